"""The filament plume of Farrell, Murlis, Long, Li and Cardé (2002), in water.

Filaments (puffs) are released at the source at a Poisson rate ``n``, each carrying
``Q / n`` grams, at a uniformly random instant within the step. Each is carried by the local
water velocity (:func:`vehicle_model.flow.current_at`: the Farrell field slowed near the
banks) plus a centre-relative random walk of intensity ``sigma_c`` (a displacement of standard
deviation ``sigma_c sqrt(dt)`` per step, so statistics do not depend on the step); its depth
random-walks with ``sigma_z`` and sinks at ``sinking_speed_mps``, reflected at the surface and
at the river bed; its squared radius grows as ``R^2 += gamma dt``. Filaments leaving the domain
are removed and their mass booked as ``removed_g``.

The walk's increments are uniform on ``[-sqrt(3), sqrt(3)]`` standard deviations rather than
Gaussian: the simplified weak Euler scheme (Kloeden and Platen 1992, section 14.1), which keeps the
mean and variance of every step and so the walk's law over many steps (the sum of ``k`` steps has
excess kurtosis ``-1.2 / k``: -0.12 after 1 s at dt = 0.1 s), at a third of the cost of normal
draws, which were 40 % of a step (``docs/fidelity.md``, 5.1).

The concentration at a point is the sum of the filaments' 3-D Gaussians

    c = m / (2 pi R^2) exp(-r_h^2 / (2 R^2)) * f_z(z; z_i, R),

where ``f_z`` is the vertical Gaussian reflected at the surface (z = 0) and the bed
(z = depth): a sum of images while ``R`` is small against the depth, its Fourier series
(cosine modes) once ``R`` is large. Both are truncated where the neglected terms fall
below ``exp(-LN_CUT)`` of the peak; horizontally a filament counts within
``sqrt(2 LN_CUT) R`` of its centre.

The state is a frozen dataclass of read-only structure-of-arrays; :func:`step` returns a
new state and never modifies its input. Kernels are numba ``njit``. A step's random numbers
come from the numpy ``Generator`` passed in, in a fixed documented order, so a seed gives the
same plume bit for bit; numpy draws them in bulk just before the kernel (numba has no fast
path for a ``Generator`` argument: handing one over cost a tenth of a step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from vehicle_model import flow as flow_mod
from vehicle_model.environment import Domain, FlowParams, PlumeParams, Source
from vehicle_model.flow import FlowState, bilinear, flow_step_kernel

LN_CUT = 18.42  # terms below exp(-LN_CUT) ~ 1e-8 of a filament's peak are neglected
_HORIZONTAL_CUT = 2.0 * LN_CUT  # (r_h / R)^2 beyond which a filament is skipped


@dataclass(frozen=True)
class PlumeState:
    """One instant of the plume: the flow and the live filaments (read-only arrays)."""

    time_s: float
    flow: FlowState
    x_m: np.ndarray  # filament centres, east
    y_m: np.ndarray  # filament centres, north
    depth_m: np.ndarray  # filament centres, below the surface
    r2_m2: np.ndarray  # squared filament radii
    released_g: float  # total mass released since the start
    removed_g: float  # total mass carried out of the domain
    filament_mass_g: float
    source: Source
    params: PlumeParams

    @property
    def domain(self) -> Domain:
        return self.flow.domain

    @property
    def n_filaments(self) -> int:
        return int(self.x_m.size)

    @property
    def mass_in_water_g(self) -> float:
        return self.n_filaments * self.filament_mass_g


def init_plume(domain: Domain, source: Source, flow_params: FlowParams, plume_params: PlumeParams,
               rng: np.random.Generator) -> PlumeState:
    """An empty plume at time 0 over a freshly initialised flow (see :func:`flow.init_flow`)."""
    if not domain.contains(source.x_m, source.y_m):
        raise ValueError(f"source ({source.x_m}, {source.y_m}) m lies outside the domain")
    if source.depth_m > domain.depth_m:
        raise ValueError(f"source.depth_m {source.depth_m} exceeds domain.depth_m {domain.depth_m}")
    flow = flow_mod.init_flow(domain, flow_params, rng)
    empty = [flow_mod.freeze(np.empty(0)) for _ in range(4)]
    mass = source.release_rate_gps / plume_params.filament_rate_hz
    return PlumeState(0.0, flow, *empty, 0.0, 0.0, mass, source, plume_params)


def step(state: PlumeState, dt_s: float, rng: np.random.Generator) -> PlumeState:
    """Advance filaments and flow by ``dt_s`` (filaments move in the flow at the start of the step).

    Draws, in order: the number of new filaments ``k`` (Poisson); one block of uniforms in [0, 1):
    2 per live filament (the x and y increments) and one more for depth when ``sigma_z > 0``, the
    same for each new filament, then the ``k`` release instants; then the flow's 16 normals
    (:func:`flow.step_flow`).
    """
    f, p = state.flow, state.params
    c = _constants(state, dt_s)
    mean_u, mean_v = flow_mod.mean_velocity(f.params, f.time_s + dt_s, f.swing_phase_rad)
    n_new = int(rng.poisson(c.mean_new))
    uniforms = rng.random(c.walks_per_filament * (state.x_m.size + n_new) + n_new)
    flow_normals = rng.standard_normal(2 * flow_mod.N_CHANNELS)
    filaments, n_live, uv, noise = _step_kernel(
        state.x_m, state.y_m, state.depth_m, state.r2_m2, f.u_mps, f.v_mps, f.noise, mean_u, mean_v,
        c.filaments, c.flow, n_new, uniforms, flow_normals)
    if n_live > p.max_filaments:
        raise RuntimeError(
            f"{n_live} live filaments exceed plume.max_filaments = {p.max_filaments}; raise it "
            "(or lower plume.filament_rate_hz)")
    flow_mod.freeze(filaments)
    m = state.filament_mass_g
    n_out = state.x_m.size + n_new - n_live
    return flow_mod.assemble(
        PlumeState, time_s=state.time_s + dt_s, flow=flow_mod.flow_state_after(f, dt_s, uv[0], uv[1], noise),
        x_m=filaments[0, :n_live], y_m=filaments[1, :n_live], depth_m=filaments[2, :n_live],
        r2_m2=filaments[3, :n_live], released_g=state.released_g + n_new * m,
        removed_g=state.removed_g + n_out * m, filament_mass_g=m, source=state.source, params=p)


class _Constants(NamedTuple):
    """What a step needs besides the state; the same every step of one configuration and dt."""

    filaments: tuple  # the scalar arguments of _move_filaments after the arrays
    flow: tuple  # phi, chol, dt, the two half-diffusivities, dx, dy (see flow.flow_step_inputs)
    mean_new: float  # mean number of filaments released per step
    walks_per_filament: int  # increments per filament and step: x, y and, with a vertical walk, depth


_CONSTANTS: dict[tuple, tuple] = {}


def _constants(state: PlumeState, dt_s: float) -> _Constants:
    """The step's constants, cached by the identity of the configuration objects and dt.

    The cache holds the objects, so that their ids stay theirs; a state built on other (even
    equal) objects gets its own entry.
    """
    p, s, f = state.params, state.source, state.flow
    key = (id(p), id(s), id(f.params), id(f.domain), dt_s)
    hit = _CONSTANTS.get(key)
    if hit is not None and hit[0] is p and hit[1] is s and hit[2] is f.params and hit[3] is f.domain:
        return hit[4]
    flow_inputs = flow_mod.flow_step_inputs(f, dt_s)  # checks dt_s
    d = f.domain
    constants = _Constants(
        filaments=(*f.geometry, f.params.bank_slowdown_fraction, d.x_max_m, d.y_max_m, d.depth_m,
                   s.x_m, s.y_m, s.depth_m, p.initial_radius_sq_m2, float(dt_s), p.centre_spread_m_per_sqrt_s,
                   p.vertical_spread_m_per_sqrt_s, p.sinking_speed_mps, p.growth_m2ps),
        flow=flow_inputs[3:5] + flow_inputs[7:],
        mean_new=p.filament_rate_hz * dt_s,
        walks_per_filament=3 if p.vertical_spread_m_per_sqrt_s > 0.0 else 2,
    )
    if len(_CONSTANTS) >= 64:
        _CONSTANTS.clear()
    _CONSTANTS[key] = (p, s, f.params, d, constants)
    return constants


def advance(state: PlumeState, duration_s: float, rng: np.random.Generator) -> PlumeState:
    """Step for ``duration_s`` at ``params.dt_s`` (the last step shortened to land exactly)."""
    if duration_s < 0:
        raise ValueError(f"duration_s must be >= 0, got {duration_s!r}")
    dt = state.params.dt_s
    n_full = int(math.floor(duration_s / dt + 1e-9))
    for _ in range(n_full):
        state = step(state, dt, rng)
    rest = duration_s - n_full * dt
    if rest > 1e-9 * dt:
        state = step(state, rest, rng)
    return state


def spin_up(state: PlumeState, rng: np.random.Generator) -> PlumeState:
    """Run the plume for ``params.warmup_s`` so that an episode starts in a developed plume."""
    return advance(state, state.params.warmup_s, rng)


def current_at(state: PlumeState, x_m, y_m):
    """The water velocity at the surface (ENU m/s), see :func:`vehicle_model.flow.current_at`."""
    return flow_mod.current_at(state.flow, x_m, y_m)


def concentration_at(state: PlumeState, x_m, y_m, depth_m):
    """Concentration in g/m^3 at points (broadcast together); scalars in, a float out."""
    args = (state.x_m, state.y_m, state.depth_m, state.r2_m2, state.filament_mass_g, state.domain.depth_m)
    if isinstance(x_m, float | int) and isinstance(y_m, float | int) and isinstance(depth_m, float | int):
        return _concentration_one(*args, float(x_m), float(y_m), float(depth_m))
    x, y, z = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x_m, y_m, depth_m)))
    out = _concentration_points(*args, x.ravel(), y.ravel(), z.ravel())
    return float(out[0]) if x.ndim == 0 else out.reshape(x.shape)


def concentration_grid(state: PlumeState, x_m: np.ndarray, y_m: np.ndarray, depth_m: float) -> np.ndarray:
    """Concentration in g/m^3 on the regular grid ``x_m`` x ``y_m`` (1-D, evenly spaced, increasing),
    at one depth; shape ``(len(y_m), len(x_m))`` (rows are y, as images are drawn).

    Each filament is added only to the nodes within its cut-off radius, so this is much faster
    than :func:`concentration_at` on a dense grid, with the same values.
    """
    x_m = np.asarray(x_m, dtype=float)
    y_m = np.asarray(y_m, dtype=float)
    for name, a in (("x_m", x_m), ("y_m", y_m)):
        if a.ndim != 1 or a.size < 2 or not np.allclose(np.diff(a), a[1] - a[0]) or a[1] <= a[0]:
            raise ValueError(f"{name} must be a 1-D, evenly spaced, increasing array of at least 2 values")
    return _concentration_splat(state.x_m, state.y_m, state.depth_m, state.r2_m2, state.filament_mass_g,
                                state.domain.depth_m, x_m[0], x_m[1] - x_m[0], x_m.size,
                                y_m[0], y_m[1] - y_m[0], y_m.size, float(depth_m))


# --------------------------------------------------------------------------- kernels


@njit(cache=True, inline="always")
def _reflect(z, depth):
    """Fold a depth into [0, depth] by reflection at the surface and the bed."""
    period = 2.0 * depth
    z = z % period
    return period - z if z > depth else z


@njit(cache=True)
def _step_kernel(x, y, z, r2, u, v, noise, mean_u, mean_v, filament_constants, flow_constants, n_new,
                 uniforms, flow_normals):
    """One plume step in one call: the filaments in the flow at the start of the step, then the flow.

    Returns the filaments as one (4, n) array (x, y, depth, R^2; the first ``n_live`` columns
    are live), u and v as one (2, nx, ny) array, and the noise state.
    """
    filaments, n_live = _move_filaments(x, y, z, r2, u, v, *filament_constants, n_new, uniforms)
    phi, chol, dt, dif_x, dif_y, dx, dy = flow_constants
    u1, v1, noise1 = flow_step_kernel(u, v, noise, phi, chol, mean_u, mean_v, dt, dif_x, dif_y, dx, dy,
                                      flow_normals)
    uv = np.empty((2,) + u1.shape)
    uv[0] = u1
    uv[1] = v1
    return filaments, n_live, uv, noise1


_UNIFORM_SPAN = 2.0 * math.sqrt(3.0)
"""Width of the uniform increment of unit variance: ``span * (U - 1/2)``, U uniform in [0, 1)."""


@njit(cache=True, fastmath={"arcp", "contract"})
def _move_filaments(x, y, z, r2, ug, vg, x0, y0, dx, dy, y_mid, half_width, bank_fraction, x1, y1, depth,
                    src_x, src_y, src_z, r0_sq, dt, sigma_c, sigma_z, w_sink, gamma, n_new, uniforms):
    """Move the live filaments and release ``n_new`` new ones, consuming ``uniforms`` in the order of
    :func:`step`'s docstring: each increment is ``sigma sqrt(t) * span * (U - 1/2)`` (mean 0, variance
    ``sigma^2 t``). ``arcp``: the grid's divisions become multiplications by reciprocals."""
    n = x.size
    out = np.empty((4, n + n_new))
    ox, oy, oz, orr = out[0], out[1], out[2], out[3]
    walk = sigma_c * math.sqrt(dt) * _UNIFORM_SPAN
    walk_z = sigma_z * math.sqrt(dt) * _UNIFORM_SPAN
    k = 0
    w = 0
    for i in range(n):
        u, v = bilinear(ug, vg, x[i], y[i], x0, y0, dx, dy, y_mid, half_width, bank_fraction)
        xi = x[i] + u * dt + walk * (uniforms[w] - 0.5)
        yi = y[i] + v * dt + walk * (uniforms[w + 1] - 0.5)
        w += 2
        zi = z[i] + w_sink * dt
        if sigma_z > 0.0:
            zi += walk_z * (uniforms[w] - 0.5)
            w += 1
        if x0 <= xi <= x1 and y0 <= yi <= y1:
            ox[k] = xi
            oy[k] = yi
            oz[k] = zi if 0.0 <= zi <= depth else _reflect(zi, depth)
            orr[k] = r2[i] + gamma * dt
            k += 1
    u_src, v_src = bilinear(ug, vg, src_x, src_y, x0, y0, dx, dy, y_mid, half_width, bank_fraction)
    ages = uniforms[uniforms.size - n_new:]
    for j in range(n_new):
        age = ages[j] * dt
        root = math.sqrt(age) * _UNIFORM_SPAN
        xi = src_x + u_src * age + sigma_c * root * (uniforms[w] - 0.5)
        yi = src_y + v_src * age + sigma_c * root * (uniforms[w + 1] - 0.5)
        w += 2
        zi = src_z + w_sink * age
        if sigma_z > 0.0:
            zi += sigma_z * root * (uniforms[w] - 0.5)
            w += 1
        if x0 <= xi <= x1 and y0 <= yi <= y1:
            ox[k] = xi
            oy[k] = yi
            oz[k] = _reflect(zi, depth)
            orr[k] = r0_sq + gamma * age
            k += 1
    return out, k


