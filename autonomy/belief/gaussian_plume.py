"""Gaussian plume forward model: a continuous point source in a uniform flow, in a water column.

State ``theta = [x_s, y_s, Q, D_y, D_z]`` (m, m, g/s, m^2/s, m^2/s). The flow moves at
``flow_speed_mps`` towards ``flow_direction_rad`` (ENU); the plume extends downstream of the source
and is zero upstream (and singular at the source: downstream distances below ``A_MIN_M`` are
clamped to it). With ``a`` the agent's downstream distance from the source, ``c`` its crosswind
offset, and ``sigma_{y,z}^2 = 2 D_{y,z} a / u``::

    C = Q / (2 pi u sigma_y sigma_z) * exp(-c^2 / (2 sigma_y^2)) * V(sigma_z)
    V = sum_n [ g(z - h - 2nH) + g(z + h - 2nH) ],   g(d) = exp(-d^2 / (2 sigma_z^2))

where ``z`` is the sensor depth, ``h`` the source depth (both below the surface) and ``H`` the water
depth: the images reflect the tracer at the surface and at the bed, so the flux ``u * integral(C dy dz)``
over the water column is exactly ``Q``. C is in g/m^3 for Q in g/s.

Two ways to sum ``V`` are exact to double precision, each fast in its own regime: the image sum
when the plume is thin (few images matter), and its Poisson-dual cosine series when it is thick::

    V = sigma_z sqrt(2 pi) / H * F,   F = 1 + sum_k 2 cos(pi k z / H) cos(pi k h / H) q^(k^2),
    q = exp(-pi^2 sigma_z^2 / (2 H^2))

(``F -> 1`` is the well-mixed, depth-averaged plume). The numba kernel switches at
``sigma_z = SWITCH_SIGMA_FRACTION * H`` and sums a fixed number of terms in each branch, so that its
loops vectorise, with :func:`autonomy.belief.batch_exp.exp_inline` for every ``exp``: ``exp(-E)`` of the
crosswind term for every particle, then one more per thick plume (``q``, then the 15-term series in 30
multiply-adds) and ``len(img_d2)`` (2-4, one fewer when sensor and source are at the same depth) per
thin one. :func:`plume_select` + :func:`plume_evaluate` pay this for the selected particles only;
``dense32.plume_dense32``, for updates that most particles see, evaluates both branches for every
particle without gathers and in float32 (``exp(-E)`` from the float64 pass), to a relative error of a few
1e-7. The numpy reference :func:`concentration_reference` sums the images by brute force and is the oracle.

numba caches each kernel with its own file only: after editing this module or ``batch_exp`` (whose
``exp_inline`` is inlined into the callers), delete the ``*.nbi`` and ``*.nbc`` files in ``__pycache__``
(``make clean``) so that the kernels that call them are rebuilt too.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from autonomy.belief.batch_exp import exp_inline

THETA_NAMES: tuple[str, ...] = ("x_s_m", "y_s_m", "q_gps", "d_y_m2ps", "d_z_m2ps")
X_S, Y_S, Q, D_Y, D_Z = range(5)

SWITCH_SIGMA_FRACTION = 0.2
"""Image sum up to ``sigma_z = 0.2 H`` (a thin plume), cosine series above (a thick plume)."""
TAIL_EXPONENT = 39.0
"""Terms smaller than exp(-39) ~ 1e-17 of the leading one are dropped."""
TAIL_EXPONENT_32 = 18.0
"""In float32 (``dense32``), images below exp(-18) ~ 1.5e-8 of the nearest one (half a float32 ulp is 3e-8)."""
N_SERIES = int(math.floor(math.sqrt(2 * TAIL_EXPONENT) / (math.pi * SWITCH_SIGMA_FRACTION))) + 1
"""Terms k = 1..N_SERIES of the cosine series: beyond, ``q^(k^2) < exp(-TAIL_EXPONENT)`` for a thick plume."""
FLUSH = 1e-150
"""Concentrations (g/m^3) below this count as 0 in the likelihood (no subnormal arithmetic)."""
if N_SERIES != 15:
    raise ImportError(f"series() sums 15 terms, but SWITCH_SIGMA_FRACTION and TAIL_EXPONENT need {N_SERIES}")
SERIES_Q6 = 4.7e-9
"""q above which terms k >= 2 of the series are summed (q^29 > 1e-241: no subnormal products)."""
A_MIN_M = 1e-6
"""Downstream distances in (0, 1 um) are taken as 1 um: the point source is singular at itself."""

# Rows of the per-particle constants table (see particle_constants).
C_XS, C_YS, C_KY, C_KZ, C_PIMG, C_PF, C_GQ, C_ASW = range(8)
N_CONSTANTS = 8


def check_geometry(flow_speed_mps: float, water_depth_m: float, sensor_depth_m: float, source_depth_m: float) -> None:
    """Raise ValueError naming the first bad quantity."""
    if not (math.isfinite(flow_speed_mps) and flow_speed_mps > 0):
        raise ValueError(f"flow_speed_mps must be a positive number, got {flow_speed_mps!r}")
    if not (math.isfinite(water_depth_m) and water_depth_m > 0):
        raise ValueError(f"water_depth_m must be a positive number, got {water_depth_m!r}")
    for name, value in (("sensor_depth_m", sensor_depth_m), ("source_depth_m", source_depth_m)):
        if not (math.isfinite(value) and 0 <= value <= water_depth_m):
            raise ValueError(f"{name} must lie in [0, water_depth_m = {water_depth_m}], got {value!r}")


def as_theta(theta: np.ndarray) -> np.ndarray:
    """``theta`` as a float (N, 5) array, checked: finite, D_y and D_z positive."""
    arr = np.asarray(theta, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 5:
        raise ValueError(f"theta must have rows [x_s, y_s, Q, D_y, D_z] (shape (N, 5) or (5,)), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("theta must be finite")
    if np.any(arr[:, D_Y] <= 0) or np.any(arr[:, D_Z] <= 0):
        raise ValueError("theta: D_y and D_z must be positive")
    return arr


# --------------------------------------------------------------------------- reference (numpy)


def concentration_reference(x_m: float, y_m: float, theta: np.ndarray, *, flow_speed_mps: float,
                            flow_direction_rad: float, water_depth_m: float, sensor_depth_m: float,
                            source_depth_m: float) -> np.ndarray:
    """The model by brute force: every image within 40 sigma_z, in plain numpy. The tests' oracle."""
    check_geometry(flow_speed_mps, water_depth_m, sensor_depth_m, source_depth_m)
    th = as_theta(theta)
    u, depth, z, h = flow_speed_mps, water_depth_m, sensor_depth_m, source_depth_m
    dx, dy = x_m - th[:, X_S], y_m - th[:, Y_S]
    along = dx * math.cos(flow_direction_rad) + dy * math.sin(flow_direction_rad)
    cross = -dx * math.sin(flow_direction_rad) + dy * math.cos(flow_direction_rad)
    down = along > 0
    a = np.where(down, np.maximum(along, A_MIN_M), 1.0)
    sig_y = np.sqrt(2.0 * th[:, D_Y] * a / u)
    sig_z = np.sqrt(2.0 * th[:, D_Z] * a / u)
    n_max = int(math.ceil((2 * depth + 40.0 * float(sig_z[down].max(initial=0.0))) / (2 * depth))) + 1
    n = np.arange(-n_max, n_max + 1)
    images = np.concatenate([h + 2 * n * depth, -h + 2 * n * depth])
    d = z - images[None, :]
    vertical = np.exp(-(d**2) / (2 * sig_z[:, None] ** 2)).sum(axis=1)
    c = th[:, Q] / (2 * np.pi * u * sig_y * sig_z) * np.exp(-(cross**2) / (2 * sig_y**2)) * vertical
    return np.where(down, c, 0.0)


