"""The field mission loop (autonomy.field_mission) on a stand-in vehicle: its measures' clock."""

from __future__ import annotations

import pytest

from autonomy.field_mission import run_mission
from autonomy.ports import Sample
from scenarios import catalog


class ClockedVehicle:
    """A boat lying still whose clock (the autopilot's, far from zero) moves on at every look."""

    def __init__(self, time_s: float) -> None:
        self.now_s = time_s

    @property
    def time_s(self) -> float:
        self.now_s += 0.05
        return self.now_s

    def position_m(self) -> tuple[float, float]:
        return (35.0, 0.0)

    def heading_rad(self) -> float:
        return 0.0

    def goto(self, x_m: float, y_m: float) -> None:
        pass

    def goal_reached(self) -> bool:
        return False

    def hold(self) -> None:
        pass


class SaltySensor:
    """Every reading a detection, stamped on the vehicle's clock as the EZO reader stamps them."""

    def __init__(self, vehicle: ClockedVehicle) -> None:
        self.vehicle = vehicle

    def latest(self) -> Sample:
        return Sample(self.vehicle.now_s, 5.0)


def test_samples_and_detections_are_on_the_mission_clock_not_the_vehicles():
    s = catalog.load_scenario("mondego")
    vehicle = ClockedVehicle(100.0)
    result = run_mission(vehicle, SaltySensor(vehicle), "silkworm", s.search, s.strategy, None, zone=None,
                         time_cap_s=3.0, distance_cap_m=1e3)
    m = result.measures
    assert m["outcome"] == "time_cap"
    assert 0.5 <= m["first_detection_time_s"] < 1.0  # the first tick, 0.5 s into the mission (not 100.5 s)
    samples = result.log.samples
    assert samples[0, 0] == pytest.approx(m["first_detection_time_s"])
    assert samples[-1, 0] <= m["movement_time_s"] + 1e-9
