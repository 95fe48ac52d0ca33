"""The tree's inputs recorded tick by tick and replayed (autonomy.tick_inputs, autonomy.replay) when a
tick brings several readings, or none: the lossy link of a field mission, where the probe's readings
queue up while the link (or the processor) is slow. Every reading reaches the belief at its arrival
position, live and in the replay, and the replay takes the recorded decisions bit for bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autonomy.app.records import MissionRecorder
from autonomy.config import Caps
from autonomy.ports import Sample
from autonomy.replay import ReplaySetup, compare_decisions, load_mission, replay, save_replay_setup
from autonomy.search import run_search
from autonomy.seeding import EpisodeSeed
from autonomy.tick_inputs import ReplaySensor, ReplayVehicle, Tick, TickInputs, TickView
from scenarios import catalog
from tests.support.strategy import KinematicAgent, ScriptedSensor

TICK_S, SUBSTEP_S = 0.5, 0.1
FILTER_SEED = (3, 0, 0)


class Boat(KinematicAgent):
    """The point agent with an autopilot's acceptance radius, its clock far from zero."""

    acceptance_radius_m = 0.5


class LossyProbe:
    """Readings every 0.1 s of a plume along the s1 source's axis (patchy: a reading inside it is a
    detection half the time), stamped with their arrival time and position, and delivered in bursts:
    at each drain, with probability 0.4, nothing (the link held them back), else everything pending."""

    def __init__(self, boat: Boat, rng: np.random.Generator, source=(140.0, 0.0)) -> None:
        self.boat, self.rng, self.source = boat, rng, source
        self.pending: list[Sample] = []
        self.sent: list[Sample] = []
        self.bursts: list[int] = []

    def read(self) -> None:
        x, y = self.boat.position_m()
        behind = self.source[0] - x
        width = 1.0 + 0.1 * max(behind, 0.0)
        c = 0.0 if behind < 0 else 20.0 * math.exp(-0.5 * ((y - self.source[1]) / width) ** 2) / width
        if self.rng.random() < 0.5:
            c *= 0.05
        self.pending.append(Sample(self.boat.time_s, c, (x, y)))

    def drain(self) -> list[Sample]:
        taken = [] if self.rng.random() < 0.4 else self.pending
        self.pending = [] if taken else self.pending
        self.sent.extend(taken)
        self.bursts.append(len(taken))
        return list(taken)

    def latest(self) -> Sample | None:
        return self.sent[-1] if self.sent else None


def _fly(tmp_path):
    s = catalog.load_scenario("s1")
    boat = Boat(72.0, -3.0, speed_mps=s.search.agent_speed_mps, time_s=1234.5)
    probe = LossyProbe(boat, np.random.default_rng(11))
    belief = s.field.make_belief(EpisodeSeed(*FILTER_SEED).generator("filter"))

    def wait(until_s):
        while boat.time_s < until_s - 1e-9:
            boat.step(SUBSTEP_S)
            probe.read()

    setup = ReplaySetup("hybrid", s.search, s.strategy, Caps(300.0, 1e3), TICK_S, Boat.acceptance_radius_m,
                        FILTER_SEED, make_belief=s.field.make_belief)
    save_replay_setup(tmp_path, field_path=catalog.scenario_path("s1"), strategy=setup.strategy,
                      filter_seed=FILTER_SEED, acceptance_radius_m=Boat.acceptance_radius_m, tick_period_s=TICK_S,
                      zone=None, truth=None)
    recorder = MissionRecorder(tmp_path)
    result = run_search(boat, probe, "hybrid", s.search, s.strategy, belief, zone=None, wait=wait,
                        tick_period_s=TICK_S, caps=setup.caps, on_tick=recorder, inputs=recorder.inputs)
    recorder.finish(result)
    return result, probe, setup


