"""The Farrell et al. (2002) 2-D flow field and the river current the boat feels.

The field lives on a regular ``grid_nx x grid_ny`` grid of nodes spanning the domain
(ENU: index ``i`` along x east, ``j`` along y north). Its boundary nodes are driven by the
mean flow plus coloured noise: at each corner, each velocity component gets its own
second-order noise channel

    x'' + 2 zeta omega x' + omega^2 x = G omega^2 xi(t)      (xi: unit white noise),

whose stationary standard deviation is ``G sqrt(omega / (4 zeta))`` m/s; the corner values
are interpolated linearly along the edges. Inside, both components obey

    du/dt = -(u du/dx + v du/dy) + K_x/2 d2u/dx2 + K_y/2 d2u/dy2     (and the same for v),

integrated with explicit Euler on the grid: centred differences (as Farrell's and pompy's
code) wherever the cell Peclet number ``|u| dx / (K/2)`` is at most 2, upwind advection where
it is larger, and sub-steps short enough that every update is a convex combination of old
values, so the field stays bounded for any K >= 0 and any step. The noise is integrated
exactly (the transition matrix and the noise covariance of the linear SDE over ``dt``), so
its statistics do not depend on the step. The fast part of the boundary noise does not reach
far inside: the interior low-passes it.

The dam swing (``FlowParams.swing_period_s > 0``) moves the mean speed of the boundary
drive sinusoidally between ``speed_min_mps`` and ``speed_max_mps`` with a random phase; the
interior follows through advection. The banks (the y edges of the domain) slow the water
down: the field is scaled by ``1 - bank_slowdown_fraction * eta^2`` with ``eta`` the
distance from mid-river over the half-width. :func:`current_at` is that scaled surface flow;
the plume's filaments are carried by the same water.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numba import njit

from vehicle_model.environment import Domain, FlowParams

N_CHANNELS = 8  # u then v, at the corners (x_min, y_min), (x_max, y_min), (x_min, y_max), (x_max, y_max)
STABILITY_SAFETY = 0.9  # fraction of the explicit scheme's limit used by a sub-step


@dataclass(frozen=True)
class FlowState:
    """One instant of the flow field. Arrays are read-only; stepping returns a new state."""

    time_s: float
    u_mps: np.ndarray  # (grid_nx, grid_ny) east component at the grid nodes
    v_mps: np.ndarray  # (grid_nx, grid_ny) north component at the grid nodes
    noise: np.ndarray  # (8, 2) coloured-noise state per channel: value (m/s) and its rate (m/s^2)
    swing_phase_rad: float
    domain: Domain
    params: FlowParams

    @property
    def grid_dx_m(self) -> float:
        return (self.domain.x_max_m - self.domain.x_min_m) / (self.params.grid_nx - 1)

    @property
    def grid_dy_m(self) -> float:
        return (self.domain.y_max_m - self.domain.y_min_m) / (self.params.grid_ny - 1)

    @functools.cached_property
    def geometry(self) -> tuple[float, float, float, float, float, float]:
        """(x0, y0, dx, dy, y_mid, half_width): grid origin and spacing, mid-river y and half-width (m)."""
        d = self.domain
        return (d.x_min_m, d.y_min_m, self.grid_dx_m, self.grid_dy_m,
                0.5 * (d.y_min_m + d.y_max_m), 0.5 * (d.y_max_m - d.y_min_m))

    def grid_x_m(self) -> np.ndarray:
        return np.linspace(self.domain.x_min_m, self.domain.x_max_m, self.params.grid_nx)

    def grid_y_m(self) -> np.ndarray:
        return np.linspace(self.domain.y_min_m, self.domain.y_max_m, self.params.grid_ny)


def freeze(a: np.ndarray) -> np.ndarray:
    """Make ``a`` read-only (states are immutable) and return it."""
    a.setflags(write=False)  # a third cheaper than setting ``a.flags.writeable``
    return a


def assemble(cls: type, **fields):
    """An instance of the frozen dataclass ``cls`` with ``fields``, which must be all of its fields: the
    steps' hot path. The generated ``__init__`` sets each field by ``object.__setattr__`` (3.5 us for
    ``PlumeState``'s 11, 1.9 us this way; a plume step builds two states). Equal to ``cls(**fields)``
    (``tests/vehicle_model/test_plume.py`` checks a stepped state against its constructor)."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


