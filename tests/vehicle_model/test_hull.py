"""The 3-DOF hull against a matrix-form numpy reference of Fossen's equations, and analytic checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_model import hull
from vehicle_model.hull import HullParams

P = HullParams()


def reference_derivatives(p: HullParams, state, thrust, current) -> np.ndarray:
    """M nu_r_dot + C_RB(nu_r) nu_r + C_A(nu_r) nu_r + D(nu_r) nu_r = tau, with full matrices."""
    _, _, psi, u, v, r = state
    c, s = math.cos(psi), math.sin(psi)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    nu = np.array([u, v, r])
    nu_c = rot.T @ np.array([current[0], current[1], 0.0])
    ur, vr, _ = nu_r = nu - nu_c
    m, xa, ya = p.mass_kg, p.added_mass_surge_kg, p.added_mass_sway_kg
    mass = np.diag([m + xa, m + ya, p.yaw_inertia_kgm2 + p.added_inertia_yaw_kgm2])
    c_rb = np.array([[0.0, 0.0, -m * vr], [0.0, 0.0, m * ur], [m * vr, -m * ur, 0.0]])
    c_a = np.array([[0.0, 0.0, -ya * vr], [0.0, 0.0, xa * ur], [ya * vr, -xa * ur, 0.0]])
    damping = np.diag([p.surge_linear_damping + p.surge_quadratic_damping * abs(ur),
                       p.sway_linear_damping + p.sway_quadratic_damping * abs(vr),
                       p.yaw_linear_damping + p.yaw_quadratic_damping * abs(r)])
    tau = np.array([thrust[0] + thrust[1], 0.0, p.thruster_offset_m * (thrust[1] - thrust[0])])
    nu_r_dot = np.linalg.solve(mass, tau - (c_rb + c_a) @ nu_r - damping @ nu_r)
    nu_c_dot = np.array([r * nu_c[1], -r * nu_c[0], 0.0])
    return np.concatenate([rot @ nu, nu_r_dot + nu_c_dot])


def reference_rk4(f, state, dt):
    k1 = f(state)
    k2 = f(state + 0.5 * dt * k1)
    k3 = f(state + 0.5 * dt * k2)
    k4 = f(state + dt * k3)
    return state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def _random_cases(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        state = np.concatenate([rng.uniform(-50, 50, 2), rng.uniform(-4, 4, 1), rng.uniform(-2.5, 2.5, 2),
                                rng.uniform(-1.5, 1.5, 1)])
        yield state, rng.uniform(-40, 50, 2), rng.uniform(-2, 2, 2)


def test_derivatives_match_the_matrix_form():
    for state, thrust, current in _random_cases(200, seed=1):
        np.testing.assert_allclose(hull.derivatives(P, state, thrust, current),
                                   reference_derivatives(P, state, thrust, current), rtol=1e-12, atol=1e-12)


def test_rk4_step_matches_a_reference_rk4():
    for state, thrust, current in _random_cases(50, seed=2):
        expected = reference_rk4(lambda s, t=thrust, c=current: reference_derivatives(P, s, t, c), state, 0.01)
        np.testing.assert_allclose(hull.rk4_step(P, state, thrust, current, 0.01), expected, rtol=1e-12, atol=1e-12)


def test_rk4_converges_at_fourth_order():
    start = np.array([0.0, 0.0, 0.3, 1.0, 0.2, 0.4])

    def run(dt: float) -> np.ndarray:
        s = start.copy()
        for _ in range(round(2.0 / dt)):
            s = hull.rk4_step(P, s, (30.0, 10.0), (-1.0, 0.5), dt)
        return s

    truth = run(0.00025)
    errors = [np.abs(run(dt) - truth).max() for dt in (0.04, 0.02, 0.01)]
    for coarse, fine in zip(errors, errors[1:], strict=False):
        assert 3.7 < math.log2(coarse / fine) < 4.6


def test_coriolis_does_no_work():
    """With C skew-symmetric, d/dt (nu^T M nu / 2) = -nu^T D nu when no thrust acts (still water)."""
    c = P.coefficients()
    mass = np.array([c[hull.M11], c[hull.M22], c[hull.M33]])
    for state, _, _ in _random_cases(100, seed=3):
        nu = state[3:]
        nu_dot = hull.derivatives(P, state, (0.0, 0.0), (0.0, 0.0))[3:]
        damping = np.array([c[hull.DU] + c[hull.DUU] * abs(nu[0]), c[hull.DV] + c[hull.DVV] * abs(nu[1]),
                            c[hull.DR] + c[hull.DRR] * abs(nu[2])])
        assert nu @ (mass * nu_dot) == pytest.approx(-(nu * damping) @ nu, rel=1e-10, abs=1e-12)


def test_steady_surge_speed_balances_thrust_and_damping():
    thrust = 12.0
    s = np.zeros(6)
    for _ in range(3000):
        s = hull.rk4_step(P, s, (thrust, thrust), (0.0, 0.0), 0.01)
    du, duu = P.surge_linear_damping, P.surge_quadratic_damping
    expected = (-du + math.sqrt(du * du + 4 * duu * 2 * thrust)) / (2 * duu)
    assert s[3] == pytest.approx(expected, rel=1e-9)
    assert abs(s[4]) < 1e-12 and abs(s[5]) < 1e-12


def test_steady_pivot_rate_balances_moment_and_damping():
    s = np.zeros(6)
    for _ in range(3000):
        s = hull.rk4_step(P, s, (-20.0, 20.0), (0.0, 0.0), 0.01)
    dr, drr = P.yaw_linear_damping, P.yaw_quadratic_damping
    moment = P.thruster_offset_m * 40.0
    assert s[5] == pytest.approx((-dr + math.sqrt(dr * dr + 4 * drr * moment)) / (2 * drr), rel=1e-9)


def test_a_uniform_current_carries_the_hull_with_it():
    """Galilean invariance: same thrust program, with and without current, differ by V_c t."""
    current = (-1.5, 0.7)
    still = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    moving = still.copy()
    moving[3:5] = [math.cos(0.5) * current[0] + math.sin(0.5) * current[1],
                   -math.sin(0.5) * current[0] + math.cos(0.5) * current[1]]  # start at rest in the water
    dt, n = 0.01, 2000
    for k in range(n):
        thrust = (30.0, 10.0) if k < n // 2 else (5.0, 25.0)
        still = hull.rk4_step(P, still, thrust, (0.0, 0.0), dt)
        moving = hull.rk4_step(P, moving, thrust, current, dt)
    t = n * dt
    np.testing.assert_allclose(moving[:2], still[:2] + np.array(current) * t, atol=1e-6)
    assert moving[2] == pytest.approx(still[2], abs=1e-6)  # RK4 stages break invariance at O(dt^4)
    assert moving[5] == pytest.approx(still[5], abs=1e-6)


def test_an_unpowered_hull_drifts_at_the_current():
    s = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    for _ in range(3000):
        s = hull.rk4_step(P, s, (0.0, 0.0), (1.2, -0.4), 0.01)
    ground = hull.derivatives(P, s, (0.0, 0.0), (1.2, -0.4))[:2]
    np.testing.assert_allclose(ground, [1.2, -0.4], atol=1e-6)


def test_footprint_radius():
    assert P.radius_m == pytest.approx(0.5)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="state must have 6"):
        hull.derivatives(P, [0, 0, 0], (0, 0), (0, 0))
    with pytest.raises(ValueError, match="thrust_n must have 2"):
        hull.rk4_step(P, np.zeros(6), (1, 2, 3), (0, 0), 0.01)
    with pytest.raises(ValueError, match="dt_s must be positive"):
        hull.rk4_step(P, np.zeros(6), (0, 0), (0, 0), 0.0)
