"""A vectorisable ``exp`` for numba kernels.

numba calls libm's scalar ``exp`` (no SVML here, nor on the boat's ARM board): about 5 ns each,
10-50 ns when the result is tiny, and it keeps LLVM from vectorising the loop around it.
:func:`exp_inline` computes ``exp`` with plain arithmetic, inlined into the caller's loop, which
LLVM then turns into SIMD code together with the rest of the loop body (no scratch arrays, no extra
pass over memory): ``x = k ln 2 + r`` with ``|r| <= ln 2 / 2`` (Cody-Waite, two-part ln 2), ``exp(r)``
by its degree-13 Taylor polynomial (truncation below 5e-18; Horner steps fused into FMAs), and ``2^k``
assembled in the exponent bits of an int64 reinterpreted as a float64 (an LLVM bitcast). Error:
within 2 ulp of libm's ``exp`` for ``x >= EXP_FLUSH``; results below ``exp(EXP_FLUSH) ~ 3e-261`` are
returned as exactly 0 (no subnormal numbers, whose arithmetic is slow), ``x > 709.78`` gives ``inf``
and NaN gives 0. :func:`exp_batch` applies it to an array in place.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

EXP_FLUSH = -600.0
_LOG2E = 1.4426950408889634
_LN2_HI = 0.6931471803691238  # ln 2 to 32 bits, so k * _LN2_HI is exact for |k| < 2^20
_LN2_LO = 1.9082149292705877e-10


@intrinsic
def _int64_bits_as_float64(typingctx, bits):
    """The float64 whose IEEE-754 bit pattern is the int64 ``bits`` (vectorises, unlike a view)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@njit(cache=True, error_model="numpy", fastmath={"contract"}, inline="always")
def exp_inline(x: float) -> float:
    """``exp(x)``, branch-free: flushed to 0 for ``x <= EXP_FLUSH`` (see the module docstring)."""
    xi = min(max(x, EXP_FLUSH), 710.0)
    kf = math.floor(xi * _LOG2E + 0.5)
    r = (xi - kf * _LN2_HI) - kf * _LN2_LO
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    scale = _int64_bits_as_float64((np.int64(kf) + 1022) << 52)  # 2^(k-1): finite up to k = 1024
    return (2.0 * p) * scale if x > EXP_FLUSH else 0.0


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def exp_batch(x: np.ndarray, n: int) -> None:
    """``x[:n] = exp(x[:n])`` in place, by :func:`exp_inline`."""
    for i in range(n):
        x[i] = exp_inline(x[i])
