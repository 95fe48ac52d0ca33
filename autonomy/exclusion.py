"""Routing around a circular exclusion zone (the source platform in the field trials).

The autopilot holds before any predicted breach of a fence; keeping the boat moving is the
planner's job: a goal whose straight path crosses the circle is reached along the shorter way
round — tangent from the boat to the circle, an arc on the circle, tangent to the goal — and a
goal inside the circle is replaced by the nearest point of its boundary, where arriving means
the source is found. The circle used for planning is the zone inflated by a margin, so the
boat's tracking error does not reach the fence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ExclusionZone:
    x_m: float
    y_m: float
    radius_m: float
    margin_m: float = 1.0

    def __post_init__(self) -> None:
        if self.radius_m <= 0 or self.margin_m < 0:
            raise ValueError(f"exclusion zone needs radius_m > 0 and margin_m >= 0, got {self}")

    @property
    def planning_radius_m(self) -> float:
        return self.radius_m + self.margin_m

    def contains(self, x_m: float, y_m: float, *, inflated: bool = False) -> bool:
        r = self.planning_radius_m if inflated else self.radius_m
        return math.hypot(x_m - self.x_m, y_m - self.y_m) < r


@dataclass(frozen=True)
class Route:
    """Waypoints to follow in order (the last is the goal or its replacement)."""

    waypoints: tuple[tuple[float, float], ...]
    goal_in_zone: bool  # the requested goal lay inside the zone: arriving ends the search

    @property
    def final(self) -> tuple[float, float]:
        return self.waypoints[-1]


def _segment_hits_circle(p: tuple[float, float], q: tuple[float, float], c: tuple[float, float], r: float) -> bool:
    px, py = p[0] - c[0], p[1] - c[1]
    dx, dy = q[0] - p[0], q[1] - p[1]
    length_sq = dx * dx + dy * dy
    t = 0.0 if length_sq == 0 else max(0.0, min(1.0, -(px * dx + py * dy) / length_sq))
    return math.hypot(px + t * dx, py + t * dy) < r - 1e-9


def _tangent_angles(p: tuple[float, float], c: tuple[float, float], r: float) -> tuple[float, float]:
    """Polar angles (around c) of the two tangent points seen from p (outside the circle)."""
    d = math.hypot(p[0] - c[0], p[1] - c[1])
    base = math.atan2(p[1] - c[1], p[0] - c[0])
    half = math.acos(min(1.0, r / d))
    return base + half, base - half


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _first_hit(p: tuple[float, float], q: tuple[float, float], c: tuple[float, float], r: float) -> tuple[float, float]:
    """Where the segment from p (outside) towards q (inside) first meets the circle."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    fx, fy = p[0] - c[0], p[1] - c[1]
    a, b, k = dx * dx + dy * dy, 2 * (fx * dx + fy * dy), fx * fx + fy * fy - r * r
    t = (-b - math.sqrt(max(0.0, b * b - 4 * a * k))) / (2 * a)
    return (p[0] + t * dx, p[1] + t * dy)


def plan_route(start: tuple[float, float], goal: tuple[float, float], zone: ExclusionZone | None,
               *, arc_step_rad: float = math.radians(20)) -> Route:
    """The path from ``start`` to ``goal`` that keeps out of ``zone`` (inflated by its margin)."""
    if zone is None:
        return Route((goal,), False)
    c, r = (zone.x_m, zone.y_m), zone.planning_radius_m
    goal_in_zone = zone.contains(*goal, inflated=True)
    if math.hypot(start[0] - c[0], start[1] - c[1]) < r:
        if goal_in_zone:  # at the boundary already, heading in: arrived
            return Route((start,), True)
        ang = math.atan2(start[1] - c[1], start[0] - c[0])  # leave radially, then plan from outside
        exit_point = (c[0] + r * (1 + 1e-9) * math.cos(ang), c[1] + r * (1 + 1e-9) * math.sin(ang))
        return Route((exit_point, *_route_outside(exit_point, goal, c, r, arc_step_rad)), False)
    if goal_in_zone:  # drive at the goal, stop where the path meets the circle
        return Route((_first_hit(start, goal, c, r),), True)
    return Route(_route_outside(start, goal, c, r, arc_step_rad), False)


def _route_outside(start: tuple[float, float], goal: tuple[float, float], c: tuple[float, float], r: float,
                   arc_step_rad: float) -> tuple[tuple[float, float], ...]:
    """Waypoints from ``start`` to ``goal``, both outside the circle, that keep out of it."""
    if not _segment_hits_circle(start, goal, c, r):
        return (goal,)
    # leave on a tangent from the start, go round the shorter way, arrive on a tangent to the goal
    start_angles, goal_angles = _tangent_angles(start, c, r), _tangent_angles(goal, c, r)
    best: tuple[float, list[tuple[float, float]]] | None = None
    for a0, a1, direction in ((start_angles[0], goal_angles[1], 1.0), (start_angles[1], goal_angles[0], -1.0)):
        sweep = _wrap(a1 - a0)
        if direction * sweep < 0:
            sweep += direction * 2 * math.pi
        steps = max(1, math.ceil(abs(sweep) / arc_step_rad))
        # polygon vertices just outside the circle, so that the chords between them stay clear of it
        r_out = r / math.cos(abs(sweep) / steps / 2)
        points = [(c[0] + r * math.cos(a0), c[1] + r * math.sin(a0))]
        points += [(c[0] + r_out * math.cos(a0 + sweep * (k - 0.5) / steps),
                    c[1] + r_out * math.sin(a0 + sweep * (k - 0.5) / steps)) for k in range(1, steps + 1)]
        points.append((c[0] + r * math.cos(a0 + sweep), c[1] + r * math.sin(a0 + sweep)))
        length = math.dist(start, points[0]) + abs(sweep) * r + math.dist(points[-1], goal)
        if best is None or length < best[0]:
            best = (length, points)
    return (*best[1], goal)
