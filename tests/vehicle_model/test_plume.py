"""The filament plume: kernels against the numpy reference, analytic checks, conservation, determinism."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from scenarios.catalog import load_scenario
from tests.support import plume_reference as ref
from vehicle_model import flow as fl
from vehicle_model import plume as pl
from vehicle_model.environment import Domain, FlowParams, PlumeParams, Source

DOMAIN = Domain(0.0, 200.0, -40.0, 40.0, 3.0)
SOURCE = Source(140.0, 0.0, 0.5, 20.0)
FLOW = FlowParams(speed_mps=1.0, direction_rad=math.pi, kx_m2ps=3.0, ky_m2ps=3.0, noise_gain=1.0,
                  noise_damping=0.071, noise_freq_radps=0.71, bank_slowdown_fraction=0.3)
PLUME = PlumeParams(filament_rate_hz=10.0, centre_spread_m_per_sqrt_s=1.0, initial_radius_sq_m2=0.001,
                    growth_m2ps=0.01, vertical_spread_m_per_sqrt_s=0.05, sinking_speed_mps=0.01)


def developed(seed=1, seconds=150.0, plume=PLUME, flow=FLOW, domain=DOMAIN, source=SOURCE) -> pl.PlumeState:
    rng = np.random.default_rng(seed)
    return pl.advance(pl.init_plume(domain, source, flow, plume, rng), seconds, rng)


def scenario_plume(name: str, seed: int, dt_s: float | None = None) -> tuple[pl.PlumeState, np.random.Generator]:
    s = load_scenario(name)
    plume = s.plume if dt_s is None else dataclasses.replace(s.plume, dt_s=dt_s)
    rng = np.random.default_rng(seed)
    return pl.spin_up(pl.init_plume(s.domain, s.source, s.flow, plume, rng), rng), rng


@pytest.mark.parametrize("vertical", [0.05, 0.0])
def test_step_kernel_matches_numpy_reference(vertical):
    state = developed(plume=dataclasses.replace(PLUME, vertical_spread_m_per_sqrt_s=vertical))
    assert state.n_filaments > 1000
    rng_kernel, rng_ref = np.random.default_rng(8), np.random.default_rng(8)
    f = state.flow.params
    phi, chol = fl.noise_transition(0.1, f.noise_damping, f.noise_freq_radps, f.noise_gain)
    for _ in range(5):
        x, y, z, r2, n_new, n_out = ref.step_filaments(state, 0.1, rng_ref)
        mean_u, mean_v = fl.mean_velocity(f, state.time_s + 0.1, 0.0)
        u, v, noise = ref.step_flow(state.flow.u_mps, state.flow.v_mps, state.flow.noise, phi, chol, mean_u,
                                    mean_v, 0.1, 0.5 * f.kx_m2ps, 0.5 * f.ky_m2ps, state.flow.grid_dx_m,
                                    state.flow.grid_dy_m, rng_ref)
        released, removed = state.released_g, state.removed_g
        state = pl.step(state, 0.1, rng_kernel)
        for got, want in ((state.x_m, x), (state.y_m, y), (state.depth_m, z), (state.r2_m2, r2),
                          (state.flow.u_mps, u), (state.flow.v_mps, v), (state.flow.noise, noise)):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        assert state.released_g - released == pytest.approx(n_new * state.filament_mass_g)
        assert state.removed_g - removed == pytest.approx(n_out * state.filament_mass_g)
    assert rng_kernel.random() == rng_ref.random()


def test_vertical_profile_is_normalised_reflecting_and_continuous():
    depth = 3.0
    for zp in (0.0, 0.5, 1.7, 3.0):
        for r2 in (1e-3, 0.09, 2.2499, 2.2501, 5.0, 40.0):  # both sides of the image/cosine switch at R = depth/2
            area, _ = quad(lambda z, zp=zp, r2=r2: pl.vertical_factor(z, zp, r2, depth), 0.0, depth,
                           points=[zp], limit=200)
            assert area == pytest.approx(1.0, abs=1e-6)
            zs = np.linspace(0.0, depth, 31)
            got = np.array([pl.vertical_factor(z, zp, r2, depth) for z in zs])
            peak = 1.0 / math.sqrt(2 * math.pi * r2)  # terms below ~1e-8 of a peak are cut off
            np.testing.assert_allclose(got, ref.vertical_profile(zs, zp, r2, depth), rtol=1e-7, atol=3e-8 * peak)
            for wall in (0.0, depth):  # mirror-symmetric about surface and bed: no flux through them
                for h in (1e-3, 0.1):
                    assert pl.vertical_factor(wall - h, zp, r2, depth) == pytest.approx(
                        pl.vertical_factor(wall + h, zp, r2, depth), rel=1e-9, abs=3e-8 * peak)
    just_below = pl.vertical_factor(0.4, 1.0, 2.25 * (1 - 1e-12), depth)
    just_above = pl.vertical_factor(0.4, 1.0, 2.25 * (1 + 1e-12), depth)
    assert just_below == pytest.approx(just_above, rel=1e-7)


def test_concentration_matches_bruteforce_reference():
    state = developed(seconds=60.0)
    rng = np.random.default_rng(3)
    near = rng.choice(state.n_filaments, 200)  # half the points next to filaments, half anywhere
    qx = np.concatenate([state.x_m[near] + rng.normal(0, 0.3, 200), rng.uniform(60, 150, 200)])
    qy = np.concatenate([state.y_m[near] + rng.normal(0, 0.3, 200), rng.uniform(-15, 15, 200)])
    qz = np.concatenate([state.depth_m[near] + rng.normal(0, 0.1, 200), rng.uniform(0, 3, 200)]).clip(0, 3)
    got = pl.concentration_at(state, qx, qy, qz)
    want = ref.concentration(state, qx, qy, qz)
    assert want.max() > 10.0
    # the kernel drops terms below exp(-LN_CUT) ~ 1e-8 of a filament's peak: at a point in the tail of a
    # compact filament that is a few 1e-7 of the point's value
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-9 * want.max())
    scalar = pl.concentration_at(state, float(qx[0]), float(qy[0]), float(qz[0]))
    assert isinstance(scalar, float) and scalar == pytest.approx(got[0], rel=1e-14)
    line = pl.concentration_at(state, np.linspace(100, 139, 40)[:, None], np.zeros(3), 0.5)
    assert line.shape == (40, 3)


def test_grid_concentration_equals_point_concentration():
    state = developed(seconds=100.0)
    xs = np.linspace(40.0, 150.0, 111)
    ys = np.linspace(-20.0, 20.0, 81)
    grid = pl.concentration_grid(state, xs, ys, 0.5)
    gx, gy = np.meshgrid(xs, ys)
    points = pl.concentration_at(state, gx, gy, 0.5)
    assert grid.shape == (81, 111) and points.max() > 1.0
    np.testing.assert_allclose(grid, points, rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="evenly spaced"):
        pl.concentration_grid(state, np.array([0.0, 1.0, 3.0]), ys, 0.5)


def test_concentration_integrates_to_the_mass_in_the_water():
    """A handful of filaments well inside: the volume integral of c is n * m (surface and bed reflect)."""
    state = developed(seconds=0.0)
    rng = np.random.default_rng(2)
    n = 6
    state = dataclasses.replace(
        state, x_m=rng.uniform(90, 110, n), y_m=rng.uniform(-5, 5, n), depth_m=np.array([0, 0.2, 1.5, 2.9, 3, 1]),
        r2_m2=np.array([0.05, 0.3, 1.0, 2.0, 4.0, 9.0]))
    xs = np.arange(70.0, 130.0 + 1e-9, 0.1)
    ys = np.arange(-25.0, 25.0 + 1e-9, 0.1)
    zs = np.linspace(0.0, 3.0, 61)
    layers = [pl.concentration_grid(state, xs, ys, z).sum() * 0.1 * 0.1 for z in zs]
    total = np.trapezoid(layers, zs)
    assert total == pytest.approx(n * state.filament_mass_g, rel=2e-3)


def test_mass_balance_and_release_rate():
    s = load_scenario("s3")
    state, rng = scenario_plume("s3", seed=4)
    state = pl.advance(state, 600.0, rng)
    t = state.time_s
    assert t == pytest.approx(s.plume.warmup_s + 600.0, abs=1e-6)
    assert state.released_g == pytest.approx(state.removed_g + state.mass_in_water_g, rel=1e-12)
    assert state.removed_g > 0.5 * state.released_g  # the plume reached the domain's edges
    expected = s.source.release_rate_gps * t
    sigma = state.filament_mass_g * math.sqrt(s.plume.filament_rate_hz * t)  # Poisson count
    assert abs(state.released_g - expected) < 4 * sigma
    d = state.domain
    assert ((state.x_m >= d.x_min_m) & (state.x_m <= d.x_max_m)).all()
    assert ((state.y_m >= d.y_min_m) & (state.y_m <= d.y_max_m)).all()
    assert ((state.depth_m >= 0) & (state.depth_m <= d.depth_m)).all()


def test_random_walk_statistics_in_a_uniform_flow():
    """No flow noise: a filament of age a is displaced by u a downstream and spread by sigma_c^2 a
    crosswind; its age is read back from its radius (R^2 = R0^2 + gamma a)."""
    wide = Domain(0.0, 300.0, -150.0, 150.0, 3.0)
    flow = dataclasses.replace(FLOW, noise_gain=0.0, bank_slowdown_fraction=0.0, speed_mps=1.2)
    plume = dataclasses.replace(PLUME, filament_rate_hz=40.0, centre_spread_m_per_sqrt_s=1.5,
                                vertical_spread_m_per_sqrt_s=0.0, sinking_speed_mps=0.0)
    source = Source(280.0, 0.0, 0.5, 1.0)
    states = [developed(seed, seconds=120.0, flow=flow, plume=plume, domain=wide, source=source) for seed in (1, 2, 3)]
    x, y = (np.concatenate([getattr(s, name) for s in states]) for name in ("x_m", "y_m"))
    age = (np.concatenate([s.r2_m2 for s in states]) - plume.initial_radius_sq_m2) / plume.growth_m2ps
    for lo, hi in ((10, 20), (40, 60), (90, 110)):
        sel = (age > lo) & (age < hi)
        a = age[sel]
        assert sel.sum() > 1000  # the variance's standard error: 1.5^2 sqrt(2 / n) < 4.5 %
        along = (source.x_m - x[sel]) - 1.2 * a
        cross = y[sel] - source.y_m
        assert abs(along.mean()) < 4 * 1.5 * math.sqrt(a.mean() / sel.sum())
        assert np.var(cross / np.sqrt(a)) == pytest.approx(1.5**2, rel=0.15)
        assert np.var(along / np.sqrt(a)) == pytest.approx(1.5**2, rel=0.15)
    for s in states:
        np.testing.assert_array_equal(s.depth_m, 0.5)


def test_a_step_of_the_walk_has_the_gaussian_mean_and_variance_and_is_bounded():
    """The simplified weak Euler scheme: each increment is uniform on +-sqrt(3) sigma_c sqrt(dt)."""
    wide = Domain(0.0, 400.0, -200.0, 200.0, 3.0)
    flow = dataclasses.replace(FLOW, noise_gain=0.0, bank_slowdown_fraction=0.0, speed_mps=1.0)
    plume = dataclasses.replace(PLUME, filament_rate_hz=40.0, centre_spread_m_per_sqrt_s=2.0,
                                vertical_spread_m_per_sqrt_s=0.3, sinking_speed_mps=0.0)
    domain = dataclasses.replace(wide, depth_m=1000.0)  # no reflection within a step
    source = Source(380.0, 0.0, 500.0, 1.0)
    rng = np.random.default_rng(5)
    before = pl.advance(pl.init_plume(domain, source, flow, plume, rng), 100.0, rng)
    after = pl.step(before, 0.1, rng)
    n = before.n_filaments  # the live filaments keep their order, the new ones are appended
    assert after.n_filaments >= n > 3000
    for got, sigma in ((after.y_m[:n] - before.y_m, 2.0), (after.depth_m[:n] - before.depth_m, 0.3)):
        bound = math.sqrt(3.0) * sigma * math.sqrt(0.1)
        assert np.abs(got).max() <= bound
        assert np.abs(got).max() > 0.98 * bound
        assert abs(got.mean()) < 4 * sigma * math.sqrt(0.1 / n)
        assert np.var(got) == pytest.approx(sigma**2 * 0.1, rel=0.06)


def test_same_seed_same_plume_bit_for_bit():
    a, ra = scenario_plume("s2", seed=7)
    b, rb = scenario_plume("s2", seed=7)
    a, b = pl.advance(a, 30.0, ra), pl.advance(b, 30.0, rb)
    for name in ("x_m", "y_m", "depth_m", "r2_m2"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert np.array_equal(a.flow.u_mps, b.flow.u_mps) and np.array_equal(a.flow.noise, b.flow.noise)
    assert a.released_g == b.released_g and a.time_s == b.time_s
    c, _ = scenario_plume("s2", seed=8)
    assert c.n_filaments != a.n_filaments or not np.array_equal(c.x_m, a.x_m)


def crosswind_spread(name: str, dt_s: float, seeds: range) -> np.ndarray:
    """Time-averaged crosswind sd of the filaments in slabs 20 m and 50 m downstream."""
    s = load_scenario(name)
    out = []
    for seed in seeds:
        state, rng = scenario_plume(name, seed, dt_s)
        sds = []
        for _ in range(60):
            state = pl.advance(state, 5.0, rng)
            row = []
            for dist in (20.0, 50.0):
                sel = np.abs(state.x_m - (s.source.x_m - dist)) < 2.5
                row.append(np.std(state.y_m[sel]))
            sds.append(row)
        out.append(np.mean(sds, axis=0))
    return np.mean(out, axis=0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["s1", "s3"])
def test_halving_dt_keeps_the_crosswind_spread(name):
    coarse = crosswind_spread(name, 0.1, range(3))
    fine = crosswind_spread(name, 0.05, range(3, 6))
    np.testing.assert_allclose(fine, coarse, rtol=0.10)


def test_steps_are_pure_and_state_is_read_only():
    state = developed(seconds=20.0)
    before = state.x_m.copy()
    nxt = pl.step(state, 0.1, np.random.default_rng(0))
    np.testing.assert_array_equal(state.x_m, before)
    assert nxt.time_s == pytest.approx(state.time_s + 0.1)
    for a in (nxt.x_m, nxt.y_m, nxt.depth_m, nxt.r2_m2):
        assert not a.flags.writeable
    with pytest.raises(ValueError):
        nxt.x_m[0] = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        nxt.time_s = 0.0
    # the step assembles its states without the dataclass __init__: each must equal its constructor's
    for stepped in (nxt, nxt.flow):
        built = type(stepped)(**{f.name: getattr(stepped, f.name) for f in dataclasses.fields(stepped)})
        assert set(vars(stepped)) == set(vars(built))
        for f in dataclasses.fields(stepped):
            a, b = getattr(stepped, f.name), getattr(built, f.name)
            assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b


def test_advance_and_spin_up_land_on_time():
    rng = np.random.default_rng(0)
    state = pl.init_plume(DOMAIN, SOURCE, FLOW, dataclasses.replace(PLUME, warmup_s=12.34), rng)
    assert state.n_filaments == 0 and state.time_s == 0.0
    state = pl.spin_up(state, rng)
    assert state.time_s == pytest.approx(12.34, abs=1e-9) and state.flow.time_s == pytest.approx(12.34, abs=1e-9)
    assert pl.advance(state, 0.0, rng) is state


def test_current_is_the_flow_current():
    state = developed(seconds=10.0)
    assert pl.current_at(state, 120.0, 30.0) == fl.current_at(state.flow, 120.0, 30.0)


def test_clear_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="outside the domain"):
        pl.init_plume(DOMAIN, dataclasses.replace(SOURCE, x_m=300.0), FLOW, PLUME, rng)
    with pytest.raises(ValueError, match="exceeds domain.depth_m"):
        pl.init_plume(DOMAIN, dataclasses.replace(SOURCE, depth_m=5.0), FLOW, PLUME, rng)
    small = dataclasses.replace(PLUME, max_filaments=50)
    state = pl.init_plume(DOMAIN, SOURCE, FLOW, small, rng)
    with pytest.raises(RuntimeError, match="plume.max_filaments = 50"):
        pl.advance(state, 30.0, rng)
    with pytest.raises(ValueError, match="dt_s"):
        pl.step(state, -0.1, rng)
