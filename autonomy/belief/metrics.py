"""Belief metrics: what the strategies read off the particle cloud, one documented function each.

All take a :class:`~autonomy.belief.particle_filter.ParticleBelief` ``b``; positions are local ENU
metres, and "left"/"right" are as seen looking downstream (along the flow direction ``u_d``). The
weighted moments behind them come from one numba kernel, :func:`cloud_moments` (vectorised passes over
the cloud: the sums, the centred second moments, the largest log-likelihood), so that a whole
:func:`summary` costs a fraction of one particle-filter update; its numpy reference is in the tests.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from autonomy.belief.gaussian_plume import D_Y, D_Z, X_S, Y_S, Q
from autonomy.belief.particle_filter import ParticleBelief

# Layout of the vector written by cloud_moments.
M_MEAN = 0  # 5 entries: the weighted mean of theta
M_VAR_X, M_VAR_Y, M_MAP = 5, 6, 7  # the weighted variances of x_s and y_s; the MAP particle's index
N_MOMENTS = 8


@njit(cache=True, error_model="numpy", fastmath={"reassoc", "nsz", "nnan", "contract"})
def cloud_moments(theta: np.ndarray, w: np.ndarray, llh: np.ndarray, out: np.ndarray) -> None:
    """The weighted mean of ``theta`` (5, N) with weights ``w`` (any positive scale), the weighted
    variances of its rows X_S and Y_S (centred on that mean) and the index of the first largest ``llh``,
    into ``out`` (rows M_*). Two vectorised passes (the sums, the centred squares), the maximum of ``llh``
    and a scan that stops at it, eight lanes at a time. Everything must be finite (``nnan``)."""
    xs, ys, q, dy, dz = theta[X_S], theta[Y_S], theta[Q], theta[D_Y], theta[D_Z]
    n = w.shape[0]
    total = s_x = s_y = s_q = s_dy = s_dz = 0.0
    for i in range(n):
        wi = w[i]
        total += wi
        s_x += wi * xs[i]
        s_y += wi * ys[i]
        s_q += wi * q[i]
        s_dy += wi * dy[i]
        s_dz += wi * dz[i]
    mx, my = s_x / total, s_y / total
    vx = vy = 0.0
    for i in range(n):
        ex = xs[i] - mx
        ey = ys[i] - my
        vx += w[i] * ex * ex
        vy += w[i] * ey * ey
    top = _largest(llh)
    first = _first_equal(llh, top)
    out[M_MEAN + X_S] = mx
    out[M_MEAN + Y_S] = my
    out[M_MEAN + Q] = s_q / total
    out[M_MEAN + D_Y] = s_dy / total
    out[M_MEAN + D_Z] = s_dz / total
    out[M_VAR_X] = vx / total
    out[M_VAR_Y] = vy / total
    out[M_MAP] = first


_LANES = 8


@njit(cache=True, error_model="numpy", fastmath={"nnan", "contract"}, inline="always")
def _largest(v: np.ndarray) -> float:
    """``max(v)`` by eight independent running maxima (LLVM does not vectorise a floating-point maximum
    reduction for numba, and one running maximum waits on every comparison: 2.3x slower)."""
    n = v.shape[0]
    t0 = t1 = t2 = t3 = t4 = t5 = t6 = t7 = v[0]
    m = n - n % _LANES
    for i in range(0, m, _LANES):
        t0, t1, t2, t3 = max(t0, v[i]), max(t1, v[i + 1]), max(t2, v[i + 2]), max(t3, v[i + 3])
        t4, t5, t6, t7 = max(t4, v[i + 4]), max(t5, v[i + 5]), max(t6, v[i + 6]), max(t7, v[i + 7])
    top = max(max(max(t0, t1), max(t2, t3)), max(max(t4, t5), max(t6, t7)))
    for i in range(m, n):
        top = max(top, v[i])
    return top


@njit(cache=True, error_model="numpy", fastmath={"nnan", "contract"}, inline="always")
def _first_equal(v: np.ndarray, value: float) -> int:
    """The first index ``i`` with ``v[i] == value`` (which must occur): one branch per eight entries."""
    n = v.shape[0]
    i = 0
    while i + _LANES <= n and not ((v[i] == value) | (v[i + 1] == value) | (v[i + 2] == value)
                                   | (v[i + 3] == value) | (v[i + 4] == value) | (v[i + 5] == value)
                                   | (v[i + 6] == value) | (v[i + 7] == value)):
        i += _LANES
    while v[i] != value:
        i += 1
    return i


def moments(b: ParticleBelief) -> np.ndarray:
    """:func:`cloud_moments` of ``b``: a fresh vector, rows M_*."""
    out = np.empty(N_MOMENTS)
    cloud_moments(*b.cloud, out)
    return out


def estimate_mean(b: ParticleBelief) -> np.ndarray:
    """The weighted mean of theta, ``[x_s, y_s, Q, D_y, D_z]``."""
    return moments(b)[M_MEAN:M_MEAN + 5].copy()


def estimate_map(b: ParticleBelief) -> np.ndarray:
    """The particle with the highest posterior density: under the uniform prior, the one whose
    accumulated log-likelihood is highest (a resampled copy inherits its parent's, so this survives
    resampling; among equals, the un-jittered first copy)."""
    return b.particles[int(np.argmax(b.log_likelihoods))].copy()


def uncertainty_m(b: ParticleBelief) -> float:
    """``U_t = sqrt(trace(Sigma_xy))``: the RMS distance of the particles' sources from the mean,
    in metres (the quantity compared with ``theta_1``)."""
    m = moments(b)
    return math.sqrt(m[M_VAR_X] + m[M_VAR_Y])


def source_std_m(b: ParticleBelief) -> tuple[float, float]:
    """The weighted standard deviations of x_s and y_s (ENU), the radii scale of the declaration ellipse."""
    m = moments(b)
    return math.sqrt(m[M_VAR_X]), math.sqrt(m[M_VAR_Y])


def _downstream(b: ParticleBelief, theta: np.ndarray, x_m: float, y_m: float) -> float:
    """The agent's downstream distance from the source of ``theta`` (negative upstream)."""
    if not (math.isfinite(x_m) and math.isfinite(y_m)):
        raise ValueError(f"agent position must be finite, got ({x_m!r}, {y_m!r})")
    u_d = b.search.flow_direction_rad
    return float((x_m - theta[X_S]) * math.cos(u_d) + (y_m - theta[Y_S]) * math.sin(u_d))