def test_a_tick_of_several_readings_replays_exactly(tmp_path):
    result, probe, setup = _fly(tmp_path)
    assert max(probe.bursts) >= 8 and probe.bursts.count(0) > 10  # bursts of many readings, and ticks of none
    inputs = result.inputs
    # the last burst is the search's end taking what arrived after its last tick: logged, never ticked
    assert [len(t.readings) for t in inputs.ticks[1:]] == probe.bursts[:-1]
    ticked = [r for t in inputs.ticks for r in t.readings]
    assert ticked == probe.sent[:len(ticked)]
    assert len(result.log.samples) == len(probe.sent)  # every reading the probe sent is logged
    assert sum(r.concentration_gpm3 >= setup.search.tau_d_gpm3 for r in probe.sent) > 20
    recorded = [d.row() for d in result.mission.record]
    assert len(recorded) > 10 and len({d["behaviour"] for d in recorded}) >= 3

    folder = load_mission(tmp_path)  # what the recorder wrote as it went
    assert folder.inputs.ticks == inputs.ticks
    assert folder.decisions == recorded
    again = replay(folder.inputs, dataclasses.replace(folder.setup, caps=setup.caps))  # the field file's: longer
    assert compare_decisions(recorded, [d.row() for d in again.mission.record]) == []
    assert again.belief.particles.tobytes() == result.belief.particles.tobytes()
    assert again.belief.weights.tobytes() == result.belief.weights.tobytes()
    assert again.measures["outcome"] == result.measures["outcome"]
    assert again.inputs.ticks == inputs.ticks  # the replay saw what the boat saw

    # the test has teeth: the newest reading of each tick alone is not what the boat used
    newest = TickInputs(dataclasses.replace(t, readings=t.readings[-1:]) for t in inputs.ticks)
    thinned = replay(newest, setup)
    assert thinned.belief.particles.tobytes() != result.belief.particles.tobytes()
    assert compare_decisions(recorded, [d.row() for d in thinned.mission.record])


def test_the_view_holds_the_tick_still_and_takes_every_reading_once():
    boat, probe = Boat(0.0, 0.0, time_s=10.0), ScriptedSensor()
    probe.push(9.9, 5.0)  # before the search: not the search's (the boat app drains them first)
    probe.drain()
    recorded = TickInputs()
    view = TickView(boat, probe, recorded)
    assert view.latest() is None and view.drain() == []
    probe.push(10.1, 1.0, (0.1, 0.0))
    probe.push(10.4, 2.0)
    boat.goto(1.0, 0.0)
    boat.step(0.5)
    fresh = view.refresh()
    boat.step(0.5)  # the boat and the probe move on during the tick: the view does not
    probe.push(10.9, 3.0)
    assert view.time_s == 10.5 and view.position_m() == (0.25, 0.0)
    assert list(fresh) == view.drain() == [Sample(10.1, 1.0, (0.1, 0.0)), Sample(10.4, 2.0)]
    assert view.drain() == [] and view.latest() == Sample(10.4, 2.0)
    view.goto(0.7, 0.0)
    assert view.goal_reached()  # 0.45 m from the tick's position (the boat is already past it)
    view.goto(0.8, 0.0)
    assert not view.goal_reached()
    view.refresh()
    assert recorded.ticks == [Tick(10.0, (0.0, 0.0)), Tick(10.5, (0.25, 0.0), fresh),
                              Tick(11.0, (0.5, 0.0), (Sample(10.9, 3.0),))]

    vehicle = ReplayVehicle(recorded, Boat.acceptance_radius_m)  # and the record answers the same
    again = TickInputs()
    replayed = TickView(vehicle, ReplaySensor(vehicle), again)
    while vehicle.advance():
        replayed.refresh()
    assert again.ticks == recorded.ticks


def test_a_torn_last_line_is_dropped_and_a_bad_line_named(tmp_path):
    inputs = TickInputs([Tick(0.0, (1.0, 2.0)), Tick(0.5, (1.1, 2.0), (Sample(0.25, 0.1 + 0.2, None),))])
    path = inputs.save(tmp_path / "ticks.jsonl")
    assert TickInputs.load(path).ticks == inputs.ticks
    path.write_text(path.read_text() + '{"tick": 2, "time_s": 1.0, "posi')
    assert TickInputs.load(path).ticks == inputs.ticks
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], lines[0], lines[1]]) + "\n")
    try:
        TickInputs.load(path)
    except ValueError as exc:
        assert "ticks.jsonl:2" in str(exc) and "tick 0 where tick 1" in str(exc)
    else:
        raise AssertionError("a repeated tick was read")
