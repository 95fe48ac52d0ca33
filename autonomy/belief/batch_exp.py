"""A vectorisable ``exp`` for numba kernels.

numba calls libm's scalar ``exp`` (no SVML here, nor on the boat's ARM board): about 5 ns each,
10-50 ns when the result is tiny, and it keeps LLVM from vectorising the loop around it.
:func:`exp_batch` computes ``exp`` of a whole array with plain arithmetic that LLVM turns into SIMD
code: ``x = k ln 2 + r`` with ``|r| <= ln 2 / 2`` (Cody-Waite, two-part ln 2), ``exp(r)`` by its
degree-13 Taylor polynomial (truncation below 5e-18; Horner steps fused into FMAs), and ``2^k``
assembled in the exponent bits of an int64 scratch array viewed as float64. Error: within 2 ulp of
libm's ``exp`` for
``x >= EXP_FLUSH``; results below ``exp(EXP_FLUSH) ~ 3e-261`` are returned as exactly 0 (no
subnormal numbers, whose arithmetic is slow), and ``x > 709.78`` gives ``inf``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

EXP_FLUSH = -600.0
_LOG2E = 1.4426950408889634
_LN2_HI = 0.6931471803691238  # ln 2 to 32 bits, so k * _LN2_HI is exact for |k| < 2^20
_LN2_LO = 1.9082149292705877e-10


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def exp_batch(x: np.ndarray, n: int, bits: np.ndarray) -> None:
    """``x[:n] = exp(x[:n])`` in place; ``bits`` is int64 scratch of length >= n."""
    for i in range(n):
        xi = min(max(x[i], EXP_FLUSH), 710.0)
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
        x[i] = 2.0 * p if x[i] > EXP_FLUSH else 0.0
        bits[i] = (np.int64(kf) + 1022) << 52  # 2^(k-1): finite up to k = 1024
    scale = bits.view(np.float64)
    for i in range(n):
        x[i] *= scale[i]
