"""Whole trees on crafted beliefs and scripted readings: pre-emption on a change of detection state,
decisions at arrival only for Fast-Cognitive, Memory Recovery and Source Declaration triggers, and the
mission's lifecycle (blackboard cleared per episode, failures named)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import py_trees
import pytest

from autonomy.belief import metrics
from autonomy.belief.particle_filter import ParticleBelief
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import Behaviour, Mission, MissionStatus, Trigger
from tests.support.strategy import KinematicAgent, ScriptedSensor

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0), n_particles=500)
PARAMS = StrategyParams(contact_hold_s=0.0)  # scripted readings: contact is the reading itself
GEOMETRY = {"water_depth_m": 20.0, "sensor_depth_m": 0.0, "source_depth_m": 0.0}
GAMMA = math.radians(PARAMS.crossflow_angle_deg)


def craft(belief, centre, std, seed=0, q_gps=200.0):
    """Replace the belief's particles by a Gaussian cloud around ``centre`` (Q = ``q_gps``, D = 0.05 m^2/s)."""
    rng = np.random.default_rng(seed)
    n = SEARCH.n_particles
    belief.set_particles(np.column_stack([rng.normal(centre[0], std[0], n), rng.normal(centre[1], std[1], n),
                                          np.full(n, q_gps), np.full(n, 0.05), np.full(n, 0.05)]))


def setup_mission(strategy, start, centre=(100.0, 0.0), std=(6.0, 3.0), namespace="/osl"):  # U_t > theta_1
    agent, sensor = KinematicAgent(*start), ScriptedSensor()
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(7), **GEOMETRY)
    craft(belief, centre, std)
    return Mission(strategy, agent, sensor, belief, SEARCH, PARAMS, namespace=namespace), agent, sensor, belief


def reading(mission, agent, sensor, c, *, move_s=0.5):
    agent.step(move_s)
    sensor.push(agent.time_s, c)
    return mission.tick()


def heading(d):
    return math.atan2(d.goal_m[1] - d.position_m[1], d.goal_m[0] - d.position_m[0])


def test_hybrid_preempts_the_move_on_every_change_of_detection_state():
    mission, agent, sensor, _ = setup_mission("hybrid", (70.0, 0.0))
    reading(mission, agent, sensor, 20.0)
    first = mission.record[-1]
    assert (first.behaviour, first.trigger) == (Behaviour.SOURCE_DIRECTED, Trigger.START)
    assert abs(heading(first)) < 0.1  # towards the estimate, upflow
    assert first.detail["length_m"] == pytest.approx(3 * first.belief.plume_width_m, rel=1e-6)
    reading(mission, agent, sensor, 0.0)  # contact lost mid-move
    lost = mission.record[-1]
    assert (lost.behaviour, lost.trigger) == (Behaviour.CROSSFLOW, Trigger.DETECTION)
    assert agent.goal == lost.goal_m  # the new goal went out in the very tick of the reading
    assert abs(abs(heading(lost)) - GAMMA) < 0.15
    reading(mission, agent, sensor, 0.0)
    assert len(mission.record) == 2  # no change, no decision (the first reading found the plume: no zig-zag)
    reading(mission, agent, sensor, 18.0)  # contact regained
    regained = mission.record[-1]
    assert (regained.behaviour, regained.trigger) == (Behaviour.SOURCE_DIRECTED, Trigger.DETECTION)
    assert agent.goal == regained.goal_m
    assert not any(c[0] == "hold" for c in agent.commands)  # the boat never stopped in between
    counts = mission.record.counts()
    assert (counts.decisions, counts.switches, counts.continuations) == (3, 2, 0)
    mission.stop()


def test_hybrid_holds_contact_through_gaps_shorter_than_contact_hold_s():
    params = StrategyParams()  # the default hold
    agent, sensor = KinematicAgent(70.0, 0.0, speed_mps=0.1), ScriptedSensor()  # slow: no leg ends within the hold
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(7), **GEOMETRY)
    craft(belief, (100.0, 0.0), (6.0, 3.0))
    mission = Mission("hybrid", agent, sensor, belief, SEARCH, params)
    reading(mission, agent, sensor, 20.0)
    assert mission.record[-1].behaviour is Behaviour.SOURCE_DIRECTED
    gap = int(params.contact_hold_s / 0.5) - 1  # readings under tau_d that stay inside the hold
    for _ in range(gap):
        reading(mission, agent, sensor, 0.0, move_s=0.5)
    assert all(d.behaviour is not Behaviour.CROSSFLOW for d in mission.record)  # a flicker is not a loss
    reading(mission, agent, sensor, 0.0, move_s=0.5)  # the newest detection is now contact_hold_s old
    lost = mission.record[-1]
    assert (lost.behaviour, lost.trigger) == (Behaviour.CROSSFLOW, Trigger.DETECTION)
    mission.stop()


