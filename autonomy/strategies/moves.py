"""The geometry of every move the strategies make, as pure functions of numbers.

Angles are ENU radians (0: east, counter-clockwise positive); positions are local metres.
The upflow direction is the measured flow direction (where the water goes) plus pi. A
positive ``sign`` turns to the left of a heading (counter-clockwise).
"""

from __future__ import annotations

import math

from autonomy.config import StrategyParams

Point = tuple[float, float]


def leg(start: Point, heading_rad: float, length_m: float) -> Point:
    """The point ``length_m`` from ``start`` along ``heading_rad``."""
    return (start[0] + length_m * math.cos(heading_rad), start[1] + length_m * math.sin(heading_rad))


def distance_m(a: Point, b: Point) -> float:
    return math.hypot(b[0] - a[0], b[1] - a[1])


def upflow_rad(flow_direction_rad: float) -> float:
    """The direction the water comes from."""
    return flow_direction_rad + math.pi


def wrap_rad(angle: float) -> float:
    """``angle`` wrapped into (-pi, pi]."""
    wrapped = math.remainder(angle, 2 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def flow_axes(flow_direction_rad: float) -> tuple[Point, Point]:
    """Unit vectors of the upflow axis and of the crossflow axis (to the left of upflow)."""
    up = upflow_rad(flow_direction_rad)
    ux, uy = math.cos(up), math.sin(up)
    return (ux, uy), (-uy, ux)


def flow_coordinates(point: Point, flow_direction_rad: float) -> Point:
    """``point`` in flow coordinates: (upflow, crossflow) metres."""
    (ux, uy), (cx, cy) = flow_axes(flow_direction_rad)
    return point[0] * ux + point[1] * uy, point[0] * cx + point[1] * cy


def box_extent(x_range_m: tuple[float, float], y_range_m: tuple[float, float],
               flow_direction_rad: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The (low, high) upflow and crossflow extents of an axis-aligned box (e.g. the prior's)."""
    corners = [flow_coordinates((x, y), flow_direction_rad) for x in x_range_m for y in y_range_m]
    ups, crosses = [c[0] for c in corners], [c[1] for c in corners]
    return (min(ups), max(ups)), (min(crosses), max(crosses))


def clamp_step(length_m: float, params: StrategyParams) -> float:
    """A step length limited to [min_step_m, max_step_m]; NaN (an undefined length) becomes the minimum."""
    if not math.isfinite(length_m):
        return params.min_step_m if math.isnan(length_m) else params.max_step_m
    return min(max(length_m, params.min_step_m), params.max_step_m)


def source_angle_rad(position: Point, estimate: Point, flow_direction_rad: float) -> float:
    """alpha_e, the direction from the agent to the estimated source (upflow when they coincide)."""
    dx, dy = estimate[0] - position[0], estimate[1] - position[1]
    if math.hypot(dx, dy) < 1e-9:
        return upflow_rad(flow_direction_rad)
    return math.atan2(dy, dx)


def side_of(position: Point, heading_rad: float, point: Point) -> int:
    """+1 if ``point`` lies to the left of the line through ``position`` along ``heading_rad``, else -1."""
    cross = math.cos(heading_rad) * (point[1] - position[1]) - math.sin(heading_rad) * (point[0] - position[0])
    return 1 if cross >= 0 else -1


def source_directed_step_m(position: Point, estimate: Point, plume_width_m: float, params: StrategyParams) -> float:
    """|v_e|: ``source_step_sigmas`` times the estimated plume width sigma_y, clamped, and not past the
    estimate by more than the minimum step (so that the agent arrives at the estimate). Where the
    belief gives no width (the agent level with or upstream of the estimated source, where the modelled
    plume does not reach: sigma_y = 0 or undefined) the step goes to the estimate (at most ``max_step_m``):
    a step of the minimum length there would be repeated every metre, each reading at nearly the same
    place fed to the belief as if it were new."""
    to_estimate = distance_m(position, estimate)
    if not plume_width_m > 0:
        return clamp_step(to_estimate, params)
    length = clamp_step(params.source_step_sigmas * plume_width_m, params)
    return min(length, max(to_estimate, params.min_step_m))


def source_directed_goal(position: Point, estimate: Point, plume_width_m: float, flow_direction_rad: float,
                         params: StrategyParams) -> tuple[Point, float, float]:
    """v_e = l_e (cos alpha_e, sin alpha_e): the goal, l_e and alpha_e."""
    angle = source_angle_rad(position, estimate, flow_direction_rad)
    length = source_directed_step_m(position, estimate, plume_width_m, params)
    return leg(position, angle, length), length, angle


def crossflow_goal(position: Point, estimate: Point, far_edge_distance_m: float, sign: int,
                   flow_direction_rad: float, params: StrategyParams,
                   gamma_deg: float | None = None) -> tuple[Point, float, float]:
    """v_x = l_x (cos alpha_x, sin alpha_x), alpha_x = alpha_e + sign * gamma, l_x the distance to the
    farther estimated plume boundary (clamped): the goal, l_x and alpha_x. gamma is ``gamma_deg``, by
    default ``params.crossflow_angle_deg``."""
    if sign not in (-1, 1):
        raise ValueError(f"sign must be +1 or -1, got {sign!r}")
    gamma = math.radians(params.crossflow_angle_deg if gamma_deg is None else gamma_deg)
    angle = wrap_rad(source_angle_rad(position, estimate, flow_direction_rad) + sign * gamma)
    length = clamp_step(far_edge_distance_m, params)
    return leg(position, angle, length), length, angle


def crossflow_angle_deg(alpha: float, params: StrategyParams) -> float:
    """Hybrid's gamma_t: ``crossflow_angle_deg`` under the first decision's uncertainty (alpha = 1),
    narrowing linearly to ``crossflow_angle_min_deg`` as the belief converges (alpha -> 0)."""
    alpha = min(max(alpha, 0.0), 1.0)
    return params.crossflow_angle_min_deg + (params.crossflow_angle_deg - params.crossflow_angle_min_deg) * alpha


def fast_cognitive_goal(position: Point, estimate: Point, plume_width_m: float, far_edge_distance_m: float,
                        sign: int, alpha: float, flow_direction_rad: float,
                        params: StrategyParams) -> tuple[Point, float, float]:
    """v_t = (1 - alpha) v_e + alpha v_x with alpha clipped to [0, 1]; a resultant shorter than the
    minimum step is stretched to it. Returns the goal, |v_t| and its angle."""
    alpha = min(max(alpha, 0.0), 1.0)
    (ex, ey), _, _ = source_directed_goal(position, estimate, plume_width_m, flow_direction_rad, params)
    (cx, cy), _, _ = crossflow_goal(position, estimate, far_edge_distance_m, sign, flow_direction_rad, params)
    vx = (1 - alpha) * (ex - position[0]) + alpha * (cx - position[0])
    vy = (1 - alpha) * (ey - position[1]) + alpha * (cy - position[1])
    length = math.hypot(vx, vy)
    angle = math.atan2(vy, vx) if length > 1e-9 else source_angle_rad(position, estimate, flow_direction_rad)
    length = clamp_step(length, params)
    return leg(position, angle, length), length, angle


def ellipse_waypoints(centre: Point, r_along_m: float, r_across_m: float, flow_direction_rad: float,
                      n_points: int, start: Point) -> tuple[Point, ...]:
    """A closed ellipse around ``centre`` with its ``r_along_m`` axis along the flow, flown
    counter-clockwise from the point nearest ``start``: ``n_points + 1`` waypoints, the last equal
    to the first."""
    if n_points < 3:
        raise ValueError(f"an ellipse needs at least 3 points, got {n_points}")
    c, s = math.cos(flow_direction_rad), math.sin(flow_direction_rad)

    def point(phi: float) -> Point:
        a, b = r_along_m * math.cos(phi), r_across_m * math.sin(phi)
        return (centre[0] + a * c - b * s, centre[1] + a * s + b * c)

    phases = [2 * math.pi * k / n_points for k in range(n_points)]
    first = min(range(n_points), key=lambda k: distance_m(point(phases[k]), start))
    return tuple(point(phases[(first + k) % n_points]) for k in range(n_points + 1))


def spiral_corner(centre: Point, k: int, step_m: float, first_heading_rad: float) -> Point:
    """Corner ``k`` of a square spiral around ``centre``: corner 0 is the centre, leg j (from corner j to
    j + 1) heads ``first_heading_rad + j pi / 2`` and is ``step_m * (j // 2 + 1)`` long."""
    x, y = centre
    for j in range(k):
        heading, length = first_heading_rad + j * math.pi / 2, step_m * (j // 2 + 1)
        x, y = x + length * math.cos(heading), y + length * math.sin(heading)
    return (x, y)


def path_length_m(start: Point, waypoints: tuple[Point, ...]) -> float:
    total, here = 0.0, start
    for p in waypoints:
        total += distance_m(here, p)
        here = p
    return total


def blend_goal(position: Point, goal_a: Point, goal_b: Point, weight_a: float,
               params: StrategyParams) -> tuple[Point, float, float]:
    """The goal of the step ``weight_a`` x (goal_a - position) + (1 - weight_a) x (goal_b - position),
    its length clamped to [min_step_m, max_step_m]; when the two steps cancel, the heavier one's
    direction. Returns (goal, length, heading)."""
    if not 0.0 <= weight_a <= 1.0:
        raise ValueError(f"weight_a must be in [0, 1], got {weight_a!r}")
    dx = weight_a * (goal_a[0] - position[0]) + (1.0 - weight_a) * (goal_b[0] - position[0])
    dy = weight_a * (goal_a[1] - position[1]) + (1.0 - weight_a) * (goal_b[1] - position[1])
    if math.hypot(dx, dy) < 1e-9:
        heavier = goal_a if weight_a >= 0.5 else goal_b
        dx, dy = heavier[0] - position[0], heavier[1] - position[1]
    angle = math.atan2(dy, dx)
    length = clamp_step(math.hypot(dx, dy), params)
    return leg(position, angle, length), length, angle
