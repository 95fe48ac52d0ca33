"""The issue's measures on the whole simulated boat: speed holding in a current, waypoints in every
direction, the exclusion fence, top speed and endurance. The river runs west at 1.5 m/s unless said."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.autopilot import Autopilot, FenceCircle, Mode, Waypoint
from vehicle_model.boat import Boat
from vehicle_model.hull import HullParams

RIVER = (-1.5, 0.0)


def uniform(current):
    return lambda t_s, x_m, y_m: current


def fly(ap: Autopilot, seconds: float, dt: float = 0.05):
    """Step and record (t, x, y, vx, vy) every dt; stops early once the goal is reached."""
    rows = []
    for _ in range(round(seconds / dt)):
        ap.step(dt)
        s = ap.status()
        rows.append((s.time_s, s.x_m, s.y_m, s.vx_mps, s.vy_mps))
    return np.array(rows)


@pytest.mark.parametrize("course_deg", [0, 45, 90, 135, 180, 225, 270, 315])
def test_straight_runs_hold_half_a_metre_per_second_in_a_river(course_deg):
    """0: upstream, 180: downstream, 90/270: across; the boat starts at rest facing east."""
    ap = Autopilot(current_fn=uniform(RIVER))
    assert ap.arm().ok
    th = math.radians(course_deg)
    assert ap.reposition(40 * math.cos(th), 40 * math.sin(th)).ok
    track = fly(ap, 140.0)
    along = track[:, 1] * math.cos(th) + track[:, 2] * math.sin(th)
    window = (along > 10.0) & (along < 34.0)  # after the start transient, before the goal
    speed = np.hypot(track[window, 3], track[window, 4])
    assert window.sum() > 500
    assert np.all(np.abs(speed - 0.5) <= 0.05), (speed.min(), speed.max())
    assert ap.status().goal_reached


@pytest.mark.parametrize("bearing_deg", range(0, 360, 30))
def test_waypoints_in_every_direction_are_reached_within_the_acceptance_radius(bearing_deg):
    th = math.radians(bearing_deg)
    for distance in (10.0, 25.0, 40.0):
        ap = Autopilot(current_fn=uniform(RIVER), start=(0.0, 0.0, math.radians(90)))
        ap.arm()
        goal = (distance * math.cos(th), distance * math.sin(th))
        ap.reposition(*goal)
        reached_at = None
        for _ in range(round((distance / 0.5 + 40.0) / 0.05)):
            ap.step(0.05)
            if any(e.kind == "goal_reached" for e in ap.pop_events()):
                s = ap.status()
                reached_at = math.hypot(s.x_m - goal[0], s.y_m - goal[1])
                break
        assert reached_at is not None, f"goal {goal} not reached"
        assert reached_at <= ap.get_param("NAV_ACC_RAD")
        ap.step(30.0)  # and it keeps station there, in the current
        s = ap.status()
        assert math.hypot(s.x_m - goal[0], s.y_m - goal[1]) <= ap.get_param("NAV_ACC_RAD")


def test_a_mission_around_the_compass_is_flown_in_order():
    legs = [(40, 0), (40, 30), (10, 30), (10, -10), (-20, -10), (-20, 20), (0, 0)]
    ap = Autopilot(current_fn=uniform(RIVER))
    ap.arm()
    assert ap.upload_mission([Waypoint(x, y) for x, y in legs]).ok
    assert ap.start_mission().ok
    ap.step(600.0)
    events = ap.pop_events()
    reached = [e.seq for e in events if e.kind == "mission_item_reached"]
    assert reached == list(range(len(legs)))
    assert [e.kind for e in events].count("mission_finished") == 1
    s = ap.status()
    assert s.mission_finished and s.mission_current == len(legs) - 1 and s.mode is Mode.MISSION


CIRCLE = FenceCircle(20.0, 0.0, 2.0)


@pytest.mark.parametrize("current", [(0.0, 0.0), (1.5, 0.0), (-1.5, 0.0), (0.0, 1.5)],
                         ids=["still", "towards-circle", "away", "across"])
@pytest.mark.parametrize("speed", [0.5, 2.0])
@pytest.mark.parametrize("goal", [(20.0, 0.0), (40.0, 1.0)], ids=["inside", "behind"])
def test_a_path_through_the_exclusion_circle_holds_before_it(current, speed, goal):
    ap = Autopilot(current_fn=uniform(current))
    assert ap.upload_fence([CIRCLE]).ok
    ap.arm()
    ap.step(10.0)
    ap.reposition(*goal, speed_mps=speed)
    track = fly(ap, 120.0)
    closest = np.hypot(track[:, 1] - CIRCLE.x_m, track[:, 2] - CIRCLE.y_m).min()
    assert closest > CIRCLE.radius_m + HullParams().radius_m  # the hull never touched the circle
    breaches = [e for e in ap.pop_events() if e.kind == "fence_breach_predicted"]
    assert len(breaches) == 1 and "exclusion circle 0" in breaches[0].text
    s = ap.status()
    assert s.mode is Mode.HOLD and s.fence_hold and not s.goal_reached and s.goal == goal
    assert s.x_m < CIRCLE.x_m - CIRCLE.radius_m  # held on the near side


def test_a_detour_after_a_fence_hold_is_flown():
    ap = Autopilot()
    ap.upload_fence([CIRCLE])
    ap.arm()
    ap.reposition(40.0, 0.0)
    ap.step(60.0)
    assert ap.status().fence_hold
    for x, y in ((20.0, 5.0), (40.0, 0.0)):
        assert ap.reposition(x, y).ok
        for _ in range(100):
            ap.step(1.0)
            if ap.status().goal_reached:
                break
        s = ap.status()
        assert s.goal_reached and not s.fence_hold


def test_top_speed_in_still_water():
    boat = Boat()
    boat.step(1.0, 1.0, n_steps=3000)
    assert 1.8 <= boat.ground_velocity_mps[0] <= 2.2
    ap = Autopilot()
    ap.arm()
    ap.reposition(200.0, 0.0, speed_mps=2.0)
    track = fly(ap, 60.0)
    speed = np.hypot(track[:, 3], track[:, 4])[track[:, 1] > 30.0]
    assert np.all(np.abs(speed - 2.0) <= 0.2)


def test_ten_minutes_at_cruise_fit_six_to_eight_hours_of_endurance():
    ap = Autopilot()
    ap.arm()
    ap.reposition(1000.0, 0.0)
    ap.step(600.0)
    s = ap.status()
    hours_from_charge = (10 / 60) / (1.0 - s.battery_remaining)
    hours_from_energy = (18.0 * 14.8) / (s.energy_used_wh * 6)
    assert 6.0 <= hours_from_charge <= 8.0
    assert 6.0 <= hours_from_energy <= 8.0


def test_a_head_current_stronger_than_the_boat_carries_it_downstream():
    ap = Autopilot(current_fn=uniform((-2.4, 0.0)))
    ap.arm()
    ap.reposition(50.0, 0.0)
    ap.step(30.0)
    s = ap.status()
    assert s.vx_mps < 0.0 and s.x_m < 0.0 and not s.goal_reached
    assert s.thrust_left_n > 40.0 and s.thrust_right_n > 40.0  # full ahead, nose into the current
    assert abs(s.heading_rad) < 0.2


class _InProcessVehicle:
    """The Vehicle port over the autopilot, as the autonomy sees it (for the routing check below)."""

    def __init__(self, ap: Autopilot):
        self.ap = ap

    @property
    def time_s(self) -> float:
        return self.ap.time_s

    def position_m(self) -> tuple[float, float]:
        s = self.ap.status()
        return s.x_m, s.y_m

    def heading_rad(self) -> float:
        return self.ap.status().heading_rad

    def goto(self, x_m: float, y_m: float) -> None:
        assert self.ap.reposition(x_m, y_m).ok

    def goal_reached(self) -> bool:
        return self.ap.status().goal_reached

    def hold(self) -> None:
        self.ap.hold()


@pytest.mark.parametrize("current", [(0.0, 0.0), (-1.5, 0.0), (1.5, 0.0), (0.0, 1.5)],
                         ids=["still", "river-west", "river-east", "across"])
@pytest.mark.parametrize(("goal", "in_zone"), [((40.0, 1.0), False), ((20.0, 0.5), True)], ids=["round", "inside"])
def test_routes_planned_by_the_autonomy_never_trip_the_fence(current, goal, in_zone):
    """The autonomy routes on the circle grown by 1 m; the autopilot's fence (grown by the hull's
    0.5 m) must let those routes through, and the hull must still stay out."""
    from autonomy.exclusion import ExclusionZone
    from autonomy.routing import RoutedVehicle

    ap = Autopilot(current_fn=uniform(current))
    ap.upload_fence([CIRCLE])
    ap.arm()
    vehicle = RoutedVehicle(_InProcessVehicle(ap), ExclusionZone(CIRCLE.x_m, CIRCLE.y_m, CIRCLE.radius_m, 1.0))
    vehicle.goto(*goal)
    closest = math.inf
    for _ in range(round(200 / 0.05)):
        ap.step(0.05)
        s = ap.status()
        closest = min(closest, math.hypot(s.x_m - CIRCLE.x_m, s.y_m - CIRCLE.y_m))
        vehicle.follow()  # what the search runner does every tick
        if vehicle.goal_reached():
            break
    assert vehicle.goal_reached() and vehicle.reached_zone == in_zone
    assert not [e for e in ap.pop_events() if e.kind == "fence_breach_predicted"]
    assert closest > CIRCLE.radius_m + HullParams().radius_m
