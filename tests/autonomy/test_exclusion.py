"""Routing around the exclusion circle: never through it, shortest way round, goal inside = found."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autonomy.exclusion import ExclusionZone, plan_route

ZONE = ExclusionZone(0.0, 0.0, 2.0, margin_m=1.0)


def _min_clearance(points) -> float:
    """Smallest distance from the zone centre to the polyline through points."""
    best = math.inf
    for p, q in zip(points[:-1], points[1:], strict=True):
        p, q = np.asarray(p), np.asarray(q)
        d = q - p
        t = 0.0 if not d.any() else float(np.clip(-(p @ d) / (d @ d), 0, 1))
        best = min(best, float(np.linalg.norm(p + t * d)))
    return best


def test_clear_path_is_direct():
    route = plan_route((-10.0, 5.0), (10.0, 5.0), ZONE)
    assert route.waypoints == ((10.0, 5.0),) and not route.goal_in_zone


def test_no_zone_is_direct():
    assert plan_route((0.0, 0.0), (3.0, 4.0), None).waypoints == ((3.0, 4.0),)


def test_crossing_path_goes_round_the_shorter_side():
    route = plan_route((-10.0, 0.5), (10.0, 0.5), ZONE)
    pts = [(-10.0, 0.5), *route.waypoints]
    assert route.final == (10.0, 0.5)
    assert _min_clearance(pts) >= ZONE.planning_radius_m - 1e-9
    assert all(p[1] > 0 for p in route.waypoints[:-1])  # the goal line is north of centre: go north
    length = sum(math.dist(p, q) for p, q in zip(pts[:-1], pts[1:], strict=True))
    assert length < 20.0 + math.pi * 3  # far shorter than any detour the long way


def test_goal_inside_zone_stops_on_the_boundary_facing_the_boat():
    route = plan_route((-20.0, 0.0), (0.5, 0.0), ZONE)
    assert route.goal_in_zone
    assert route.final == pytest.approx((-3.0, 0.0))


def test_start_inside_margin_leaves_radially():
    route = plan_route((2.5, 0.0), (-10.0, 0.0), ZONE)
    assert route.waypoints[0] == pytest.approx((3.0, 0.0))
    assert _min_clearance([(2.5, 0.0), *route.waypoints]) >= ZONE.radius_m


coords = st.floats(-30, 30, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(coords, coords, coords, coords)
def test_routes_never_enter_the_zone(sx, sy, gx, gy):
    if math.hypot(sx, sy) < ZONE.planning_radius_m:
        return
    route = plan_route((sx, sy), (gx, gy), ZONE)
    pts = [(sx, sy), *route.waypoints]
    assert _min_clearance(pts) >= ZONE.planning_radius_m - 1e-6
    if not route.goal_in_zone:
        assert route.final == (gx, gy)
    else:
        assert math.hypot(*route.final) == pytest.approx(ZONE.planning_radius_m)


@settings(max_examples=300, deadline=None)
@given(st.floats(0, 2 * math.pi), st.floats(0.0, 1.0), coords, coords)
def test_start_inside_the_margin_never_loops(angle, depth, gx, gy):
    """A start between the fence and the planning circle (tracking error) leaves radially."""
    r = ZONE.radius_m + depth * ZONE.margin_m
    start = (r * math.cos(angle), r * math.sin(angle))
    route = plan_route(start, (gx, gy), ZONE)
    assert route.waypoints
    if not route.goal_in_zone:
        assert route.final == (gx, gy)
        assert _min_clearance([start, *route.waypoints]) >= ZONE.radius_m - 1e-9
