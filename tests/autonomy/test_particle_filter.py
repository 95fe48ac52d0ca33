"""The particle filter: kernels against numpy references, convergence, robustness, reproducibility."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import pytest

from autonomy.belief import ParticleBelief, concentration, concentration_reference, estimate_mean, uncertainty_m
from autonomy.belief.gaussian_plume import PlumeKernel
from autonomy.belief.particle_filter import (
    DENSE_FRACTION,
    STRONG_SIGMAS,
    keep_upflow,
    kernel_factor,
    kernel_weights,
    optimal_bandwidth,
    resample,
    systematic_parents,
    weighted_moments,
)
from autonomy.config import SearchParams
from tests.support.transects import zigzag

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
GEO = dict(water_depth_m=3.0, sensor_depth_m=0.5, source_depth_m=0.5)
FLOW = dict(flow_speed_mps=1.0, flow_direction_rad=math.pi)
NEVER_RESAMPLE = replace(SEARCH, resample_ess_fraction=1e-9)
FLOAT32_WEIGHTS_RTOL = 5e-4
"""Normalised weights against the float64 numpy oracle in the reference test: the dense updates' float32
model errs by a few 1e-7 of C, which moves a log-weight by that much of its gain; measured at most 1.5e-4
(for weights down to 1e-250 of the largest, whose log-weights have moved by hundreds), 2e-5 for the
weights above 1e-12 of the largest."""


def plume_readings(path: np.ndarray, truth: np.ndarray, noise_gpm3: float, seed: int) -> np.ndarray:
    c = np.array([concentration(x, y, truth, **FLOW, **GEO)[0] for x, y in path])
    return np.maximum(c + np.random.default_rng(seed).normal(0.0, noise_gpm3, c.size), 0.0)


def reference_log_likelihood(b: ParticleBelief, x: float, y: float, z: float) -> np.ndarray:
    """log p(z | theta) of every particle, up to a constant, in plain numpy."""
    return log_likelihood_of(b, concentration_reference(x, y, b.particles, **FLOW, **GEO), z)


def reference_gain(b: ParticleBelief, theta: np.ndarray, x: float, y: float, z: float) -> np.ndarray:
    """log p(z | C(theta)) - log p(z | C = 0) for every row of ``theta``: what the filter's log-likelihoods add up."""
    c = concentration_reference(x, y, theta, **FLOW, **GEO)
    return log_likelihood_of(b, c, z) - log_likelihood_of(b, np.zeros(1), z)


def log_likelihood_of(b: ParticleBelief, c: np.ndarray, z: float) -> np.ndarray:
    """log p(z | C) under the belief's likelihood, for every modelled concentration in ``c``."""
    s = b.search
    if b.likelihood == "censored" and z < s.tau_d_gpm3:
        cdf = 0.5 * np.array([math.erfc((ci - s.tau_d_gpm3) / (s.sigma_m_gpm3 * math.sqrt(2))) for ci in c])
        return np.log(s.miss_probability + (1 - s.miss_probability) * cdf)
    if b.likelihood == "detection":  # Poisson encounters: p(z >= tau_d) = 1 - (1 - eps) exp(-C / c_0)
        log_miss = math.log(1 - s.false_alarm_probability) - c / s.detection_scale_gpm3
        return np.log1p(-np.exp(log_miss)) if z >= s.tau_d_gpm3 else log_miss
    if b.likelihood == "intermittent":  # the mixture, term by term
        pm, var = s.miss_probability, s.sigma_m_gpm3**2
        return np.logaddexp(math.log(pm) - z**2 / (2 * var), math.log(1 - pm) - (z - c / (1 - pm)) ** 2 / (2 * var))
    return -((z - c) ** 2) / (2 * s.sigma_m_gpm3**2)


