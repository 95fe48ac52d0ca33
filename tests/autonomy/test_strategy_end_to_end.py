"""Each belief-based strategy, end to end, against a scripted world: a steady Gaussian plume and a
kinematic agent (tests/support/strategy.py), with the real particle belief.

The plume releases Q = 200 g/s, so that readings near it (tens of g/m^3) are informative under the
paper's likelihood spread sigma_m = 10 g/m^3; the agent starts 80 m downflow and 10 m to the side of
the source, outside the detectable plume, and finds it with the zig-zag."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest

from autonomy.belief.particle_filter import ParticleBelief
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import Behaviour, Mission, MissionStatus, Trigger
from tests.support.strategy import IntermittentPlume, KinematicAgent, ScriptedSensor, StaticPlume, run_episode

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
PARAMS = StrategyParams()
# The world's plume is a surface source seen by a surface probe; a deep river makes the belief's
# reflecting water column the same model.
GEOMETRY = {"water_depth_m": 20.0, "sensor_depth_m": 0.0, "source_depth_m": 0.0}


PLUME = StaticPlume(source_m=(140.0, 0.0), q_gps=200.0)
START = (60.0, -10.0)


def episode(strategy, seed, *, pass_radius_m=2.0, max_time_s=1200.0, gaps=0.0):
    """One search; with ``gaps`` a fraction of the readings are lost to patchiness, and the belief uses
    the censored likelihood, which expects missed detections."""
    agent, sensor = KinematicAgent(*START), ScriptedSensor()
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(seed), likelihood="censored" if gaps else "gaussian",
                            **GEOMETRY)
    mission = Mission(strategy, agent, sensor, belief, SEARCH, PARAMS)
    world = IntermittentPlume(PLUME, gaps, np.random.default_rng(100 + seed)) if gaps else PLUME
    outcome = run_episode(mission, agent, sensor, world, max_time_s=max_time_s, pass_radius_m=pass_radius_m)
    return mission, outcome


def test_the_start_is_outside_the_detectable_plume():
    assert PLUME.concentration(*START) < SEARCH.tau_d_gpm3


@pytest.mark.parametrize("strategy", ["hybrid", "fast_cognitive", "infotaxis"])
def test_strategy_reaches_the_source(strategy):
    mission, outcome = episode(strategy, seed=1)
    assert outcome.passed, (outcome, mission.record.counts())
    counts = mission.record.counts()
    assert counts.plume_search_legs >= 1 and counts.decisions >= 2
    assert all(d.belief is not None for d in mission.record if d.behaviour is not Behaviour.PLUME_SEARCH)
    assert mission.status is MissionStatus.STOPPED


@pytest.mark.parametrize("strategy", ["hybrid", "fast_cognitive", "infotaxis"])
def test_strategy_declares_the_source(strategy):
    """Not stopped when passing over the source, each strategy flies the declaration ellipse and declares."""
    mission, outcome = episode(strategy, seed=2, pass_radius_m=0.0)
    assert mission.status is MissionStatus.DECLARED, (outcome, mission.failure, mission.record.counts())
    assert outcome.declared_error_m < 1.0
    declaration = mission.record.declaration
    assert declaration.uncertainty_m < SEARCH.theta1_m
    assert mission.record[-1].behaviour is Behaviour.DECLARATION
    assert mission.record[-1].time_s < declaration.time_s


def test_hybrid_switches_with_contact_in_a_patchy_plume_and_is_reproducible():
    a, outcome = episode("hybrid", seed=5, gaps=0.4)
    assert outcome.passed, outcome
    counts = a.record.counts()
    assert counts.source_directed >= 1 and counts.crossflow >= 1 and counts.switches >= 2
    assert counts.switches + counts.continuations == counts.decisions - 1
    for d in a.record:
        if d.behaviour is Behaviour.SOURCE_DIRECTED and d.belief.uncertainty_m >= SEARCH.theta1_m:
            assert d.detected  # once U_t < theta_1 the agent approaches the estimate with or without contact
        elif d.behaviour is Behaviour.CROSSFLOW:
            assert not d.detected
    assert any(d.trigger is Trigger.DETECTION for d in a.record)
    b, _ = episode("hybrid", seed=5, gaps=0.4)
    assert [(d.time_s, d.behaviour, d.waypoints_m) for d in a.record] == \
           [(d.time_s, d.behaviour, d.waypoints_m) for d in b.record]
    assert math.isfinite(a.compute_s) and a.compute_s > 0


@pytest.mark.parametrize("watched", ["visitor", "debug"])
def test_a_watched_tree_ticks_through_py_trees_and_decides_the_same(watched, monkeypatch):
    """With a visitor attached (or py_trees logging at DEBUG) the mission ticks through py_trees' own
    ``tick`` instead of the nodes' ``run``; the decisions are the same."""
    def decisions(watch: bool):
        agent, sensor = KinematicAgent(*START), ScriptedSensor()
        belief = ParticleBelief(SEARCH, rng=np.random.default_rng(3), **GEOMETRY)
        mission = Mission("hybrid", agent, sensor, belief, SEARCH, PARAMS)
        visitor = py_trees.visitors.SnapshotVisitor()
        if watch and watched == "visitor":
            mission.tree.visitors.append(visitor)
        with monkeypatch.context() as m:
            if watch and watched == "debug":
                m.setattr(py_trees.logging, "level", py_trees.logging.Level.DEBUG)
            run_episode(mission, agent, sensor, PLUME, max_time_s=300.0)
        return [(d.time_s, d.behaviour, d.goal_m) for d in mission.record], visitor.visited

    fast, seen_fast = decisions(False)
    slow, seen_slow = decisions(True)
    assert fast and slow == fast
    assert not seen_fast and (seen_slow or watched == "debug")  # the visitor saw the nodes go by
