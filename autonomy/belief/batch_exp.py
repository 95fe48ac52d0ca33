"""A vectorisable ``exp`` for numba kernels (and the normal distribution's CDF built on it).

numba calls libm's scalar ``exp`` (no SVML here, nor on the boat's ARM board): about 5 ns each,
10-50 ns when the result is tiny, and it keeps LLVM from vectorising the loop around it.
:func:`exp_inline` computes ``exp`` with plain arithmetic, inlined into the caller's loop, which
LLVM then turns into SIMD code together with the rest of the loop body (no scratch arrays, no extra
pass over memory). About 20 vector operations per value:

- ``x = k ln 2 + r``, ``|r| <= ln 2 / 2``: ``k`` by the round-to-nearest "magic number" addition
  (``t = x log2(e) + 1.5 * 2^52`` holds ``k`` in its low mantissa bits, so no float-to-integer
  conversion), ``r`` by Cody-Waite with a two-part ln 2;
- ``2 exp(r)`` by a degree-11 polynomial: the Chebyshev interpolant of ``exp`` on ``[-ln 2/2, ln 2/2]``
  (computed in 60-digit decimal arithmetic; relative error 4.3e-18 before rounding its coefficients
  to doubles, checked in ``tests/autonomy/test_batch_exp.py``), its coefficients doubled (exactly) so that the
  scale can be ``2^(k-1)``, finite up to k = 1024; Horner steps fused into FMAs;
- ``2^(k-1)`` assembled in the exponent bits of ``t``'s bit pattern (an LLVM bitcast, no memory).

Error: within 1 ulp of libm's ``exp`` for ``EXP_FLUSH < x <= 709.78`` (tested against ``np.exp``);
results below ``exp(EXP_FLUSH) ~ 3e-261`` are returned as exactly 0 (no subnormal numbers, whose
arithmetic is slow), ``x > 709.78`` gives ``inf`` and NaN gives 0. :func:`exp_batch` applies it to an
array in place. :func:`exp32_inline` is the same construction in float32 (degree 6, 8 lanes per AVX2
instruction, within 2 float32 ulp, flushed to 0 below ``exp(EXP32_FLUSH)``), for the plume model's dense
pass (:func:`autonomy.belief.dense32.plume_dense32`). :func:`normal_cdf_inline` is Phi(x) by W. J. Cody's
rational approximations of ``erfc`` (Math. Comp. 23, 1969, as in SPECFUN's CALERF) with :func:`exp_inline`,
branch-free, to an absolute error of a few 1e-16: about a sixth of the cost of a loop over libm's ``erf``
(~30 ns each here), for Infotaxis' reading bins (:mod:`autonomy.strategies.infotaxis`).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

EXP_FLUSH = -600.0
_LOG2E = 1.4426950408889634
_LN2_HI = 0.6931471803691238  # ln 2 to 32 bits, so k * _LN2_HI is exact for |k| < 2^20
_LN2_LO = 1.9082149292705877e-10
_ROUND = 6755399441055744.0  # 1.5 * 2^52: x + _ROUND rounds x to an integer, held in the low bits
EXP_POLY = (1.0, 1.0, 0.5000000000000019, 0.1666666666666668, 0.0416666666664881, 0.008333333333319601,
            0.0013888888952314775, 0.00019841269890047113, 2.4801485482328494e-05, 2.755724091857897e-06,
            2.763263963904103e-07, 2.5110037605963777e-08)
"""Coefficients of r^0..r^11 of the polynomial for exp(r), |r| <= ln 2 / 2."""
_P = tuple(2.0 * c for c in EXP_POLY)


@intrinsic
def _int64_bits_as_float64(typingctx, bits):
    """The float64 whose IEEE-754 bit pattern is the int64 ``bits`` (vectorises, unlike a view)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@intrinsic
