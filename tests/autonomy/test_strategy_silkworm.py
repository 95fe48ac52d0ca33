"""Silkworm-Moth: surge, cast, spiral, pre-emption by a new detection, and an end-to-end search."""

from __future__ import annotations

import math

import pytest

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import Behaviour, Mission, MissionStatus, Trigger
from tests.support.strategy import KinematicAgent, ScriptedSensor, StaticPlume, run_episode

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
PARAMS = StrategyParams(contact_hold_s=0.0)  # scripted readings: contact is the reading itself
UPFLOW = 0.0  # the flow goes west


class Script:
    """Drive a mission reading by reading, with the agent teleported to its goal when told."""

    def __init__(self, mission, agent, sensor):
        self.mission, self.agent, self.sensor = mission, agent, sensor

    def reading(self, c, *, arrive=False, dt=0.5):
        if arrive:
            self.agent.teleport(*self.agent.goal)
        self.agent.t += dt
        self.sensor.push(self.agent.t, c)
        return self.mission.tick()

    def last(self):
        return self.mission.record[-1]


def heading_and_length(d):
    (x0, y0), (x1, y1) = d.position_m, d.goal_m
    return math.atan2(y1 - y0, x1 - x0), math.hypot(x1 - x0, y1 - y0)


def test_surge_cast_spiral_and_preemption():
    agent, sensor = KinematicAgent(60.0, 0.0), ScriptedSensor()
    mission = Mission("silkworm", agent, sensor, None, SEARCH, PARAMS)
    s = Script(mission, agent, sensor)
    s.reading(0.0)
    assert s.last().behaviour is Behaviour.PLUME_SEARCH
    assert s.reading(2.0) is MissionStatus.RUNNING
    surge = s.last()
    assert surge.behaviour is Behaviour.SURGE and surge.trigger is Trigger.START and surge.detected
    assert heading_and_length(surge) == pytest.approx((UPFLOW, PARAMS.surge_length_m))
    assert agent.goal == surge.goal_m  # the new goal went out in the same tick
    n = len(mission.record)
    s.reading(0.0)  # losing contact does not interrupt a surge
    assert len(mission.record) == n
    s.reading(0.0, arrive=True)
    casts = [s.last()]
    for _ in range(PARAMS.cast_legs - 1):
        s.reading(0.0, arrive=True)
        casts.append(s.last())
    a = math.radians(PARAMS.cast_angle_deg)
    expected = [(a, PARAMS.cast_length_m / 2), (-a, PARAMS.cast_length_m), (a, PARAMS.cast_length_m)]
    assert [d.behaviour for d in casts] == [Behaviour.CAST] * 3
    assert [heading_and_length(d) for d in casts] == [pytest.approx(e) for e in expected[:PARAMS.cast_legs]]
    spiral = []
    for _ in range(5):
        s.reading(0.0, arrive=True)
        spiral.append(s.last())
    assert [d.behaviour for d in spiral] == [Behaviour.SPIRAL] * 5
    # back to the last detection (where the surge started), then a square spiral around it: leg j heads
    # upflow + j * 90 degrees and is spiral_step_m * (j // 2 + 1) long
    assert spiral[0].goal_m == pytest.approx(surge.position_m)
    step = PARAMS.spiral_step_m
    for j, d in enumerate(spiral[1:]):
        heading, length = heading_and_length(d)
        assert math.cos(heading - (UPFLOW + j * math.pi / 2)) == pytest.approx(1.0)
        assert length == pytest.approx(step * (j // 2 + 1))
    s.reading(3.0)  # a new detection mid-leg pre-empts the spiral at once
    assert s.last().behaviour is Behaviour.SURGE and s.last().trigger is Trigger.DETECTION
    assert agent.goal == s.last().goal_m
    assert not any(c[0] == "hold" for c in agent.commands)  # never stopped between moves
    s.reading(3.0, arrive=True)  # still in contact at the end of a surge: surge again
    assert s.last().behaviour is Behaviour.SURGE and s.last().trigger is Trigger.ARRIVAL
    s.reading(0.0, arrive=True)
    assert heading_and_length(s.last()) == pytest.approx(expected[0])  # the cast count restarted
    mission.stop()
    assert mission.status is MissionStatus.STOPPED and agent.commands[-1][0] == "hold"
    counts = mission.record.counts()
    assert counts.by_behaviour["surge"] == 3 and counts.plume_search_legs == 1


def test_silkworm_finds_the_source_in_a_steady_plume():
    plume = StaticPlume()
    agent, sensor = KinematicAgent(60.0, 0.0), ScriptedSensor()
    mission = Mission("silkworm", agent, sensor, None, SEARCH, PARAMS)
    outcome = run_episode(mission, agent, sensor, plume, max_time_s=1200.0)
    assert outcome.found(), outcome
    assert mission.record.counts().by_behaviour.get("surge", 0) > 3

