"""Riding out a bad link: the app's pacing through outages (autonomy.app.link), and MavsdkVehicle's
commands (timeouts retried, refusals reported) and clock (run on through outages, monotonic),
without a network: the MAVSDK objects are stand-ins, the wall clock a fake."""

from __future__ import annotations

import json
import threading
from types import SimpleNamespace

import pytest
from mavsdk.plugins.action import ActionError, ActionResult

from autonomy import mavsdk_vehicle
from autonomy.app.link import LINK_QUIET_S, LinkWatch
from autonomy.mavsdk_vehicle import MavsdkVehicle, VehicleError
from autonomy.search import Outcome


class Wall:
    """A wall clock the test moves."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def wall(monkeypatch):
    clock = Wall()
    monkeypatch.setattr(mavsdk_vehicle.time, "monotonic", clock)
    return clock


def _boot(vehicle: MavsdkVehicle, boot_ms: int) -> None:
    vehicle._on_boot_time(SimpleNamespace(fields_json=json.dumps({"time_boot_ms": boot_ms})))


def _connected(wall: Wall, rate: float = 10.0) -> MavsdkVehicle:
    """A vehicle that has heard the autopilot's clock run at ``rate`` x wall time for 2 s."""
    v = MavsdkVehicle("udpin://test")
    for i in range(21):
        _boot(v, 50_000 + int(i * 100 * rate))
        wall.now += 0.1
    wall.now -= 0.1
    v._t0_ms = 50_000
    v._on_position(SimpleNamespace(latitude_deg=40.0, longitude_deg=-8.0, absolute_altitude_m=0.0))
    return v


def test_the_clock_runs_on_at_the_measured_rate_through_an_outage_and_never_goes_back(wall):
    v = _connected(wall, rate=10.0)
    assert v.clock_rate == pytest.approx(10.0)
    assert v.time_s == pytest.approx(20.0)
    wall.now += 0.5  # silent: 5 s of autopilot time estimated
    assert v.silence_s == pytest.approx(5.0) and v.time_s == pytest.approx(25.0)
    _boot(v, 50_000 + 24_000)  # back, the autopilot a little behind the estimate
    assert v.time_s == pytest.approx(25.0)  # held until the autopilot catches up
    assert v.silence_s == 0.0
    wall.now += 0.2
    assert v.clock_rate == pytest.approx(24.0 / 2.5)  # 24 s of autopilot time in the 2.5 wall s heard
    now_s = v.time_s
    assert now_s == pytest.approx(24.0 + 0.2 * 24.0 / 2.5)
    _boot(v, 10_000)  # an older message is ignored
    assert v.time_s == now_s


def test_a_timeout_is_sent_again_while_the_link_lives_then_kept_pending(wall):
    v = _connected(wall)
    calls = []

    def goto():
        calls.append(1)
        raise ActionError(ActionResult.TIMEOUT, "goto_location")

    v._command("goto_location", goto, tolerate_timeout=True)  # does not raise
    assert len(calls) == mavsdk_vehicle.COMMAND_TRIES
    assert v.pending == "goto_location" and v.commands_timed_out == {"goto_location": 3}
    v.resend_pending()
    assert len(calls) == 2 * mavsdk_vehicle.COMMAND_TRIES
    v._command("goto_location", lambda: None, tolerate_timeout=True)
    assert v.pending is None and v.commands_sent == {"goto_location": 1}


def test_a_timeout_during_an_outage_is_not_sent_again_at_once(wall):
    v = _connected(wall)
    wall.now += 1.5  # not heard for 1.5 wall s
    calls = []

    def hold():
        calls.append(1)
        raise ActionError(ActionResult.TIMEOUT, "hold")

    v._command("hold", hold, tolerate_timeout=True)
    assert len(calls) == 1 and v.pending == "hold"


def test_a_refusal_is_reported_as_a_refusal_and_a_setup_timeout_as_a_timeout(wall):
    v = _connected(wall)

    def denied():
        raise ActionError(ActionResult.COMMAND_DENIED, "arm")

    with pytest.raises(VehicleError, match="arm refused: COMMAND_DENIED"):
        v._command("arm", denied)

    def timeout():
        raise ActionError(ActionResult.TIMEOUT, "arm")

    with pytest.raises(VehicleError, match=r"arm timed out \(TIMEOUT, 3 sends"):
        v._command("arm", timeout)
    with pytest.raises(VehicleError, match="goto_location refused: COMMAND_DENIED"):
        v._command("goto_location", denied, tolerate_timeout=True)  # with a position: a real refusal


class Boat:
    """What LinkWatch reads of a vehicle, scripted."""

    def __init__(self) -> None:
        self.time_s, self.silence_s, self.position_age_s = 0.0, 0.0, 0.0
        self.pending: str | None = None
        self.resent = 0

    def resend_pending(self) -> None:
        self.resent += 1
        self.pending = None


def _watch(boat: Boat, script, link_loss_s: float = 20.0):
    """A LinkWatch whose every poll runs the next step of ``script`` on the boat."""
    said: list[str] = []
    steps = iter(script)

    class Stop(threading.Event):
        def wait(self, timeout=None):
            next(steps)(boat)
            return False

    return LinkWatch(boat, Stop(), link_loss_s, say=said.append), said


def _set(**values):
    return lambda boat: [setattr(boat, k, v) for k, v in values.items()]


def test_an_outage_pauses_the_search_says_so_and_resumes_it():
    boat = Boat()
    boat.time_s, boat.silence_s, boat.pending = 10.0, LINK_QUIET_S + 1, "goto_location"
    watch, said = _watch(boat, [_set(silence_s=5.0, time_s=13.0), _set(silence_s=0.0, time_s=15.0)])
    assert watch(11.0) is None  # returns only after the link is back
    assert said[0].startswith("link quiet") and said[1] == "link back after 8.0 s of silence; search resumes"
    assert boat.resent == 1
    assert watch.summary()["link_outages"] == 1 and watch.summary()["link_outage_s"] == [8.0]


def test_the_search_gives_up_after_the_chosen_loss_time():
    boat = Boat()
    boat.silence_s = 3.0
    watch, said = _watch(boat, [_set(silence_s=10.0), _set(silence_s=15.0)], link_loss_s=15.0)
    assert watch(1.0) is Outcome.LOST_LINK
    assert "not heard for 15.0 s" in watch.reason and watch.summary()["link_outages_resumed"] == 0


def test_a_lost_position_pauses_the_search_until_it_returns():
    boat = Boat()
    boat.time_s, boat.position_age_s = 5.0, 4.0
    watch, said = _watch(boat, [_set(position_age_s=8.0), _set(position_age_s=0.0)])
    assert watch(5.0) is None
    assert said[0].startswith("no position") and said[1].startswith("position back after about 8.0 s")
    assert watch.summary()["position_losses"] == 1 and watch.summary()["link_outages"] == 0


def test_sigterm_stops_the_wait_and_a_bad_loss_time_is_refused():
    boat = Boat()
    watch, _ = _watch(boat, [])
    watch.stop.set()
    assert watch(100.0) is Outcome.STOPPED
    with pytest.raises(ValueError, match="link_loss_s must be >"):
        LinkWatch(boat, threading.Event(), LINK_QUIET_S)