@pytest.mark.parametrize("likelihood", ["gaussian", "censored", "intermittent", "detection"])
def test_update_kernel_matches_numpy_reference(likelihood):
    b = ParticleBelief(NEVER_RESAMPLE, rng=np.random.default_rng(4), likelihood=likelihood, **GEO)
    truth = np.array([120.0, 1.0, 200.0, 0.05, 0.03])
    # two readings far upflow, which only the few sources upflow of them see (sparse updates), then the zig-zag
    path = np.vstack([[[190.0, 0.0], [175.0, 12.0]], zigzag(60.0, 125.0)[::12]])
    readings = plume_readings(path, truth, 0.1, seed=5)
    readings[-1] = 800.0  # far above the model: re-bases the linear weights
    log_w = np.zeros(b.n_particles)
    in_play, seen = [], []
    for (x, y), z in zip(path, readings, strict=True):
        log_w += reference_log_likelihood(b, x, y, z)
        assert b.update(x, y, z)
        seen.append(b.n_seen_last / b.n_particles)
        ref = np.exp(log_w - log_w.max())
        ref /= ref.sum()
        # weights below exp(-600) of the largest are stored as 0; the dense updates' model is float32 (a few
        # 1e-7 of C, see test_gaussian_plume), the sparse ones' float64 (1e-9)
        np.testing.assert_allclose(b.weights, ref, rtol=FLOAT32_WEIGHTS_RTOL, atol=1e-250)
        in_play.append(np.count_nonzero(ref > 1e-12))
        # the MAP score is the accumulated log-likelihood, up to one constant for all particles
        diff = (b.log_likelihoods - log_w)[ref > 1e-12]
        assert np.ptp(diff) <= FLOAT32_WEIGHTS_RTOL * max(1.0, np.abs(log_w).max())
    assert b.n_resamples == 0
    assert min(in_play[:-1]) > 100  # many particles in play: the comparison means something
    assert min(seen) < DENSE_FRACTION < max(seen)  # both the sparse and the dense update ran


