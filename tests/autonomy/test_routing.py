"""RoutedVehicle on a kinematic double: the path keeps out of the zone; goal inside = found."""

from __future__ import annotations

import math

from autonomy.exclusion import ExclusionZone
from autonomy.ports import Vehicle
from autonomy.routing import RoutedVehicle


class PointVehicle:
    """Moves straight to its goal at a fixed speed when stepped; reached within 0.5 m."""

    def __init__(self, x: float, y: float) -> None:
        self.x, self.y, self.goal, self.t = x, y, None, 0.0
        self.track = [(x, y)]

    @property
    def time_s(self) -> float:
        return self.t

    def position_m(self):
        return (self.x, self.y)

    def heading_rad(self) -> float:
        return 0.0

    def goto(self, x, y):
        self.goal = (x, y)

    def goal_reached(self):
        return self.goal is None or math.dist((self.x, self.y), self.goal) < 0.5

    def hold(self):
        self.goal = None

    def step(self, dt):
        self.t += dt
        if self.goal is None:
            return
        d = math.dist((self.x, self.y), self.goal)
        s = min(d, 0.5 * dt)
        if d > 0:
            self.x += (self.goal[0] - self.x) / d * s
            self.y += (self.goal[1] - self.y) / d * s
        self.track.append((self.x, self.y))


def _drive(routed: RoutedVehicle, inner: PointVehicle, limit=2000):
    """What the search runner does every tick: follow the route, then ask."""
    for _ in range(limit):
        routed.follow()
        if routed.goal_reached():
            return True
        inner.step(0.2)
    return False


def test_routed_vehicle_is_a_vehicle_and_goes_around():
    inner = PointVehicle(-20.0, 0.0)
    routed = RoutedVehicle(inner, ExclusionZone(0.0, 0.0, 2.0, margin_m=1.0))
    assert isinstance(routed, Vehicle)
    routed.goto(20.0, 0.0)
    assert _drive(routed, inner)
    assert math.dist(inner.position_m(), (20.0, 0.0)) < 0.5
    assert min(math.hypot(x, y) for x, y in inner.track) > 2.0
    assert not routed.reached_zone


def test_goal_inside_zone_is_reached_at_the_boundary():
    inner = PointVehicle(-20.0, 1.0)
    routed = RoutedVehicle(inner, ExclusionZone(0.0, 0.0, 2.0, margin_m=1.0))
    routed.goto(0.0, 0.0)
    assert _drive(routed, inner)
    assert routed.reached_zone
    assert 2.0 < math.hypot(*inner.position_m()) < 3.6
    assert routed.goal == routed.zone_goal == (0.0, 0.0)
    routed.goto(5.0, 5.0)  # the tree's next decision, in the same tick: the zone goal stays
    assert routed.reached_zone and routed.zone_goal == (0.0, 0.0)


def test_hold_drops_the_route():
    inner = PointVehicle(-20.0, 0.0)
    routed = RoutedVehicle(inner, ExclusionZone(0.0, 0.0, 2.0))
    routed.goto(20.0, 0.0)
    routed.hold()
    assert inner.goal is None and routed.goal_reached()


def test_goal_reached_is_a_query():
    inner = PointVehicle(-20.0, 0.0)
    routed = RoutedVehicle(inner, ExclusionZone(0.0, 0.0, 2.0, margin_m=1.0))
    routed.goto(20.0, 0.0)
    assert len(routed.route.waypoints) > 2
    first = inner.goal
    while math.dist(inner.position_m(), first) > 0.1:
        inner.step(0.2)
    for _ in range(5):  # at the first waypoint: asking, however often, moves nothing on
        assert not routed.goal_reached()
    assert inner.goal == first and not routed.reached_zone
    routed.follow()
    assert inner.goal == routed.route.waypoints[1]
