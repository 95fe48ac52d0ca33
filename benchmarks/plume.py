"""Plume benchmark: prints its figures (targets from issues 3 and 16 in brackets).

1. Seconds to simulate 600 s of S3 at the episode step, and the real-time factor [>= 2000x, one core],
   both in wall time and in this thread's processor time (``time.thread_time``: the time it ran on a
   core, which does not count the waits of a loaded machine; the verdict is on it). Beside it, the
   same run's baseline, which moves with the machine as ours does: the pure-numpy reference step of
   the tests (``tests/support/plume_reference``, vectorised numpy and scipy) from the same state.
2. Microseconds per point query (concentration, current) at S3's steady-state filament count [<= 20 us].
3. Against the published pompy package (if installed) on Farrell's configuration, in this process:
   u = 1 m/s, K = 10 m^2/s, sigma_c = 2, 10 filaments/s, R0^2 = 0.001 m^2, gamma = 0.001 m^2/s,
   a 100 m x 50 m domain on a 21 x 11 flow grid, dt = 0.01 s (pompy's explicit solver) [>= 50x].
   Both start from the same developed plume (ours, copied into pompy) and run the same number of
   filaments. pompy scales its random walk by dt, ours by sqrt(dt): at dt = 0.01 s its sigma_c = 2
   is our 0.2, and its boundary gain (Farrell's update) G = 3 is our 0.3.

Run: python -m benchmarks.plume [--repeats N]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from scenarios.catalog import load_scenario
from tests.support import plume_reference as ref
from vehicle_model import flow as fl
from vehicle_model import plume as pl
from vehicle_model.environment import Domain, FlowParams, PlumeParams, Source

S3_TARGET_X = 2000.0


def best_of(fn, repeats: int, clock=time.perf_counter) -> tuple[float, float]:
    """(best, worst) seconds of ``repeats`` calls on ``clock``."""
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times), max(times)


def run_steps(state: pl.PlumeState, dt: float, n: int, seed: int) -> pl.PlumeState:
    rng = np.random.default_rng(seed)
    for _ in range(n):
        state = pl.step(state, dt, rng)
    return state


def reference_steps(state: pl.PlumeState, dt: float, n: int, seed: int) -> None:
    """``n`` steps of the numpy reference (filaments, then the flow), as the tests' oracle runs them."""
    rng = np.random.default_rng(seed)
    f = state.flow
    p = f.params
    phi, chol = fl.noise_transition(dt, p.noise_damping, p.noise_freq_radps, p.noise_gain)
    for _ in range(n):
        x, y, z, r2, _, _ = ref.step_filaments(state, dt, rng)
        mean_u, mean_v = fl.mean_velocity(p, f.time_s + dt, f.swing_phase_rad)
        u, v, noise = ref.step_flow(f.u_mps, f.v_mps, f.noise, phi, chol, mean_u, mean_v, dt, 0.5 * p.kx_m2ps,
                                    0.5 * p.ky_m2ps, f.grid_dx_m, f.grid_dy_m, rng)
        f = fl.FlowState(f.time_s + dt, u, v, noise, f.swing_phase_rad, f.domain, p)
        state = pl.PlumeState(state.time_s + dt, f, x, y, z, r2, state.released_g, state.removed_g,
                              state.filament_mass_g, state.source, state.params)


