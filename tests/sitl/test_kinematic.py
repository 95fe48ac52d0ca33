"""The point agent: exact straight-line motion at 0.5 m/s behind the autopilot's interface."""

from __future__ import annotations

import math

import pytest

from sitl.autopilot import Autopilot, FenceCircle, Mode, Waypoint
from sitl.kinematic import KinematicAgent


def public(cls) -> set[str]:
    return {n for n in dir(cls) if not n.startswith("_")}


def test_same_command_surface_as_the_autopilot():
    assert public(Autopilot) - {"state_of_charge"} == public(KinematicAgent)


def test_moves_straight_to_the_goal_at_half_a_metre_per_second():
    agent = KinematicAgent(start=(1.0, 2.0, 0.0))
    agent.arm()
    agent.reposition(1.0 + 30.0, 2.0 + 40.0)  # 50 m away
    agent.step(40.0)
    s = agent.status()
    assert math.hypot(s.x_m - 1.0, s.y_m - 2.0) == pytest.approx(20.0)
    assert (s.x_m - 1.0) / (s.y_m - 2.0) == pytest.approx(0.75)
    assert math.hypot(s.vx_mps, s.vy_mps) == pytest.approx(0.5) and s.heading_rad == pytest.approx(math.atan2(4, 3))
    agent.step(70.0)
    s = agent.status()
    assert (s.x_m, s.y_m) == pytest.approx((31.0, 42.0), abs=1e-12) and s.goal_reached
    reached = [e for e in agent.pop_events() if e.kind == "goal_reached"]
    assert len(reached) == 1 and reached[0].time_s == pytest.approx(100.0)


def test_a_mission_takes_the_sum_of_the_legs_over_the_speed():
    agent = KinematicAgent()
    agent.arm()
    agent.upload_mission([Waypoint(10.0, 0.0), Waypoint(10.0, 10.0, speed_mps=1.0), Waypoint(0.0, 0.0, hold_s=3.0)])
    agent.start_mission()
    agent.step(100.0)
    events = {(e.kind, e.seq): e.time_s for e in agent.pop_events()}
    assert events[("mission_item_reached", 0)] == pytest.approx(20.0)
    assert events[("mission_item_reached", 1)] == pytest.approx(30.0)
    assert events[("mission_item_reached", 2)] == pytest.approx(30.0 + math.sqrt(200.0), abs=0.05)
    assert events[("mission_finished", None)] == pytest.approx(events[("mission_item_reached", 2)] + 3.0, abs=0.05)


def test_stops_on_the_grown_exclusion_circle_and_reports():
    agent = KinematicAgent()
    agent.upload_fence([FenceCircle(20.0, 0.0, 2.0)])
    agent.arm()
    agent.reposition(20.0, 0.0)  # a goal inside the circle, as the paper's source
    agent.step(100.0)
    s = agent.status()
    margin = agent.get_param("ASV_GF_MARGIN")
    assert s.x_m == pytest.approx(20.0 - 2.0 - margin) and s.y_m == 0.0
    assert s.mode is Mode.HOLD and s.fence_hold and not s.goal_reached
    assert [e.kind for e in agent.pop_events()].count("fence_breach_predicted") == 1
    assert agent.reposition(17.0, 5.0).ok  # a detour that leaves the circle alone
    agent.step(30.0)
    assert agent.status().goal_reached


def test_ignores_the_current_and_draws_no_energy():
    agent = KinematicAgent()
    agent.arm()
    agent.reposition(0.0, 10.0)
    agent.step(30.0)
    s = agent.status()
    assert s.battery_remaining == 1.0 and s.energy_used_wh == 0.0 and s.thrust_left_n == 0.0
    assert (s.x_m, s.y_m) == pytest.approx((0.0, 10.0))


def test_disarmed_agent_stays_put():
    agent = KinematicAgent()
    assert not agent.reposition(5.0, 0.0).ok
    agent.step(10.0)
    assert (agent.status().x_m, agent.status().y_m) == (0.0, 0.0)
