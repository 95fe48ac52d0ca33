"""The move geometry and the decision record, against hand-computed values."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autonomy.config import StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.records import Behaviour, DecisionRecord, Trigger

P = StrategyParams()
WEST = math.pi  # flow towards -x: upflow is east (+x)


def test_upflow_and_wrap():
    assert moves.upflow_rad(WEST) == pytest.approx(2 * math.pi)
    assert moves.wrap_rad(moves.upflow_rad(WEST)) == pytest.approx(0.0)
    assert moves.wrap_rad(-math.pi) == pytest.approx(math.pi)
    assert moves.wrap_rad(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_side_of():
    assert moves.side_of((0, 0), 0.0, (5, 1)) == 1  # north of an eastward line: left
    assert moves.side_of((0, 0), 0.0, (5, -1)) == -1
    assert moves.side_of((0, 0), math.pi / 2, (-1, 3)) == 1  # west of a northward line: left


def test_source_directed_points_at_the_estimate_with_three_sigma():
    goal, length, angle = moves.source_directed_goal((0, 0), (30, 40), 2.0, WEST, P)
    assert length == pytest.approx(6.0)  # 3 sigma_y
    assert angle == pytest.approx(math.atan2(40, 30))
    assert goal == pytest.approx((3.6, 4.8))


def test_source_directed_step_is_clamped_and_stops_at_the_estimate():
    assert moves.source_directed_step_m((0, 0), (100, 0), 0.01, P) == P.min_step_m
    assert moves.source_directed_step_m((0, 0), (100, 0), 50.0, P) == P.max_step_m
    assert moves.source_directed_step_m((0, 0), (4, 0), 5.0, P) == pytest.approx(4.0)  # not past the estimate
    assert moves.source_directed_step_m((0, 0), (0.2, 0), 5.0, P) == P.min_step_m  # but at least the minimum
    assert moves.source_directed_step_m((0, 0), (100, 0), math.nan, P) == P.max_step_m


def test_source_directed_step_without_a_plume_width_goes_to_the_estimate():
    """Issue 15: upstream of the estimate sigma_y = 0, and the step used to be the 1 m minimum, repeated."""
    assert moves.source_directed_step_m((0, 0), (8, 0), 0.0, P) == pytest.approx(8.0)
    assert moves.source_directed_step_m((0, 0), (80, 0), 0.0, P) == P.max_step_m
    assert moves.source_directed_step_m((0, 0), (0.3, 0), 0.0, P) == P.min_step_m


def test_source_direction_at_the_estimate_is_upflow():
    assert moves.source_angle_rad((3, 3), (3, 3), WEST) == pytest.approx(2 * math.pi)


@pytest.mark.parametrize("sign", [1, -1])
def test_crossflow_deviates_gamma_from_the_source_direction(sign):
    goal, length, angle = moves.crossflow_goal((0, 0), (50, 0), 12.0, sign, WEST, P)
    assert angle == pytest.approx(sign * math.radians(80))
    assert length == 12.0
    assert goal == pytest.approx((12 * math.cos(math.radians(80)), sign * 12 * math.sin(math.radians(80))))


def test_crossflow_rejects_a_bad_sign():
    with pytest.raises(ValueError, match="sign"):
        moves.crossflow_goal((0, 0), (50, 0), 12.0, 0, WEST, P)


def test_fast_cognitive_blend_ends_are_the_two_vectors():
    here, est = (0.0, 0.0), (50.0, 10.0)
    for alpha, reference in ((0.0, moves.source_directed_goal(here, est, 3.0, WEST, P)),
                             (1.0, moves.crossflow_goal(here, est, 15.0, 1, WEST, P))):
        goal, length, angle = moves.fast_cognitive_goal(here, est, 3.0, 15.0, 1, alpha, WEST, P)
        assert goal == pytest.approx(reference[0])
        assert length == pytest.approx(reference[1])


def test_fast_cognitive_blend_is_the_weighted_sum():
    here, est = (10.0, -5.0), (50.0, 10.0)
    (ex, ey), _, _ = moves.source_directed_goal(here, est, 3.0, WEST, P)
    (cx, cy), _, _ = moves.crossflow_goal(here, est, 15.0, -1, WEST, P)
    goal, length, _ = moves.fast_cognitive_goal(here, est, 3.0, 15.0, -1, 0.3, WEST, P)
    expected = (here[0] + 0.7 * (ex - here[0]) + 0.3 * (cx - here[0]),
                here[1] + 0.7 * (ey - here[1]) + 0.3 * (cy - here[1]))
    assert goal == pytest.approx(expected)
    assert length == pytest.approx(moves.distance_m(here, expected))


def test_fast_cognitive_alpha_is_clipped():
    a = moves.fast_cognitive_goal((0, 0), (50, 0), 3.0, 15.0, 1, 7.0, WEST, P)
    b = moves.fast_cognitive_goal((0, 0), (50, 0), 3.0, 15.0, 1, 1.0, WEST, P)
    assert a == b


def test_ellipse_is_closed_aligned_with_the_flow_and_starts_near_the_agent():
    pts = moves.ellipse_waypoints((100, 5), 6.0, 2.0, WEST, 8, start=(90, 5))
    assert len(pts) == 9 and pts[0] == pts[-1]
    assert pts[0] == pytest.approx((94, 5))  # the along-flow vertex nearest the agent (downflow)
    for x, y in pts:
        assert ((x - 100) / 6) ** 2 + ((y - 5) / 2) ** 2 == pytest.approx(1.0)
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    assert max(xs) - min(xs) == pytest.approx(12.0) and max(ys) - min(ys) == pytest.approx(4.0)
    # counter-clockwise around the centre
    area = sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(pts, pts[1:], strict=False)) / 2
    assert area > 0


@given(st.floats(-math.pi, math.pi), st.floats(0.5, 20), st.floats(0.5, 20))
def test_ellipse_points_lie_on_the_rotated_ellipse(phi, ra, rc):
    pts = moves.ellipse_waypoints((0, 0), ra, rc, phi, 6, start=(30, 30))
    for x, y in pts:
        along = x * math.cos(phi) + y * math.sin(phi)
        across = -x * math.sin(phi) + y * math.cos(phi)
        assert (along / ra) ** 2 + (across / rc) ** 2 == pytest.approx(1.0)


def test_path_length():
    assert moves.path_length_m((0, 0), ((3, 4), (3, 0))) == pytest.approx(9.0)


def _add(record, behaviour):
    record.add(time_s=len(record), position_m=(0, 0), behaviour=behaviour, trigger=Trigger.ARRIVAL,
               waypoints_m=((1, 1),), concentration_gpm3=0.0, detected=False)


def test_decision_counts_as_in_the_paper():
    record = DecisionRecord()
    for b in ("plume_search", "plume_search", "source_directed", "source_directed", "crossflow", "source_directed",
              "crossflow", "crossflow", "recovery"):
        _add(record, Behaviour(b))
    c = record.counts()
    assert c.plume_search_legs == 2
    assert c.decisions == 7
    assert c.switches == 4 and c.continuations == 2
    assert c.switches + c.continuations == c.decisions - 1
    assert c.source_directed == 3 and c.crossflow == 3
    assert c.by_behaviour == {"source_directed": 3, "crossflow": 3, "recovery": 1}
    assert record[3].goal_m == (1.0, 1.0) and record[3].index == 3


def test_empty_record_counts_and_bad_decisions():
    c = DecisionRecord().counts()
    assert (c.decisions, c.switches, c.continuations) == (0, 0, 0)
    with pytest.raises(ValueError, match="waypoint"):
        DecisionRecord().add(time_s=0, position_m=(0, 0), behaviour=Behaviour.SURGE, trigger=Trigger.START,
                             waypoints_m=(), concentration_gpm3=0, detected=False)


def test_strategy_params_are_validated():
    from scenarios import catalog

    text = (catalog.BUILTIN_DIR / "s3.toml").read_text() + "\n[strategy]\ncast_legs = 0\nsurge_length_m = 4.0\n"
    with pytest.raises(catalog.ScenarioError, match=r"strategy.cast_legs: expected >= 1"):
        catalog.parse_scenario(text)
    good = catalog.parse_scenario(text.replace("cast_legs = 0", "cast_legs = 2"))
    assert good.strategy.cast_legs == 2 and good.strategy.surge_length_m == 4.0
    with pytest.raises(ValueError, match="min_step_m must not exceed max_step_m"):
        StrategyParams(min_step_m=5.0, max_step_m=2.0)


def test_hybrid_crossflow_angle_narrows_from_gamma_as_the_belief_converges():
    p = StrategyParams(crossflow_angle_deg=80.0, crossflow_angle_min_deg=20.0)
    assert moves.crossflow_angle_deg(1.0, p) == 80.0 and moves.crossflow_angle_deg(2.0, p) == 80.0
    assert moves.crossflow_angle_deg(0.5, p) == pytest.approx(50.0)
    assert moves.crossflow_angle_deg(0.0, p) == pytest.approx(20.0)
    assert moves.crossflow_angle_deg(0.3, StrategyParams()) == pytest.approx(24.0)  # by default gamma_t = gamma alpha
    assert moves.crossflow_angle_deg(0.3, StrategyParams(crossflow_angle_min_deg=80.0)) == 80.0  # fixed
    goal, _, angle = moves.crossflow_goal((0.0, 0.0), (10.0, 0.0), 5.0, 1, math.pi, p, gamma_deg=30.0)
    assert angle == pytest.approx(math.radians(30.0))
    assert goal == pytest.approx((5 * math.cos(angle), 5 * math.sin(angle)))


def test_spiral_corners_around_the_centre():
    corners = [moves.spiral_corner((10.0, 5.0), k, 2.0, 0.0) for k in range(7)]
    expected = [(10, 5), (12, 5), (12, 7), (8, 7), (8, 3), (14, 3), (14, 9)]
    assert corners == [pytest.approx(c) for c in expected]