def _float64_bits(typingctx, value):
    """The IEEE-754 bit pattern of the float64 ``value`` as an int64."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def exp_inline(x: float) -> float:
    """``exp(x)``, branch-free: flushed to 0 for ``x <= EXP_FLUSH`` (see the module docstring). Lanes
    with ``x <= EXP_FLUSH`` compute garbage (never a subnormal number) that the final select drops."""
    xi = min(x, 710.0)
    t = xi * _LOG2E + _ROUND
    kf = t - _ROUND
    r = (xi - kf * _LN2_HI) - kf * _LN2_LO
    p = _P[11]
    p = p * r + _P[10]
    p = p * r + _P[9]
    p = p * r + _P[8]
    p = p * r + _P[7]
    p = p * r + _P[6]
    p = p * r + _P[5]
    p = p * r + _P[4]
    p = p * r + _P[3]
    p = p * r + _P[2]
    p = p * r + _P[1]
    p = p * r + _P[0]
    scale = _int64_bits_as_float64((_float64_bits(t) + 1022) << 52)  # 2^(k-1): k sits in t's low bits
    return p * scale if x > EXP_FLUSH else 0.0


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def exp_batch(x: np.ndarray, n: int) -> None:
    """``x[:n] = exp(x[:n])`` in place, by :func:`exp_inline`."""
    for i in range(n):
        x[i] = exp_inline(x[i])


# --------------------------------------------------------------------------- float32

EXP32_FLUSH = -86.0
"""float32 results below ``exp(EXP32_FLUSH) ~ 4.5e-38`` are returned as 0 (no subnormal numbers)."""
EXP32_POLY = (1.0, 1.0, 0.5, 0.16666415333747864, 0.04166635125875473, 0.00837512593716383, 0.0013941108481958508)
"""float32 coefficients of r^0..r^6 of the polynomial for exp(r), |r| <= ln 2 / 2 (the degree-6 Chebyshev
interpolant: relative error 2.5e-9 before rounding, well inside float32's 6e-8)."""
_F = np.float32
_P32 = tuple(_F(2.0 * c) for c in EXP32_POLY)
_LOG2E_32 = _F(_LOG2E)
_LN2_HI_32 = _F(0.693145751953125)  # ln 2 to 16 bits, so k * _LN2_HI_32 is exact for |k| < 2^8
_LN2_LO_32 = _F(1.428606765330187e-06)
_ROUND_32 = _F(12582912.0)  # 1.5 * 2^23
_CAP_32 = _F(89.0)  # exp(89) > float32 max: inf
_FLUSH_32 = _F(EXP32_FLUSH)
_ZERO_32 = _F(0.0)
_BIAS_32 = np.int32(126)
_SHIFT_32 = np.int32(23)


@intrinsic
def _int32_bits_as_float32(typingctx, bits):
    """The float32 whose IEEE-754 bit pattern is the int32 ``bits``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.FloatType())
    return types.float32(types.int32), codegen


@intrinsic
def _float32_bits(typingctx, value):
    """The IEEE-754 bit pattern of the float32 ``value`` as an int32."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(32))
    return types.int32(types.float32), codegen


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def exp32_inline(x: np.float32) -> np.float32:
    """:func:`exp_inline` in float32 (8 lanes per AVX2 instruction instead of 4, and a degree-6
    polynomial): within 2 ulp of float32 for ``EXP32_FLUSH < x <= 88.7``, 0 at or below ``EXP32_FLUSH``
    (and for NaN), ``inf`` above 88.7. ``x`` must be a float32 (a float64 would be rounded first)."""
    xi = min(x, _CAP_32)
    t = xi * _LOG2E_32 + _ROUND_32
    kf = t - _ROUND_32
    r = (xi - kf * _LN2_HI_32) - kf * _LN2_LO_32
    p = _P32[6]
    p = p * r + _P32[5]
    p = p * r + _P32[4]
    p = p * r + _P32[3]
    p = p * r + _P32[2]
    p = p * r + _P32[1]
    p = p * r + _P32[0]
    scale = _int32_bits_as_float32((_float32_bits(t) + _BIAS_32) << _SHIFT_32)  # 2^(k-1)
    return p * scale if x > _FLUSH_32 else _ZERO_32


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def exp32_batch(x: np.ndarray, n: int) -> None:
    """``x[:n] = exp(x[:n])`` in place for a float32 array, by :func:`exp32_inline`."""
    for i in range(n):
        x[i] = exp32_inline(x[i])


# --------------------------------------------------------------------------- the normal CDF

# W. J. Cody (1969), "Rational Chebyshev approximations for the error function", Math. Comp. 23, 631-637,
# the coefficients of SPECFUN's CALERF: erf(a) = a P1(a^2) / Q1(a^2) for a <= 0.5; erfc(a) = exp(-a^2)
# P2(a) / Q2(a) for 0.5 < a <= 4; erfc(a) = exp(-a^2) / a (1/sqrt(pi) - z P3(z) / Q3(z)), z = 1/a^2, beyond.
# Highest degree first, for Horner; each Q has a leading coefficient of 1.
_ERF_P1 = (1.85777706184603153e-1, 3.16112374387056560e00, 1.13864154151050156e02, 3.77485237685302021e02,
           3.20937758913846947e03)
_ERF_Q1 = (2.36012909523441209e01, 2.44024637934444173e02, 1.28261652607737228e03, 2.84423683343917062e03)
_ERFC_P2 = (2.15311535474403846e-8, 5.64188496988670089e-1, 8.88314979438837594e00, 6.61191906371416295e01,
            2.98635138197400131e02, 8.81952221241769090e02, 1.71204761263407058e03, 2.05107837782607147e03,
            1.23033935479799725e03)
_ERFC_Q2 = (1.57449261107098347e01, 1.17693950891312499e02, 5.37181101862009858e02, 1.62138957456669019e03,
            3.29079923573345963e03, 4.36261909014324716e03, 3.43936767414372164e03, 1.23033935480374942e03)
_ERFC_P3 = (1.63153871373020978e-2, 3.05326634961232344e-1, 3.60344899949804439e-1, 1.25781726111229246e-1,
            1.60837851487422766e-2, 6.58749161529837803e-4)
_ERFC_Q3 = (2.56852019228982242e00, 1.87295284992346725e00, 5.27905102951428412e-1, 6.05183413124413191e-2,
            2.33520497626869185e-3)
_INV_SQRT_PI = 0.56418958354775628695
_INV_SQRT2 = 0.7071067811865476
_ERFC_CAP = 27.0  # erfc(27) < 1e-318: beyond, a is capped (the result is 0 to double precision anyway)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def _horner(x: float, c: tuple) -> float:
    """``c[0] x^(n-1) + c[1] x^(n-2) + ... + c[n-1]`` by Horner's rule (unrolled: ``c`` is a module constant)."""
    p = c[0]
    for k in range(1, len(c)):
        p = p * x + c[k]
    return p


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def _monic(x: float, c: tuple) -> float:
    """``x^n + c[0] x^(n-1) + ... + c[n-1]``."""
    q = x + c[0]
    for k in range(1, len(c)):
        q = q * x + c[k]
    return q


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def erfc_abs_inline(a: float) -> float:
    """``erfc(a)`` for ``a >= 0`` (relative error ~1e-16 where it is not 0), all three of Cody's ranges
    computed and one selected, so that a loop around it vectorises."""
    a = min(a, _ERFC_CAP)
    s = a * a
    small = 1.0 - a * _horner(s, _ERF_P1) / _monic(s, _ERF_Q1)
    g = exp_inline(-s)
    middle = g * _horner(a, _ERFC_P2) / _monic(a, _ERFC_Q2)
    z = 1.0 / max(s, 1.0)  # the tail's formula holds for a > 4; the max keeps its lanes finite below 1
    tail = g * (_INV_SQRT_PI - z * _horner(z, _ERFC_P3) / _monic(z, _ERFC_Q3)) / max(a, 1.0)
    return small if a <= 0.5 else (middle if a <= 4.0 else tail)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def normal_cdf_inline(x: float) -> float:
    """Phi(x), the standard normal CDF, to an absolute error of a few 1e-16 (``erfc`` of ``|x| / sqrt 2``,
    reflected for ``x > 0``)."""
    half = 0.5 * erfc_abs_inline(abs(x) * _INV_SQRT2)
    return 1.0 - half if x > 0.0 else half


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def normal_cdf_batch(x: np.ndarray, out: np.ndarray) -> None:
    """``out[i] = Phi(x[i])`` by :func:`normal_cdf_inline`."""
    for i in range(x.size):
        out[i] = normal_cdf_inline(x[i])
