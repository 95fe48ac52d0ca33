"""Hybrid and Fast-Cognitive decision leaves on crafted belief-derived parameters."""

from __future__ import annotations

import math

import py_trees
import pytest
from py_trees.common import Status

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import fast_cognitive, hybrid, weighted
from autonomy.strategies.leaves.perceive import OdourDetected
from autonomy.strategies.records import Behaviour, Trigger
from autonomy.strategies.state import NAMESPACE, BeliefParameters, Due
from tests.support.strategy import KinematicAgent, mission_board, ports

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
PARAMS = StrategyParams()
GAMMA = math.radians(PARAMS.crossflow_angle_deg)


def crafted(estimate=(100.0, 2.0), u=8.0, width=1.5, far_edge=(90.0, -5.0), far_d=5.0):
    return BeliefParameters(estimate_m=estimate, uncertainty_m=u, source_std_m=(2.0, 1.0), plume_width_m=width,
                            far_edge_m=far_edge, far_edge_distance_m=far_d)


def decide(node, agent, board, parameters, *, detected=False):
    kw = ports(agent)
    for n in node.iterate():
        n.setup(**kw)
    board.set("state/parameters", parameters)
    board.set("state/contact", detected)
    board.set("state/due", Due(Trigger.DETECTION, kw["cpu_clock"]()))
    node.tick_once()
    assert node.status == Status.SUCCESS
    return kw["record"][-1]


def heading_and_length(d):
    (x0, y0), (x1, y1) = d.position_m, d.goal_m
    return math.atan2(y1 - y0, x1 - x0), math.hypot(x1 - x0, y1 - y0)


def test_source_directed_vector_points_at_the_estimate_scaled_by_the_plume_width():
    board = mission_board()
    d = decide(hybrid.SourceDirectedVector(SEARCH, PARAMS, namespace=NAMESPACE), KinematicAgent(90.0, 0.0), board,
               crafted())
    assert d.behaviour is Behaviour.SOURCE_DIRECTED and d.trigger is Trigger.DETECTION
    assert heading_and_length(d) == pytest.approx((math.atan2(2.0, 10.0), 4.5))
    assert d.compute_s > 0
    assert board.get("plan").preemptible and board.get("plan").decision == d.index


def test_in_contact_at_the_estimate_the_hybrid_explores_instead_of_shuffling():
    """Issue 15: within theta_2 of the estimate with U_t > theta_1 (Memory Recovery spent) v_e was a 1 m
    step, taken again and again on the spot; now the crossflow vector explores."""
    board = mission_board()
    tree = hybrid.build(SEARCH, PARAMS, namespace=NAMESPACE).children[1].children[2].children[1]
    switch = tree.children[1].children[2]
    assert switch.name == "Detection Switch"
    d = decide(switch, KinematicAgent(99.0, 1.5), board, crafted(), detected=True)
    assert d.behaviour is Behaviour.CROSSFLOW and heading_and_length(d)[1] == pytest.approx(5.0)
    far = decide(switch, KinematicAgent(90.0, 0.0), board, crafted(), detected=True)
    assert far.behaviour is Behaviour.SOURCE_DIRECTED


def test_hybrid_crossflow_narrows_its_deviation_as_the_belief_converges():
    board = mission_board()
    params = StrategyParams(crossflow_angle_min_deg=20.0)
    node = hybrid.CrossflowVector(SEARCH, params, namespace=NAMESPACE)
    agent = KinematicAgent(90.0, 0.0)
    alpha_e = math.atan2(2.0, 10.0)
    board.set("state/u1_m", 40.0)
    wide = decide(node, agent, board, crafted(u=40.0))
    narrow = decide(node, agent, board, crafted(u=10.0))  # alpha 0.25: gamma 20 + 60 x 0.25 = 35 degrees
    assert abs(heading_and_length(wide)[0] - alpha_e) == pytest.approx(GAMMA)
    assert abs(heading_and_length(narrow)[0] - alpha_e) == pytest.approx(math.radians(35.0))


