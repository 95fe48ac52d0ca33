"""The shared behaviours, one at a time, on crafted blackboard states and readings."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from autonomy.belief import ParticleBelief
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies.branches import declaration_branch
from autonomy.strategies.helm import Helm
from autonomy.strategies.leaves.base import OslBehaviour, time_budget_s
from autonomy.strategies.leaves.decide import DeriveParameters, NoDecisionDue, next_crossflow_sign, uncertainty_ratio
from autonomy.strategies.leaves.declare import DeclarationConditions, DeclarationEllipse
from autonomy.strategies.leaves.moving import Moving
from autonomy.strategies.leaves.perceive import EvaluatingOdourState, Sensing
from autonomy.strategies.leaves.plume_search import ZigZagUpflow, zigzag_leg
from autonomy.strategies.leaves.recover import RecoveryConditions, ReturnToContact
from autonomy.strategies.records import Behaviour, Trigger
from autonomy.strategies.state import NAMESPACE, BeliefParameters, Contact, Due, Plan
from tests.support.strategy import KinematicAgent, RecordingBelief, ScriptedSensor, mission_board, ports

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
PARAMS = StrategyParams()


def ready(node, agent, sensor=None, **extra):
    kw = ports(agent, sensor, **extra)
    node.setup(**kw)
    return kw


def plan(decision=0, waypoints=((10.0, 0.0),), *, detected=False, onsets=0, preemptible=True, deadline_s=1e9,
         behaviour=Behaviour.CROSSFLOW):
    return Plan(decision=decision, behaviour=behaviour, waypoints_m=waypoints, issued_s=0.0,
                deadline_s=deadline_s, detected=detected, onsets=onsets, preemptible=preemptible)


# --------------------------------------------------------------------------- helm


def test_helm_drops_a_cancel_followed_by_a_goal_in_the_same_tick():
    agent = KinematicAgent()
    helm = Helm(agent)
    helm.goto((5.0, 0.0))
    helm.cancel()
    helm.goto((0.0, 5.0))
    helm.end_tick()
    assert agent.commands == [("goto", 5.0, 0.0, 0.0), ("goto", 0.0, 5.0, 0.0)]


def test_helm_cancels_only_the_goal_of_the_behaviour_that_sent_it():
    agent = KinematicAgent()
    helm = Helm(agent)
    leaving, entering = object(), object()
    helm.goto((5.0, 0.0), by=leaving)
    helm.end_tick()
    helm.goto((0.0, 5.0), by=entering)  # the branch a selector enters sends its goal, then the one it leaves
    helm.cancel(by=leaving)             # is stopped and cancels: not the entering branch's goal
    helm.end_tick()
    assert agent.commands == [("goto", 5.0, 0.0, 0.0), ("goto", 0.0, 5.0, 0.0)]
    helm.cancel(by=entering)  # its own goal
    helm.end_tick()
    assert agent.commands[-1] == ("hold", 0.0)


def test_helm_holds_at_the_end_of_a_tick_with_a_cancel_and_skips_repeated_goals():
    agent = KinematicAgent()
    helm = Helm(agent)
    helm.goto((5.0, 0.0))
    helm.goto((5.0, 0.0))
    helm.end_tick()
    helm.cancel()
    assert agent.commands == [("goto", 5.0, 0.0, 0.0)]
    helm.end_tick()
    assert agent.commands[-1] == ("hold", 0.0)
    assert not helm.goal_reached()  # no goal of ours
    helm.cancel()
    helm.end_tick()
    assert len(agent.commands) == 2  # nothing to cancel


def test_a_behaviour_without_its_ports_is_refused():
    with pytest.raises(ValueError, match=r"Sensing .* needs setup\(sensor=...\)"):
        Sensing(PARAMS).setup(helm=Helm(KinematicAgent()))


# --------------------------------------------------------------------------- blackboard access


class Reader(OslBehaviour):
    READS = ("state/contact",)
    WRITES = ("state/onsets",)

    def update(self) -> Status:
        return Status.SUCCESS


def test_board_reads_and_writes_the_mission_keys_with_the_clients_access_rules():
    board, node = mission_board(), Reader("reader")
    board.set("state/contact", True)
    assert node.bb.get("state/contact") is True
    node.bb.set("state/onsets", 3)
    assert board.get("state/onsets") == 3 and node.bb.get("state/onsets") == 3  # a written key can be read
    with pytest.raises(AttributeError, match="reader.*write access.*state/contact"):
        node.bb.set("state/contact", False)  # registered read-only
    with pytest.raises(AttributeError, match="reader.*read/write access.*state/plan"):
        node.bb.get("state/plan")  # not registered
    py_trees.blackboard.Blackboard.unset(f"{NAMESPACE}/state/contact")
    with pytest.raises(KeyError, match="/osl/state/contact.*does not yet exist"):
        node.bb.get("state/contact")


def test_board_goes_through_the_client_while_the_activity_stream_records():
    board, node = mission_board(), Reader("reader")
    board.set("state/contact", False)
    py_trees.blackboard.Blackboard.enable_activity_stream()
    try:
        node.bb.get("state/contact")
        node.bb.set("state/onsets", 1)
        seen = [(item.client_name, item.key, item.activity_type)
                for item in py_trees.blackboard.Blackboard.activity_stream.data]
    finally:
        py_trees.blackboard.Blackboard.disable_activity_stream()
    assert ("reader", "/osl/state/contact", "READ") in seen and ("reader", "/osl/state/onsets", "WRITE") in seen


# --------------------------------------------------------------------------- sensing


def test_sensing_consumes_each_sample_once_and_updates_the_belief_at_the_agent():
    board = mission_board()
    agent, sensor, belief = KinematicAgent(3.0, 4.0), ScriptedSensor(), RecordingBelief()
    a, b = Sensing(PARAMS), Sensing(PARAMS)
    kw = ready(a, agent, sensor, belief=belief)
    b.setup(**kw)
    a.tick_once()
    assert a.status == Status.SUCCESS and board.get("state/sample") is None and belief.readings == []
    sensor.push(0.5, 2.5)
    a.tick_once()
    b.tick_once()
    a.tick_once()
    assert belief.readings == [(3.0, 4.0, 2.5)]
    assert board.get("state/sample").concentration_gpm3 == 2.5


def test_sensing_fails_when_the_sensor_goes_quiet_on_the_mission_clock():
    board = mission_board(started_s=0.0)
    agent, sensor = KinematicAgent(), ScriptedSensor()
    node = Sensing(PARAMS)
    ready(node, agent, sensor)
    agent.t = PARAMS.sensor_timeout_s
    node.tick_once()
    assert node.status == Status.SUCCESS
    sensor.push(agent.t, 0.0)
    agent.t += PARAMS.sensor_timeout_s + 0.1
    node.tick_once()
    assert node.status == Status.FAILURE
    assert "no new conductivity sample for 10.1 s" in board.get("state/failure")


def test_evaluating_odour_state_thresholds_counts_onsets_and_remembers_detections():
    board = mission_board()
    agent, sensor = KinematicAgent(1.0, 2.0), ScriptedSensor()
    sense, evaluate = Sensing(PARAMS), EvaluatingOdourState(SEARCH)
    kw = ready(sense, agent, sensor)
    evaluate.setup(**kw)
    readings = [0.2, 1.0, 3.0, math.nan, 0.5, 2.0, 2.0]
    states = []
    for i, c in enumerate(readings):
        sensor.push(0.5 * (i + 1), c)
        agent.teleport(float(i), 0.0)
        sense.tick_once()
        evaluate.tick_once()
        evaluate.tick_once()  # the same sample twice changes nothing
        states.append(board.get("state/detected"))
    assert states == [False, True, True, True, False, True, True]  # NaN keeps the state
    assert board.get("state/onsets") == 2
    assert board.get("state/plume_found")
    memory = board.get("state/memory")
    assert [c.concentration_gpm3 for c in memory] == [1.0, 3.0, 2.0, 2.0]
    assert memory[0].position_m == (1.0, 0.0) and memory[0].time_s == 1.0
    assert board.get("state/concentration_gpm3") == 2.0
    assert board.get("state/contact") == board.get("state/detected")  # no hold: contact is c_t >= tau_d


def test_contact_is_held_for_contact_hold_s_after_the_newest_detection():
    board = mission_board()
    agent, sensor = KinematicAgent(), ScriptedSensor()
    sense, evaluate = Sensing(PARAMS), EvaluatingOdourState(SEARCH, contact_hold_s=2.0)
    evaluate.setup(**ready(sense, agent, sensor))
    # 2 Hz readings: detection at 0.5 s, a 1.5 s gap (held), detection at 2.5 s, then silence
    readings = [3.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0]
    contact, detected = [], []
    for i, c in enumerate(readings):
        sensor.push(0.5 * (i + 1), c)
        sense.tick_once()
        evaluate.tick_once()
        contact.append(board.get("state/contact"))
        detected.append(board.get("state/detected"))
    assert detected == [c >= SEARCH.tau_d_gpm3 for c in readings]
    # contact ends once the newest detection is 2 s old (at 4.5 s), and a detection after that is an onset
    assert contact == [True, True, True, True, True, True, True, True, False, False, True]
    assert board.get("state/onsets") == 2
    with pytest.raises(ValueError, match="contact_hold_s"):
        EvaluatingOdourState(SEARCH, contact_hold_s=-1.0)


def test_the_plume_is_lost_after_plume_lost_s_without_a_detection_and_found_again_by_the_next():
    board = mission_board()
    agent, sensor = KinematicAgent(), ScriptedSensor()
    sense, evaluate = Sensing(PARAMS), EvaluatingOdourState(SEARCH, plume_lost_s=3.0)
    evaluate.setup(**ready(sense, agent, sensor))
    readings = {0.5: 2.0, 1.0: 0.0, 3.0: 0.0, 3.5: 0.0, 4.0: math.nan, 5.0: 0.0, 6.0: 1.5, 9.0: 0.0}
    found = []
    for t, c in readings.items():
        sensor.push(t, c)
        sense.tick_once()
        evaluate.tick_once()
        found.append(board.get("state/plume_found"))
    # lost by the reading that finds the detection 3 s old, not by a NaN; found again by a detection
    assert found == [True, True, True, False, False, False, True, False]  # lost twice
    assert len(board.get("state/memory")) == 2  # a loss forgets nothing
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="plume_lost_s"):
            EvaluatingOdourState(SEARCH, plume_lost_s=bad)


# --------------------------------------------------------------------------- triggers


def due_after(node, board):
    node.tick_once()
    due = board.get("state/due")
    return None if due is None else due.trigger


def test_triggers_start_arrival_and_timeout():
    board = mission_board()
    agent = KinematicAgent()
    node = NoDecisionDue(on_onset=True, on_loss=True)
    kw = ready(node, agent)
    assert due_after(node, board) is Trigger.START and node.status == Status.FAILURE
    board.set("plan", plan(waypoints=((10.0, 0.0), (10.0, 10.0)), deadline_s=100.0))
    kw["helm"].goto((10.0, 0.0))
    assert due_after(node, board) is None and node.status == Status.SUCCESS
    agent.teleport(10.0, 0.0)
    assert due_after(node, board) is None  # an intermediate waypoint is not the end of the plan
    board.set("plan_waypoint", 1)
    kw["helm"].goto((10.0, 10.0))
    assert due_after(node, board) is None
    agent.teleport(10.0, 10.0)
    assert due_after(node, board) is Trigger.ARRIVAL
    agent.teleport(0.0, 0.0)
    agent.t = 100.5
    assert due_after(node, board) is Trigger.TIMEOUT


@pytest.mark.parametrize(("on_onset", "on_loss", "expected_onset", "expected_loss"),
                         [(True, True, Trigger.DETECTION, Trigger.DETECTION), (True, False, Trigger.DETECTION, None),
                          (False, False, None, None)])
def test_detection_changes_preempt_according_to_the_strategy(on_onset, on_loss, expected_onset, expected_loss):
    board = mission_board()
    node = NoDecisionDue(on_onset=on_onset, on_loss=on_loss)
    kw = ready(node, KinematicAgent())
    kw["helm"].goto((10.0, 0.0))
    board.set("plan", plan(detected=False, onsets=0))
    board.set("state/onsets", 1)
    board.set("state/contact", True)
    assert due_after(node, board) is expected_onset
    board.set("plan", plan(detected=True, onsets=1))
    board.set("state/contact", False)
    assert due_after(node, board) is expected_loss
    board.set("plan", plan(detected=True, onsets=1, preemptible=False))
    assert due_after(node, board) is None


# --------------------------------------------------------------------------- moving


def test_moving_follows_waypoints_and_switches_to_a_new_plan_at_once():
    board = mission_board()
    agent = KinematicAgent()
    node = Moving()
    kw = ready(node, agent)
    node.tick_once()
    assert node.status == Status.RUNNING and agent.commands == []
    board.set("plan", plan(0, ((4.0, 0.0), (4.0, 4.0))))
    node.tick_once()
    assert agent.goal == (4.0, 0.0)
    agent.teleport(4.0, 0.0)
    node.tick_once()
    assert agent.goal == (4.0, 4.0) and board.get("plan_waypoint") == 1
    board.set("plan", plan(1, ((-3.0, 0.0),)))
    node.tick_once()
    assert agent.goal == (-3.0, 0.0) and board.get("plan_waypoint") == 0
    kw["helm"].end_tick()
    board.set("state/declared", (1.0, 1.0))
    node.tick_once()
    kw["helm"].end_tick()
    assert node.status == Status.SUCCESS and agent.commands[-1][0] == "hold"


def test_moving_cancels_its_goal_when_interrupted():
    board = mission_board()
    agent = KinematicAgent()
    node = Moving()
    kw = ready(node, agent)
    board.set("plan", plan(0, ((4.0, 0.0),)))
    node.tick_once()
    node.stop(Status.INVALID)
    kw["helm"].end_tick()
    assert agent.commands[-1][0] == "hold"


# --------------------------------------------------------------------------- plume search


def test_zigzag_upflow_legs_span_the_prior_box_crossflow_and_are_recorded():
    board = mission_board()
    agent = KinematicAgent(60.0, -20.0)  # outside the prior box (y in [-15, 15]), flow towards -x
    node = ZigZagUpflow(SEARCH, PARAMS)
    kw = ready(node, agent)
    board.set("state/concentration_gpm3", 0.3)
    goals = []
    for _ in range(4):
        node.tick_once()
        goals.append(agent.goal)
        agent.teleport(*agent.goal)
    node.tick_once()
    t = math.tan(math.radians(PARAMS.zigzag_angle_deg))
    expected, x = [], 60.0 + 35.0 / t  # first leg: from y = -20 across to the far edge y = +15
    expected.append((x, 15.0))
    for k in range(1, 4):
        x += 30.0 / t
        expected.append((x, -15.0 if k % 2 else 15.0))
    assert goals == [pytest.approx(g) for g in expected]
    record = kw["record"]
    assert [d.behaviour for d in record] == [Behaviour.PLUME_SEARCH] * 5
    assert [d.trigger for d in record][:2] == [Trigger.START, Trigger.ARRIVAL]
    assert record[0].concentration_gpm3 == 0.3 and record[0].compute_s > 0
    node.stop(Status.INVALID)
    kw["helm"].end_tick()
    assert agent.commands[-1][0] == "hold"


def test_zigzag_turns_downflow_at_the_upflow_end_of_the_prior_box_and_back():
    t = math.tan(math.radians(PARAMS.zigzag_angle_deg))
    goal, _, along = zigzag_leg((190.0, -15.0), 1, SEARCH, PARAMS)
    assert along == -1 and goal == pytest.approx((190.0 - 30.0 / t, 15.0))
    goal, _, along = zigzag_leg((55.0, 15.0), -1, SEARCH, PARAMS)
    assert along == 1 and goal == pytest.approx((55.0 + 30.0 / t, -15.0))
    goal, _, along = zigzag_leg((100.0, 15.0), -1, SEARCH, PARAMS)
    assert along == -1 and goal == pytest.approx((100.0 - 30.0 / t, -15.0))


def test_zigzag_leg_is_never_shorter_than_zigzag_leg_m():
    narrow = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-2.0, 2.0))
    goal, _, _ = zigzag_leg((60.0, 0.0), 1, narrow, PARAMS)
    assert math.dist(goal, (60.0, 0.0)) == pytest.approx(PARAMS.zigzag_leg_m)


def test_zigzag_leg_is_abandoned_when_its_time_budget_is_spent():
    mission_board()
    agent = KinematicAgent(0.0, 0.0)
    node = ZigZagUpflow(SEARCH, PARAMS)
    kw = ready(node, agent)
    node.tick_once()
    budget = time_budget_s((0.0, 0.0), (agent.goal,), SEARCH, PARAMS)
    assert budget == pytest.approx(3 * math.dist((0.0, 0.0), agent.goal) / 0.5 + 10.0)
    agent.t = budget + 0.1
    node.tick_once()
    assert kw["record"][-1].trigger is Trigger.TIMEOUT


# --------------------------------------------------------------------------- supporting behaviours


def crafted(estimate=(100.0, 0.0), u=3.0, std=(1.5, 0.5), width=1.0, far_edge=(95.0, 4.0), far_d=4.0):
    return BeliefParameters(estimate_m=estimate, uncertainty_m=u, source_std_m=std, plume_width_m=width,
                            far_edge_m=far_edge, far_edge_distance_m=far_d)


def decide_with(node, board, agent, trigger=Trigger.ARRIVAL, **extra):
    kw = ready(node, agent, **extra)
    board.set("state/due", Due(trigger, kw["cpu_clock"]()))
    node.tick_once()
    return kw


@pytest.mark.parametrize(("position", "u", "expected"),
                         [((99.0, 1.0), 3.0, True), ((99.0, 1.0), 6.0, False), ((97.0, 0.0), 3.0, False)])
def test_declaration_conditions(position, u, expected):
    board = mission_board()
    board.set("state/parameters", crafted(u=u))
    node = DeclarationConditions(SEARCH)
    ready(node, KinematicAgent(*position))
    node.tick_once()
    assert (node.status == Status.SUCCESS) is expected


def test_declaration_ellipse_is_aligned_with_the_flow_scaled_by_the_std_and_not_preemptible():
    board = mission_board()
    board.set("state/parameters", crafted(std=(1.5, 0.2)))
    node = DeclarationEllipse(SEARCH, PARAMS)
    kw = decide_with(node, board, KinematicAgent(99.0, 0.0))
    d = kw["record"][-1]
    assert d.behaviour is Behaviour.DECLARATION
    assert d.detail["r_along_m"] == pytest.approx(3.0)  # 2 x std_x: the flow runs along x
    assert d.detail["r_across_m"] == pytest.approx(PARAMS.ellipse_min_radius_m)  # 2 x 0.2 < the minimum
    assert len(d.waypoints_m) == PARAMS.ellipse_points + 1
    nearest = min(d.waypoints_m, key=lambda w: math.hypot(w[0] - 99.0, w[1]))
    assert d.waypoints_m[0] == nearest and d.waypoints_m[0][0] < 99.0  # starts on the agent's side
    p = board.get("plan")
    assert not p.preemptible and p.behaviour is Behaviour.DECLARATION and p.waypoints_m == d.waypoints_m


def after_the_ellipse(refined):
    """A declaration branch whose ellipse (around (100, 0), radii 3 m along and 1 m across the flow) has
    just been flown, the belief now ``refined``; returns the branch's status, the board and the ports."""
    board = mission_board()
    agent = KinematicAgent(99.0, 0.0)
    kw = ports(agent)
    board.set("state/parameters", crafted(estimate=(100.0, 0.0), u=2.0))
    ellipse = DeclarationEllipse(SEARCH, PARAMS)
    ellipse.setup(**kw)
    board.set("state/due", Due(Trigger.DETECTION, 0.0))
    ellipse.tick_once()
    assert kw["record"][-1].detail["r_along_m"] == pytest.approx(3.0)
    tree = declaration_branch(SEARCH, PARAMS, NAMESPACE)
    for node in tree.iterate():
        node.setup(**kw)
    board.set("state/parameters", refined)
    board.set("state/due", Due(Trigger.ARRIVAL, 0.0))
    tree.tick_once()
    return tree.status, board, kw


