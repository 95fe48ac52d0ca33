"""A Vehicle that keeps out of an exclusion zone by routing each goal around it.

Wraps any :class:`autonomy.ports.Vehicle`: ``goto`` plans a route with
:func:`autonomy.exclusion.plan_route`, and :meth:`RoutedVehicle.follow` (called by the search
runner once per tick, before the tree) hands the inner vehicle the route's next waypoint when it
has reached one. A goal inside the zone ends at the zone's boundary, and arriving there sets
:attr:`RoutedVehicle.reached_zone` (in the field trials: the source is found) and keeps that goal as
:attr:`RoutedVehicle.zone_goal` (later gotos, e.g. the tree's next decision in the same tick, do not
change it). ``goal_reached`` is a query: it changes nothing.
"""

from __future__ import annotations

from autonomy.exclusion import ExclusionZone, Route, plan_route
from autonomy.ports import Vehicle


class RoutedVehicle:
    def __init__(self, inner: Vehicle, zone: ExclusionZone | None) -> None:
        self.inner = inner
        self.zone = zone
        self.route: Route | None = None
        self.goal: tuple[float, float] | None = None  # the goal as requested (may lie inside the zone)
        self._leg = 0
        self.reached_zone = False
        self.zone_goal: tuple[float, float] | None = None  # the goal inside the zone, once reached

    @property
    def time_s(self) -> float:
        return self.inner.time_s

    def position_m(self) -> tuple[float, float]:
        return self.inner.position_m()

    def heading_rad(self) -> float:
        return self.inner.heading_rad()

    def goto(self, x_m: float, y_m: float) -> None:
        self.goal = (x_m, y_m)
        self.route = plan_route(self.inner.position_m(), (x_m, y_m), self.zone)
        self._leg = 0
        self.inner.goto(*self.route.waypoints[0])

    def follow(self) -> None:
        """Advance along the route: the next waypoint once the inner vehicle is at the current one;
        at the end of a route into the zone, the zone is reached."""
        if self.route is None or not self.inner.goal_reached():
            return
        if self._leg + 1 < len(self.route.waypoints):
            self._leg += 1
            self.inner.goto(*self.route.waypoints[self._leg])
        elif self.route.goal_in_zone and not self.reached_zone:
            self.reached_zone, self.zone_goal = True, self.goal

    def goal_reached(self) -> bool:
        """At the requested goal: the route's last waypoint reached (or no route)."""
        at_last = self.route is None or self._leg + 1 == len(self.route.waypoints)
        return at_last and self.inner.goal_reached()

    def hold(self) -> None:
        self.route = self.goal = None
        self.inner.hold()
