"""Pure-numpy references for the flow and plume kernels: the tests' oracles.

Written independently of the kernels (vectorised, scipy's grid interpolator, image sums with
many images and no cut-off), drawing random numbers in the documented order.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import RegularGridInterpolator


def boundary(u: np.ndarray, v: np.ndarray, noise: np.ndarray, mean_u: float, mean_v: float) -> None:
    nx, ny = u.shape
    sx = np.linspace(0.0, 1.0, nx)
    sy = np.linspace(0.0, 1.0, ny)
    for f, mean, c in ((u, mean_u, noise[0:4, 0]), (v, mean_v, noise[4:8, 0])):
        c0, c1, c2, c3 = mean + c
        f[:, 0] = c0 + sx * (c1 - c0)
        f[:, -1] = c2 + sx * (c3 - c2)
        f[0, :] = c0 + sy * (c2 - c0)
        f[-1, :] = c1 + sy * (c3 - c1)


def _axis_rate(fm, fc, fp, a, dif, d):
    centred = -a * (fp - fm) / (2 * d)
    upwind = np.where(a > 0, -a * (fc - fm) / d, -a * (fp - fc) / d)
    adv = np.where(np.abs(a) * d <= 2 * dif, centred, upwind)
    return adv + dif * (fp - 2 * fc + fm) / d**2


def step_flow(u0, v0, noise0, phi, chol, mean_u, mean_v, dt, dif_x, dif_y, dx, dy, rng, safety=0.9):
    n = rng.standard_normal((noise0.shape[0], 2))
    noise = noise0 @ phi.T + n @ chol.T
    u, v = u0.copy(), v0.copy()
    boundary(u, v, noise, mean_u, mean_v)
    rate = np.abs(u).max() / dx + np.abs(v).max() / dy + 2 * dif_x / dx**2 + 2 * dif_y / dy**2
    n_sub = max(1, math.ceil(dt * rate / safety))
    h = dt / n_sub
    for _ in range(n_sub):
        uc, vc = u[1:-1, 1:-1], v[1:-1, 1:-1]
        du = (_axis_rate(u[:-2, 1:-1], uc, u[2:, 1:-1], uc, dif_x, dx)
              + _axis_rate(u[1:-1, :-2], uc, u[1:-1, 2:], vc, dif_y, dy))
        dv = (_axis_rate(v[:-2, 1:-1], vc, v[2:, 1:-1], uc, dif_x, dx)
              + _axis_rate(v[1:-1, :-2], vc, v[1:-1, 2:], vc, dif_y, dy))
        u[1:-1, 1:-1] += h * du
        v[1:-1, 1:-1] += h * dv
    return u, v, noise


def water_velocity(flow_state, x, y):
    """The field at (x, y) by scipy's linear grid interpolator, clipped to the domain, with the bank profile."""
    d = flow_state.domain
    gx, gy = flow_state.grid_x_m(), flow_state.grid_y_m()
    xc = np.clip(x, d.x_min_m, d.x_max_m)
    yc = np.clip(y, d.y_min_m, d.y_max_m)
    pts = np.column_stack([np.ravel(xc), np.ravel(yc)])
    u = RegularGridInterpolator((gx, gy), flow_state.u_mps)(pts).reshape(np.shape(xc))
    v = RegularGridInterpolator((gx, gy), flow_state.v_mps)(pts).reshape(np.shape(xc))
    f = flow_state.params.bank_slowdown_fraction
    eta = np.minimum(np.abs(y - 0.5 * (d.y_min_m + d.y_max_m)) / (0.5 * (d.y_max_m - d.y_min_m)), 1.0)
    scale = 1.0 - f * eta**2
    return u * scale, v * scale


def reflect(z, depth):
    z = np.array(z, dtype=float, copy=True)
    while True:
        low, high = z < 0, z > depth
        if not (low.any() or high.any()):
            return z
        z[low] = -z[low]
        z[high] = 2 * depth - z[high]


def step_filaments(state, dt, rng):
    """One plume step of the filaments (flow untouched): (x, y, depth, r2, n_new, n_removed).

    The increments are uniform with the variance of the Gaussian walk (sigma^2 t): one block of
    uniforms, live filaments' increments first, then the new filaments', then their release instants."""
    p, s, d, f = state.params, state.source, state.domain, state.flow
    n_new = rng.poisson(p.filament_rate_hz * dt)
    n = state.n_filaments
    ncols = 3 if p.vertical_spread_m_per_sqrt_s > 0 else 2
    block = rng.random(ncols * (n + n_new) + n_new)
    unit = math.sqrt(12.0) * (block[:ncols * (n + n_new)].reshape(n + n_new, ncols) - 0.5)  # mean 0, variance 1
    xi, xi_new, ages = unit[:n], unit[n:], block[ncols * (n + n_new):] * dt
    u, v = water_velocity(f, state.x_m, state.y_m)
    walk = p.centre_spread_m_per_sqrt_s * math.sqrt(dt)
    x = state.x_m + u * dt + walk * xi[:, 0]
    y = state.y_m + v * dt + walk * xi[:, 1]
    z = state.depth_m + p.sinking_speed_mps * dt
    if ncols == 3:
        z = z + p.vertical_spread_m_per_sqrt_s * math.sqrt(dt) * xi[:, 2]
    r2 = state.r2_m2 + p.growth_m2ps * dt
    us, vs = water_velocity(f, np.array([s.x_m]), np.array([s.y_m]))
    root = np.sqrt(ages)
    nx_ = s.x_m + us[0] * ages + p.centre_spread_m_per_sqrt_s * root * xi_new[:, 0]
    ny_ = s.y_m + vs[0] * ages + p.centre_spread_m_per_sqrt_s * root * xi_new[:, 1]
    nz_ = s.depth_m + p.sinking_speed_mps * ages
    if ncols == 3:
        nz_ = nz_ + p.vertical_spread_m_per_sqrt_s * root * xi_new[:, 2]
    nr_ = p.initial_radius_sq_m2 + p.growth_m2ps * ages
    x, y, z, r2 = (np.concatenate(pair) for pair in ((x, nx_), (y, ny_), (z, nz_), (r2, nr_)))
    keep = (x >= d.x_min_m) & (x <= d.x_max_m) & (y >= d.y_min_m) & (y <= d.y_max_m)
    return x[keep], y[keep], reflect(z[keep], d.depth_m), r2[keep], n_new, int((~keep).sum())


def vertical_profile(z, zp, r2, depth, images=12):
    """Reflected vertical Gaussian by brute force: 2 * (2 images + 1) mirror sources, no cut-off."""
    k = np.arange(-images, images + 1)[:, None]
    s1 = np.asarray(z) - zp - 2 * k * depth
    s2 = np.asarray(z) + zp - 2 * k * depth
    g = np.exp(-(s1**2) / (2 * r2)) + np.exp(-(s2**2) / (2 * r2))
    return g.sum(0) / np.sqrt(2 * np.pi * r2)


def concentration(state, qx, qy, qz):
    qx, qy, qz = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (qx, qy, qz))
    out = np.zeros(qx.shape)
    for x, y, z, r2 in zip(state.x_m, state.y_m, state.depth_m, state.r2_m2, strict=True):
        h = np.exp(-((qx - x) ** 2 + (qy - y) ** 2) / (2 * r2)) / (2 * np.pi * r2)
        out += h * vertical_profile(qz, z, r2, state.domain.depth_m)
    return out * state.filament_mass_g
