"""Nothing recorded is lost: the records appended as the search goes (autonomy.app.records), every
reading to the tree and the log at its arrival position (autonomy.search, Sensing), and
``measures.json`` on every way out of ``osl mission``, Ctrl-C at every stage (exit 130)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from autonomy.app import mission as app
from autonomy.app.records import MissionRecorder
from autonomy.config import Caps
from autonomy.ports import Sample
from autonomy.search import Search, run_search
from scenarios import catalog
from scenarios.cli import main
from tests.support.strategy import RecordingBelief


class Boat:
    """A still boat whose clock moves half a second per tick."""

    def __init__(self) -> None:
        self.time_s = 0.0

    def position_m(self):
        return (35.0, 0.0)

    def heading_rad(self):
        return 0.0

    def goto(self, x_m, y_m):
        pass

    def goal_reached(self):
        return False

    def hold(self):
        pass


class Burst:
    """Three readings a tick, taken at three different places (as an EZO port queues them)."""

    def __init__(self, boat: Boat) -> None:
        self.boat, self.sent = boat, []

    def latest(self):
        return self.sent[-1] if self.sent else None

    def drain(self):
        t = self.boat.time_s
        fresh = [Sample(t - 0.3 + 0.1 * i, 0.1 * len(self.sent) + i, (float(i), float(len(self.sent)))) for i in
                 range(3)]
        self.sent.extend(fresh)
        return fresh


def _search(tmp_path, on_tick=None):
    s = catalog.load_scenario("mondego")
    boat = Boat()
    sensor = Burst(boat)

    def wait(until_s):
        boat.time_s = until_s

    result = run_search(boat, sensor, "silkworm", s.search, s.strategy, None, zone=None, wait=wait,
                        tick_period_s=0.5, caps=Caps(5.0, 1e3), on_tick=on_tick)
    return result, sensor


def test_every_reading_reaches_the_belief_and_the_log_at_its_own_position():
    s = catalog.load_scenario("mondego")
    boat, belief = Boat(), RecordingBelief()
    sensor = Burst(boat)
    search = Search(boat, sensor, "silkworm", s.search, s.strategy, belief, zone=None, tick_period_s=0.5,
                    caps=Caps(5.0, 1e3))
    for _ in range(10):
        boat.time_s = search.next_tick_s
        search.tick()
    result = search
    search.mission.stop()
    assert len(sensor.sent) == 30 and len(result.log.samples) == 30
    assert [r[:2] for r in belief.readings] == [s.position_m for s in sensor.sent]
    assert [r[2] for r in belief.readings] == [s.concentration_gpm3 for s in sensor.sent]
    np.testing.assert_allclose(result.log.samples[:, 1:3], [s.position_m for s in sensor.sent])
    np.testing.assert_allclose(result.log.samples[:, 0], [s.time_s for s in sensor.sent])


def test_the_records_are_on_disk_after_every_tick_and_whole_at_the_end(tmp_path):
    recorder = MissionRecorder(tmp_path)
    seen = []

    def on_tick(log, mission):
        recorder(log, mission)
        lines = (tmp_path / "samples.csv").read_text().splitlines()
        seen.append(len(lines) - 1)
        assert len(lines) - 1 == log.sample_count  # flushed on the tick that made them

    result, _ = _search(tmp_path, on_tick=on_tick)
    recorder.finish(result)
    assert seen == [3 * (i + 1) for i in range(10)]
    samples = np.loadtxt(tmp_path / "samples.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(samples, result.log.samples, atol=5e-5)
    trajectory = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    np.testing.assert_allclose(trajectory, result.log.trajectory, atol=5e-4)
    decisions = [json.loads(line) for line in (tmp_path / "decisions.jsonl").read_text().splitlines()]
    assert len(decisions) == len(result.mission.record) >= 1
    assert (tmp_path / "trajectory.csv").read_text().startswith("time_s,x_m,y_m\n")


class FakeVehicle:
    """MavsdkVehicle's surface, interrupted (Ctrl-C) at one stage."""

    stop_at = ""
    acceptance_radius_m = 0.5
    clock_zero_s = 12.5  # the autopilot's time at mission time 0

    def __init__(self, url, **_):
        self.url, self.commands_sent, self.commands_timed_out = url, {}, {}
        self.now_s, self.silence_s, self.position_age_s, self.pending = 0.0, 0.0, 0.0, None

    @property
    def time_s(self):  # the autopilot's clock, a quarter second on at every look
        self.now_s += 0.25
        return self.now_s

    def _maybe(self, stage):
        if stage == self.stop_at:
            raise KeyboardInterrupt

    def connect(self, *, on_stage, **_):
        for stage in ("discovery", "health"):
            on_stage(stage)
            self._maybe(stage)

    def upload_exclusion(self, *_):
        self._maybe("fence")

    def arm(self):
        self._maybe("arm")

    def position_m(self):
        if self.stop_at == "search" and self.now_s > 5.0:
            raise KeyboardInterrupt
        return (35.0, 0.0)

    def heading_rad(self):
        return 0.0

    def goto(self, *_):
        pass

    def goal_reached(self):
        return False

    def hold(self):
        pass

    def resend_pending(self):
        pass

    def close(self):
        pass