def reference_resample(theta: np.ndarray, llh: np.ndarray, w: np.ndarray, rng: np.random.Generator, shrink: float,
                       mean: np.ndarray, factor: np.ndarray, bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = w.size
    cum = np.cumsum(w)
    targets = (rng.random() + np.arange(n)) * (cum[-1] / n)
    parent = np.minimum(np.searchsorted(cum, targets, side="left"), np.flatnonzero(w > 0)[-1])
    normals = np.array([rng.standard_normal() for _ in range(n * theta.shape[0])]).reshape(n, theta.shape[0])
    new = shrink * theta[:, parent] + (1 - shrink) * mean[:, None] + factor @ normals.T
    lo, hi = bounds[0][:, None], bounds[1][:, None]
    new = np.where(new < lo, 2 * lo - new, np.where(new > hi, 2 * hi - new, new))
    return np.clip(new, lo, hi), llh[parent]


def test_regularisation_kernel_is_the_weighted_covariance_times_the_bandwidth():
    rng = np.random.default_rng(3)
    theta = rng.normal(size=(5, 4000)) * np.array([[10.0], [3.0], [100.0], [0.05], [0.02]])
    theta[1] += 0.5 * theta[0]  # correlated x_s, y_s
    theta[4] = 0.01  # a component with no spread at all
    w = rng.random(4000)
    mean, cov = np.empty(5), np.empty((5, 5))
    weighted_moments(theta, w, mean, cov)
    np.testing.assert_allclose(mean, theta @ w / w.sum(), rtol=1e-12)
    np.testing.assert_allclose(cov, np.cov(theta, aweights=w, bias=True), rtol=1e-9, atol=1e-18)
    factor = kernel_factor(cov, 0.4)
    np.testing.assert_allclose(factor @ factor.T, 0.16 * cov, rtol=1e-9, atol=1e-15)
    assert np.abs(factor[4]).max() < 1e-15  # no spread, no jitter (but round-off)
    assert optimal_bandwidth(5000, 5) == pytest.approx((4 / 35000) ** (1 / 9))
    assert 0.36 < optimal_bandwidth(5000, 5) < 0.37


def test_resample_kernel_matches_numpy_reference():
    rng = np.random.default_rng(8)
    n = 3000
    bounds = np.array([[50.0, -15.0, 0.01, 0.001, 0.001], [200.0, 15.0, 1000.0, 0.2, 0.2]])
    theta = np.array([rng.uniform(lo, hi, n) for lo, hi in bounds.T])
    llh = rng.normal(size=n)
    w = rng.random(n) ** 30
    w[:10] = 0.0
    w[-7:] = 0.0  # trailing zero weights must never be picked
    mean, cov = np.empty(5), np.empty((5, 5))
    weighted_moments(theta, w, mean, cov)
    factor = kernel_factor(cov, 3.0)  # large jitters reach the reflecting bounds
    ref_theta, ref_llh = reference_resample(theta, llh, w, copy.deepcopy(rng), 0.8, mean, factor, bounds)
    got_theta, got_llh = theta.copy(), llh.copy()
    resample(got_theta, got_llh, w, rng, 0.8, mean, factor, bounds, np.empty(n, np.int64), np.empty((5, n)),
             np.empty(n))
    np.testing.assert_allclose(got_theta, ref_theta, rtol=1e-12, atol=1e-12)
    assert np.array_equal(got_llh, ref_llh)
    assert np.all(got_theta >= bounds[0][:, None]) and np.all(got_theta <= bounds[1][:, None])
    assert not np.isin(llh[w == 0], got_llh).any()
    inside = got_theta[0][(got_theta[0] > bounds[0, 0]) & (got_theta[0] < bounds[1, 0])]
    assert np.unique(inside).size == inside.size  # every particle moved, not only the duplicates


def test_liu_west_shrinkage_keeps_the_clouds_mean_and_covariance():
    rng = np.random.default_rng(5)
    n = 20000
    theta = np.vstack([rng.normal(120.0, 10.0, n), rng.normal(0.0, 3.0, n), rng.uniform(100, 900, n),
                       rng.uniform(0.01, 0.19, n), rng.uniform(0.01, 0.19, n)])
    w = np.exp(-0.5 * ((theta[0] - 125.0) / 6.0) ** 2)
    mean, cov = np.empty(5), np.empty((5, 5))
    weighted_moments(theta, w, mean, cov)
    h = 0.5
    bounds = np.array([[0.0, -100.0, 0.0, -1.0, -1.0], [300.0, 100.0, 2000.0, 1.0, 1.0]])  # never reached
    resample(theta, np.zeros(n), w, rng, math.sqrt(1 - h * h), mean, kernel_factor(cov, h), bounds,
             np.empty(n, np.int64), np.empty((5, n)), np.empty(n))
    sd = np.sqrt(np.diag(cov))
    assert np.all(np.abs(theta.mean(axis=1) - mean) < 0.05 * sd)
    assert np.all(np.abs(np.cov(theta) - cov) < 0.05 * np.outer(sd, sd))


@pytest.mark.parametrize("direction", [math.pi, 0.3, -2.0])
def test_keep_upflow_matches_numpy_reference(direction):
    rng = np.random.default_rng(11)
    n = 2000
    old_xy = np.vstack([rng.uniform(50, 200, n), rng.uniform(-15, 15, n)])
    parent = rng.integers(0, n, n)
    theta = np.vstack([old_xy[:, parent] + rng.normal(0.0, 5.0, (2, n)), rng.uniform(1, 900, (3, n))])
    u = np.array([math.cos(direction), math.sin(direction)])
    bound = float(np.median(u @ theta[:2]))
    expected = theta.copy()
    moved_out = u @ theta[:2] > bound
    expected[:2, moved_out] = old_xy[:, parent[moved_out]]
    keep_upflow(theta, parent, old_xy, u[0], u[1], bound)
    np.testing.assert_array_equal(theta, expected)


def test_a_strong_reading_keeps_every_resampled_source_upflow_of_it():
    """A reading of 3 sigma_m or more rules out (likelihood ratio < 1 %) every source downflow of it: the
    kernel's copies, which forget the old readings, are kept upflow of the most upflow such reading;
    weaker readings set no bound."""
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(4), **GEO)  # flow towards -x: upflow is +x
    b.update(120.0, 0.0, 0.9 * STRONG_SIGMAS * SEARCH.sigma_m_gpm3)
    assert b.upstream_bound_m == math.inf
    b.update(120.0, 0.0, STRONG_SIGMAS * SEARCH.sigma_m_gpm3)
    b.update(100.0, 0.0, 2 * STRONG_SIGMAS * SEARCH.sigma_m_gpm3)  # downflow of the first: not tighter
    assert b.upstream_bound_m == pytest.approx(-120.0)
    b.force_resample()
    assert np.all(b.particles[:, 0] >= 120.0 - 1e-9)