# --------------------------------------------------------------------------- numba kernel


def thin_images(d2: np.ndarray, water_depth_m: float, tail_exponent: float) -> np.ndarray:
    """The squared image offsets ``d2`` (ascending) that a thin plume (``sigma_z <= SWITCH_SIGMA_FRACTION *
    H``) needs to a relative ``exp(-tail_exponent)``: an image with ``d^2 > d_0^2 + 2 tail_exponent
    sigma_z^2`` is below that fraction of the nearest one."""
    return d2[d2 <= d2[0] + 2 * tail_exponent * (SWITCH_SIGMA_FRACTION * water_depth_m) ** 2]


def geometry_tables(water_depth_m: float, sensor_depth_m: float, source_depth_m: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's tables for this geometry: ``(img_d2, coef)``.

    - ``img_d2``: squared offsets ``(z - image)^2``, ascending, of the images a thin plume needs (2-4) to
      ``exp(-TAIL_EXPONENT)`` (:func:`thin_images`).
    - ``coef``: ``2 cos(pi k z / H) cos(pi k h / H)`` for k = 1..N_SERIES of the thick-plume series.
    """
    depth, z, h = water_depth_m, sensor_depth_m, source_depth_m
    n = np.arange(-4, 5)
    images = np.concatenate([h + 2 * n * depth, -h + 2 * n * depth])
    d2 = np.sort((z - images) ** 2)
    img_d2 = thin_images(d2, depth, TAIL_EXPONENT)
    k = np.arange(1, N_SERIES + 1)
    coef = 2.0 * np.cos(np.pi * k * z / depth) * np.cos(np.pi * k * h / depth)
    return img_d2, coef


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def particle_constants(theta_t: np.ndarray, flow_speed_mps: float, water_depth_m: float, out: np.ndarray) -> None:
    """Per-particle constants of the model, rows C_*: with ``a`` the downstream distance and ``c`` the
    crosswind offset, ``E = ky c^2 / a``; thin plume (``a <= asw``): ``C = pimg / a * sum_j exp(-E - kz
    d_j^2 / a)``; thick plume: ``C = pf / sqrt(a) * exp(-E) * F(q)``, ``q = exp(-gq a)``.
    ``theta_t`` is (5, N), ``out`` is (N_CONSTANTS, N)."""
    u, depth = flow_speed_mps, water_depth_m
    sw = SWITCH_SIGMA_FRACTION * depth
    q, dy, dz = theta_t[Q], theta_t[D_Y], theta_t[D_Z]
    ky, kz, pimg, pf, gq, asw = out[C_KY], out[C_KZ], out[C_PIMG], out[C_PF], out[C_GQ], out[C_ASW]
    out[C_XS] = theta_t[X_S]
    out[C_YS] = theta_t[Y_S]
    n = q.shape[0]
    # one output per loop: few enough alias checks for LLVM to vectorise each
    for i in range(n):
        ky[i] = 0.25 * u / dy[i]
    for i in range(n):
        kz[i] = 0.25 * u / dz[i]
    for i in range(n):
        pimg[i] = q[i] / (4.0 * math.pi * math.sqrt(dy[i] * dz[i]))
    for i in range(n):
        pf[i] = q[i] / (depth * math.sqrt(4.0 * math.pi * u * dy[i]))
    for i in range(n):
        gq[i] = math.pi * math.pi * dz[i] / (u * depth * depth)
    for i in range(n):
        asw[i] = 0.5 * u * sw * sw / dz[i]


# Rows of PlumeKernel.geo, written by plume_prepare for every particle.
G_A, G_INV_A, G_E, G_EXP_E, G_BOUND = range(5)
N_GEO = 5
# Rows of PlumeKernel.pack, written by plume_select for the selected particles only.
K_THIN_E, K_THIN_EX, K_THIN_KZA, K_THIN_C, K_THICK_Q, K_THICK_C = range(6)
N_PACK = 6
# Rows of PlumeKernel.scratch32 (float32), written by plume_dense32.
S32_INV_A, S32_A, S32_EXP_E, S32_V, S32_ACC = range(5)
N_SCRATCH32 = 5


class PlumeKernel:
    """The model's tables, per-particle constants and scratch arrays for ``n`` particles in one
    geometry. One evaluation is :func:`plume_prepare` (every particle), :func:`plume_select` (which
    particles, thin or thick) and :func:`plume_evaluate` (their concentrations)."""

    def __init__(self, n: int, *, flow_speed_mps: float, flow_direction_rad: float, water_depth_m: float,
                 sensor_depth_m: float, source_depth_m: float) -> None:
        check_geometry(flow_speed_mps, water_depth_m, sensor_depth_m, source_depth_m)
        self.flow_speed_mps = float(flow_speed_mps)
        self.water_depth_m = float(water_depth_m)
        self.cos_d, self.sin_d = math.cos(flow_direction_rad), math.sin(flow_direction_rad)
        self.img_d2, self.coef = geometry_tables(water_depth_m, sensor_depth_m, source_depth_m)
        self.img32_d2 = thin_images(self.img_d2, water_depth_m, TAIL_EXPONENT_32)  # dense32's images
        self.k = np.empty((N_CONSTANTS, n))
        self.geo = np.empty((N_GEO, n))
        self.pack = np.empty((N_PACK, n))
        self.thin_i = np.empty(n, dtype=np.int64)
        self.thick_i = np.empty(n, dtype=np.int64)
        self.k32 = np.empty((N_CONSTANTS, n), dtype=np.float32)
        self.scratch32 = np.empty((N_SCRATCH32, n), dtype=np.float32)

    def set_particles(self, theta_t: np.ndarray) -> None:
        """Recompute the per-particle constants from ``theta_t`` (5, n)."""
        particle_constants(theta_t, self.flow_speed_mps, self.water_depth_m, self.k)
        self.k32[:] = self.k

    def evaluate(self, x_m: float, y_m: float, out: np.ndarray) -> None:
        """``out`` = C of every particle at ``(x_m, y_m)``."""
        _concentration_all(x_m, y_m, self.cos_d, self.sin_d, self.k, self.img_d2, self.coef, self.geo, self.pack,
                           self.thin_i, self.thick_i, out)

    def evaluate_theta(self, x_m: float, y_m: float, theta_t: np.ndarray, out: np.ndarray) -> None:
        """:meth:`set_particles` ``(theta_t)`` then :meth:`evaluate`, in one call (the same numbers)."""
        _concentration_theta(x_m, y_m, theta_t, self.flow_speed_mps, self.water_depth_m, self.cos_d, self.sin_d,
                             self.k, self.img_d2, self.coef, self.geo, self.pack, self.thin_i, self.thick_i, out)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def plume_prepare(x: float, y: float, cos_d: float, sin_d: float, k: np.ndarray, geo: np.ndarray, lin: float,
                  quad: float, threshold: float) -> int:
    """For every particle, in one branch-free (vectorised) pass, the rows G_* of ``geo``: ``a`` the
    downstream distance of ``(x, y)`` (<= 0 upstream), ``1/a`` (``a`` clamped to ``A_MIN_M``), the crosswind
    exponent E and ``exp(-E)``, and an upper bound ``ub`` of C: each image family sums to at most its largest
    term plus its integral, so ``V <= 2 + sigma_z sqrt(2 pi) / H`` and ``C <= exp(-E) (2 pimg / a + pf /
    sqrt(a))``, with ``1 / sqrt(a) <= (1 + 1/a) / 2``. Returns how many particles :func:`plume_select` will
    select with these ``lin, quad, threshold``."""
    xs, ys, ky, pimg, pf = k[C_XS], k[C_YS], k[C_KY], k[C_PIMG], k[C_PF]
    a, inv_a, e, ex, bound = geo[G_A], geo[G_INV_A], geo[G_E], geo[G_EXP_E], geo[G_BOUND]
    n_keep = 0
    for i in range(xs.shape[0]):
        dx = x - xs[i]
        dy = y - ys[i]
        along = dx * cos_d + dy * sin_d
        c = dy * cos_d - dx * sin_d
        inv = 1.0 / (along if along > A_MIN_M else A_MIN_M)
        ei = ky[i] * c * c * inv
        exi = exp_inline(-ei)
        a[i] = along
        inv_a[i] = inv
        e[i] = ei
        ex[i] = exi
        ub = exi * (2.0 * pimg[i] * inv + 0.5 * pf[i] * (1.0 + inv))
        bound[i] = ub
        n_keep += (along > 0.0) & (ub * (lin + quad * ub) > threshold)
    return n_keep


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def plume_select(k: np.ndarray, geo: np.ndarray, lin: float, quad: float, threshold: float, thin_i: np.ndarray,
                 thick_i: np.ndarray) -> tuple[int, int]:
    """The downstream particles whose bound ``ub`` has ``ub * (lin + quad * ub) > threshold``
    (``threshold < 0``: every downstream particle), thin plumes (``a <= asw``) into ``thin_i`` and
    thick ones into ``thick_i``. Branch-free; returns ``(n_thin, n_thick)``."""
    asw = k[C_ASW]
    a, ub = geo[G_A], geo[G_BOUND]
    n_thin = 0
    n_thick = 0
    for i in range(a.shape[0]):
        keep = (a[i] > 0.0) & (ub[i] * (lin + quad * ub[i]) > threshold)
        thick = a[i] > asw[i]
        thin_i[n_thin] = i
        thick_i[n_thick] = i
        n_thin += keep & ~thick
        n_thick += keep & thick
    return n_thin, n_thick


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def plume_evaluate(n_thin: int, n_thick: int, thin_i: np.ndarray, thick_i: np.ndarray, k: np.ndarray,
                   geo: np.ndarray, img_d2: np.ndarray, coef: np.ndarray, pack: np.ndarray) -> None:
    """The concentrations of the particles ``thin_i[:n_thin]`` and ``thick_i[:n_thick]`` (selected by
    :func:`plume_select`) into ``pack[K_THIN_C, :n_thin]`` and ``pack[K_THICK_C, :n_thick]``. Their
    inputs are first gathered into contiguous rows; then fixed-length loops (vectorised) with
    ``len(img_d2)`` exps per thin plume and one per thick one (``q``, then the series)."""
    kz, pimg, pf, gq = k[C_KZ], k[C_PIMG], k[C_PF], k[C_GQ]
    a, inv_a, e, ex = geo[G_A], geo[G_INV_A], geo[G_E], geo[G_EXP_E]
    thin_e, thin_ex, thin_kza, thin_c = pack[K_THIN_E], pack[K_THIN_EX], pack[K_THIN_KZA], pack[K_THIN_C]
    thick_q, thick_c = pack[K_THICK_Q], pack[K_THICK_C]
    # thin plumes: pimg / a * sum_j exp(-E - kz d_j^2 / a), image by image; an image at the sensor's
    # depth (d = 0: sensor and source at the same depth) contributes exp(-E), already known
    for t in range(n_thin):
        i = thin_i[t]
        thin_e[t] = e[i]
        thin_ex[t] = ex[i] if img_d2[0] == 0.0 else 0.0
        thin_kza[t] = kz[i] * inv_a[i]
        thin_c[t] = pimg[i] * inv_a[i]
    for s in range(1 if img_d2[0] == 0.0 else 0, img_d2.shape[0]):
        d2 = img_d2[s]
        for t in range(n_thin):
            thin_ex[t] += exp_inline(-thin_e[t] - thin_kza[t] * d2)
    for t in range(n_thin):
        thin_c[t] *= thin_ex[t]
    # thick plumes: pf exp(-E) / sqrt(a) * F(q)
    for t in range(n_thick):
        i = thick_i[t]
        thick_q[t] = -gq[i] * a[i]
        thick_c[t] = pf[i] * math.sqrt(inv_a[i]) * ex[i]
    for t in range(n_thick):
        thick_q[t] = exp_inline(thick_q[t])
    c = series_coefficients(coef)
    for t in range(n_thick):
        thick_c[t] *= series(thick_q[t], c)


@njit(cache=True, error_model="numpy", inline="always")
def series_coefficients(coef: np.ndarray) -> tuple:
    """``coef`` as a tuple, to be taken before a loop calling :func:`series`: values in registers,
    which LLVM cannot assume of an array that the loop's stores might alias."""
    return (coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6], coef[7], coef[8], coef[9], coef[10],
            coef[11], coef[12], coef[13], coef[14])


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def series(q: float, coef: tuple) -> float:
    """``F(q) = 1 + sum_{k=1}^{15} coef[k-1] q^(k^2)`` for ``0 <= q < 0.82`` (a thick plume), nested as
    ``1 + q (c_1 + q^3 (c_2 + q^5 (c_3 + ... (c_14 + q^29 c_15))))`` (odd powers summing to k^2): 15
    multiplications for the powers, 15 multiply-adds. Branch-free and free of subnormal numbers: every
    product is at least ``q^29 > 1e-241`` for q > SERIES_Q6; below, the terms k >= 2 (< q^4 < 1e-33) are
    dropped (their powers are 0)."""
    qg = q if q > SERIES_Q6 else 0.0
    q2 = qg * qg
    q3 = qg * q2
    q5 = q3 * q2
    q7 = q5 * q2
    q9 = q7 * q2
    q11 = q9 * q2
    q13 = q11 * q2
    q15 = q13 * q2
    q17 = q15 * q2
    q19 = q17 * q2
    q21 = q19 * q2
    q23 = q21 * q2
    q25 = q23 * q2
    q27 = q25 * q2
    q29 = q27 * q2
    f = coef[13] + q29 * coef[14]
    f = coef[12] + q27 * f
    f = coef[11] + q25 * f
    f = coef[10] + q23 * f
    f = coef[9] + q21 * f
    f = coef[8] + q19 * f
    f = coef[7] + q17 * f
    f = coef[6] + q15 * f
    f = coef[5] + q13 * f
    f = coef[4] + q11 * f
    f = coef[3] + q9 * f
    f = coef[2] + q7 * f
    f = coef[1] + q5 * f
    f = coef[0] + q3 * f
    return 1.0 + q * f


