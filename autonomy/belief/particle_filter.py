"""Particle filter over the source parameters theta = [x_s, y_s, Q, D_y, D_z].

``N`` particles are drawn from the uniform prior of :class:`autonomy.config.SearchParams` (the
paper's Table 1) and weighted by every accepted 2 Hz reading. Likelihoods, each up to a factor
common to all particles:

- ``"gaussian"`` (the paper's): ``p(z | theta) ~ exp(-(z - C(theta))^2 / (2 sigma_m^2))``;
- ``"censored"``: a reading below ``tau_d`` counts only as "no detection",
  ``p = P_m + (1 - P_m) Phi((tau_d - C) / sigma_m)`` (the plume may be there but unseen with
  probability ``P_m``); readings at or above ``tau_d`` use the Gaussian;
- ``"intermittent"``: a filament plume, seen at the probe only a fraction ``1 - P_m`` of the time
  (with the same mean): ``p = P_m N(z; 0, sigma_m) + (1 - P_m) N(z; C / (1 - P_m), sigma_m)``. A
  reading of ~0 inside a modelled plume costs at most ``-log P_m``, and a detection is explained by
  a filament of ``C / (1 - P_m)``, not by ``C`` itself. Measured (kinematic, hybrid and
  fast_cognitive): on mondego no better than the Gaussian at the same sigma_m; on s3 much worse.
- ``"detection"``: only whether a reading reaches ``tau_d`` counts, as a Poisson encounter with
  filaments whose rate is proportional to the modelled mean (the "hits" of Vergassola et al. 2007):
  ``p(z >= tau_d | C) = 1 - (1 - eps) exp(-C / c_0)``, ``p(z < tau_d | C) = (1 - eps) exp(-C / c_0)``,
  ``c_0`` ``detection_scale_gpm3``, ``eps`` ``false_alarm_probability`` (a detection where the model puts
  no plume). A time-averaged model cannot say how high a filament reads, only how often one comes.

Weights live as log-weights. One update adds to each log-weight its log-likelihood relative to
that of a particle predicting ``C = 0``, so particles that cannot see the reading (upstream of the
agent, or far crosswind) get exactly 0 and are skipped: a cheap upper bound of C rules out every
particle whose change would be below ``DELTA_SKIP``. The model is float64 for the selected particles
one by one and, when more than ``DENSE_FRACTION`` of them see the reading, float32 in one dense pass
(``plume_dense32``: C to a few 1e-7, half the time); gains and log-weights are float64. The linear weights
``exp(logw - shift)`` are refreshed only where a log-weight changed (or, after a dense pass, all at once in
a vectorised pass, to the same numbers), their sums kept for the normalisation and the effective sample
size, and the cloud is re-based on its largest log-weight only when the weights drift towards overflow
or underflow ("lazy normalisation"). When the effective sample size falls
below ``resample_ess_fraction * N`` the cloud is resampled systematically and regularised as in the
regularised particle filter (Musso, Oudjane and Le Gland 2001) with Liu and West's (2001) shrinkage:
every copy of a particle p becomes ``a p + (1 - a) m + h L e``, m and L L^T the weighted cloud's own
mean and covariance, e standard normals, h ``kernel_bandwidth`` (0.5, as advised for multimodal
densities) times the optimal bandwidth for a Gaussian density from N particles in 5 dimensions
(0.365 for N = 5000) and a = sqrt(1 - h^2), so that the new cloud has the old one's mean and
covariance (a plain kernel would widen it by 1 + h^2 at every resampling, and resampling follows
most detections), reflected into the prior box. When one reading has left fewer effective particles
than the resampling threshold (in the extreme, one particle with all the weight and a covariance of zero) the
covariance is taken with the weights tempered, ``w^beta``, until they count that many
(:func:`kernel_weights`). The jitter is as wide as the belief itself, whatever the
scenario's likelihood: no fixed floor, and a cloud that the readings narrow keeps a proportionate
spread instead of collapsing onto copies of one particle. The jitter forgets old readings, so the strong
ones are remembered as a bound: a reading of ``STRONG_SIGMAS`` sigma_m or more rules out every source
downflow of it (the model's plume is 0 upflow of its source), and a kernel move across the most upflow
such bound is undone (:func:`keep_upflow`).

``search.resample_move = "metropolis"`` moves the copies differently (resample-move, Gilks and Berzuini
2001): a Gaussian random-walk step with the same kernel's covariance, accepted by Metropolis-Hastings on
the likelihood of every reading so far (kept for it), so that no move forgets a reading and every
particle's log-likelihood is that of all the readings at its own parameters. It converges where the
kernel's forgetting keeps the cloud open, and on the scenarios that is measured worse: the misspecified
model's exact posterior is confidently wrong by 5-22 m on mondego (``docs/calibration.md``, session 15).

All randomness comes from the numpy ``Generator`` given at construction (numba draws from it
inside the kernels with numpy's own stream), so a run is reproducible bit for bit. Readings that
are NaN, infinite or negative are rejected and counted, not applied.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from autonomy.belief.batch_exp import exp_batch, exp_inline
from autonomy.belief.dense32 import plume_dense32
from autonomy.belief.gaussian_plume import (
    D_Y,
    D_Z,
    FLUSH,
    K_THICK_C,
    K_THIN_C,
    PlumeKernel,
    as_theta,
    plume_evaluate,
    plume_prepare,
    plume_select,
)
from autonomy.config import LIKELIHOODS, SearchParams

DELTA_SKIP = 1e-12
"""A particle whose log-weight would change by less than this is not updated."""
DENSE_FRACTION = 0.2
"""When more than this fraction of the particles see a reading, they are updated densely: the float32 pass
over all N costs about what the gathered float64 pass costs for a fifth of them (session 17: the Q = 20
stream of ``benchmarks.belief``, 40 % seen on average, 25.3 -> 20.7 us per update from 0.7 to 0.2; flat
from 0.35 to 0.1)."""
_REBASE_HIGH = 1e100  # the linear weights are re-based on the log-weights when their sum leaves this range
_REBASE_LOW = 1e-100
_INV_SQRT_2PI = 0.3989422804014327

# Layout of the parameter vector handed to the kernel.
P_SIGMA, P_TAU, P_PMISS, P_MODE, P_LOG_P0, P_C0, P_EPS = range(7)
N_PARAMS = 7
# Layout of the state vector.
S_SHIFT, S_SUM_W, S_SUM_W2 = range(3)


@njit(cache=True, error_model="numpy", fastmath={"reassoc", "nsz", "contract"})
def weight_sums(w: np.ndarray, state: np.ndarray) -> None:
    """Store sum(w) and sum(w^2) in ``state`` (a vectorised reduction)."""
    s1 = 0.0
    s2 = 0.0
    for i in range(w.shape[0]):
        s1 += w[i]
        s2 += w[i] * w[i]
    state[S_SUM_W] = s1
    state[S_SUM_W2] = s2


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def rebase(logw: np.ndarray, w: np.ndarray, state: np.ndarray) -> None:
    """Recompute every linear weight ``exp(logw - shift)`` with ``shift`` the largest log-weight."""
    shift = logw.max()
    state[S_SHIFT] = shift
    for i in range(logw.shape[0]):
        w[i] = exp_inline(logw[i] - shift)
    weight_sums(w, state)


@njit(cache=True, error_model="numpy")
def censored_gain(c: float, par: np.ndarray) -> float:
    """log p(no detection | C = c) - log p(no detection | C = 0) of the censored likelihood."""
    pm = par[P_PMISS]
    p = pm + (1.0 - pm) * 0.5 * math.erfc((c - par[P_TAU]) / (par[P_SIGMA] * math.sqrt(2.0)))
    return math.log(p) - par[P_LOG_P0]


@njit(cache=True, error_model="numpy")
def intermittent_gain(c: float, z: float, par: np.ndarray) -> float:
    """log p(z | C = c) - log p(z | C = 0) of the intermittent likelihood (exact for any size of the
    Gaussian exponent: the larger mixture term is factored out)."""
    pm = par[P_PMISS]
    sigma = par[P_SIGMA]
    m = c / (1.0 - pm)  # the concentration in a filament
    x = m * (2.0 * z - m) / (2.0 * sigma * sigma)
    if x > 0.0:
        return x + math.log((1.0 - pm) + pm * math.exp(-x))
    return math.log(pm + (1.0 - pm) * math.exp(x))


@njit(cache=True, error_model="numpy")
def detection_gain(c: float, detected: bool, par: np.ndarray) -> float:
    """log p(z | C = c) - log p(z | C = 0) of the detection likelihood: ``-c / c_0`` for a reading below
    tau_d, ``log(1 + (1 - eps) (1 - exp(-c / c_0)) / eps)`` for one at or above it."""
    x = c / par[P_C0]
    if not detected:
        return -x
    eps = par[P_EPS]
    return math.log1p(-(1.0 - eps) / eps * math.expm1(-x))


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _apply_gains(ids: np.ndarray, gains: np.ndarray, count: int, shift: float, logw: np.ndarray, w: np.ndarray,
                 llh: np.ndarray) -> None:
    """Add ``gains[:count]`` to the log-weights of particles ``ids[:count]``; refresh their weights.
    ``gains`` is overwritten (the exponentials are taken in a contiguous, vectorised pass)."""
    for t in range(count):
        i = ids[t]
        lw = logw[i] + gains[t]
        logw[i] = lw
        llh[i] += gains[t]
        gains[t] = lw - shift
    exp_batch(gains, count)
    for t in range(count):
        w[ids[t]] = gains[t]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _apply_dense(c: np.ndarray, z: float, mode: int, par: np.ndarray, shift: float, logw: np.ndarray, w: np.ndarray,
                 llh: np.ndarray) -> None:
    """Add the gains of the concentrations ``c`` (0 where a particle is not updated) to every log-weight
    and refresh every weight; the Gaussian gain in the same pass (the numbers of :func:`_gains`)."""
    if mode == 0:
        half_inv_var = 1.0 / (2.0 * par[P_SIGMA] * par[P_SIGMA])
        for i in range(logw.shape[0]):
            ct = c[i] if c[i] > FLUSH else 0.0
            gain = ct * (2.0 * z - ct) * half_inv_var
            lw = logw[i] + gain
            logw[i] = lw
            llh[i] += gain
            w[i] = exp_inline(lw - shift)
        return
    _gains(c, logw.shape[0], z, mode, par)
    for i in range(logw.shape[0]):
        lw = logw[i] + c[i]
        logw[i] = lw
        llh[i] += c[i]
        w[i] = exp_inline(lw - shift)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _gains(c: np.ndarray, count: int, z: float, mode: int, par: np.ndarray) -> None:
    """Replace the concentrations ``c[:count]`` by their log-likelihood gains: ``mode`` 0 Gaussian,
    1 censored (a reading below tau_d), 2 intermittent, 3 detection."""
    if mode == 3:
        detected = z >= par[P_TAU]
        for t in range(count):
            c[t] = detection_gain(c[t] if c[t] > FLUSH else 0.0, detected, par)
    elif mode == 1:
        for t in range(count):
            c[t] = censored_gain(c[t] if c[t] > FLUSH else 0.0, par)
    elif mode == 2:
        for t in range(count):
            c[t] = intermittent_gain(c[t] if c[t] > FLUSH else 0.0, z, par)
    else:
        half_inv_var = 1.0 / (2.0 * par[P_SIGMA] * par[P_SIGMA])
        for t in range(count):
            ct = c[t] if c[t] > FLUSH else 0.0
            c[t] = ct * (2.0 * z - ct) * half_inv_var


@njit(cache=True, error_model="numpy")
def reading_mode(z: float, par: np.ndarray) -> int:
    """The likelihood a reading ``z`` is weighed by (:func:`_gains`' ``mode``): the belief's, except that the
    censored likelihood's detections (``z >= tau_d``) are Gaussian."""
    mode = int(par[P_MODE])
    return 0 if mode == 1 and z >= par[P_TAU] else mode


@njit(cache=True, error_model="numpy")
def gain_bound(z: float, mode: int, par: np.ndarray) -> tuple[float, float]:
    """``(lin, quad)`` with ``|gain| <= ub * (lin + quad * ub)`` for every modelled concentration ``C <= ub``
    of a reading ``z`` under ``mode``: what lets :func:`plume_prepare` skip the particles that cannot see it."""
    sigma = par[P_SIGMA]
    pm = par[P_PMISS]
    if mode == 1:
        return (1.0 - pm) * _INV_SQRT_2PI / (sigma * pm), 0.0
    if mode == 2:  # |gain| <= |x| with the filament concentration C / (1 - P_m)
        return z / ((1.0 - pm) * sigma * sigma), 1.0 / (2.0 * (1.0 - pm) * (1.0 - pm) * sigma * sigma)
    if mode == 3:  # |gain| <= C / c_0, and log(1 + a (1 - e^-x)) <= a x for a detection
        eps = par[P_EPS]
        return ((1.0 - eps) / eps if z >= par[P_TAU] else 1.0) / par[P_C0], 0.0
    return z / (sigma * sigma), 1.0 / (2.0 * sigma * sigma)


@njit(cache=True, error_model="numpy")
def likelihood_update(x: float, y: float, z: float, par: np.ndarray, cos_d: float, sin_d: float, k: np.ndarray,
                      img_d2: np.ndarray, img32_d2: np.ndarray, coef: np.ndarray, geo: np.ndarray, pack: np.ndarray,
                      thin_i: np.ndarray, thick_i: np.ndarray, k32: np.ndarray, scratch32: np.ndarray,
                      logw: np.ndarray, w: np.ndarray, llh: np.ndarray, state: np.ndarray) -> int:
    """Apply one reading ``z`` taken at ``(x, y)`` and refresh the weight sums; returns how many particles
    could see the reading (were updated). The plume arrays are a :class:`PlumeKernel`'s (``img32_d2`` the
    images the float32 dense pass needs)."""
    n = logw.shape[0]
    mode = reading_mode(z, par)
    censored = mode == 1
    lin, quad = gain_bound(z, mode, par)
    n_keep = plume_prepare(x, y, cos_d, sin_d, k, geo, lin, quad, DELTA_SKIP)
    shift = state[S_SHIFT]
    if not censored and n_keep > DENSE_FRACTION * n:
        # enough particles see the reading: the model (in float32) and the weights (float64) densely
        c = pack[K_THICK_C]
        plume_dense32(k32, geo, img32_d2, coef, lin, quad, DELTA_SKIP, scratch32, c)
        _apply_dense(c, z, mode, par, shift, logw, w, llh)
    else:
        n_thin, n_thick = plume_select(k, geo, lin, quad, DELTA_SKIP, thin_i, thick_i)
        plume_evaluate(n_thin, n_thick, thin_i, thick_i, k, geo, img_d2, coef, pack)
        for ids, c, count in ((thin_i, pack[K_THIN_C], n_thin), (thick_i, pack[K_THICK_C], n_thick)):
            _gains(c, count, z, mode, par)
            _apply_gains(ids, c, count, shift, logw, w, llh)
    weight_sums(w, state)
    if not _REBASE_LOW <= state[S_SUM_W] <= _REBASE_HIGH:
        rebase(logw, w, state)
    return n_keep


@njit(cache=True, error_model="numpy")
def systematic_parents(w: np.ndarray, u: float, parent: np.ndarray) -> None:
    """Systematic resampling: ``parent[m]`` is the first index whose cumulative weight reaches
    ``(u + m) * sum(w) / N``, never a particle of zero weight; ``u`` in [0, 1)."""
    n = w.shape[0]
    total = 0.0
    last = 0
    for i in range(n):
        total += w[i]
        if w[i] > 0.0:
            last = i
    step = total / n
    j = 0
    cum = w[0]
    for m in range(n):
        target = (u + m) * step
        while cum < target and j < last:
            j += 1
            cum += w[j]
        parent[m] = j


BETA_TOLERANCE = 1e-12
""":func:`kernel_weights` stops when Newton's next step in ``beta`` would be smaller than this."""
_MAX_ITERATIONS = 200  # the bisection safeguard alone halves (0, 1) to below BETA_TOLERANCE in 40


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _tempered(logw: np.ndarray, top: float, beta: float, out: np.ndarray) -> None:
    """``out = exp(beta (logw - top))`` by :func:`exp_inline` (vectorised; its rounding trick must not be
    compiled with ``reassoc``, hence a loop of its own)."""
    for i in range(logw.shape[0]):
        out[i] = exp_inline(beta * (logw[i] - top))


@njit(cache=True, error_model="numpy", fastmath={"reassoc", "nsz", "contract"})
def _log_ess_and_slope(logw: np.ndarray, top: float, v: np.ndarray) -> tuple[float, float]:
    """``log ESS`` of the weights ``v`` = ``exp(beta (logw - top))`` and its derivative in ``beta``:
    ``2 log s1 - log s2`` and ``2 (m1 / s1 - m2 / s2)``, ``m`` the sums weighted by ``logw - top``."""
    s1 = 0.0
    s2 = 0.0
    m1 = 0.0
    m2 = 0.0
    for i in range(logw.shape[0]):
        vi = v[i]
        dv = (logw[i] - top) * vi if vi > 0.0 else 0.0  # a log-weight of -inf: no weight, no moment
        s1 += vi
        s2 += vi * vi
        m1 += dv
        m2 += dv * vi
    return 2.0 * math.log(s1) - math.log(s2), 2.0 * (m1 / s1 - m2 / s2)


def kernel_weights(logw: np.ndarray, ess_min: float, out: np.ndarray) -> float:
    """The weights the regularisation kernel's covariance is taken with: ``out = exp(beta (logw - max))``,
    with ``beta`` = 1 when those weights have an effective sample size of at least ``ess_min``, else the
    ``beta`` in (0, 1) that gives them ``ess_min`` (to ``BETA_TOLERANCE``): when one reading left nearly all
    the weight on a few particles, their own covariance is ~0, and the kernel is instead as wide as the
    cloud was with that reading's weight flattened. Returns ``beta``.

    ``log ESS`` falls with ``beta`` from ``log N`` at 0; its root is found by Newton's method from
    ``beta`` = 1, safeguarded by bisection (a step that leaves the bracket is replaced by the bracket's
    midpoint), each iterate two vectorised passes (the tempered weights, then ``log ESS`` and its slope):
    3-5 iterates on the 23 resamplings of ``benchmarks.belief`` (the tests compare ``beta`` with a plain bisection
    that evaluates every one of its 40 steps by libm's ``exp``, and ``out``'s ESS with ``ess_min``). ``out``
    holds the weights at the returned ``beta``.

    The iteration is Python calling the two kernels, not a kernel calling them: compiled inside a caller, the
    reassociated sums of :func:`_log_ess_and_slope` can be vectorised in another order than compiled alone,
    and a caller loaded from numba's cache and one compiled afresh then differ in the last bits (measured:
    a mission on a fresh cache and its replay on the cached kernels disagreed at the 1e-14 level). Each
    kernel called from Python is compiled alone, the same code whether fresh or cached."""
    top = float(logw.max())
    target = math.log(ess_min)
    lo, hi = 0.0, 1.0
    beta = 1.0
    for _ in range(_MAX_ITERATIONS):
        _tempered(logw, top, beta, out)
        h, g = _log_ess_and_slope(logw, top, out)
        h -= target
        if h >= 0.0:
            if beta == 1.0:
                return 1.0
            lo = beta
        else:
            hi = beta
        step = beta - h / g if g < 0.0 else math.nan
        if abs(step - beta) <= BETA_TOLERANCE:  # Newton has converged (h == 0 included)
            break
        if not (lo < step < hi):
            step = 0.5 * (lo + hi)
            if hi - lo <= BETA_TOLERANCE:  # the bracket has
                break
        beta = step
    return beta


@njit(cache=True, error_model="numpy", fastmath={"reassoc", "nsz", "contract"})
def weighted_moments(theta: np.ndarray, w: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> None:
    """The weighted mean (d,) and covariance (d, d) of the particles ``theta`` (d, N) with weights ``w``."""
    n, n_dim = w.shape[0], theta.shape[0]
    total = 0.0
    for i in range(n):
        total += w[i]
    for a in range(n_dim):
        s = 0.0
        for i in range(n):
            s += w[i] * theta[a, i]
        mean[a] = s / total
    for a in range(n_dim):
        for b in range(a, n_dim):
            s = 0.0
            for i in range(n):
                s += w[i] * (theta[a, i] - mean[a]) * (theta[b, i] - mean[b])
            cov[a, b] = cov[b, a] = s / total


def optimal_bandwidth(n: int, n_dim: int) -> float:
    """The bandwidth of a Gaussian kernel that minimises the mean integrated squared error of a density
    estimate from ``n`` samples when the density is Gaussian: (4 / (n (d + 2)))^(1 / (d + 4)), in units
    of the samples' own standard deviations (Musso, Oudjane and Le Gland 2001, the regularised particle
    filter)."""
    return (4.0 / (n * (n_dim + 2.0))) ** (1.0 / (n_dim + 4.0))


@njit(cache=True, error_model="numpy")
def kernel_factor(cov: np.ndarray, bandwidth: float) -> np.ndarray:
    """A matrix ``A`` with ``A A^T = bandwidth^2 cov``, also for a singular covariance (a component with no
    spread gets none): the eigen-decomposition of the correlation matrix (LAPACK's, as numpy's), negative
    round-off clipped."""
    n_dim = cov.shape[0]
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    scale = np.where(sd > 0.0, sd, 1.0)
    corr = cov / np.outer(scale, scale)
    values, vectors = np.linalg.eigh(corr)
    root = vectors * np.sqrt(np.maximum(values, 0.0))
    return np.ascontiguousarray(bandwidth * sd.reshape(n_dim, 1) * root)


@njit(cache=True, error_model="numpy")
def _pick_parents(w: np.ndarray, u: float, parent: np.ndarray, llh: np.ndarray, llh_new: np.ndarray) -> None:
    """Systematic parents of the weights ``w`` (``u`` in [0, 1)) into ``parent``; ``llh`` takes its parents'
    values in place (``llh_new`` scratch)."""
    systematic_parents(w, u, parent)
    for m in range(w.shape[0]):
        llh_new[m] = llh[parent[m]]
    llh[:] = llh_new


@njit(cache=True, error_model="numpy")
def resample(theta: np.ndarray, llh: np.ndarray, w: np.ndarray, rng: np.random.Generator, shrink: float,
             mean: np.ndarray, factor: np.ndarray, bounds: np.ndarray, parent: np.ndarray, theta_new: np.ndarray,
             llh_new: np.ndarray) -> None:
    """Systematic resampling of ``theta`` (d, N) and ``llh`` in place by the weights ``w``; every copy of a
    parent p becomes ``shrink p + (1 - shrink) mean + factor @ e`` (``mean`` (d,), ``factor`` (d, d), ``e``
    d standard normals drawn particle by particle), reflected into ``bounds`` ((2, d): low, high). Draws
    one uniform, then d N normals into ``theta_new`` (scratch, as are ``parent`` and ``llh_new``): normal k
    of particle m goes to ``theta_new[k, m]``, so that each coordinate's jitter is a loop over contiguous rows
    (vectorised; every element summed in the same order as particle by particle)."""
    n = w.shape[0]
    n_dim = theta.shape[0]
    _pick_parents(w, rng.random(), parent, llh, llh_new)
    for m in range(n):
        for k in range(n_dim):
            theta_new[k, m] = rng.standard_normal()
    row_new = llh_new  # free again: llh is done
    for d in range(n_dim):
        row = theta[d]
        lo, hi = bounds[0, d], bounds[1, d]
        centre = (1.0 - shrink) * mean[d]
        for m in range(n):
            row_new[m] = 0.0
        for k in range(n_dim):
            f, e = factor[d, k], theta_new[k]
            for m in range(n):
                row_new[m] += f * e[m]
        for m in range(n):
            v = shrink * row[parent[m]] + centre + row_new[m]
            v = 2.0 * lo - v if v < lo else (2.0 * hi - v if v > hi else v)
            row_new[m] = lo if v < lo else (hi if v > hi else v)
        row[:] = row_new


STRONG_SIGMAS = 3.0
"""A reading of at least this many sigma_m is one that a particle predicting 0 there explains with a
likelihood ratio below exp(-STRONG_SIGMAS^2 / 2) (1 %): the posterior has (almost) no mass on sources
downflow of where it was taken, since the model's plume is 0 upflow of its source."""


@njit(cache=True, error_model="numpy")
def keep_upflow(theta: np.ndarray, parent: np.ndarray, old_xy: np.ndarray, cos_d: float, sin_d: float,
                bound: float) -> None:
    """Undo the kernel's move of every source ``theta[0:2]`` it took downflow of ``bound`` (its along-flow
    coordinate above it): that copy keeps its parent's position ``old_xy[:, parent]``. The support of
    the strong readings is the target's, so this is the Metropolis step of a symmetric move onto it
    (accept inside, stay outside); the kernel's jitter forgets old readings, this keeps what the strong
    ones ruled out (the upwind constraint of Li et al. 2011)."""
    for m in range(theta.shape[1]):
        if theta[0, m] * cos_d + theta[1, m] * sin_d > bound:
            theta[0, m] = old_xy[0, parent[m]]
            theta[1, m] = old_xy[1, parent[m]]


@njit(cache=True, error_model="numpy")
def resample_copies(theta: np.ndarray, llh: np.ndarray, w: np.ndarray, u: float, parent: np.ndarray,
                    theta_new: np.ndarray, llh_new: np.ndarray) -> None:
    """Systematic resampling of ``theta`` (d, N) and ``llh`` in place by the weights ``w`` (``u`` in [0, 1)),
    the copies unmoved; ``parent``, ``theta_new`` and ``llh_new`` are scratch."""
    _pick_parents(w, u, parent, llh, llh_new)
    n = w.shape[0]
    for d in range(theta.shape[0]):
        for m in range(n):
            theta_new[d, m] = theta[d, parent[m]]
    theta[:] = theta_new


@njit(cache=True, error_model="numpy")
def propose(theta: np.ndarray, rng: np.random.Generator, factor: np.ndarray, bounds: np.ndarray,
            proposal: np.ndarray, inside: np.ndarray) -> None:
    """A Gaussian random-walk step for every particle: ``proposal = theta + factor @ e``, ``e`` d standard
    normals drawn particle by particle. ``inside[m]`` says whether proposal m lies in ``bounds`` ((2, d):
    low, high), where the prior is; one outside is replaced by its particle (the move will be rejected)."""
    n_dim, n = theta.shape
    e = np.empty(n_dim)
    for m in range(n):
        for d in range(n_dim):
            e[d] = rng.standard_normal()
        ok = True
        for d in range(n_dim):
            s = 0.0
            for j in range(n_dim):
                s += factor[d, j] * e[j]
            v = theta[d, m] + s
            proposal[d, m] = v
            ok = ok and bounds[0, d] <= v <= bounds[1, d]
        inside[m] = ok
        if not ok:
            for d in range(n_dim):
                proposal[d, m] = theta[d, m]


@njit(cache=True, error_model="numpy")
def history_log_likelihoods(history: np.ndarray, count: int, par: np.ndarray, cos_d: float, sin_d: float,
                            k: np.ndarray, img_d2: np.ndarray, coef: np.ndarray, geo: np.ndarray, pack: np.ndarray,
                            thin_i: np.ndarray, thick_i: np.ndarray, out: np.ndarray) -> None:
    """``out[i]``: the log-likelihood of the readings ``history[:, :count]`` (rows x, y, z) for the particle
    whose model constants are column i of ``k`` (a :class:`PlumeKernel`'s arrays), relative to a particle
    predicting no tracer: what :func:`likelihood_update` adds up reading by reading, all at once (float64,
    the particles that cannot see a reading skipped)."""
    out[:] = 0.0
    for j in range(count):
        x, y, z = history[0, j], history[1, j], history[2, j]
        mode = reading_mode(z, par)
        lin, quad = gain_bound(z, mode, par)
        plume_prepare(x, y, cos_d, sin_d, k, geo, lin, quad, DELTA_SKIP)
        n_thin, n_thick = plume_select(k, geo, lin, quad, DELTA_SKIP, thin_i, thick_i)
        plume_evaluate(n_thin, n_thick, thin_i, thick_i, k, geo, img_d2, coef, pack)
        for ids, c, count_sel in ((thin_i, pack[K_THIN_C], n_thin), (thick_i, pack[K_THICK_C], n_thick)):
            _gains(c, count_sel, z, mode, par)
            for t in range(count_sel):
                out[ids[t]] += c[t]


@njit(cache=True, error_model="numpy")
def metropolis_accept(theta: np.ndarray, llh: np.ndarray, proposal: np.ndarray, llh_proposal: np.ndarray,
                      inside: np.ndarray, rng: np.random.Generator) -> int:
    """Accept each proposal m inside the prior with probability ``min(1, exp(llh_proposal[m] - llh[m]))``
    (one uniform per particle, drawn in order): ``theta`` and ``llh`` take it in place. The prior is uniform
    and the step symmetric, so this is Metropolis-Hastings on the posterior. Returns how many moved."""
    moved = 0
    for m in range(llh.shape[0]):
        u = rng.random()
        if inside[m] and math.log(u) < llh_proposal[m] - llh[m]:
            for d in range(theta.shape[0]):
                theta[d, m] = proposal[d, m]
            llh[m] = llh_proposal[m]
            moved += 1
    return moved


class ParticleBelief:
    """The belief ``b_t`` over theta: ``search.n_particles`` weighted particles.

    ``water_depth_m``, ``sensor_depth_m`` and ``source_depth_m`` (below the surface) fix the vertical
    geometry of the plume model; the flow speed and direction are ``search.flow_speed_mps`` and
    ``search.flow_direction_rad``. ``rng`` is the episode's "filter" generator.
    """

    def __init__(self, search: SearchParams, *, water_depth_m: float, sensor_depth_m: float, source_depth_m: float,
                 rng: np.random.Generator, likelihood: str | None = None) -> None:
        likelihood = search.likelihood if likelihood is None else likelihood
        if likelihood not in LIKELIHOODS:
            raise ValueError(f"likelihood must be one of {', '.join(LIKELIHOODS)}, got {likelihood!r}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        for name, ok in (("miss_probability", 0 < search.miss_probability <= 1),
                         ("false_alarm_probability", 0 < search.false_alarm_probability <= 1),
                         ("detection_scale_gpm3", search.detection_scale_gpm3 > 0),
                         ("n_particles", search.n_particles >= 1), ("kernel_bandwidth", search.kernel_bandwidth >= 0)):
            if not ok:
                raise ValueError(f"search.{name} out of range: {getattr(search, name)!r}")
        n = search.n_particles
        self._kernels: dict[int, PlumeKernel] = {}
        self._out_one = np.empty(1)
        self._plume = PlumeKernel(n, flow_speed_mps=search.flow_speed_mps, flow_direction_rad=search.flow_direction_rad,
                                  water_depth_m=water_depth_m, sensor_depth_m=sensor_depth_m,
                                  source_depth_m=source_depth_m)
        self.search = search
        self.water_depth_m = float(water_depth_m)
        self.sensor_depth_m = float(sensor_depth_m)
        self.source_depth_m = float(source_depth_m)
        self.likelihood = likelihood
        self._rng = rng
        self._bounds = np.array([search.prior_x_m, search.prior_y_m, search.prior_q_gps, search.prior_dy_m2ps,
                                 search.prior_dz_m2ps], dtype=np.float64).T.copy()
        self._bandwidth = min(search.kernel_bandwidth * optimal_bandwidth(n, 5), 1.0)
        self._shrink = math.sqrt(1.0 - self._bandwidth**2)  # Liu-West: the kernel keeps the cloud's covariance
        self._theta = np.empty((5, n))
        for d in range(5):
            self._theta[d] = rng.uniform(self._bounds[0, d], self._bounds[1, d], n)
        self._plume.set_particles(self._theta)
        par = np.zeros(N_PARAMS)
        par[P_SIGMA], par[P_TAU], par[P_PMISS] = search.sigma_m_gpm3, search.tau_d_gpm3, search.miss_probability
        par[P_C0], par[P_EPS] = search.detection_scale_gpm3, search.false_alarm_probability
        par[P_MODE] = float(LIKELIHOODS.index(likelihood))
        if likelihood == "intermittent" and not search.miss_probability < 1:
            raise ValueError("search.miss_probability must be below 1 for the intermittent likelihood")
        pm, no_plume = search.miss_probability, search.tau_d_gpm3 / (search.sigma_m_gpm3 * math.sqrt(2.0))
        par[P_LOG_P0] = math.log(pm + (1.0 - pm) * 0.5 * math.erfc(-no_plume))  # p(no detection | C = 0)
        self._par = par
        self._ess_min = search.resample_ess_fraction * n
        self._logw = np.zeros(n)
        self._w = np.ones(n)
        self._llh = np.zeros(n)
        self._state = np.array([0.0, float(n), float(n)])
        self._parent = np.empty(n, dtype=np.int64)
        self._theta_new = np.empty((5, n))
        self._old_xy = np.empty((2, n))
        self._llh_new = np.empty(n)
        self._mean = np.empty(5)
        self._kernel_w = np.empty(n)
        self.kernel_beta = 1.0
        """The tempering of the weights behind the last regularisation kernel (1: the weights as they were)."""
        self._cov = np.empty((5, 5))
        p = self._plume  # the arrays are only ever changed in place: their tuple is built once
        self._cloud = (self._theta.view(), self._w.view(), self._llh.view())
        for view in self._cloud:
            view.flags.writeable = False
        self._update_args = (par, p.cos_d, p.sin_d, p.k, p.img_d2, p.img32_d2, p.coef, p.geo, p.pack, p.thin_i,
                             p.thick_i, p.k32, p.scratch32, self._logw, self._w, self._llh, self._state)
        self.upstream_bound_m = math.inf
        """Along-flow coordinate (``x cos u_d + y sin u_d``) of the most upflow strong reading so far: the
        model's plume is 0 upflow of its source, so every source downflow of it is ruled out
        (:data:`STRONG_SIGMAS`); the regularisation kernel's copies are kept upflow of it."""
        self._metropolis = search.resample_move == "metropolis"
        self._history = np.empty((3, 256))  # x, y, z of every accepted reading, for the Metropolis move
        self._n_history = 0
        self._inside = np.empty(n, dtype=np.bool_)
        self.n_moves_proposed = 0
        self.n_moves_accepted = 0
        """Metropolis moves proposed and accepted (``resample_move = "metropolis"``)."""
        self.n_updates = 0
        self.n_rejected = 0
        self.n_resamples = 0
        self.n_seen_last = 0
        """How many particles could see the last accepted reading (were updated by it)."""

    # ------------------------------------------------------------------ state, read-only

    @property
    def n_particles(self) -> int:
        return self._theta.shape[1]

    @property
    def particles(self) -> np.ndarray:
        """(N, 5) read-only view of the particles, columns [x_s, y_s, Q, D_y, D_z]."""
        view = self._theta.T
        view.flags.writeable = False
        return view

    @property
    def weights(self) -> np.ndarray:
        """Normalised weights (a fresh read-only array summing to 1)."""
        out = self._w / self._state[S_SUM_W]
        out.flags.writeable = False
        return out

    @property
    def cloud(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(theta, w, llh)``: the particles as rows (5, N), their weights up to a common positive
        factor (divide by their sum for :attr:`weights`) and :attr:`log_likelihoods`; read-only views,
        made once, of the arrays the filter changes in place (for the metrics' kernels)."""
        return self._cloud

    @property
    def log_likelihoods(self) -> np.ndarray:
        """Each particle's log-likelihood of all accepted readings, relative to a particle that predicts
        no tracer anywhere; resampled copies inherit their parent's. A read-only view."""
        view = self._llh.view()
        view.flags.writeable = False
        return view

    def predict(self, x_m: float, y_m: float, theta: np.ndarray) -> np.ndarray:
        """The model's concentration (g/m^3) at the sensor at ``(x_m, y_m)`` for each row of ``theta``
        ((N, 5) or (5,)), in this belief's geometry and flow; returns shape (N,)."""
        th = as_theta(theta)
        out = np.empty(th.shape[0])
        self._kernel(th.shape[0]).evaluate_theta(float(x_m), float(y_m), np.ascontiguousarray(th.T), out)
        return out

    def predict_cloud(self, points: np.ndarray) -> np.ndarray:
        """:meth:`predict` of the belief's own particles at each of ``points`` ((P, 2): x, y), as one (P, N)
        array, the same numbers, with the per-particle constants taken once (those the updates use) instead of
        once per point. For Infotaxis, which asks it at every candidate."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if not np.all(np.isfinite(pts)):
            raise ValueError(f"predict_cloud: points must be finite, got {points!r}")
        kernel = self._kernel(self.n_particles)
        kernel.k[:] = self._plume.k
        out = np.empty((pts.shape[0], self.n_particles))
        for row, (x, y) in zip(out, pts, strict=True):
            kernel.evaluate(float(x), float(y), row)
        return out

    def _kernel(self, n: int) -> PlumeKernel:
        """A scratch model kernel for ``n`` particles in this belief's geometry (made once per size)."""
        kernel = self._kernels.get(n)
        if kernel is None:
            s = self.search
            kernel = self._kernels[n] = PlumeKernel(
                n, flow_speed_mps=s.flow_speed_mps, flow_direction_rad=s.flow_direction_rad,
                water_depth_m=self.water_depth_m, sensor_depth_m=self.sensor_depth_m,
                source_depth_m=self.source_depth_m)
        return kernel

    def predict_one(self, x_m: float, y_m: float, theta: np.ndarray) -> float:
        """:meth:`predict` for one ``theta`` (5,) (the same number), without its checks and allocations
        beyond the first call: for the metrics, which ask it of the cloud's own (valid) mean."""
        if not (theta.shape == (5,) and theta[D_Y] > 0.0 and theta[D_Z] > 0.0):
            raise ValueError(f"predict_one: theta must be [x_s, y_s, Q, D_y, D_z] with D_y, D_z > 0, got {theta!r}")
        self._kernel(1).evaluate_theta(float(x_m), float(y_m), theta.reshape(5, 1), self._out_one)
        return float(self._out_one[0])

    @property
    def ess(self) -> float:
        """Effective sample size (sum w)^2 / sum w^2."""
        return float(self._state[S_SUM_W] ** 2 / self._state[S_SUM_W2])

    def set_particles(self, particles: np.ndarray, weights: np.ndarray | None = None) -> None:
        """Replace the cloud by ``particles`` ((N, 5), N = ``n_particles``) with ``weights`` (any positive
        scale; uniform if None); the log-likelihoods restart at 0, and the readings the Metropolis move
        weighs are forgotten. For tests and warm starts."""
        th = as_theta(particles)
        n = self.n_particles
        if th.shape[0] != n:
            raise ValueError(f"particles: expected {n} rows, got {th.shape[0]}")
        w = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64)
        if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
            raise ValueError("weights must be N finite, non-negative numbers with a positive sum")
        self._theta[:] = th.T
        self._plume.set_particles(self._theta)
        with np.errstate(divide="ignore"):
            self._logw[:] = np.log(w / w.max())
        self._llh[:] = 0.0
        self._n_history = 0
        rebase(self._logw, self._w, self._state)

    # ------------------------------------------------------------------ update

    def update(self, x_m: float, y_m: float, concentration_gpm3: float) -> bool:
        """Weight the particles by one reading taken at ``(x_m, y_m)``; resample when the ESS is low.
        Returns False (and counts it in ``n_rejected``) for a NaN, infinite or negative reading."""
        z = float(concentration_gpm3)
        if not (math.isfinite(z) and z >= 0.0):
            self.n_rejected += 1
            return False
        x, y = float(x_m), float(y_m)
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"update: agent position must be finite, got ({x_m!r}, {y_m!r})")
        self.n_seen_last = likelihood_update(x, y, z, *self._update_args)
        self.n_updates += 1
        if self._metropolis:
            self._remember(x, y, z)
        if z >= STRONG_SIGMAS * self.search.sigma_m_gpm3:
            p = self._plume
            self.upstream_bound_m = min(self.upstream_bound_m, x * p.cos_d + y * p.sin_d)
        state = self._state
        if state[S_SUM_W] * state[S_SUM_W] < self._ess_min * state[S_SUM_W2]:
            self.force_resample()
        return True

    def _remember(self, x: float, y: float, z: float) -> None:
        if self._n_history == self._history.shape[1]:
            grown = np.empty((3, 2 * self._history.shape[1]))
            grown[:, :self._n_history] = self._history
            self._history = grown
        self._history[:, self._n_history] = (x, y, z)
        self._n_history += 1

    def force_resample(self) -> None:
        """Resample the cloud now (:meth:`update` does when the ESS falls below the threshold); the
        mission's warm-up uses it to load the resampling kernels before the search."""
        self.kernel_beta = kernel_weights(self._logw, self._ess_min, self._kernel_w)
        weighted_moments(self._theta, self._kernel_w, self._mean, self._cov)
        factor = kernel_factor(self._cov, self._bandwidth)
        if self._metropolis:
            self._resample_move(factor)
        else:
            self._resample_kernel(factor)
        self._plume.set_particles(self._theta)
        self._logw[:] = 0.0
        self._w[:] = 1.0
        self._state[:] = (0.0, float(self.n_particles), float(self.n_particles))
        self.n_resamples += 1

    def _resample_move(self, factor: np.ndarray) -> None:
        """Resample-move (Gilks and Berzuini 2001): systematic copies, then one random-walk step per copy
        with the kernel's covariance (``factor``), accepted by Metropolis-Hastings on the likelihood of every
        reading so far. The posterior is invariant under the step, so no shrinkage is needed, and each
        particle's log-likelihood stays that of all the readings at its own parameters (the tests check it).
        Draws one uniform, then d N normals, then N uniforms. Cost: every reading so far, for every
        particle, at every resampling."""
        rng, p = self._rng, self._plume
        resample_copies(self._theta, self._llh, self._w, rng.random(), self._parent, self._theta_new, self._llh_new)
        propose(self._theta, rng, factor, self._bounds, self._theta_new, self._inside)
        kernel = self._kernel(self.n_particles)
        kernel.set_particles(self._theta_new)
        history_log_likelihoods(self._history, self._n_history, self._par, p.cos_d, p.sin_d, kernel.k, kernel.img_d2,
                                kernel.coef, kernel.geo, kernel.pack, kernel.thin_i, kernel.thick_i, self._llh_new)
        self.n_moves_accepted += metropolis_accept(self._theta, self._llh, self._theta_new, self._llh_new,
                                                   self._inside, rng)
        self.n_moves_proposed += self.n_particles

    def _resample_kernel(self, factor: np.ndarray) -> None:
        """Systematic copies, each moved by the regularisation kernel (Liu-West), the strong readings' bound kept."""
        bounded = math.isfinite(self.upstream_bound_m)
        if bounded:
            self._old_xy[:] = self._theta[:2]
        resample(self._theta, self._llh, self._w, self._rng, self._shrink, self._mean, factor, self._bounds,
                 self._parent, self._theta_new, self._llh_new)
        if bounded:
            p = self._plume
            keep_upflow(self._theta, self._parent, self._old_xy, p.cos_d, p.sin_d, self.upstream_bound_m)