def test_a_sharp_likelihood_does_not_collapse_the_cloud_to_a_point():
    """Issue 15: with sigma_m 20 times below Table 1's every detection leaves a handful of particles; the
    kernel, taken from the cloud itself, keeps the particles distinct and the estimate near the truth."""
    search = replace(SEARCH, sigma_m_gpm3=0.5)
    b = ParticleBelief(search, rng=np.random.default_rng(2), **GEO)
    truth = np.array([120.0, 0.0, 100.0, 0.05, 0.03])
    path = zigzag(60.0, 118.0)
    for (x, y), z in zip(path, plume_readings(path, truth, 0.2, seed=3), strict=True):
        b.update(x, y, z)
    assert b.n_resamples > 20
    assert np.unique(b.particles[:, 0]).size > b.n_particles // 2
    assert np.unique(b.particles[:, 1]).size > b.n_particles // 2
    assert math.dist(estimate_mean(b)[:2], truth[:2]) < 3.0 and uncertainty_m(b) > 0.0


def test_zigzag_through_a_known_plume_finds_the_source():
    truth = np.array([140.0, 2.0, 100.0, 0.05, 0.02])
    path = zigzag()
    readings = plume_readings(path, truth, 0.1, seed=1)
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(0), **GEO)
    u_first = uncertainty_m(b)
    for (x, y), z in zip(path, readings, strict=True):
        b.update(x, y, z)
    mean = estimate_mean(b)
    assert math.hypot(mean[0] - truth[0], mean[1] - truth[1]) < 2.0
    assert uncertainty_m(b) < SEARCH.theta1_m < u_first
    assert b.n_resamples > 0


@pytest.mark.parametrize("noise", ["half_normal", "exponential_spikes"])
def test_pure_noise_does_not_converge_to_a_false_point(noise):
    rng = np.random.default_rng(11)
    path = zigzag()
    if noise == "half_normal":
        readings = np.abs(rng.normal(0.0, 0.3, len(path)))  # below tau_d everywhere
    else:
        readings = rng.exponential(2.0, len(path)) * (rng.random(len(path)) < 0.2)  # random "detections"
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(12), **GEO)
    for (x, y), z in zip(path, readings, strict=True):
        b.update(x, y, z)
        assert uncertainty_m(b) > SEARCH.theta1_m


def test_weights_stay_finite_for_ten_thousand_updates():
    rng = np.random.default_rng(21)
    b = ParticleBelief(replace(SEARCH, n_particles=1000), rng=np.random.default_rng(22), **GEO)
    kinds = rng.integers(0, 6, 10_000)
    bad = 0
    for i, kind in enumerate(kinds):
        x, y = 60.0 + 0.01 * i, 10.0 * math.sin(i / 50.0)
        z = [0.0, rng.exponential(3.0), 1e4 * rng.random(), math.nan, -1.0, 1e-300][kind]
        bad += kind in (3, 4)
        accepted = b.update(x, y, z)
        assert accepted == (kind not in (3, 4))
        if i % 97 == 0:
            w = b.weights
            assert np.all(np.isfinite(w)) and w.sum() == pytest.approx(1.0) and b.ess >= 1.0
    assert b.n_rejected == bad and b.n_updates == 10_000 - bad
    assert np.all(np.isfinite(b.weights)) and np.all(np.isfinite(b.particles))
    assert np.unique(b.particles[:, 0]).size > 100  # regularisation: the cloud never collapses to a point


def test_long_runs_of_zeros_keep_the_cloud_spread():
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(2), **GEO)
    for i in range(2000):
        b.update(60.0 + 0.05 * i, 0.0, 0.0)
    assert np.all(np.isfinite(b.weights))
    assert uncertainty_m(b) > SEARCH.theta1_m


def test_rejected_readings_change_nothing():
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(3), **GEO)
    b.update(70.0, 0.0, 2.0)
    before = (b.particles.copy(), b.weights.copy())
    for z in (math.nan, -0.5, math.inf, -math.inf):
        assert b.update(70.0, 0.0, z) is False
    assert b.n_rejected == 4 and b.n_updates == 1
    assert np.array_equal(b.particles, before[0]) and np.array_equal(b.weights, before[1])