def test_crossflow_vector_alternates_sides_starting_towards_the_far_edge():
    board = mission_board()
    node = hybrid.CrossflowVector(SEARCH, PARAMS, namespace=NAMESPACE)
    agent = KinematicAgent(90.0, 0.0)
    alpha_e = math.atan2(2.0, 10.0)
    signs = []
    for _ in range(3):
        d = decide(node, agent, board, crafted(far_edge=(90.0, -5.0), far_d=7.0))
        heading, length = heading_and_length(d)
        signs.append(d.detail["sign"])
        assert heading == pytest.approx(alpha_e + d.detail["sign"] * GAMMA)
        assert length == pytest.approx(7.0)
        assert d.behaviour is Behaviour.CROSSFLOW
    assert signs == [-1, 1, -1]  # the far edge lies to the right (south) of the source direction


def test_crossflow_vector_stays_inside_the_priors_crossflow_band():
    board = mission_board()
    node = hybrid.CrossflowVector(SEARCH, PARAMS, namespace=NAMESPACE)
    # 12 m north of the axis, estimate straight upflow: the left (north) leg of 20 m would end at y ~ 31.7,
    # outside the prior's y in [-15, 15], so the leg turns to the other side even though it is the left's turn
    agent = KinematicAgent(90.0, 12.0)
    board.set("state/crossflow_sign", -1)
    d = decide(node, agent, board, crafted(estimate=(120.0, 12.0), far_edge=(90.0, -5.0), far_d=20.0))
    assert d.detail["sign"] == -1
    assert -15.0 <= d.goal_m[1] <= 15.0
    assert heading_and_length(d)[1] == pytest.approx(20.0)
    # in a band too narrow for either side, the leg is shortened to end on the edge it heads for
    narrow = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(10.0, 14.0))
    node = hybrid.CrossflowVector(narrow, PARAMS, namespace=NAMESPACE)
    board.set("state/crossflow_sign", -1)
    d = decide(node, KinematicAgent(90.0, 12.0), board, crafted(estimate=(120.0, 12.0), far_d=20.0))
    heading, length = heading_and_length(d)
    assert d.goal_m[1] == pytest.approx(14.0 if d.detail["sign"] > 0 else 10.0)
    assert length == pytest.approx(2.0 / math.sin(GAMMA))
    assert heading == pytest.approx(d.detail["sign"] * GAMMA)


def test_detection_switch_selects_by_detection_state():
    board = mission_board()
    tree = py_trees.composites.Selector("Detection Switch", memory=False, children=[
        py_trees.composites.Sequence("Source-Directed", memory=False, children=[
            OdourDetected(), hybrid.SourceDirectedVector(SEARCH, PARAMS, namespace=NAMESPACE)]),
        hybrid.CrossflowVector(SEARCH, PARAMS, namespace=NAMESPACE)])
    agent = KinematicAgent(90.0, 0.0)
    assert decide(tree, agent, board, crafted(), detected=True).behaviour is Behaviour.SOURCE_DIRECTED
    assert decide(tree, agent, board, crafted(), detected=False).behaviour is Behaviour.CROSSFLOW


def test_fast_cognitive_starts_exploring_and_blends_towards_the_source_as_uncertainty_drops():
    board = mission_board()
    node = fast_cognitive.FastCognitiveVector(SEARCH, PARAMS, namespace=NAMESPACE)
    agent = KinematicAgent(90.0, 0.0)
    board.set("state/u1_m", 20.0)  # what DeriveParameters keeps at the first decision
    first = decide(node, agent, board, crafted(u=20.0, far_d=10.0))
    assert first.detail["alpha"] == 1.0
    assert first.behaviour is Behaviour.CROSSFLOW
    alpha_e = math.atan2(2.0, 10.0)
    assert heading_and_length(first)[0] == pytest.approx(alpha_e - GAMMA)  # towards the far edge
    later = decide(node, agent, board, crafted(u=2.0, width=2.0, far_d=10.0))
    assert later.detail["alpha"] == pytest.approx(0.1)
    assert later.detail["sign"] == 1  # the crossflow term alternates
    assert later.behaviour is Behaviour.SOURCE_DIRECTED  # 0.9 x 6 m > 0.1 x 10 m
    ve = (6.0 * math.cos(alpha_e), 6.0 * math.sin(alpha_e))
    vx = (10.0 * math.cos(alpha_e + GAMMA), 10.0 * math.sin(alpha_e + GAMMA))
    want = (90.0 + 0.9 * ve[0] + 0.1 * vx[0], 0.9 * ve[1] + 0.1 * vx[1])
    assert later.goal_m == pytest.approx(want)


