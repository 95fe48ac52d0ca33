"""A vectorisable ``exp`` for numba kernels.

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
array in place.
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