def test_hybrid_searches_for_the_plume_again_once_it_is_lost_for_plume_lost_s():
    params = replace(PARAMS, plume_lost_s=10.0)
    agent, sensor = KinematicAgent(70.0, 0.0, speed_mps=0.1), ScriptedSensor()
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(7), **GEOMETRY)
    craft(belief, (100.0, 0.0), (6.0, 3.0))
    mission = Mission("hybrid", agent, sensor, belief, SEARCH, params)
    reading(mission, agent, sensor, 20.0)  # found at 0.5 s
    for _ in range(19):  # readings under tau_d until the detection is 10 s old (at 10.5 s)
        reading(mission, agent, sensor, 0.0)
    assert Behaviour.PLUME_SEARCH not in [d.behaviour for d in mission.record]
    assert mission.record[-1].behaviour is Behaviour.CROSSFLOW
    reading(mission, agent, sensor, 0.0)
    lost = mission.record[-1]
    assert (lost.behaviour, lost.trigger) == (Behaviour.PLUME_SEARCH, Trigger.START)
    assert agent.goal == lost.goal_m  # the zig-zag leg went out in the tick of the reading
    assert lost.detail["along"] == 1  # upflow from where the agent is
    assert py_trees.blackboard.Blackboard.get("/osl/state/plume_found") is False
    assert len(py_trees.blackboard.Blackboard.get("/osl/state/memory")) == 1  # the memory of detections is kept
    reading(mission, agent, sensor, 0.0)
    assert mission.record[-1] is lost  # the zig-zag goes on while nothing is detected
    reading(mission, agent, sensor, 5.0)  # found again: the Hybrid decides at once
    again = mission.record[-1]
    assert again.behaviour is Behaviour.SOURCE_DIRECTED and again.trigger in (Trigger.START, Trigger.DETECTION)
    mission.stop()


def test_fast_cognitive_decides_only_at_arrival():
    mission, agent, sensor, _ = setup_mission("fast_cognitive", (70.0, 0.0))
    reading(mission, agent, sensor, 20.0)
    first = mission.record[-1]
    assert first.trigger is Trigger.START and first.detail["alpha"] == 1.0
    for c in (0.0, 20.0, 0.0):
        reading(mission, agent, sensor, c)
    assert mission.record[-1] is first  # detections never pre-empt
    agent.teleport(*agent.goal)
    reading(mission, agent, sensor, 0.0, move_s=0.0)
    assert mission.record[-1].trigger is Trigger.ARRIVAL
    mission.stop()


def test_memory_recovery_goes_back_to_the_strongest_contact_when_near_a_diffuse_estimate():
    mission, agent, sensor, belief = setup_mission("hybrid", (80.0, 0.0))
    reading(mission, agent, sensor, 30.0)  # remembered at (80, 0)
    agent.teleport(*agent.goal)
    here = agent.position_m()
    craft(belief, here, (8.0, 8.0))  # the estimate is here, but U_t ~ 11 m > theta_1
    reading(mission, agent, sensor, math.nan, move_s=0.0)  # a rejected reading: the belief stays as crafted
    d = mission.record[-1]
    assert (d.behaviour, d.trigger) == (Behaviour.RECOVERY, Trigger.ARRIVAL)
    assert d.belief.uncertainty_m > SEARCH.theta1_m
    assert d.goal_m == pytest.approx((80.0, 0.0), abs=0.3)
    mission.stop()


