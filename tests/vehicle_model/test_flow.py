"""The Farrell flow field and the river current: kernels against the numpy reference, analytic checks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.support import plume_reference as ref
from vehicle_model import flow as fl
from vehicle_model.environment import Domain, FlowParams

DOMAIN = Domain(0.0, 200.0, -40.0, 40.0, 3.0)


def params(**kw) -> FlowParams:
    base = dict(speed_mps=1.0, direction_rad=math.pi, kx_m2ps=10.0, ky_m2ps=10.0, noise_gain=1.0,
                noise_damping=0.2, noise_freq_radps=0.1)
    return FlowParams(**{**base, **kw})


@pytest.mark.parametrize("dt", [0.01, 0.1, 1.0, 10.0])
def test_exact_noise_update_keeps_the_stationary_law(dt):
    """The stationary covariance diag(G^2 w/(4 z), G^2 w^3/(4 z)) is a fixed point of the update."""
    g, z, w = 1.3, 0.071, 0.71
    phi, chol = fl.noise_transition(dt, z, w, g)
    var0 = g**2 * w / (4 * z)
    p_inf = np.diag([var0, var0 * w**2])
    np.testing.assert_allclose(phi @ p_inf @ phi.T + chol @ chol.T, p_inf, rtol=1e-9, atol=1e-12)
    a = np.array([[0.0, 1.0], [-(w**2), -2 * z * w]])
    # Phi is the flow of the deterministic oscillator: compare with a fine RK4 integration
    x = np.eye(2)
    n = 2000
    h = dt / n
    for _ in range(n):
        k1 = a @ x
        k2 = a @ (x + h / 2 * k1)
        k3 = a @ (x + h / 2 * k2)
        k4 = a @ (x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(phi, x, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("dt", [0.1, 0.5])
def test_boundary_noise_has_the_stationary_std_at_any_step(dt):
    p = params(noise_gain=0.8, noise_damping=0.5, noise_freq_radps=1.0, grid_nx=3, grid_ny=3)
    rng = np.random.default_rng(11)
    state = fl.init_flow(DOMAIN, p, rng)
    values = []
    for _ in range(int(4000 / dt)):
        state = fl.step_flow(state, dt, rng)
        values.append(state.noise[:, 0])
    std = np.std(values)
    assert std == pytest.approx(fl.noise_std_mps(p), rel=0.05)
    assert fl.noise_std_mps(p) == pytest.approx(0.8 * math.sqrt(1.0 / 2.0))


@pytest.mark.parametrize(
    "kw, dt",
    [({}, 0.1),  # centred differences everywhere (cell Peclet <= 2)
     ({"kx_m2ps": 0.5, "ky_m2ps": 0.2, "noise_gain": 3.0}, 0.1),  # upwind where the Peclet number is large
     ({"kx_m2ps": 40.0, "ky_m2ps": 40.0}, 3.0)],  # several sub-steps
)
def test_flow_kernel_matches_numpy_reference(kw, dt):
    p = params(**kw)
    state = fl.init_flow(DOMAIN, p, np.random.default_rng(3))
    perturb = np.random.default_rng(4)
    u = state.u_mps + 0.3 * perturb.standard_normal(state.u_mps.shape)
    v = state.v_mps + 0.3 * perturb.standard_normal(state.v_mps.shape)
    state = dataclasses.replace(state, u_mps=u, v_mps=v)
    rng_kernel, rng_ref = np.random.default_rng(5), np.random.default_rng(5)
    ru, rv, rnoise = state.u_mps, state.v_mps, state.noise
    phi, chol = fl.noise_transition(dt, p.noise_damping, p.noise_freq_radps, p.noise_gain)
    for k in range(20):
        mean_u, mean_v = fl.mean_velocity(p, (k + 1) * dt, state.swing_phase_rad)
        ru, rv, rnoise = ref.step_flow(ru, rv, rnoise, phi, chol, mean_u, mean_v, dt, 0.5 * p.kx_m2ps,
                                       0.5 * p.ky_m2ps, state.grid_dx_m, state.grid_dy_m, rng_ref)
        state = fl.step_flow(state, dt, rng_kernel)
    np.testing.assert_allclose(state.u_mps, ru, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(state.v_mps, rv, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(state.noise, rnoise, rtol=1e-13, atol=1e-15)
    assert rng_kernel.random() == rng_ref.random()  # same number of draws


def test_noiseless_flow_is_uniform_and_moves_towards_direction():
    p = params(noise_gain=0.0, speed_mps=1.3, direction_rad=math.pi)
    rng = np.random.default_rng(0)
    state = fl.init_flow(DOMAIN, p, rng)
    for _ in range(200):
        state = fl.step_flow(state, 0.5, rng)
    np.testing.assert_allclose(state.u_mps, -1.3, atol=1e-12)
    np.testing.assert_allclose(state.v_mps, 0.0, atol=1e-12)
    assert fl.velocity_at(state, 10.0, 5.0) == pytest.approx((-1.3, 0.0), abs=1e-12)
    north = fl.init_flow(DOMAIN, params(noise_gain=0.0, direction_rad=math.pi / 2), rng)
    assert fl.velocity_at(north, 50.0, 0.0) == pytest.approx((0.0, 1.0), abs=1e-12)


def test_field_stays_bounded_without_diffusion():
    """K = 0 and wild noise: the hybrid scheme obeys a maximum principle, so the interior never
    exceeds what the boundary has carried in."""
    p = params(kx_m2ps=0.0, ky_m2ps=0.0, noise_gain=4.0, noise_freq_radps=0.7, noise_damping=0.07)
    rng = np.random.default_rng(9)
    state = fl.init_flow(DOMAIN, p, rng)
    bound = max(np.abs(state.u_mps).max(), np.abs(state.v_mps).max())
    for _ in range(3000):
        state = fl.step_flow(state, 0.1, rng)
        edge = np.concatenate([state.u_mps[[0, -1], :].ravel(), state.u_mps[:, [0, -1]].ravel(),
                               state.v_mps[[0, -1], :].ravel(), state.v_mps[:, [0, -1]].ravel()])
        bound = max(bound, np.abs(edge).max())
        interior = max(np.abs(state.u_mps[1:-1, 1:-1]).max(), np.abs(state.v_mps[1:-1, 1:-1]).max())
        assert interior <= bound + 1e-9


def test_velocity_is_bilinear_exact_for_linear_fields_and_clipped_outside():
    state = fl.init_flow(DOMAIN, params(), np.random.default_rng(1))
    gx, gy = np.meshgrid(state.grid_x_m(), state.grid_y_m(), indexing="ij")
    state = dataclasses.replace(state, u_mps=0.5 + 0.01 * gx - 0.02 * gy, v_mps=-0.3 + 0.004 * gx + 0.01 * gy)
    pts = np.random.default_rng(2).uniform([0, -40], [200, 40], size=(500, 2))
    u, v = fl.velocity_at(state, pts[:, 0], pts[:, 1])
    np.testing.assert_allclose(u, 0.5 + 0.01 * pts[:, 0] - 0.02 * pts[:, 1], atol=1e-12)
    np.testing.assert_allclose(v, -0.3 + 0.004 * pts[:, 0] + 0.01 * pts[:, 1], atol=1e-12)
    us, vs = fl.velocity_at(state, 37.5, -12.25)
    assert isinstance(us, float) and (us, vs) == pytest.approx((1.12, -0.2725), abs=1e-12)
    assert fl.velocity_at(state, -50.0, 100.0) == pytest.approx(fl.velocity_at(state, 0.0, 40.0))
    grid_u, _ = fl.velocity_at(state, np.zeros((3, 4)), np.zeros(4))
    assert grid_u.shape == (3, 4)


def test_current_slows_parabolically_to_the_banks():
    state = fl.init_flow(DOMAIN, params(noise_gain=0.0, bank_slowdown_fraction=0.4), np.random.default_rng(0))
    y = np.array([-40.0, -20.0, 0.0, 20.0, 40.0, 55.0])
    u, v = fl.current_at(state, np.full(y.size, 100.0), y)
    np.testing.assert_allclose(u, -np.array([0.6, 0.9, 1.0, 0.9, 0.6, 0.6]), atol=1e-12)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    assert fl.velocity_at(state, 100.0, 40.0) == pytest.approx((-1.0, 0.0))  # the field itself is not slowed
    ref_u, _ = ref.water_velocity(state, np.array([100.0]), np.array([-20.0]))
    assert fl.current_at(state, 100.0, -20.0)[0] == pytest.approx(ref_u[0])


def test_dam_swing_moves_the_river_between_min_and_max():
    p = params(noise_gain=0.0, speed_mps=1.5, speed_min_mps=1.0, speed_max_mps=2.0, swing_period_s=600.0)
    rng = np.random.default_rng(4)
    state = fl.init_flow(DOMAIN, p, rng)
    speeds = []
    for _ in range(1800):
        state = fl.step_flow(state, 1.0, rng)
        speeds.append(-fl.current_at(state, 100.0, 0.0)[0])
    speeds = np.array(speeds[300:])
    assert 1.0 <= speeds.min() < 1.05 and 1.95 < speeds.max() <= 2.0
    # a sinusoid of period 600 s and amplitude 0.5 m/s about 1.5 m/s (the interior lags the boundary a little)
    t = np.arange(301, 1801, dtype=float)
    basis = np.column_stack([np.ones_like(t), np.sin(2 * np.pi * t / 600), np.cos(2 * np.pi * t / 600)])
    coef, *_ = np.linalg.lstsq(basis, speeds, rcond=None)
    assert coef[0] == pytest.approx(1.5, abs=0.01) and math.hypot(*coef[1:]) == pytest.approx(0.5, abs=0.03)
    assert np.abs(basis @ coef - speeds).max() < 0.06
    other = fl.init_flow(DOMAIN, p, np.random.default_rng(5))
    assert other.swing_phase_rad != state.swing_phase_rad  # episodes meet different phases


def test_state_is_immutable_and_steps_are_pure():
    rng = np.random.default_rng(0)
    state = fl.init_flow(DOMAIN, params(), rng)
    before = state.u_mps.copy()
    nxt = fl.step_flow(state, 0.1, rng)
    np.testing.assert_array_equal(state.u_mps, before)
    assert nxt.time_s == pytest.approx(0.1)
    for a in (nxt.u_mps, nxt.v_mps, nxt.noise):
        assert not a.flags.writeable
    with pytest.raises(ValueError, match="dt_s"):
        fl.step_flow(state, 0.0, rng)