@njit(cache=True, error_model="numpy")
def _concentration_all(x: float, y: float, cos_d: float, sin_d: float, k: np.ndarray, img_d2: np.ndarray,
                       coef: np.ndarray, geo: np.ndarray, pack: np.ndarray, thin_i: np.ndarray,
                       thick_i: np.ndarray, out: np.ndarray) -> None:
    plume_prepare(x, y, cos_d, sin_d, k, geo, 0.0, 0.0, -1.0)  # every downstream particle
    n_thin, n_thick = plume_select(k, geo, 0.0, 0.0, -1.0, thin_i, thick_i)
    plume_evaluate(n_thin, n_thick, thin_i, thick_i, k, geo, img_d2, coef, pack)
    out[:] = 0.0
    for t in range(n_thin):
        out[thin_i[t]] = pack[K_THIN_C, t]
    for t in range(n_thick):
        out[thick_i[t]] = pack[K_THICK_C, t]


@njit(cache=True, error_model="numpy")
def _concentration_theta(x: float, y: float, theta_t: np.ndarray, flow_speed_mps: float, water_depth_m: float,
                         cos_d: float, sin_d: float, k: np.ndarray, img_d2: np.ndarray, coef: np.ndarray,
                         geo: np.ndarray, pack: np.ndarray, thin_i: np.ndarray, thick_i: np.ndarray,
                         out: np.ndarray) -> None:
    particle_constants(theta_t, flow_speed_mps, water_depth_m, k)
    _concentration_all(x, y, cos_d, sin_d, k, img_d2, coef, geo, pack, thin_i, thick_i, out)


def concentration(x_m: float, y_m: float, theta: np.ndarray, *, flow_speed_mps: float, flow_direction_rad: float,
                  water_depth_m: float, sensor_depth_m: float, source_depth_m: float) -> np.ndarray:
    """Concentration (g/m^3) at the sensor at ``(x_m, y_m)`` for each row ``[x_s, y_s, Q, D_y, D_z]`` of
    ``theta`` (shape (N, 5) or (5,)); returns shape (N,). The numba kernel; see the module docstring."""
    th = as_theta(theta)
    kernel = PlumeKernel(th.shape[0], flow_speed_mps=flow_speed_mps, flow_direction_rad=flow_direction_rad,
                         water_depth_m=water_depth_m, sensor_depth_m=sensor_depth_m, source_depth_m=source_depth_m)
    out = np.empty(th.shape[0])
    kernel.evaluate_theta(float(x_m), float(y_m), np.ascontiguousarray(th.T), out)
    return out