def test_declare_source_after_the_ellipse():
    status, board, kw = after_the_ellipse(crafted(estimate=(101.0, 0.5), u=2.0))
    assert status == Status.SUCCESS
    assert board.get("state/declared") == (101.0, 0.5)
    assert kw["record"].declaration.source_m == (101.0, 0.5)
    assert kw["record"].declaration.uncertainty_m == 2.0
    assert len(kw["record"]) == 1  # declaring is not a movement decision


@pytest.mark.parametrize("refined", [crafted(estimate=(101.0, 0.5), u=6.0),  # U_t rose above theta_1
                                     crafted(estimate=(104.0, 0.0), u=2.0),  # the estimate left the ellipse
                                     crafted(estimate=(100.0, 1.5), u=2.0)])
def test_no_declaration_when_the_ellipse_did_not_confirm_the_belief(refined):
    """Issue 15: the declaration used to follow the ellipse whatever the ellipse's readings did to the belief."""
    status, board, kw = after_the_ellipse(refined)
    assert board.get("state/declared") is None and kw["record"].declaration is None
    if math.dist(refined.estimate_m, (99.0, 0.0)) < SEARCH.theta2_m and refined.uncertainty_m < SEARCH.theta1_m:
        # still converged and the agent near the new estimate: a new ellipse, around it
        assert status == Status.SUCCESS and len(kw["record"]) == 2
        assert (kw["record"][-1].detail["centre_x_m"], kw["record"][-1].detail["centre_y_m"]) == refined.estimate_m
    else:
        assert status == Status.FAILURE  # nothing of the branch applies: the search goes on


