"""Belief benchmark: microseconds per particle-filter update and per decision, N = 5000, one core.

An update is what the 2 Hz loop pays per reading: likelihood + normalisation + conditional
resampling. A decision adds the metrics the strategy reads (``summary``). Streams, all in the s3
geometry (water 3 m deep, sensor and assumed source at 0.5 m, flow 1 m/s towards west, Table 1 prior):

- ``zigzag Q=100``: a zig-zag upflow from 80 m downstream of a Q = 100 g/s Gaussian plume to 20 m past
  its source (800 readings); the belief converges, so late on nearly every particle sees every reading;
- ``zigzag Q=20``: the same path, Q = 20 g/s near the scenarios' 17-18 g/s (weak readings: the cloud stays broad);
- ``worst case``: a converged cloud 5-15 m upstream of the agent, detections every step: every
  particle is evaluated at every reading.

Each stream is run ``--repeats`` times from the same seed; the best mean and the spread of the means
are printed. The means are processor time of this thread over the whole pass (time the scheduler gave
to other processes on a shared core is not counted, as it is in the wall-clock median and p90 of single
updates). Every figure is printed beside the numpy reference model measured in the same run, as a ratio,
and the verdicts on issue #16's targets (``TARGET_UPDATE_US`` per update on the worst stream,
``TARGET_SUMMARY_US`` per summary) are given twice: as measured, and scaled by the reference (the targets
hold at the reference's ``REFERENCE_QUIET_US`` on a quiet core), which is the fair verdict on a loaded
machine. Run: ``taskset -c 1 python -m benchmarks.belief`` (the script pins itself to the first core it
may use).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import replace

import numpy as np

from autonomy.belief import ParticleBelief, concentration, concentration_reference, summary
from autonomy.belief.particle_filter import kernel_weights
from autonomy.config import SearchParams
from tests.support.kernel_reference import kernel_weights_bisection
from tests.support.transects import zigzag  # the tests' transect, one definition

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
GEO = dict(water_depth_m=3.0, sensor_depth_m=0.5, source_depth_m=0.5)
FLOW = dict(flow_speed_mps=1.0, flow_direction_rad=math.pi)
PAPER_S_PER_MISSION, PAPER_DECISIONS = 3.42, 16  # Orange Pi 3, field trials (paper, section 5.2)
TARGET_UPDATE_US = 20.0  # issue #16: microseconds per update (worst stream), N = 5000, one core
TARGET_SUMMARY_US = 20.0  # issue #16: microseconds per summary (the metrics of one decision)
REFERENCE_QUIET_US = 11_500.0  # the numpy reference per reading on a quiet core when the targets were set


def readings(path: np.ndarray, q_gps: float) -> np.ndarray:
    truth = np.array([140.0, 2.0, q_gps, 0.05, 0.02])
    c = np.array([concentration(x, y, truth, **FLOW, **GEO)[0] for x, y in path])
    return np.maximum(c + np.random.default_rng(1).normal(0.0, 0.1, c.size), 0.0)


def numpy_moments(b: ParticleBelief) -> tuple[np.ndarray, np.ndarray, int]:
    """The weighted mean, the x_s-y_s covariance and the MAP index by numpy reductions (how the metrics
    took them before ``metrics.cloud_moments``): the summary's same-run baseline."""
    w, p = b.weights, b.particles
    mean = w @ p
    d = p[:, :2] - mean[:2]
    return mean, (d * w[:, None]).T @ d, int(np.argmax(b.log_likelihoods))


def converged(n: int) -> ParticleBelief:
    rng = np.random.default_rng(3)
    theta = np.column_stack([rng.normal(141.0, 1.5, n), rng.normal(2.0, 1.0, n), rng.uniform(50.0, 150.0, n),
                             rng.uniform(0.03, 0.07, n), rng.uniform(0.01, 0.03, n)])
    b = ParticleBelief(replace(SEARCH, n_particles=n), rng=np.random.default_rng(4), **GEO)
    b.set_particles(np.clip(theta, [50, -15, 0.01, 0.001, 0.001], [200, 15, 1000, 0.2, 0.2]))
    return b


def run(make: callable, path: np.ndarray, z: np.ndarray
        ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, ParticleBelief]:
    """One pass over the stream: the mean processor time per update (us), the wall-clock time of every
    update (us), the particles updated per reading and which updates resampled."""
    b = make()
    times = np.empty(len(z))
    seen = np.empty(len(z))
    resampled = np.zeros(len(z), dtype=bool)
    clock = time.perf_counter
    cpu = time.thread_time()
    for i, ((x, y), zi) in enumerate(zip(path, z, strict=True)):
        before = b.n_resamples
        t = clock()
        b.update(x, y, zi)
        times[i] = clock() - t
        seen[i] = b.n_seen_last
        resampled[i] = b.n_resamples > before
    return (time.thread_time() - cpu) / len(z) * 1e6, times * 1e6, seen, resampled, b