@pytest.mark.parametrize("move", ["kernel", "metropolis"])
def test_a_run_is_reproducible_bit_for_bit(move):
    truth = np.array([140.0, 2.0, 100.0, 0.05, 0.02])
    path = zigzag()[::3]
    readings = plume_readings(path, truth, 0.1, seed=1)
    runs = []
    for _ in range(2):
        b = ParticleBelief(replace(SEARCH, resample_move=move), rng=np.random.default_rng(99), **GEO)
        for (x, y), z in zip(path, readings, strict=True):
            b.update(x, y, z)
        runs.append((b.particles.copy(), b.weights.copy(), b.log_likelihoods.copy(), b.n_resamples,
                     b.n_moves_accepted))
    assert runs[0][3] > 0 and (runs[0][4] > 0) == (move == "metropolis")
    for a, c in zip(runs[0], runs[1], strict=True):
        assert np.array_equal(a, c)


def test_prior_matches_table_1():
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(5), **GEO)
    p = b.particles
    assert p.shape == (5000, 5) and np.allclose(b.weights, 1 / 5000)
    for d, (lo, hi) in enumerate([SEARCH.prior_x_m, SEARCH.prior_y_m, SEARCH.prior_q_gps, SEARCH.prior_dy_m2ps,
                                  SEARCH.prior_dz_m2ps]):
        assert lo <= p[:, d].min() and p[:, d].max() <= hi
        assert abs(p[:, d].mean() - (lo + hi) / 2) < 0.02 * (hi - lo)


def test_state_is_read_only():
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(5), **GEO)
    with pytest.raises(ValueError):
        b.particles[0, 0] = 1.0
    with pytest.raises(ValueError):
        b.weights[0] = 1.0


def test_set_particles_and_predict():
    b = ParticleBelief(replace(SEARCH, n_particles=3), rng=np.random.default_rng(5), **GEO)
    theta = np.array([[100.0, 0.0, 10.0, 0.05, 0.05], [120.0, 1.0, 20.0, 0.1, 0.1], [150.0, -1.0, 5.0, 0.01, 0.02]])
    b.set_particles(theta, np.array([1.0, 3.0, 0.0]))
    assert np.array_equal(b.particles, theta)
    np.testing.assert_allclose(b.weights, [0.25, 0.75, 0.0])
    np.testing.assert_allclose(b.predict(80.0, 0.5, theta), concentration(80.0, 0.5, theta, **FLOW, **GEO))
    with pytest.raises(ValueError, match="rows"):
        b.set_particles(theta[:2])
    with pytest.raises(ValueError, match="weights"):
        b.set_particles(theta, np.zeros(3))


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    (dict(likelihood="poisson"), ValueError, "likelihood"),
    (dict(rng=np.random.RandomState(0)), TypeError, "Generator"),
    (dict(sensor_depth_m=5.0), ValueError, "sensor_depth_m"),
    (dict(search=replace(SEARCH, miss_probability=0.0)), ValueError, "miss_probability"),
])
def test_bad_construction_is_named(kwargs, error, match):
    args = dict(search=SEARCH, rng=np.random.default_rng(0), **GEO) | kwargs
    with pytest.raises(error, match=match):
        ParticleBelief(**args)


def test_non_finite_agent_position_is_an_error():
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(0), **GEO)
    with pytest.raises(ValueError, match="position"):
        b.update(math.nan, 0.0, 1.0)


def test_intermittent_likelihood_bounds_the_cost_of_a_missed_filament():
    """A zero inside a strong modelled plume costs at most -log P_m, where the Gaussian would cost
    -C^2 / (2 sigma_m^2); a detection favours the particle whose filament concentration C / (1 - P_m)
    matches it over the one whose mean C does (which the Gaussian would favour)."""
    search = replace(NEVER_RESAMPLE, likelihood="intermittent", miss_probability=0.8, sigma_m_gpm3=2.0,
                     n_particles=3)
    b = ParticleBelief(search, rng=np.random.default_rng(0), **GEO)
    x, y = 100.0, 0.0
    theta = np.array([[110.0, 0.0, q, 0.05, 0.05] for q in (4.0, 20.0, 1000.0)])
    c = b.predict(x, y, theta)
    assert c[2] > 100 * search.sigma_m_gpm3 and c[1] == pytest.approx(c[0] / 0.2)
    b.set_particles(theta)
    b.update(x, y, 0.0)
    np.testing.assert_allclose(b.log_likelihoods[2], math.log(0.8), rtol=1e-9)
    assert math.log(0.8) <= b.log_likelihoods[1] < b.log_likelihoods[0] < 0.0
    b.set_particles(theta)
    b.update(x, y, c[1])  # particle 0's filament, particle 1's mean
    assert b.log_likelihoods[0] > 1.0 > 0.0 > b.log_likelihoods[1] >= math.log(0.8)