def test_derive_parameters_keeps_the_first_decisions_uncertainty_as_u1():
    board = mission_board()
    node = DeriveParameters()
    belief = ParticleBelief(replace(SEARCH, n_particles=500), rng=np.random.default_rng(0), water_depth_m=3.0,
                            sensor_depth_m=0.5, source_depth_m=0.5)
    ready(node, KinematicAgent(60.0, 0.0), belief=belief)
    node.tick_once()
    u1 = board.get("state/u1_m")
    assert u1 == pytest.approx(board.get("state/summary").uncertainty_m) and u1 > 0
    board.set("state/u1_m", 123.0)
    node.tick_once()
    assert board.get("state/u1_m") == 123.0
    assert uncertainty_ratio(30.0, 60.0) == 0.5 and uncertainty_ratio(90.0, 60.0) == 1.0
    assert uncertainty_ratio(1.0, 0.0) == 0.0 and uncertainty_ratio(1.0, math.nan) == 1.0


def test_recovery_returns_to_the_strongest_unvisited_contact_farther_than_theta2():
    board = mission_board()
    board.set("state/parameters", crafted(estimate=(100.0, 0.0), u=8.0))
    board.set("state/memory", [Contact(1.0, (80.0, 1.0), 2.0), Contact(2.0, (90.0, -1.0), 6.0),
                               Contact(3.0, (100.5, 0.0), 9.0), Contact(4.0, (85.0, 0.0), 4.0)])
    agent = KinematicAgent(100.0, 1.0)
    cond = RecoveryConditions(SEARCH)
    ready(cond, agent)
    cond.tick_once()
    assert cond.status == Status.SUCCESS
    node = ReturnToContact(SEARCH, PARAMS)
    kw = decide_with(node, board, agent)
    assert kw["record"][-1].goal_m == (90.0, -1.0)  # 9.0 is within theta_2 of the agent
    assert board.get("state/revisited") == {1}
    node.tick_once()
    assert kw["record"][-1].goal_m == (85.0, 0.0)
    node.tick_once()
    node.tick_once()
    assert node.status == Status.FAILURE  # memory exhausted: the selector falls through


