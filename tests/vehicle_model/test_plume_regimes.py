"""The catalog's plumes behave as the paper's scenarios: S1 stable, S2 meandering, S3 turbulent, and
the Mondego salt plume as measured in the field. One 600 s episode (after spin-up) per scenario,
sampled as the sensor would be: at 2 Hz, 0.5 m deep."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pytest

from autonomy.seeding import EpisodeSeed
from scenarios.catalog import load_scenario
from vehicle_model import plume as pl

SECONDS = 600.0
AXIS_M = (20.0, 50.0)  # the intermittency points downstream of the source, on the flow axis
UPFLOW_M = (2.0, 5.0)  # points upflow of the source on the axis, where a Gaussian plume is zero


@dataclass(frozen=True)
class Regime:
    detect: dict[float, float]  # downstream distance (m) -> fraction of 2 Hz samples >= tau_d on the axis
    upflow_detect: dict[float, float]  # the same upflow of the source (UPFLOW_M)
    start_detect: float  # the same at the agent's start pose
    meander_m: float  # sd over time of the filaments' mean crosswind position 45-55 m downstream
    centre_m: dict[float, float]  # time-averaged concentration: crosswind centre at 20 m and 50 m
    spread_m: dict[float, float]  # ... and its crosswind sd


@functools.cache
def regime(name: str) -> Regime:
    s = load_scenario(name)
    rng = EpisodeSeed(2024, 0, 0).generator("plume")
    state = pl.spin_up(pl.init_plume(s.domain, s.source, s.flow, s.plume, rng), rng)
    ex, ey = math.cos(s.flow.direction_rad), math.sin(s.flow.direction_rad)
    along = list(AXIS_M) + [-d for d in UPFLOW_M]
    px = np.array([s.source.x_m + d * ex for d in along] + [s.start.x_m])
    py = np.array([s.source.y_m + d * ey for d in along] + [s.start.y_m])
    ys = np.linspace(s.domain.y_min_m, s.domain.y_max_m, 161)
    samples, centroids, profile = [], [], np.zeros((len(AXIS_M), ys.size))
    for k in range(int(SECONDS * s.sensor.rate_hz)):
        state = pl.advance(state, 1.0 / s.sensor.rate_hz, rng)
        samples.append(pl.concentration_at(state, px, py, s.sensor.depth_m))
        if k % 2 == 0:
            along = (state.x_m - s.source.x_m) * ex + (state.y_m - s.source.y_m) * ey
            slab = np.abs(along - 50.0) < 5.0
            centroids.append(state.y_m[slab].mean())
            for i, d in enumerate(AXIS_M):
                profile[i] += pl.concentration_at(state, s.source.x_m + d * ex, ys, s.sensor.depth_m)
    hits = np.array(samples) >= s.search.tau_d_gpm3
    w = profile / profile.sum(axis=1, keepdims=True)
    centre = (w * ys).sum(axis=1)
    spread = np.sqrt((w * (ys - centre[:, None]) ** 2).sum(axis=1))
    return Regime(
        detect={d: float(hits[:, i].mean()) for i, d in enumerate(AXIS_M)},
        upflow_detect={d: float(hits[:, len(AXIS_M) + i].mean()) for i, d in enumerate(UPFLOW_M)},
        start_detect=float(hits[:, -1].mean()),
        meander_m=float(np.std(centroids)),
        centre_m=dict(zip(AXIS_M, centre.tolist(), strict=True)),
        spread_m=dict(zip(AXIS_M, spread.tolist(), strict=True)),
    )


@pytest.mark.parametrize("distance", AXIS_M)
def test_intermittency_rises_from_s1_to_s2_to_s3(distance):
    """Intermittency = the fraction of 2 Hz samples below tau_d at a fixed point on the axis."""
    s1, s2, s3 = (1 - regime(n).detect[distance] for n in ("s1", "s2", "s3"))
    assert s1 < s2 < s3, (s1, s2, s3)


def test_s1_is_continuous_near_the_source():
    assert regime("s1").detect[20.0] > 0.97


def test_meander_is_larger_in_s2_than_in_s1():
    assert regime("s2").meander_m > 3 * regime("s1").meander_m
    assert regime("s2").meander_m > 3.0  # metres: the whole plume sways


@pytest.mark.parametrize("name, tolerance", [("s1", 0.1), ("s2", 1.0), ("s3", 0.15)])
def test_time_averaged_plume_is_centred_on_the_axis_and_widens_downstream(name, tolerance):
    """S2 sways slowly (a ~60 s period), so 600 s holds only ~10 sways: its centre is checked loosely."""
    r = regime(name)
    for d in AXIS_M:
        assert abs(r.centre_m[d]) < tolerance * r.spread_m[d], (d, r.centre_m[d], r.spread_m[d])
    assert r.spread_m[50.0] > 1.2 * r.spread_m[20.0]


def test_s3_filaments_diffuse_upflow_of_the_source_and_s1_s2_ones_do_not():
    """The filaments' centre walk (sigma_c, m/sqrt(s)) is a diffusivity D = sigma_c^2 / 2 against the mean
    flow U: upflow of a continuous source the concentration falls as exp(-U d / D) / d. S1 and S2
    (sigma_c = 0.5 at 1 m/s: D / U = 0.125 m) put nothing 2 m upflow; S3 (sigma_c = 2: D / U = 2 m) reaches
    tau_d there 39 % of the time and 5 m upflow 14 % (seed 2024). A Gaussian plume is zero upflow of its
    source, so the belief can explain those readings only with a source farther upflow: of the S3 failures
    of the belief strategies on campaign seed 2026, all but 4 end with the estimate upflow of the source
    (docs/calibration.md, session 5)."""
    s1, s2, s3 = (regime(n).upflow_detect for n in ("s1", "s2", "s3"))
    assert s1[2.0] == 0.0 and s1[5.0] == 0.0, s1
    assert s2[2.0] == 0.0 and s2[5.0] == 0.0, s2
    assert s3[2.0] > 0.15 and 0.0 < s3[5.0] < 0.5 * s3[2.0], s3


@pytest.mark.parametrize("name", ["s1", "s2", "s3"])
def test_agent_starts_outside_the_active_plume(name):
    assert regime(name).start_detect < 0.05


def test_mondego_matches_the_field_measurements():
    """Excess conductivity (1 g/m^3 = 2 uS/cm) on crosswind transects, as a boat crossing the plume reads it:
    above 50 uS/cm near the source at times, falling off beyond 20 m yet still detectable at 30 m (the
    paper's first detections came 21-31 m from the source), and a probe at the start outside the plume."""
    s = load_scenario("mondego")
    rng = EpisodeSeed(2024, 3, 0).generator("plume")
    state = pl.spin_up(pl.init_plume(s.domain, s.source, s.flow, s.plume, rng), rng)
    distances = np.array([2.0, 3.0, 10.0, 30.0])
    ys = np.arange(-10.0, 10.0 + 1e-9, 0.25)
    x = (s.source.x_m - distances)[:, None] + 0.0 * ys
    y = np.zeros((distances.size, 1)) + ys
    start_x, start_y = np.array([s.start.x_m]), np.array([s.start.y_m])
    peaks, at_start = [], []
    for _ in range(1200):
        state = pl.advance(state, 1.0, rng)
        peaks.append(pl.concentration_at(state, x, y, s.sensor.depth_m).max(axis=1) * s.sensor.uScm_per_gpm3)
        at_start.append(pl.concentration_at(state, start_x, start_y, s.sensor.depth_m)[0])
    peaks = np.array(peaks)
    p99, median = np.percentile(peaks, 99, axis=0), np.median(peaks, axis=0)
    assert 50.0 <= max(p99[0], p99[1]) <= 90.0, p99
    assert median[3] < 0.25 * median[2], median
    tau_uScm = s.search.tau_d_gpm3 * s.sensor.uScm_per_gpm3
    assert (peaks[:, 3] >= tau_uScm).mean() > 0.2
    assert (np.array(at_start) >= s.search.tau_d_gpm3).mean() < 0.05


def test_mondego_detection_rate_follows_the_mean_as_poisson_encounters():
    """The ``detection`` likelihood's premise on this site: at a point, the fraction of 2 Hz samples at or
    above tau_d is ``1 - exp(-C / c_0)`` of the time-averaged concentration C there, c_0 a few g/m^3
    (3.4-5.4 unlagged here; 2.7-3.5 through the probe's lag, docs/calibration.md, session 12), across two
    decades of C from 3 to 35 m downflow."""
    s = load_scenario("mondego")
    rng = EpisodeSeed(2024, 4, 0).generator("plume")
    state = pl.spin_up(pl.init_plume(s.domain, s.source, s.flow, s.plume, rng), rng)
    xx, yy = np.meshgrid(s.source.x_m - np.arange(3.0, 36.0, 3.0), np.arange(-6.0, 6.5, 1.0), indexing="ij")
    x, y = xx.ravel(), yy.ravel()
    total, hits = np.zeros(x.size), np.zeros(x.size)
    n = int(SECONDS * s.sensor.rate_hz)
    for _ in range(n):
        state = pl.advance(state, 1.0 / s.sensor.rate_hz, rng)
        c = pl.concentration_at(state, x, y, s.sensor.depth_m)
        total += c
        hits += c >= s.search.tau_d_gpm3
    mean, rate = total / n, hits / n
    for lo, hi in ((0.02, 0.05), (0.05, 0.15), (0.15, 0.4), (0.4, 1.0), (1.0, 3.0)):
        sel = (mean >= lo) & (mean < hi)
        assert sel.sum() >= 5, (lo, hi)
        c0 = -mean[sel].mean() / math.log1p(-rate[sel].mean())
        assert 2.5 < c0 < 6.5, (lo, hi, c0)
