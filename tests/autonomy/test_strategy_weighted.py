"""The Weighted tree on crafted beliefs and scripted readings: contact from the filter (a miss in a
patchy plume is not a loss, a run of misses is), the blend of v_e and v_x by the contact
probability, Memory Recovery on the map, and a declaration withdrawn when the belief diverges."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autonomy.belief.particle_filter import ParticleBelief
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import Behaviour, Mission, MissionStatus, Trigger, moves
from autonomy.strategies.contact import ContactFilter
from tests.support.strategy import KinematicAgent, ScriptedSensor

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0), n_particles=500)
PARAMS = StrategyParams()
GEOMETRY = {"water_depth_m": 20.0, "sensor_depth_m": 0.0, "source_depth_m": 0.0}


def craft(belief, centre, std, seed=0):
    rng = np.random.default_rng(seed)
    n = SEARCH.n_particles
    belief.set_particles(np.column_stack([rng.normal(centre[0], std[0], n), rng.normal(centre[1], std[1], n),
                                          np.full(n, 200.0), np.full(n, 0.05), np.full(n, 0.05)]))


def start(position=(80.0, 0.0), centre=(100.0, 0.0), std=(12.0, 6.0)):  # U_t > theta_1
    agent, sensor = KinematicAgent(*position), ScriptedSensor()
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(7), **GEOMETRY)
    craft(belief, centre, std)
    return Mission("weighted", agent, sensor, belief, SEARCH, PARAMS), agent, sensor, belief


def reading(mission, agent, sensor, c, *, move_s=0.5):
    agent.step(move_s)
    sensor.push(agent.time_s, c)
    return mission.tick()


def test_blend_goal_weights_the_two_steps():
    here = (0.0, 0.0)
    goal, length, angle = moves.blend_goal(here, (10.0, 0.0), (0.0, 10.0), 0.75, PARAMS)
    assert goal == pytest.approx((7.5, 2.5)) and length == pytest.approx(math.hypot(7.5, 2.5))
    assert moves.blend_goal(here, (10.0, 0.0), (-10.0, 0.0), 0.5, PARAMS)[0] == pytest.approx((10.0, 0.0))
    assert moves.blend_goal(here, (100.0, 0.0), (0.0, 0.0), 1.0, PARAMS)[1] == PARAMS.max_step_m
    with pytest.raises(ValueError, match="weight_a must be in"):
        moves.blend_goal(here, here, here, 1.5, PARAMS)


def test_contact_follows_the_filter_not_a_hold_time():
    mission, agent, sensor, _ = start()
    expected = ContactFilter(mean_in_s=PARAMS.contact_mean_in_s, mean_out_s=PARAMS.contact_mean_out_s,
                             p_detect_in=PARAMS.contact_p_detect_in, p_detect_out=PARAMS.contact_p_detect_out)
    readings = [30.0] * 4 + [0.0] + [30.0] + [0.0] * 12
    losses = []
    for c in readings:
        before = len(mission.record)
        reading(mission, agent, sensor, c)
        p = expected.update(agent.time_s, c >= SEARCH.tau_d_gpm3)
        new = list(mission.record)[before:]
        losses += [d for d in new if d.trigger is Trigger.DETECTION and d.behaviour is Behaviour.CROSSFLOW]
        for d in new:
            assert d.detail["p_contact"] == pytest.approx(p)
    assert len(mission.record) >= 2
    # the single miss after four detections kept contact; the run of misses ended it, once
    assert len(losses) == 1 and losses[0].detail["p_contact"] < 0.5
    first_miss_run = agent.time_s - 0.5 * 11
    assert losses[0].time_s > first_miss_run
    mission.stop()


def test_the_step_blends_v_e_and_v_x_by_the_contact_probability():
    mission, agent, sensor, _ = start()
    for c in (30.0, 30.0):
        reading(mission, agent, sensor, c)
    d = mission.record[-1]
    p = d.detail["p_contact"]
    assert 0.0 < p < 1.0
    assert d.behaviour is (Behaviour.SOURCE_DIRECTED if p >= 0.5 else Behaviour.CROSSFLOW)
    assert d.detail["length_m"] == pytest.approx(moves.distance_m(d.position_m, d.goal_m))
    mission.stop()


def test_memory_recovery_goes_back_to_the_mapped_detections():
    mission, agent, sensor, belief = start()
    reading(mission, agent, sensor, 30.0)  # a detection on the map here
    spot = agent.position_m()
    agent.teleport(*agent.goal)  # arrival, farther than theta_2 from the detection
    assert math.dist(agent.position_m(), spot) > SEARCH.theta2_m
    craft(belief, agent.position_m(), (8.0, 8.0))  # the estimate is here, but U_t > theta_1: divergence
    reading(mission, agent, sensor, math.nan, move_s=0.0)  # a rejected reading: the belief stays as crafted
    d = mission.record[-1]
    assert (d.behaviour, d.trigger) == (Behaviour.RECOVERY, Trigger.ARRIVAL)
    assert math.dist(d.goal_m, spot) <= PARAMS.map_cell_m * math.sqrt(2) / 2 + 1e-9  # the cell's centre
    mission.stop()


def test_a_declaration_is_withdrawn_when_the_belief_diverges():
    mission, agent, sensor, belief = start()
    reading(mission, agent, sensor, 30.0)
    agent.teleport(*agent.goal)
    craft(belief, agent.position_m(), (0.8, 0.4))
    reading(mission, agent, sensor, math.nan, move_s=0.0)
    ellipse = mission.record[-1]
    assert ellipse.behaviour is Behaviour.DECLARATION
    agent.teleport(*ellipse.waypoints_m[0])
    assert reading(mission, agent, sensor, 0.0, move_s=0.0) is MissionStatus.RUNNING
    assert mission.record[-1] is ellipse  # flown without pre-emption while the belief holds
    craft(belief, agent.position_m(), (9.0, 9.0))  # diverged: U_t > 1.5 theta_1
    assert reading(mission, agent, sensor, math.nan, move_s=0.0) is MissionStatus.RUNNING
    after = mission.record[-1]
    assert after.trigger is Trigger.WITHDRAWAL and after.behaviour is not Behaviour.DECLARATION
    assert mission.record.declaration is None
    mission.stop()