def test_recovery_revisits_a_place_once_whatever_new_detections_come_there():
    """Issue 15: detections made while flying back refilled the memory, and recovery looped."""
    board = mission_board()
    board.set("state/parameters", crafted(estimate=(100.0, 0.0), u=8.0))
    memory = [Contact(1.0, (80.0, 0.0), 5.0)]
    board.set("state/memory", memory)
    agent = KinematicAgent(100.0, 1.0)
    node = ReturnToContact(SEARCH, PARAMS)
    kw = decide_with(node, board, agent)
    assert kw["record"][-1].goal_m == (80.0, 0.0)
    memory += [Contact(9.0, (81.0, 3.0), 7.0), Contact(10.0, (60.0, 0.0), 1.5)]  # near, and far from, it
    cond = RecoveryConditions(SEARCH)
    ready(cond, agent)
    cond.tick_once()
    assert cond.status == Status.SUCCESS
    node.tick_once()
    assert kw["record"][-1].goal_m == (60.0, 0.0)  # the stronger 7.0 is at a place already revisited
    memory.append(Contact(11.0, (60.5, -1.0), 9.0))
    cond.tick_once()
    node.tick_once()
    assert cond.status == Status.FAILURE and node.status == Status.FAILURE


@pytest.mark.parametrize(("position", "u"), [((100.0, 1.0), 3.0), ((95.0, 0.0), 8.0)])
def test_recovery_conditions_need_proximity_and_high_uncertainty(position, u):
    board = mission_board()
    board.set("state/parameters", crafted(u=u))
    board.set("state/memory", [Contact(1.0, (80.0, 1.0), 2.0)])
    cond = RecoveryConditions(SEARCH)
    ready(cond, KinematicAgent(*position))
    cond.tick_once()
    assert cond.status == Status.FAILURE


