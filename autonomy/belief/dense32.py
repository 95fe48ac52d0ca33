"""The particle filter's dense pass with the plume model in float32.

When most particles see a reading, :func:`plume_dense32` evaluates the model of
:mod:`autonomy.belief.gaussian_plume` for every particle at once, thin and thick plumes alike, in
float32: 8 lanes per AVX2 instruction instead of 4, a degree-6 ``exp``
(:func:`autonomy.belief.batch_exp.exp32_inline`) and a 10-term series (:func:`series32`), about half
the time of the same loops in float64. What float32 cannot carry stays float64: the downstream
distance, ``1/a``, ``exp(-E)`` and the selection come from ``gaussian_plume.plume_prepare``, and the
gains and weights from ``particle_filter``. The tests bound the result against the float64 kernel.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from autonomy.belief.batch_exp import exp32_inline
from autonomy.belief.gaussian_plume import (
    C_ASW,
    C_GQ,
    C_KZ,
    C_PF,
    C_PIMG,
    G_A,
    G_BOUND,
    G_EXP_E,
    G_INV_A,
    S32_A,
    S32_ACC,
    S32_EXP_E,
    S32_INV_A,
    S32_V,
)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def plume_dense32(k32: np.ndarray, geo: np.ndarray, img_d2: np.ndarray, coef: np.ndarray, lin: float, quad: float,
                  threshold: float, scratch32: np.ndarray, out: np.ndarray) -> None:
    """Dense twin of :func:`plume_select` + :func:`plume_evaluate`, with the model in float32: ``out[i]``
    (float64) = C of particle ``i`` if :func:`plume_select` would select it (the same selection), else 0,
    for every particle at once, to a relative error of a few 1e-7 (tested against the float64 kernel).
    No gathers, every loop vectorised over 8 float32 lanes (:func:`exp32_inline`, the 10-term
    :func:`series32`): about half the time of the same loops in float64, and cheaper than the gathers
    when most particles are selected. The downstream distance, ``1/a`` and ``exp(-E)`` come from
    :func:`plume_prepare` in float64 (E can be hundreds: its float32 rounding alone would cost 1e-5 of
    C); the images are ``exp(-E) exp(-kz d_j^2 / a)``. Both branches are evaluated for every particle:
    ``max(1, len(img_d2) - [img_d2[0] == 0])`` float32 exps each (``q`` for a thick plume, the first
    image for a thin one, then the others). ``img_d2`` is the kernel's ``img32_d2``: the images within
    ``exp(-TAIL_EXPONENT_32)`` of the nearest, which float32 can tell apart (one fewer exp in the scenarios'
    geometries than the float64 table). ``k32`` is the float32 copy of the constants table, ``scratch32``
    (N_SCRATCH32, N) float32 scratch."""
    f32 = np.float32
    zero, one = f32(0.0), f32(1.0)
    kz, pimg, pf, gq, asw = k32[C_KZ], k32[C_PIMG], k32[C_PF], k32[C_GQ], k32[C_ASW]
    a, inv_a, ex, ub = geo[G_A], geo[G_INV_A], geo[G_EXP_E], geo[G_BOUND]
    inv32, a32, ex32, v, acc = (scratch32[S32_INV_A], scratch32[S32_A], scratch32[S32_EXP_E], scratch32[S32_V],
                                scratch32[S32_ACC])
    n = a.shape[0]
    for i in range(n):  # the float64 inputs, once; a particle not selected gets exp(-E) = 0, so C = 0
        keep = (a[i] > 0.0) & (ub[i] * (lin + quad * ub[i]) > threshold)
        inv32[i] = f32(inv_a[i])
        a32[i] = f32(a[i])
        ex32[i] = f32(ex[i]) if keep else zero
    s0 = 1 if img_d2[0] == 0.0 else 0
    sensor_image = one if s0 == 1 else zero
    d2_first = f32(img_d2[s0]) if s0 < img_d2.shape[0] else f32(math.inf)  # exp(-inf) = 0: adds nothing
    for i in range(n):
        kza = kz[i] * inv32[i]
        vi = exp32_inline(-gq[i] * a32[i] if a32[i] > asw[i] else -kza * d2_first)
        v[i] = vi
        acc[i] = sensor_image + vi
    for s in range(s0 + 1, img_d2.shape[0]):
        d2 = f32(img_d2[s])
        for i in range(n):
            acc[i] += exp32_inline(-(kz[i] * inv32[i]) * d2)
    cf = series32_coefficients(coef)
    for i in range(n):
        thick = a32[i] > asw[i]
        c_thick = pf[i] * math.sqrt(inv32[i]) * series32(v[i] if thick else zero, cf)
        c_thin = pimg[i] * inv32[i] * acc[i]
        out[i] = np.float64(ex32[i] * (c_thick if thick else c_thin))


@njit(cache=True, error_model="numpy", inline="always")
def series32_coefficients(coef: np.ndarray) -> tuple:
    """The first 10 of ``coef`` in float32, for :func:`series32` (see :func:`series_coefficients`)."""
    f32 = np.float32
    return (f32(coef[0]), f32(coef[1]), f32(coef[2]), f32(coef[3]), f32(coef[4]), f32(coef[5]), f32(coef[6]),
            f32(coef[7]), f32(coef[8]), f32(coef[9]))


SERIES32_TERMS = 10
"""Terms of the float32 series: for a thick plume ``q <= exp(-pi^2 SWITCH_SIGMA_FRACTION^2 / 2) = 0.821``,
and ``2 q^(k^2) < 2^-25`` (half a float32 ulp) from k = 11 on."""
_SERIES32_Q = np.float32(0.011)  # below, q^(k^2) for k >= 2 is < 1.5e-8 (dropped); above, q^19 > 1.2e-38
_ONE_32 = np.float32(1.0)
_ZERO_32 = np.float32(0.0)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def series32(q: np.float32, coef: tuple) -> np.float32:
    """:func:`series` in float32 with SERIES32_TERMS terms: ``1 + q (c_1 + q^3 (c_2 + ... (c_9 + q^19
    c_10)))``; free of subnormal numbers (terms k >= 2 dropped for q below 0.011)."""
    qg = q if q > _SERIES32_Q else _ZERO_32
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
    f = coef[8] + q19 * coef[9]
    f = coef[7] + q17 * f
    f = coef[6] + q15 * f
    f = coef[5] + q13 * f
    f = coef[4] + q11 * f
    f = coef[3] + q9 * f
    f = coef[2] + q7 * f
    f = coef[1] + q5 * f
    f = coef[0] + q3 * f
    return _ONE_32 + q * f