class FakeProbe:
    def __init__(self, url, *, clock, **_):
        self.clock, self.stats = clock, type("Stats", (), {})()

    def start(self):
        return self

    def drain(self):
        return [Sample(self.clock(), 0.0)]

    def latest(self):
        return None

    def close(self):
        pass


@pytest.mark.parametrize("stage", app.STAGES)
def test_ctrl_c_at_every_stage_exits_130_with_the_measures_written(tmp_path, monkeypatch, stage):
    from autonomy import ezo_sensor, mavsdk_vehicle

    monkeypatch.setattr(FakeVehicle, "stop_at", stage)
    monkeypatch.setattr(mavsdk_vehicle, "MavsdkVehicle", FakeVehicle)
    monkeypatch.setattr(ezo_sensor, "EzoConductivitySensor", FakeProbe)
    if stage == "warm-up":
        monkeypatch.setattr(app, "warm_up", lambda config: (_ for _ in ()).throw(KeyboardInterrupt))
    else:
        monkeypatch.setattr(app, "warm_up", lambda config: 0.0)

    log = tmp_path / "log"
    strategy = "hybrid" if stage == "warm-up" else "silkworm"  # silkworm needs no kernels: no warm-up
    code = main(["mission", "--connect", "udpin://127.0.0.1:9", "--strategy", strategy, "--log", str(log)])
    assert code == app.EXIT_INTERRUPTED
    m = json.loads((log / "measures.json").read_text())
    assert m["outcome"] == "interrupted"
    if stage == "search":
        assert m["reason"] == "Ctrl-C during the search" and math.isfinite(m["travelled_distance_m"])
        assert (log / "samples.csv").read_text().count("\n") >= 2
        assert main(["replay", str(log)]) == 0  # a mission cut short replays up to where it was cut
        assert m["search_start_autopilot_s"] > FakeVehicle.clock_zero_s
    else:
        assert m["reason"] == f"Ctrl-C during {stage}" and m["stage"] == stage


@pytest.mark.parametrize(("stage", "code", "outcome"), [("discovery", app.EXIT_TERMINATED, "stopped"),
                                                        ("search", app.EXIT_FAILED, "stopped")])
def test_sigterm_before_and_during_the_search_writes_the_measures(tmp_path, monkeypatch, stage, code, outcome):
    import os
    import signal

    from autonomy import ezo_sensor, mavsdk_vehicle

    class Terminated(FakeVehicle):
        def _maybe(self, at):
            if at == stage:
                os.kill(os.getpid(), signal.SIGTERM)

        def position_m(self):
            if stage == "search" and self.now_s > 5.0:
                self._maybe("search")
            return (35.0, 0.0)

    monkeypatch.setattr(mavsdk_vehicle, "MavsdkVehicle", Terminated)
    monkeypatch.setattr(ezo_sensor, "EzoConductivitySensor", FakeProbe)
    monkeypatch.setattr(app, "warm_up", lambda config: 0.0)
    log, before = tmp_path / "log", signal.getsignal(signal.SIGTERM)
    assert main(["mission", "--connect", "udpin://127.0.0.1:9", "--strategy", "silkworm", "--log", str(log)]) == code
    m = json.loads((log / "measures.json").read_text())
    assert m["outcome"] == outcome and "SIGTERM during" in m["reason"]
    assert signal.getsignal(signal.SIGTERM) == before  # the handler is the mission's only while it runs