def test_first_crossflow_turns_towards_the_far_edge_then_alternates():
    p = crafted(estimate=(100.0, 0.0), far_edge=(90.0, -6.0))
    assert next_crossflow_sign(0, (90.0, 0.0), p, math.pi) == -1  # the far edge is to the right (south)
    assert next_crossflow_sign(-1, (90.0, 0.0), p, math.pi) == 1
    assert next_crossflow_sign(1, (90.0, 0.0), p, math.pi) == -1


def test_crossflow_length_without_estimated_plume_edges_is_the_uncertainty():
    """Issue 15: upstream of the estimate the estimated plume has no edges, and l_x was the 1 m minimum."""
    from autonomy.belief import metrics
    from autonomy.strategies.leaves.decide import parameters_from_summary

    belief = ParticleBelief(replace(SEARCH, n_particles=500), rng=np.random.default_rng(1), water_depth_m=3.0,
                            sensor_depth_m=0.5, source_depth_m=0.5)
    rng = np.random.default_rng(2)
    belief.set_particles(np.column_stack([rng.normal(120.0, 4.0, 500), rng.normal(0.0, 2.0, 500),
                                          np.full(500, 100.0), np.full(500, 0.05), np.full(500, 0.05)]))
    upstream = metrics.summary(belief, 130.0, 1.0)
    assert upstream.boundaries.half_width_m == 0.0
    assert parameters_from_summary(upstream).far_edge_distance_m == pytest.approx(upstream.uncertainty_m)
    downstream = metrics.summary(belief, 100.0, 1.0)
    assert downstream.boundaries.half_width_m > 0.0
    assert parameters_from_summary(downstream).far_edge_distance_m == downstream.boundaries.farther_distance_m