@pytest.mark.parametrize("strategy", ["hybrid", "fast_cognitive"])
def test_a_converged_belief_brings_the_agent_to_the_estimate(strategy):
    mission, agent, sensor, belief = setup_mission(strategy, (60.0, 8.0), std=(1.0, 0.5))
    reading(mission, agent, sensor, 20.0)
    d = mission.record[-1]
    assert d.belief.uncertainty_m < SEARCH.theta1_m
    assert d.behaviour is Behaviour.SOURCE_DIRECTED and d.detail["length_m"] == PARAMS.max_step_m
    estimate = d.belief.mean[:2]
    assert heading(d) == pytest.approx(math.atan2(estimate[1] - d.position_m[1], estimate[0] - d.position_m[0]))
    agent.teleport(*agent.goal)
    reading(mission, agent, sensor, 0.0, move_s=0.0)  # no contact: the approach goes on to the estimate
    last = mission.record[-1]
    assert last.trigger is Trigger.ARRIVAL and last.behaviour is Behaviour.SOURCE_DIRECTED
    assert last.detail["length_m"] < PARAMS.max_step_m and last.goal_m == pytest.approx(last.belief.mean[:2])
    mission.stop()


def test_declaration_flies_the_ellipse_without_preemption_then_declares():
    mission, agent, sensor, belief = setup_mission("hybrid", (80.0, 0.0))
    reading(mission, agent, sensor, 30.0)
    agent.teleport(*agent.goal)
    here = agent.position_m()
    # a faint source (0.05 g/s), which the ellipse's readings of 0 agree with, so the refined belief still
    # meets the declaration condition after the ellipse (RefinedBeliefConverged)
    craft(belief, here, (0.8, 0.4), q_gps=0.05)
    reading(mission, agent, sensor, math.nan, move_s=0.0)
    d = mission.record[-1]
    assert (d.behaviour, d.trigger) == (Behaviour.DECLARATION, Trigger.ARRIVAL)
    assert d.detail["r_along_m"] == pytest.approx(2 * d.belief.source_std_m[0], rel=1e-6)
    assert len(d.waypoints_m) == PARAMS.ellipse_points + 1
    estimate = d.belief.mean[:2]
    for k, waypoint in enumerate(d.waypoints_m):
        agent.teleport(*waypoint)
        status = reading(mission, agent, sensor, (0.0, math.nan)[k % 2], move_s=0.0)  # contact changes: ignored
        if k < len(d.waypoints_m) - 1:
            assert status is MissionStatus.RUNNING and mission.record[-1] is d
    assert status is MissionStatus.DECLARED
    # every ellipse reading refines the belief (none is dropped for sharing a time stamp): the estimate
    # declared is the refined one, near the one the ellipse was flown around
    assert tuple(mission.declared_source_m) == pytest.approx(tuple(metrics.estimate_mean(belief)[:2]), abs=0.2)
    assert math.dist(mission.declared_source_m, estimate) < 3.0
    assert mission.record.declaration.time_s == agent.time_s
    assert agent.commands[-1][0] == "hold"
    assert not py_trees.blackboard.Blackboard.keys_filtered_by_regex("^/osl/")  # cleared for the next episode


def test_mission_lifecycle_namespaces_and_errors():
    mission, agent, sensor, belief = setup_mission("hybrid", (70.0, 0.0))
    with pytest.raises(RuntimeError, match="namespace '/osl' is in use"):
        Mission("hybrid", agent, sensor, belief, SEARCH, PARAMS)
    other, *_ = setup_mission("infotaxis", (70.0, 0.0), namespace="/osl2")
    assert py_trees.blackboard.Blackboard.keys_filtered_by_regex("^/osl2/")
    other.stop()
    assert not py_trees.blackboard.Blackboard.keys_filtered_by_regex("^/osl2/")
    mission.stop()
    with pytest.raises(ValueError, match="needs a belief"):
        Mission("fast_cognitive", agent, sensor, None, SEARCH, PARAMS)
    with pytest.raises(ValueError, match="unknown strategy 'gradient'"):
        Mission("gradient", agent, sensor, belief, SEARCH, PARAMS)


def test_a_silent_sensor_fails_the_mission_with_its_reason():
    mission, agent, sensor, _ = setup_mission("hybrid", (70.0, 0.0))
    reading(mission, agent, sensor, 0.0)
    agent.step(PARAMS.sensor_timeout_s + 1.0)
    assert mission.tick() is MissionStatus.FAILED
    assert "no new conductivity sample" in mission.failure
    assert agent.commands[-1][0] == "hold"
    assert mission.tick() is MissionStatus.FAILED