@njit(cache=True)
def vertical_factor(z, zp, r2, depth):
    """The normalised vertical profile at depth ``z`` of a filament at ``zp`` with squared radius
    ``r2``, reflected at 0 and ``depth`` (1/m; its integral over [0, depth] is 1)."""
    if 4.0 * r2 < depth * depth:  # R < depth/2: images up to two periods away
        acc = 0.0
        limit = _HORIZONTAL_CUT * r2
        for kk in range(-2, 3):
            shift = 2.0 * kk * depth
            s = z - zp - shift
            if s * s < limit:
                acc += math.exp(-s * s / (2.0 * r2))
            s = z + zp - shift
            if s * s < limit:
                acc += math.exp(-s * s / (2.0 * r2))
        return acc / math.sqrt(2.0 * math.pi * r2)
    # R >= depth/2: cosine modes, exp(-n^2 a) with a = pi^2 r2 / (2 depth^2) >= pi^2/8
    a = math.pi * math.pi * r2 / (2.0 * depth * depth)
    q = math.exp(-a)
    q2 = q * q
    ca = math.cos(math.pi * z / depth)
    cb = math.cos(math.pi * zp / depth)
    acc = 1.0
    weight = 1.0
    step_w = q  # q^(2n-1): weight_n = weight_{n-1} * q^(2n-1) = q^(n^2)
    cos_a_prev, cos_a = 1.0, ca
    cos_b_prev, cos_b = 1.0, cb
    n = 1
    while True:
        weight *= step_w
        acc += 2.0 * weight * cos_a * cos_b
        if n * n * a > LN_CUT:
            break
        step_w *= q2
        cos_a_prev, cos_a = cos_a, 2.0 * ca * cos_a - cos_a_prev
        cos_b_prev, cos_b = cos_b, 2.0 * cb * cos_b - cos_b_prev
        n += 1
    return acc / depth


