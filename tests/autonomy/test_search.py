"""The one search loop (autonomy.search) on stand-in ports: its clock, its end rules, goal arrival."""

from __future__ import annotations

import pytest

from autonomy.config import Caps
from autonomy.ports import Sample, at_goal
from autonomy.search import Outcome, Truth, judge, run_search
from scenarios import catalog


class ClockedVehicle:
    """A boat lying still whose clock (the autopilot's, far from zero) moves on at every look."""

    def __init__(self, time_s: float, position=(35.0, 0.0)) -> None:
        self.now_s = time_s
        self.position = position
        self.holds = 0

    @property
    def time_s(self) -> float:
        self.now_s += 0.05
        return self.now_s

    def position_m(self) -> tuple[float, float]:
        return self.position

    def heading_rad(self) -> float:
        return 0.0

    def goto(self, x_m: float, y_m: float) -> None:
        pass

    def goal_reached(self) -> bool:
        return False

    def hold(self) -> None:
        self.holds += 1


class SaltySensor:
    """Every reading a detection, stamped on the vehicle's clock as the EZO reader stamps them."""

    def __init__(self, vehicle: ClockedVehicle) -> None:
        self.vehicle = vehicle

    def latest(self) -> Sample:
        return Sample(self.vehicle.now_s, 5.0)

    def drain(self) -> list[Sample]:
        return [Sample(self.vehicle.time_s, 5.0)]  # one reading a tick, just arrived


SHORT = Caps(3.0, 1e3)


def _search(vehicle, *, caps=SHORT, truth=None, wait=lambda until_s: None):
    s = catalog.load_scenario("mondego")
    return run_search(vehicle, SaltySensor(vehicle), "silkworm", s.search, s.strategy, None, zone=None, wait=wait,
                      tick_period_s=0.5, caps=caps, truth=truth)


def test_samples_and_detections_are_on_the_mission_clock_not_the_vehicles():
    vehicle = ClockedVehicle(100.0)
    result = _search(vehicle)
    m = result.measures
    assert result.outcome is Outcome.TIME_CAP and m["outcome"] == "time_cap"
    assert 0.0 < m["first_detection_time_s"] < 1.0  # the first tick, not 100.5 s
    samples = result.log.samples
    assert samples[0, 0] == pytest.approx(m["first_detection_time_s"])
    # the last one arrived after the last tick took its readings: logged too, at the search's end
    assert m["movement_time_s"] < samples[-1, 0] < m["movement_time_s"] + 0.5
    assert samples[-2, 0] <= m["movement_time_s"] + 1e-9
    assert vehicle.holds >= 1  # the boat holds at the end


def test_what_wait_reports_ends_the_search_and_keeps_the_record():
    vehicle = ClockedVehicle(0.0)
    calls = []

    def wait(until_s):
        calls.append(until_s)
        return Outcome.LOST_LINK if len(calls) == 4 else None

    result = _search(vehicle, caps=Caps(1e3, 1e3), wait=wait)
    assert result.outcome is Outcome.LOST_LINK and result.measures["success"] is None
    # one reading a tick, and the one that arrived while wait held the search up: kept
    assert result.mission.ticks == 3 and len(result.log.samples) == 4
    assert calls[1] - calls[0] == pytest.approx(0.5)  # one tick period apart on the vehicle's clock


def test_passing_over_a_known_source_finds_it():
    vehicle = ClockedVehicle(0.0, position=(10.0, 0.5))
    result = _search(vehicle, caps=Caps(1e3, 1e3), truth=Truth((10.0, 0.0), 1.0, 5.0))
    assert result.outcome is Outcome.PASSED_OVER and result.measures["success"] is True
    assert result.mission.ticks == 1


def test_judge():
    truth = Truth((0.0, 0.0), 1.0, 5.0)
    assert judge(Outcome.DECLARED, (3.0, 4.0), truth) is True
    assert judge(Outcome.DECLARED, (3.0, 4.1), truth) is False
    assert judge(Outcome.DECLARED, (3.0, 4.0), None) is None  # nothing to judge against
    assert judge(Outcome.REACHED_EXCLUSION, (50.0, 0.0), None) is True
    assert judge(Outcome.TIME_CAP, (0.0, 0.0), truth) is False


def test_at_goal_is_the_one_definition():
    assert at_goal((0.0, 0.0), None, 1.0)
    assert at_goal((0.6, 0.8), (0.0, 0.0), 1.0) and not at_goal((0.6, 0.81), (0.0, 0.0), 1.0)
    assert at_goal((2.0, 3.0), (2.0, 3.0), 0.0) and not at_goal((2.0, 3.001), (2.0, 3.0), 0.0)