def test_kernel_weights_flatten_a_degenerate_cloud_to_the_resampling_threshold():
    logw = np.zeros(1000)
    logw[0] = 0.0
    logw[1:] = -800.0  # one particle holds all the weight
    out = np.empty(1000)
    beta = kernel_weights(logw, 500.0, out)
    assert 0.0 < beta < 1.0
    ess = out.sum() ** 2 / (out**2).sum()
    assert ess == pytest.approx(500.0, rel=1e-9)
    spread = np.zeros(1000)
    spread[:600] = -0.001  # already enough effective particles: the weights as they are
    assert kernel_weights(spread, 500.0, out) == 1.0
    np.testing.assert_allclose(out, np.exp(spread - spread.max()))


def test_predict_cloud_is_predict_of_the_particles_bit_for_bit():
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(7), **GEO)
    points = np.array([[100.0, 1.5], [60.0, -3.0], [199.0, 14.0], [130.0, 0.0]])
    for _ in range(2):  # the prior cloud, then one after readings and a resampling
        got = b.predict_cloud(points)
        assert got.shape == (4, SEARCH.n_particles)
        for row, (x, y) in zip(got, points, strict=True):
            assert np.array_equal(row, b.predict(x, y, b.particles))
        for x in np.linspace(60.0, 180.0, 30):
            b.update(x, 0.0, 5.0)
        b.force_resample()
    assert b.predict_cloud(np.empty((0, 2))).shape == (0, SEARCH.n_particles)
    with pytest.raises(ValueError, match="points must be finite"):
        b.predict_cloud(np.array([[np.nan, 0.0]]))


def test_predict_one_is_predict_and_the_cloud_is_read_only():
    b = ParticleBelief(SEARCH, rng=np.random.default_rng(6), **GEO)
    theta = np.array([120.0, 1.0, 40.0, 0.05, 0.03])
    for x, y in [(100.0, 1.5), (119.9, 1.0), (130.0, 0.0)]:
        assert b.predict_one(x, y, theta) == b.predict(x, y, theta)[0]
    with pytest.raises(ValueError, match="D_y, D_z > 0"):
        b.predict_one(100.0, 0.0, np.array([120.0, 1.0, 40.0, 0.0, 0.03]))
    theta_rows, w, llh = b.cloud
    assert np.array_equal(theta_rows, b.particles.T) and np.array_equal(w / w.sum(), b.weights)
    for view in b.cloud:
        with pytest.raises(ValueError):
            view[0] = 1.0


def test_float32_model_keeps_the_float64_weights_and_resampling_decisions():
    """800 readings through a Q = 100 plume, most of them dense (float32 model) updates, against float64
    log-likelihoods from the selected kernel (itself the numpy oracle to 1e-9): the normalised weights,
    the resampling decision (ESS below half N) at every reading and the systematic-resampling parents."""
    truth = np.array([140.0, 2.0, 100.0, 0.05, 0.02])
    path = zigzag()
    readings = plume_readings(path, truth, 0.1, seed=1)
    b = ParticleBelief(NEVER_RESAMPLE, rng=np.random.default_rng(0), **GEO)
    oracle = PlumeKernel(b.n_particles, **FLOW, **GEO)
    oracle.set_particles(np.ascontiguousarray(b.particles.T))
    c, log_w = np.empty(b.n_particles), np.zeros(b.n_particles)
    parents, parents_ref = np.empty(b.n_particles, np.int64), np.empty(b.n_particles, np.int64)
    worst_w, worst_parents, n_dense, n_decisions = 0.0, 0, 0, 0
    for (x, y), z in zip(path, readings, strict=True):
        oracle.evaluate(x, y, c)
        log_w -= (z - c) ** 2 / (2 * SEARCH.sigma_m_gpm3**2)
        b.update(x, y, z)
        n_dense += b.n_seen_last > DENSE_FRACTION * b.n_particles
        ref = np.exp(log_w - log_w.max())
        ref /= ref.sum()
        live = ref > 1e-12 * ref.max()
        worst_w = max(worst_w, float(np.max(np.abs(b.weights[live] / ref[live] - 1))))
        resample_ref = 1.0 / np.sum(ref**2) < 0.5 * b.n_particles
        assert (b.ess < 0.5 * b.n_particles) == resample_ref
        if resample_ref:
            n_decisions += 1
            systematic_parents(b.weights, 0.5, parents)
            systematic_parents(ref, 0.5, parents_ref)
            worst_parents = max(worst_parents, int(np.count_nonzero(parents != parents_ref)))
    assert n_dense > 100 and n_decisions > 100
    assert worst_w < 1e-4  # measured 9e-6
    assert worst_parents <= 5  # of 5000; measured 1