def fly_crossflow_legs(node, board, parameters, start, n, trigger=Trigger.ARRIVAL):
    """``n`` crossflow decisions on fixed ``parameters``, the agent arriving at each goal before the next."""
    agent = KinematicAgent(*start)
    kw = ports(agent)
    node.setup(**kw)
    found = []
    for _ in range(n):
        board.set("state/parameters", parameters)
        board.set("state/contact", False)
        board.set("state/due", Due(trigger, kw["cpu_clock"]()))
        node.tick_once()
        assert node.status == Status.SUCCESS
        found.append(board.get("state/plume_found"))
        agent.x, agent.y = kw["record"][-1].goal_m
    return kw["record"], found


# Issue 15's S2 tail (seed 1, S2 run 55, docs/calibration.md session 18): 3 m from a diffuse estimate, legs of
# 4.7 m at gamma_t = 40 degrees cancel, and the boat flew 22 legs between the same two points.
DIFFUSE = BeliefParameters(estimate_m=(115.3, 11.4), uncertainty_m=20.0, source_std_m=(10.0, 8.0), plume_width_m=0.8,
                           far_edge_m=(114.0, 12.5), far_edge_distance_m=4.7)


def test_a_crossflow_leg_that_repeats_the_one_two_decisions_back_loses_the_plume():
    board = mission_board()
    board.set("state/plume_found", True)
    board.set("state/u1_m", 40.0)
    node = hybrid.CrossflowVector(SEARCH, PARAMS, namespace=NAMESPACE)
    record, found = fly_crossflow_legs(node, board, DIFFUSE, (114.0, 8.9), 3)
    assert found == [True, True, False]  # the third leg closes the cycle: the Initial Plume Search runs next
    assert math.dist(record[2].goal_m, record[0].goal_m) < PARAMS.crossflow_cycle_m
    assert [d.detail["closes_cycle"] for d in record] == [False, False, True]
    assert record[2].behaviour is Behaviour.CROSSFLOW  # the leg is still flown: the tree takes over after it


@pytest.mark.parametrize("leave_cycles, radius, trigger", [(False, 2.0, Trigger.ARRIVAL), (True, 0.0, Trigger.ARRIVAL),
                                                           (True, 2.0, Trigger.DETECTION)])
def test_the_cycle_rule_applies_to_legs_flown_to_arrival_where_it_is_on_and_can_be_switched_off(
        leave_cycles, radius, trigger):
    """Weighted keeps the plain vector (``LEAVES_CYCLES`` False); ``crossflow_cycle_m`` = 0 turns the rule off; a
    leg ended by a change of contact is not a repetition."""
    board = mission_board()
    board.set("state/plume_found", True)
    board.set("state/u1_m", 40.0)
    plain = type("PlainCrossflow", (hybrid.CrossflowVector,), {"LEAVES_CYCLES": False})
    node = (hybrid.CrossflowVector if leave_cycles else plain)(SEARCH, StrategyParams(crossflow_cycle_m=radius),
                                                               namespace=NAMESPACE)
    record, found = fly_crossflow_legs(node, board, DIFFUSE, (114.0, 8.9), 5, trigger)
    assert found == [True] * 5
    assert math.dist(record[2].goal_m, record[0].goal_m) < 2.0  # the same legs as above


def test_crossflow_legs_that_progress_do_not_close_a_cycle():
    """A converging belief narrows gamma_t (here 20 degrees): the legs zig-zag towards the estimate, 60 m upflow.
    (At gamma = 80 degrees, U_t = U_1, two 10 m legs advance 1.8 m: those do close a cycle.)"""
    board = mission_board()
    board.set("state/plume_found", True)
    board.set("state/u1_m", 40.0)
    node = hybrid.CrossflowVector(SEARCH, PARAMS, namespace=NAMESPACE)
    far = crafted(estimate=(150.0, 0.0), u=10.0, far_d=10.0)
    record, found = fly_crossflow_legs(node, board, far, (90.0, 0.0), 6)
    assert found == [True] * 6
    assert record[-1].goal_m[0] > record[0].goal_m[0] + 40.0


def test_the_hybrids_tree_leaves_crossflow_cycles():
    switch = hybrid.build(SEARCH, PARAMS, namespace=NAMESPACE).children[1].children[2].children[1].children[1]
    crossflow = [n for n in switch.iterate() if isinstance(n, hybrid.CrossflowVector)]
    assert len(crossflow) == 1 and crossflow[0].LEAVES_CYCLES
    assert not weighted.WeightedVector.LEAVES_CYCLES