def report(name: str, make: callable, path: np.ndarray, z: np.ndarray, repeats: int, ref_us: float) -> float:
    """Print the best of ``repeats`` passes (by mean) and the spread of the means; return the best mean."""
    passes = [run(make, path, z) for _ in range(repeats)]
    means = [p[0] for p in passes]
    mean, t, seen, resampled, b = passes[int(np.argmin(means))]
    print(f"{name:<13}{len(z):>4} updates: mean {mean:5.1f} us = 1/{ref_us / mean:,.0f} of the reference "
          f"(means {min(means):.1f}-{max(means):.1f}), wall median {np.median(t):5.1f}, "
          f"p90 {np.percentile(t, 90):5.1f}; "
          f"{b.n_resamples:>2} resamples; {seen.mean():4.0f} particles updated per reading")
    if resampled.any():  # what the resamplings cost where they happen (colder than any microbenchmark of them)
        print(f"{'':13}the {resampled.sum()} updates that resampled: wall mean {t[resampled].mean():5.0f} us each, "
              f"{t[resampled].sum() / len(z):4.1f} us per update of the stream; the others' wall mean "
              f"{t[~resampled].mean():5.1f}")
    return mean


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--particles", type=int, default=SEARCH.n_particles)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    n = args.particles
    params = replace(SEARCH, n_particles=n)
    path = zigzag()
    z100, z20 = readings(path, 100.0), readings(path, 20.0)
    run(lambda: ParticleBelief(params, rng=np.random.default_rng(0), **GEO), path, z100)  # load the kernels
    ref_b = ParticleBelief(params, rng=np.random.default_rng(0), **GEO)
    ref_us = min(thread_us(lambda: concentration_reference(100.0, 0.0, ref_b.particles, **FLOW, **GEO), 3)
                 for _ in range(5))
    print(f"belief benchmark: N = {n}, one core, best of {args.repeats}; the numpy reference model takes "
          f"{ref_us:,.0f} us per reading in this run ({ref_us / REFERENCE_QUIET_US:.2f}x its quiet-core "
          f"{REFERENCE_QUIET_US:,.0f} us)")
    mean_100 = report("zigzag Q=100", lambda: ParticleBelief(params, rng=np.random.default_rng(0), **GEO),
                      path, z100, args.repeats, ref_us)
    mean_20 = report("zigzag Q=20", lambda: ParticleBelief(params, rng=np.random.default_rng(0), **GEO), path, z20,
                     args.repeats, ref_us)
    near = np.column_stack([np.linspace(126.0, 135.0, 400), 2.0 + np.sin(np.arange(400) / 7.0)])
    z_near = np.array([float(converged(1).predict(x, y, np.array([141.0, 2.0, 100.0, 0.05, 0.02]))[0])
                       for x, y in near])
    mean_worst = report("worst case", lambda: converged(n), near, z_near, args.repeats, ref_us)
    slowest = max(mean_100, mean_20, mean_worst)

    _, _, _, _, b = run(lambda: ParticleBelief(params, rng=np.random.default_rng(0), **GEO), path, z100)
    x, y = path[-1]
    summary(b, x, y)
    best = min(thread_us(lambda: summary(b, x, y), 50) for _ in range(args.repeats))
    np_us = min(thread_us(lambda: numpy_moments(b), 50) for _ in range(args.repeats))
    print(f"summary (metrics) {best:6.1f} us = 1/{ref_us / best:,.0f} of the reference, {best / np_us:.2f}x its "
          f"moments alone in numpy ({np_us:.1f} us);  one decision = worst update + summary: {slowest + best:6.1f} us")
    kernel_us, bisection_us = resampling_exponent(n, args.repeats)
    print(f"resampling's tempering exponent (kernel_weights, log-weights of sd 3): {kernel_us:6.1f} us, the plain "
          f"40-step bisection by libm's exp that it agrees with to 1e-11 {bisection_us:6.1f} us "
          f"({bisection_us / kernel_us:.1f}x)")
    # a field mission: the paper's 156 s at 2 Hz, 16 decisions
    n_updates = int(156.07 * 2)
    mission_s = (n_updates * mean_100 + PAPER_DECISIONS * best) * 1e-6
    print(f"a 156 s mission (312 updates, 16 decisions): {mission_s * 1e3:.1f} ms of belief computation, "
          f"{mission_s / PAPER_DECISIONS * 1e3:.2f} ms per decision; the paper's boat: {PAPER_S_PER_MISSION} s, "
          f"{PAPER_S_PER_MISSION / PAPER_DECISIONS * 1e3:.0f} ms per decision (Orange Pi 3, whole strategy)")
    scale = ref_us / REFERENCE_QUIET_US
    for label, factor in (("as measured", 1.0), (f"scaled by the reference ({scale:.2f}x)", scale)):
        update_ok = slowest <= TARGET_UPDATE_US * factor
        summary_ok = best <= TARGET_SUMMARY_US * factor
        print(f"targets {TARGET_UPDATE_US:.0f} us per update, {TARGET_SUMMARY_US:.0f} us per summary, {label}: "
              f"update {'met' if update_ok else 'not met'} (worst stream {slowest:.1f} us vs "
              f"{TARGET_UPDATE_US * factor:.1f}), summary {'met' if summary_ok else 'not met'} ({best:.1f} us vs "
              f"{TARGET_SUMMARY_US * factor:.1f})")


def resampling_exponent(n: int, repeats: int) -> tuple[float, float]:
    """Processor time (us) of ``kernel_weights`` (Newton's method over vectorised sums) and of the tests' plain
    bisection, which evaluates every one of its 40 steps by libm's ``exp``, on the same log-weights (a cloud a
    reading left with an ESS of a few dozen)."""
    logw = np.random.default_rng(5).normal(0.0, 3.0, n)
    out = np.empty(n)
    ess_min = 0.5 * n
    kernel_weights(logw, ess_min, out)
    kernel_weights_bisection(logw, ess_min, out)
    fast = min(thread_us(lambda: kernel_weights(logw, ess_min, out), 20) for _ in range(repeats))
    plain = min(thread_us(lambda: kernel_weights_bisection(logw, ess_min, out), 20) for _ in range(repeats))
    return fast, plain


def thread_us(f: callable, k: int) -> float:
    """Processor time of this thread per call of ``f`` (us), over ``k`` calls."""
    t = time.thread_time()
    for _ in range(k):
        f()
    return (time.thread_time() - t) / k * 1e6


if __name__ == "__main__":
    main()
