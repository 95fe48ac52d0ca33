"""benchmarks.calibration_sweep's helpers: the outcome summary and OSL_PROBE=mean's river."""

from __future__ import annotations

import numpy as np
import pytest

from autonomy.seeding import EpisodeSeed
from benchmarks.calibration_sweep import mean_plume_concentration, outcome_counts
from scenarios.catalog import load_scenario
from scenarios.plume_plot import PlumeMaps
from scenarios.worlds import build_world
from sitl import world


def test_outcome_counts_name_every_ending_and_the_declarations_within_the_radius():
    cell = [{"outcome": "passed_over", "success": True}] * 3 + [
        {"outcome": "declared", "success": True}, {"outcome": "declared", "success": False},
        {"outcome": "time_cap", "success": False}]
    assert outcome_counts(cell) == "passed_over 3, declared 2 (1 within the radius), time_cap 1"


def test_mean_probe_reads_the_averaged_map_at_the_boat_whatever_the_filaments_do(monkeypatch):
    s = load_scenario("mondego")
    xs, ys = np.arange(0.0, 100.5, 0.5), np.arange(-30.0, 30.5, 0.5)
    field = 0.01 * xs[None, :] + 0.02 * ys[:, None] + 0.5  # linear: bilinear interpolation is exact
    maps = PlumeMaps(s, xs, ys, snapshot=np.zeros_like(field), mean=field, detect_fraction=np.zeros_like(field))
    monkeypatch.setattr(world.River, "concentration_gpm3", mean_plume_concentration(maps))
    w = build_world(s, EpisodeSeed(5, 0, 0), "kinematic")
    expected = 0.01 * s.start.x_m + 0.02 * s.start.y_m + 0.5
    readings = []
    for _ in range(20):  # the river steps, its filaments move; the moored boat's reading does not
        w.advance(5)
        readings.append(w.concentration_gpm3)
    assert readings == pytest.approx([expected] * 20, rel=1e-12)
    assert w.probe.lagged_uScm == pytest.approx(s.sensor.conductivity_uScm(expected), rel=1e-6)  # the probe saw it
