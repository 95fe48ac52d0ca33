"""Each belief-based strategy, end to end, against a scripted world: a steady Gaussian plume and a
kinematic agent (tests/strategy_support.py), with the real particle belief."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest
from strategy_support import KinematicAgent, ScriptedSensor, StaticPlume, run_episode

from autonomy.belief.particle_filter import ParticleBelief
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import Behaviour, Mission, MissionStatus

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
PARAMS = StrategyParams()
# The world's plume is a surface source seen by a surface probe; a deep river makes the belief's
# reflecting water column the same model.
GEOMETRY = {"water_depth_m": 20.0, "sensor_depth_m": 0.0, "source_depth_m": 0.0}


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def episode(strategy, seed, *, start=(60.0, 0.0), plume=None, max_time_s=1500.0):
    plume = plume or StaticPlume()
    agent, sensor = KinematicAgent(*start), ScriptedSensor()
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(seed), **GEOMETRY)
    mission = Mission(strategy, agent, sensor, belief, SEARCH, PARAMS)
    outcome = run_episode(mission, agent, sensor, plume, max_time_s=max_time_s)
    return mission, outcome, agent


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["hybrid", "fast_cognitive", "infotaxis"])
def test_strategy_finds_the_source(strategy):
    mission, outcome, _ = episode(strategy, seed=1)
    assert outcome.found(), (outcome, mission.record.counts())
    counts = mission.record.counts()
    assert counts.plume_search_legs >= 1 and counts.decisions >= 2
    assert all(d.belief is not None for d in mission.record if d.behaviour is not Behaviour.PLUME_SEARCH)
    assert mission.status in (MissionStatus.DECLARED, MissionStatus.STOPPED)


@pytest.mark.slow
def test_hybrid_switches_with_contact_and_is_reproducible():
    a, outcome, agent = episode("hybrid", seed=4, start=(60.0, 6.0))
    assert outcome.found(), outcome
    counts = a.record.counts()
    assert counts.source_directed >= 1 and counts.crossflow >= 1
    for d in a.record:
        if d.behaviour is Behaviour.SOURCE_DIRECTED:
            assert d.detected
        elif d.behaviour is Behaviour.CROSSFLOW:
            assert not d.detected
    b, _, _ = episode("hybrid", seed=4, start=(60.0, 6.0))
    assert [(d.time_s, d.behaviour, d.waypoints_m) for d in a.record] == \
           [(d.time_s, d.behaviour, d.waypoints_m) for d in b.record]
    assert math.isfinite(a.compute_s) and a.compute_s > 0