def bench_s3(repeats: int) -> pl.PlumeState:
    s = load_scenario("s3")
    rng = np.random.default_rng(1)
    state = pl.spin_up(pl.init_plume(s.domain, s.source, s.flow, s.plume, rng), rng)
    dt = s.plume.dt_s
    n = round(600.0 / dt)
    best, worst = best_of(lambda: run_steps(state, dt, n, 2), repeats)
    cpu, cpu_worst = best_of(lambda: run_steps(state, dt, n, 2), repeats, time.thread_time)
    n_ref = 200
    ref_cpu, _ = best_of(lambda: reference_steps(state, dt, n_ref, 2), repeats, time.thread_time)
    ours_per_step, ref_per_step = cpu / n, ref_cpu / n_ref
    factor = 600 / cpu
    print(f"S3, 600 s at dt = {dt} s ({n} steps, ~{state.n_filaments} filaments): wall {best:.3f} s best, "
          f"{worst:.3f} s worst of {repeats} (real-time factor {600 / best:.0f}x); processor time {cpu:.3f} s best, "
          f"{cpu_worst:.3f} s worst: real-time factor {factor:.0f}x on one core [>= {S3_TARGET_X:.0f}x: "
          f"{'met' if factor >= S3_TARGET_X else 'NOT met'}]")
    print(f"  same run, the numpy reference step: {ref_per_step * 1e3:.2f} ms per step (processor time), "
          f"ours {ours_per_step * 1e6:.1f} us: {ref_per_step / ours_per_step:.0f}x the reference")
    return state