@njit(cache=True)
def _concentration_sum(px, py, pz, pr2, depth, qx, qy, qz):
    """Sum over the filaments of exp(-r_h^2 / (2 R^2)) / R^2 * f_z (times m / (2 pi): the concentration)."""
    c = 0.0
    for i in range(px.size):
        ddx = qx - px[i]
        ddy = qy - py[i]
        d2 = ddx * ddx + ddy * ddy
        r2 = pr2[i]
        if d2 < _HORIZONTAL_CUT * r2:
            c += math.exp(-d2 / (2.0 * r2)) / r2 * vertical_factor(qz, pz[i], r2, depth)
    return c


@njit(cache=True)
def _concentration_one(px, py, pz, pr2, mass, depth, qx, qy, qz):
    return _concentration_sum(px, py, pz, pr2, depth, qx, qy, qz) * mass / (2.0 * math.pi)


@njit(cache=True)
def _concentration_points(px, py, pz, pr2, mass, depth, qx, qy, qz):
    out = np.empty(qx.size)
    for k in range(qx.size):
        out[k] = _concentration_sum(px, py, pz, pr2, depth, qx[k], qy[k], qz[k]) * mass / (2.0 * math.pi)
    return out


@njit(cache=True)
def _concentration_splat(px, py, pz, pr2, mass, depth, gx0, gdx, gnx, gy0, gdy, gny, z):
    out = np.zeros((gny, gnx))
    norm = mass / (2.0 * math.pi)
    for i in range(px.size):
        r2 = pr2[i]
        reach = math.sqrt(_HORIZONTAL_CUT * r2)
        ia = max(int(math.ceil((px[i] - reach - gx0) / gdx)), 0)
        ib = min(int(math.floor((px[i] + reach - gx0) / gdx)), gnx - 1)
        ja = max(int(math.ceil((py[i] - reach - gy0) / gdy)), 0)
        jb = min(int(math.floor((py[i] + reach - gy0) / gdy)), gny - 1)
        if ia > ib or ja > jb:
            continue
        amp = norm / r2 * vertical_factor(z, pz[i], r2, depth)
        for j in range(ja, jb + 1):
            ddy = gy0 + j * gdy - py[i]
            for ii in range(ia, ib + 1):
                ddx = gx0 + ii * gdx - px[i]
                d2 = ddx * ddx + ddy * ddy
                if d2 < _HORIZONTAL_CUT * r2:
                    out[j, ii] += amp * math.exp(-d2 / (2.0 * r2))
    return out