def _hard_log_weights(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Log-weight vectors of every shape a reading leaves: narrow and wide spreads, heavy tails, one or a
    few particles holding the weight, ties, weights of exactly 0 (-inf) and an offset far from 0."""
    cases = []
    for scale in (0.05, 0.5, 2.0, 10.0, 100.0, 1e4):
        cases.append(rng.normal(0.0, scale, n))
        cases.append(-rng.exponential(scale, n))
        cases.append(-scale * rng.standard_cauchy(n) ** 2)
    few = np.full(n, -50.0)
    few[:3] = (0.0, -0.5, -1.0)
    cases.append(few)
    ties = np.where(rng.random(n) < 0.3, 0.0, -4.0)
    cases.append(ties)
    dead = rng.normal(0.0, 3.0, n)
    dead[rng.random(n) < 0.2] = -np.inf
    cases.append(dead)
    cases.append(rng.normal(0.0, 3.0, n) + 1e5)
    return cases


BETA_AGREEMENT = 1e-11
"""``kernel_weights``' tempering exponent against the plain bisection's (2^-39 below the root by libm sums):
measured at most 3.6e-12 apart on the hard log-weights."""


def assert_kernel_weights_agree(logw: np.ndarray, ess_min: float, beta: float, out: np.ndarray) -> float:
    """``beta`` within BETA_AGREEMENT of the plain 40-step bisection's, ``out`` the weights at it, and their
    ESS ``ess_min`` (to 1e-6: log ESS falls by up to 1e4 per unit of beta on the hard log-weights) unless even
    beta -> 0 cannot reach it (weights of 0); returns the bisection's."""
    from tests.support.kernel_reference import kernel_weights_bisection
    ref = np.empty_like(out)
    beta_ref, _ = kernel_weights_bisection(logw, ess_min, ref)
    assert abs(beta - beta_ref) <= BETA_AGREEMENT, (ess_min, beta, beta_ref)
    finite = np.isfinite(logw)
    np.testing.assert_allclose(out[finite], np.exp(beta * (logw[finite] - logw.max())), rtol=1e-14, atol=1e-250)
    assert np.all(out[~finite] == 0.0)
    if beta < 1.0 and finite.sum() > 1.001 * ess_min:
        assert out.sum() ** 2 / (out**2).sum() == pytest.approx(ess_min, rel=1e-6)
    return beta_ref


def test_kernel_weights_agree_with_the_plain_bisection():
    rng = np.random.default_rng(40)
    tempered = 0
    for n in (5000, 1000, 37):
        for logw in _hard_log_weights(rng, n):
            for ess_min in (0.5 * n, 0.1 * n, 0.9 * n):
                out = np.empty(n)
                beta = kernel_weights(logw, ess_min, out)
                beta_ref = assert_kernel_weights_agree(logw, ess_min, beta, out)
                assert (beta == 1.0) == (beta_ref == 1.0)
                tempered += beta < 1.0
    assert tempered > 100


def test_kernel_weights_match_the_bisection_on_the_clouds_a_search_resamples(monkeypatch):
    """Every resampling of beliefs fed a zig-zag through a Gaussian plume (strong and weak readings, the
    tight sigma_m of the field and Table 1's), with the reference run on the same log-weights."""
    from autonomy.belief import particle_filter as pf
    from tests.support.transects import zigzag
    seen = []

    def both(logw, ess_min, out):
        beta = kernel_weights(logw, ess_min, out)
        assert_kernel_weights_agree(logw, ess_min, beta, out)
        seen.append(beta)
        return beta

    monkeypatch.setattr(pf, "kernel_weights", both)
    noise = np.random.default_rng(42)
    for q, sigma in ((60.0, 10.0), (20.0, 10.0), (60.0, 0.5)):
        b = ParticleBelief(replace(SEARCH, sigma_m_gpm3=sigma), rng=np.random.default_rng(41), **GEO)
        truth = np.array([140.0, 2.0, q, 0.05, 0.02])
        for x, y in zigzag():
            z = max(float(concentration(x, y, truth, **FLOW, **GEO)[0]) + noise.normal(0.0, 0.2), 0.0)
            b.update(x, y, z)
    assert len(seen) > 20 and min(seen) < 1.0


# --------------------------------------------------------------------------- resample-move (Metropolis)

@pytest.mark.parametrize("likelihood", ["gaussian", "censored", "intermittent", "detection"])
def test_metropolis_moves_keep_every_log_likelihood_that_of_all_the_readings(likelihood):
    """After each resample-move every particle's log-likelihood is the sum of its gains over every reading so
    far at its own (moved) parameters; the kernel's copies keep their parent's, which is what it forgets."""
    truth = np.array([120.0, 1.0, 200.0, 0.05, 0.03])
    path = zigzag(60.0, 118.0)[::4]
    readings = plume_readings(path, truth, 0.1, seed=5)
    final = {}
    for move in ("metropolis", "kernel"):
        b = ParticleBelief(replace(SEARCH, n_particles=1000, resample_move=move), rng=np.random.default_rng(3),
                           likelihood=likelihood, **GEO)
        seen = []
        for (x, y), z in zip(path, readings, strict=True):
            b.update(x, y, z)
            seen.append((x, y, z))
        ref = sum(reference_gain(b, b.particles, x, y, z) for x, y, z in seen)
        final[move] = (b, np.abs(b.log_likelihoods - ref), np.abs(ref).max())
    b, err, scale = final["metropolis"]
    assert b.n_resamples > 3 and 0.05 < b.n_moves_accepted / b.n_moves_proposed < 0.99
    # the dense updates' float32 model errs by a few 1e-7 of C per reading (see the reference test above)
    assert err.max() <= FLOAT32_WEIGHTS_RTOL * max(1.0, scale)
    kernel, err_k, scale_k = final["kernel"]
    assert kernel.n_resamples > 3 and kernel.n_moves_proposed == 0
    assert err_k.max() > 100 * FLOAT32_WEIGHTS_RTOL * max(1.0, scale_k)


def test_metropolis_cloud_is_the_posterior_importance_sampling_gives():
    """A crossflow transect 40 m downflow of the source, then 200 more resample-move sweeps (a random walk
    mixes slowly along the posterior's x_s-Q-D ridge: after 40 the means still err by up to 0.4 sd): the
    cloud's mean and spread are those of the exact posterior (importance sampling from the uniform prior,
    2 million draws, the model the tested kernel evaluates). The kernel's cloud, which forgets, is 1.7 times
    too wide across the flow."""
    noise = 2.0
    search = replace(SEARCH, n_particles=2000, sigma_m_gpm3=noise)
    truth = np.array([140.0, 2.0, 60.0, 0.05, 0.02])
    path = np.column_stack([np.full(25, 100.0), np.linspace(-12.0, 12.0, 25)])
    readings = plume_readings(path, truth, noise, seed=5)
    oracle = ParticleBelief(search, rng=np.random.default_rng(0), **GEO)
    prior = np.random.default_rng(1).uniform(oracle._bounds[0], oracle._bounds[1], (2_000_000, 5))
    log_w = sum(-((z - oracle.predict(x, y, prior)) ** 2 - z * z) for (x, y), z in zip(path, readings, strict=True))
    w = np.exp((log_w - log_w.max()) / (2 * noise**2))
    w /= w.sum()
    assert 1 / (w**2).sum() > 1000  # the oracle's effective sample size
    mean = w @ prior
    sd = np.sqrt(w @ (prior - mean) ** 2)
    spreads = {}
    for move in ("metropolis", "kernel"):
        b = ParticleBelief(replace(search, resample_move=move), rng=np.random.default_rng(2), **GEO)
        for (x, y), z in zip(path, readings, strict=True):
            b.update(x, y, z)
        for _ in range(200):
            b.force_resample()
        spreads[move] = b.particles.std(axis=0) / sd
        if move == "metropolis":
            assert np.all(np.abs(b.particles.mean(axis=0) - mean) < 0.25 * sd)
    assert np.all((0.85 < spreads["metropolis"]) & (spreads["metropolis"] < 1.2))
    assert spreads["kernel"][1] > 1.5  # y_s