def per_call_us(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def bench_queries(state: pl.PlumeState, repeats: int) -> None:
    pts = np.random.default_rng(3).uniform([40, -15], [140, 15], size=(1000, 2))
    xs, ys = pts[:, 0].tolist(), pts[:, 1].tolist()
    n = state.n_filaments

    def scalar_conc():
        for x, y in zip(xs, ys, strict=True):
            pl.concentration_at(state, x, y, 0.5)

    def scalar_current():
        for x, y in zip(xs, ys, strict=True):
            pl.current_at(state, x, y)

    conc = min(per_call_us(scalar_conc, 1) for _ in range(repeats)) / len(xs)
    batch = min(per_call_us(lambda: pl.concentration_at(state, pts[:, 0], pts[:, 1], 0.5), 1)
                for _ in range(repeats)) / len(xs)
    cur = min(per_call_us(scalar_current, 1) for _ in range(repeats)) / len(xs)
    print(f"point query at {n} filaments: concentration {conc:.2f} us (scalar call), {batch:.2f} us/point "
          f"(1000 points per call) [<= 20 us]; current {cur:.2f} us (scalar call)")


FARRELL_DOMAIN = Domain(0.0, 100.0, -25.0, 25.0, 10.0)
FARRELL_SOURCE = Source(5.0, 0.0, 0.0, 1.0)
POMPY_DT = 0.01


def farrell_ours(dt: float) -> tuple[FlowParams, PlumeParams]:
    flow = FlowParams(speed_mps=1.0, direction_rad=0.0, kx_m2ps=10.0, ky_m2ps=10.0,
                      noise_gain=3.0 * math.sqrt(POMPY_DT), noise_damping=0.071, noise_freq_radps=0.71)
    plume = PlumeParams(filament_rate_hz=10.0, centre_spread_m_per_sqrt_s=2.0 * math.sqrt(POMPY_DT),
                        initial_radius_sq_m2=0.001, growth_m2ps=0.001, dt_s=dt)
    return flow, plume


def developed_farrell(dt: float) -> pl.PlumeState:
    flow, plume = farrell_ours(dt)
    rng = np.random.default_rng(5)
    state = pl.init_plume(FARRELL_DOMAIN, FARRELL_SOURCE, flow, plume, rng)
    return pl.advance(state, 150.0, rng)


def patch_pompy(models) -> None:
    """pompy 0.1.1 calls float() on a (1, 1) spline result, which numpy >= 2 refuses: take .item()."""

    def velocity_at_pos(self, x, y):
        if not self._interp_set:
            self._set_interpolators()
        return np.array([self._interp_u(x, y).item(), self._interp_v(x, y).item()])

    models.WindModel.velocity_at_pos = velocity_at_pos


def bench_pompy(repeats: int) -> None:
    try:
        from pompy import models, processors
    except ImportError:
        print("pompy is not installed (pip install pompy): comparison skipped")
        return
    patch_pompy(models)
    ours = developed_farrell(POMPY_DT)
    region = models.Rectangle(FARRELL_DOMAIN.x_min_m, FARRELL_DOMAIN.x_max_m,
                              FARRELL_DOMAIN.y_min_m, FARRELL_DOMAIN.y_max_m)
    rng = np.random.default_rng(6)
    wind = models.WindModel(region, 21, 11, u_av=1.0, v_av=0.0, k_x=10.0, k_y=10.0, noise_gain=3.0,
                            noise_damp=0.071, noise_bandwidth=0.71, use_original_noise_updates=True, rng=rng)
    plume = models.PlumeModel(region, (FARRELL_SOURCE.x_m, FARRELL_SOURCE.y_m, 0.0), wind, model_z_disp=False,
                              centre_rel_diff_scale=2.0, puff_init_rad=math.sqrt(0.001), puff_spread_rate=0.001,
                              puff_release_rate=10, init_num_puffs=0, max_num_puffs=100000, rng=rng)

    def reset_pompy():
        wind._u_int[:] = ours.flow.u_mps
        wind._v_int[:] = ours.flow.v_mps
        wind._interp_set = False
        plume.puffs = [models.Puff(x, y, 0.0, r2) for x, y, r2 in
                       zip(ours.x_m.tolist(), ours.y_m.tolist(), ours.r2_m2.tolist(), strict=True)]

    n_pompy, n_ours = 30, 3000

    def pompy_steps():
        reset_pompy()
        for _ in range(n_pompy):
            wind.update(POMPY_DT)
            plume.update(POMPY_DT)

    pompy_best, pompy_worst = best_of(pompy_steps, repeats)
    ours_best, ours_worst = best_of(lambda: run_steps(ours, POMPY_DT, n_ours, 7), repeats)
    pompy_per_s = pompy_best / (n_pompy * POMPY_DT)
    ours_per_s = ours_best / (n_ours * POMPY_DT)
    print(f"Farrell configuration, {ours.n_filaments} filaments, dt = {POMPY_DT} s: pompy {pompy_per_s:.2f} s "
          f"per simulated s (real-time factor {1 / pompy_per_s:.2f}x; spread {pompy_worst / pompy_best - 1:.0%}), "
          f"ours {ours_per_s * 1e3:.2f} ms (real-time factor {1 / ours_per_s:.0f}x; spread "
          f"{ours_worst / ours_best - 1:.0%}): ours is {pompy_per_s / ours_per_s:.0f}x faster [>= 50x]")

    at_episode_dt = developed_farrell(0.1)
    n_ep = 3000
    ep_best, _ = best_of(lambda: run_steps(at_episode_dt, 0.1, n_ep, 8), repeats)
    ep_per_s = ep_best / (n_ep * 0.1)
    print(f"  ours at the episode dt = 0.1 s: {ep_per_s * 1e3:.3f} ms per simulated s (real-time factor "
          f"{1 / ep_per_s:.0f}x), {pompy_per_s / ep_per_s:.0f}x pompy's cost at its dt")

    puffs = np.array([[x, y, 0.0, r2] for x, y, r2 in zip(ours.x_m, ours.y_m, ours.r2_m2, strict=True)])
    calc = processors.ConcentrationValueCalculator(1.0)
    pts = np.random.default_rng(9).uniform([5, -5], [100, 5], size=(300, 2)).tolist()
    pompy_q = min(per_call_us(lambda: [calc.calc_conc_point(puffs, x, y, 0.0) for x, y in pts], 1)
                  for _ in range(repeats)) / len(pts)
    ours_q = min(per_call_us(lambda: [pl.concentration_at(ours, x, y, 0.0) for x, y in pts], 1)
                 for _ in range(repeats)) / len(pts)
    print(f"  point query at {ours.n_filaments} filaments: pompy {pompy_q:.1f} us, ours {ours_q:.2f} us "
          f"({pompy_q / ours_q:.0f}x)")
    fl.noise_transition.cache_clear()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    warm = developed_farrell(0.1)  # compile (or load) the numba kernels outside the timings
    pl.concentration_at(warm, 50.0, 0.0, 0.0)
    pl.current_at(warm, 50.0, 0.0)
    state = bench_s3(args.repeats)
    bench_queries(state, args.repeats)
    bench_pompy(args.repeats)


if __name__ == "__main__":
    main()