def noise_std_mps(flow: FlowParams) -> float:
    """Stationary standard deviation of one boundary noise channel."""
    return flow.noise_gain * math.sqrt(flow.noise_freq_radps / (4.0 * flow.noise_damping))


def mean_speed_mps(flow: FlowParams, time_s: float, swing_phase_rad: float) -> float:
    """Speed of the boundary drive at ``time_s``: constant, or the dam swing between min and max."""
    if flow.swing_period_s <= 0:
        return flow.speed_mps
    mid = 0.5 * (flow.speed_min_mps + flow.speed_max_mps)
    amp = 0.5 * (flow.speed_max_mps - flow.speed_min_mps)
    return mid + amp * math.sin(2.0 * math.pi * time_s / flow.swing_period_s + swing_phase_rad)


def mean_velocity(flow: FlowParams, time_s: float, swing_phase_rad: float) -> tuple[float, float]:
    """ENU components of the boundary drive's mean flow at ``time_s``."""
    speed = mean_speed_mps(flow, time_s, swing_phase_rad)
    return speed * math.cos(flow.direction_rad), speed * math.sin(flow.direction_rad)


@functools.lru_cache(maxsize=64)
def noise_transition(dt_s: float, damping: float, freq_radps: float, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact one-step update of the noise SDE: ``state' = Phi @ state + L @ n`` with ``n ~ N(0, I)``.

    ``Phi = expm(A dt)`` and ``L`` is the Cholesky factor of the noise covariance accumulated
    over ``dt`` (Van Loan's method), so the process has the same statistics for any ``dt``.
    """
    a = np.array([[0.0, 1.0], [-freq_radps**2, -2.0 * damping * freq_radps]])
    b = np.array([[0.0], [gain * freq_radps**2]])
    m = np.zeros((4, 4))
    m[:2, :2] = -a
    m[:2, 2:] = b @ b.T
    m[2:, 2:] = a.T
    e = scipy.linalg.expm(m * dt_s)
    phi = e[2:, 2:].T
    cov = phi @ e[:2, 2:]
    cov = 0.5 * (cov + cov.T)
    l11 = math.sqrt(max(cov[0, 0], 0.0))
    l21 = cov[1, 0] / l11 if l11 > 0 else 0.0
    l22 = math.sqrt(max(cov[1, 1] - l21 * l21, 0.0))
    chol = np.array([[l11, 0.0], [l21, l22]])
    return freeze(phi), freeze(chol)


def init_flow(domain: Domain, flow: FlowParams, rng: np.random.Generator) -> FlowState:
    """A uniform field at the mean flow, with the boundary noise drawn from its stationary law.

    Draws: the swing phase (one uniform, only when the dam swing is on), then per channel the
    noise value and its rate (16 normals).
    """
    phase = float(rng.uniform(0.0, 2.0 * math.pi)) if flow.swing_period_s > 0 else 0.0
    var0 = flow.noise_gain**2 * flow.noise_freq_radps / (4.0 * flow.noise_damping)
    std = np.array([math.sqrt(var0), math.sqrt(var0) * flow.noise_freq_radps])
    noise = rng.standard_normal((N_CHANNELS, 2)) * std
    mean_u, mean_v = mean_velocity(flow, 0.0, phase)
    u = np.full((flow.grid_nx, flow.grid_ny), mean_u)
    v = np.full((flow.grid_nx, flow.grid_ny), mean_v)
    _set_boundary(u, v, noise, mean_u, mean_v)
    return FlowState(0.0, freeze(u), freeze(v), freeze(noise), phase, domain, flow)


def step_flow(state: FlowState, dt_s: float, rng: np.random.Generator) -> FlowState:
    """Advance the field by ``dt_s``: noise first (16 normals), then the boundary, then the interior."""
    inputs = flow_step_inputs(state, dt_s)
    u, v, noise = flow_step_kernel(*inputs, rng.standard_normal(2 * N_CHANNELS))
    return flow_state_after(state, dt_s, u, v, noise)


def flow_step_inputs(state: FlowState, dt_s: float) -> tuple:
    """The arguments of :func:`flow_step_kernel` (all but the noise's normals) for a step of ``dt_s``.

    The plume calls the kernel from its own fused kernel, with the normals drawn by numpy in its
    own draw order: numba types a ``Generator`` argument in Python on every call (~10 us).
    """
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    p = state.params
    phi, chol = noise_transition(float(dt_s), p.noise_damping, p.noise_freq_radps, p.noise_gain)
    mean_u, mean_v = mean_velocity(p, state.time_s + dt_s, state.swing_phase_rad)
    return (state.u_mps, state.v_mps, state.noise, phi, chol, mean_u, mean_v, float(dt_s),
            0.5 * p.kx_m2ps, 0.5 * p.ky_m2ps, state.geometry[2], state.geometry[3])


def flow_state_after(state: FlowState, dt_s: float, u: np.ndarray, v: np.ndarray, noise: np.ndarray) -> FlowState:
    return assemble(FlowState, time_s=state.time_s + dt_s, u_mps=freeze(u), v_mps=freeze(v), noise=freeze(noise),
                    swing_phase_rad=state.swing_phase_rad, domain=state.domain, params=state.params)


def velocity_at(state: FlowState, x_m, y_m):
    """The Farrell field (bilinear between nodes; positions clipped to the domain), ENU m/s.

    Scalars in, floats out; arrays in, arrays of the broadcast shape out.
    """
    return _sample(state, x_m, y_m, 0.0)


def current_at(state: FlowState, x_m, y_m):
    """The water velocity the boat feels at the surface: the field slowed near the banks."""
    return _sample(state, x_m, y_m, state.params.bank_slowdown_fraction)


def _sample(state: FlowState, x_m, y_m, bank_fraction: float):
    if isinstance(x_m, float | int) and isinstance(y_m, float | int):
        return _velocity_one(state.u_mps, state.v_mps, float(x_m), float(y_m), *state.geometry, bank_fraction)
    x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
    u, v = _velocity_many(state.u_mps, state.v_mps, x.ravel(), y.ravel(), *state.geometry, bank_fraction)
    if x.ndim == 0:
        return float(u[0]), float(v[0])
    return u.reshape(x.shape), v.reshape(x.shape)


# --------------------------------------------------------------------------- kernels


@njit(cache=True)
def _set_boundary(u, v, noise, mean_u, mean_v):
    nx, ny = u.shape
    for comp in range(2):
        f = u if comp == 0 else v
        mean = mean_u if comp == 0 else mean_v
        c0 = mean + noise[4 * comp + 0, 0]  # (x_min, y_min)
        c1 = mean + noise[4 * comp + 1, 0]  # (x_max, y_min)
        c2 = mean + noise[4 * comp + 2, 0]  # (x_min, y_max)
        c3 = mean + noise[4 * comp + 3, 0]  # (x_max, y_max)
        for i in range(nx):
            s = i / (nx - 1)
            f[i, 0] = c0 + s * (c1 - c0)
            f[i, ny - 1] = c2 + s * (c3 - c2)
        for j in range(ny):
            s = j / (ny - 1)
            f[0, j] = c0 + s * (c2 - c0)
            f[nx - 1, j] = c1 + s * (c3 - c1)


@njit(cache=True, inline="always")
def _advect_diffuse(fm, fc, fp, a, inv_d, dif_d2, a_centred):
    """Rate of change along one axis at a node: advection by ``a`` plus diffusion.

    ``inv_d = 1/d``, ``dif_d2 = D/d^2`` and ``a_centred = 2 D/d``. Hybrid differencing: centred
    while the cell Peclet number ``|a| d / D`` is at most 2 (``|a| <= a_centred``), upwind beyond;
    either way every neighbour gets a non-negative weight.
    """
    diffusion = dif_d2 * (fp - 2.0 * fc + fm)
    if abs(a) <= a_centred:
        return diffusion - 0.5 * a * inv_d * (fp - fm)
    if a > 0.0:
        return diffusion - a * inv_d * (fc - fm)
    return diffusion - a * inv_d * (fp - fc)


@njit(cache=True)
def _interior_substeps(u, v, dt, dif_x, dif_y, dx, dy):
    """Explicit Euler on the interior nodes, sub-stepped; u and v are updated in place.

    A sub-step h with ``h (|u|/dx + |v|/dy + 2 D_x/dx^2 + 2 D_y/dy^2) <= 1`` makes each update a
    convex combination of old values, so the field obeys a maximum principle and cannot blow up.
    """
    nx, ny = u.shape
    umax = 0.0
    vmax = 0.0
    for i in range(nx):
        for j in range(ny):
            umax = max(umax, abs(u[i, j]))
            vmax = max(vmax, abs(v[i, j]))
    ix, iy = 1.0 / dx, 1.0 / dy
    kx, ky = dif_x * ix * ix, dif_y * iy * iy
    cx, cy = 2.0 * dif_x * ix, 2.0 * dif_y * iy
    rate = umax * ix + vmax * iy + 2.0 * (kx + ky)
    n_sub = max(1, int(math.ceil(dt * rate / STABILITY_SAFETY)))
    h = dt / n_sub
    du = np.empty((nx, ny))
    dv = np.empty((nx, ny))
    for _ in range(n_sub):
        for i in range(1, nx - 1):
            for j in range(1, ny - 1):
                uc = u[i, j]
                vc = v[i, j]
                du[i, j] = (_advect_diffuse(u[i - 1, j], uc, u[i + 1, j], uc, ix, kx, cx)
                            + _advect_diffuse(u[i, j - 1], uc, u[i, j + 1], vc, iy, ky, cy))
                dv[i, j] = (_advect_diffuse(v[i - 1, j], vc, v[i + 1, j], uc, ix, kx, cx)
                            + _advect_diffuse(v[i, j - 1], vc, v[i, j + 1], vc, iy, ky, cy))
        for i in range(1, nx - 1):
            for j in range(1, ny - 1):
                u[i, j] += h * du[i, j]
                v[i, j] += h * dv[i, j]


@njit(cache=True)
def flow_step_kernel(u0, v0, noise0, phi, chol, mean_u, mean_v, dt, dif_x, dif_y, dx, dy, normals):
    """One flow step; ``normals`` holds the 16 standard normals of the noise, two per channel in order."""
    noise = np.empty_like(noise0)
    for c in range(noise0.shape[0]):
        n1 = normals[2 * c]
        n2 = normals[2 * c + 1]
        a = noise0[c, 0]
        b = noise0[c, 1]
        noise[c, 0] = phi[0, 0] * a + phi[0, 1] * b + chol[0, 0] * n1
        noise[c, 1] = phi[1, 0] * a + phi[1, 1] * b + chol[1, 0] * n1 + chol[1, 1] * n2
    u = u0.copy()
    v = v0.copy()
    _set_boundary(u, v, noise, mean_u, mean_v)
    _interior_substeps(u, v, dt, dif_x, dif_y, dx, dy)
    return u, v, noise


@njit(cache=True, inline="always")
def bilinear(u, v, x, y, x0, y0, dx, dy, y_mid, half_width, bank_fraction):
    """Field at (x, y), clipped to the grid, times the bank profile ``1 - f * eta^2``."""
    nx, ny = u.shape
    fx = min(max((x - x0) / dx, 0.0), nx - 1.0)
    fy = min(max((y - y0) / dy, 0.0), ny - 1.0)
    i = min(int(fx), nx - 2)
    j = min(int(fy), ny - 2)
    sx = fx - i
    sy = fy - j
    w00 = (1.0 - sx) * (1.0 - sy)
    w10 = sx * (1.0 - sy)
    w01 = (1.0 - sx) * sy
    w11 = sx * sy
    uu = w00 * u[i, j] + w10 * u[i + 1, j] + w01 * u[i, j + 1] + w11 * u[i + 1, j + 1]
    vv = w00 * v[i, j] + w10 * v[i + 1, j] + w01 * v[i, j + 1] + w11 * v[i + 1, j + 1]
    if bank_fraction > 0.0:
        eta = min(abs(y - y_mid) / half_width, 1.0)
        scale = 1.0 - bank_fraction * eta * eta
        uu *= scale
        vv *= scale
    return uu, vv


@njit(cache=True)
def _velocity_one(u, v, x, y, x0, y0, dx, dy, y_mid, half_width, bank_fraction):
    return bilinear(u, v, x, y, x0, y0, dx, dy, y_mid, half_width, bank_fraction)


@njit(cache=True)
def _velocity_many(u, v, xs, ys, x0, y0, dx, dy, y_mid, half_width, bank_fraction):
    out_u = np.empty(xs.size)
    out_v = np.empty(xs.size)
    for k in range(xs.size):
        out_u[k], out_v[k] = bilinear(u, v, xs[k], ys[k], x0, y0, dx, dy, y_mid, half_width, bank_fraction)
    return out_u, out_v