def _sigma_y(b: ParticleBelief, theta: np.ndarray, along_m: float) -> float:
    return math.sqrt(2.0 * theta[D_Y] * along_m / b.search.flow_speed_mps) if along_m > 0 else 0.0


def plume_width_m(b: ParticleBelief, x_m: float, y_m: float) -> float:
    """The estimated plume width ``sigma_y = sqrt(2 D_y a / u_s)`` at the agent, ``a`` being its
    downstream distance from the estimated source (weighted mean); 0 upstream of it."""
    theta = estimate_mean(b)
    return _sigma_y(b, theta, _downstream(b, theta, x_m, y_m))


@dataclass(frozen=True)
class PlumeBoundaries:
    """The two estimated plume edges on the crosswind line through the agent.

    ``centre_xy_m`` is where the estimated plume axis crosses that line; the edges lie ``half_width_m``
    to its left and right, where the estimated concentration at the sensor falls to ``tau_d``
    (``half_width_m = sigma_y sqrt(2 ln(C_axis / tau_d))``; 0 where even the axis is below ``tau_d``
    or the line is upstream of the estimated source). ``farther`` names the edge farther from the agent.
    """

    centre_xy_m: tuple[float, float]
    half_width_m: float
    centreline_gpm3: float
    left_xy_m: tuple[float, float]
    right_xy_m: tuple[float, float]
    left_distance_m: float
    right_distance_m: float
    farther: str

    @property
    def farther_xy_m(self) -> tuple[float, float]:
        return self.left_xy_m if self.farther == "left" else self.right_xy_m

    @property
    def farther_distance_m(self) -> float:
        return self.left_distance_m if self.farther == "left" else self.right_distance_m


def plume_boundaries(b: ParticleBelief, x_m: float, y_m: float) -> PlumeBoundaries:
    """The estimated plume edges crosswind of the agent at ``(x_m, y_m)``, their distances from it
    and which is farther (ties: left), from the weighted-mean estimate of theta."""
    return _boundaries(b, estimate_mean(b), x_m, y_m)


def _boundaries(b: ParticleBelief, theta: np.ndarray, x_m: float, y_m: float) -> PlumeBoundaries:
    along = _downstream(b, theta, x_m, y_m)
    u_d = b.search.flow_direction_rad
    ux, uy = math.cos(u_d), math.sin(u_d)
    cx, cy = float(theta[X_S] + along * ux), float(theta[Y_S] + along * uy)
    c_axis = 0.0
    half = 0.0
    if along > 0:
        c_axis = b.predict_one(cx, cy, theta)
        tau = b.search.tau_d_gpm3
        if c_axis > tau:
            half = _sigma_y(b, theta, along) * math.sqrt(2.0 * math.log(c_axis / tau))
    left = (cx - half * uy, cy + half * ux)
    right = (cx + half * uy, cy - half * ux)
    d_left = math.hypot(left[0] - x_m, left[1] - y_m)
    d_right = math.hypot(right[0] - x_m, right[1] - y_m)
    return PlumeBoundaries(centre_xy_m=(cx, cy), half_width_m=half, centreline_gpm3=c_axis, left_xy_m=left,
                           right_xy_m=right, left_distance_m=d_left, right_distance_m=d_right,
                           farther="left" if d_left >= d_right else "right")


@dataclass(frozen=True)
class BeliefSummary:
    """Everything above at one agent position, for decision records (``as_dict`` for JSON)."""

    agent_xy_m: tuple[float, float]
    mean: tuple[float, ...]
    map: tuple[float, ...]
    uncertainty_m: float
    source_std_m: tuple[float, float]
    plume_width_m: float
    boundaries: PlumeBoundaries
    ess: float
    n_updates: int
    n_rejected: int
    n_resamples: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def summary(b: ParticleBelief, x_m: float, y_m: float) -> BeliefSummary:
    """All the metrics of ``b`` for an agent at ``(x_m, y_m)``, from one :func:`cloud_moments`."""
    m = moments(b)
    theta = m[M_MEAN:M_MEAN + 5]
    var_x, var_y, i_map = m[M_VAR_X], m[M_VAR_Y], int(m[M_MAP])
    return BeliefSummary(
        agent_xy_m=(float(x_m), float(y_m)), mean=tuple(theta.tolist()), map=tuple(b.cloud[0][:, i_map].tolist()),
        uncertainty_m=math.sqrt(var_x + var_y), source_std_m=(math.sqrt(var_x), math.sqrt(var_y)),
        plume_width_m=_sigma_y(b, theta, _downstream(b, theta, x_m, y_m)), boundaries=_boundaries(b, theta, x_m, y_m),
        ess=b.ess, n_updates=b.n_updates, n_rejected=b.n_rejected, n_resamples=b.n_resamples)
