"""The plain bisection for the regularisation kernel's tempering exponent, every one of its 40 steps evaluated
by libm's ``exp`` and summed in order: the oracle ``particle_filter.kernel_weights`` (Newton's method over
vectorised sums) is checked against, to ``BETA_AGREEMENT`` (it was the filter's definition until session 17,
and its bit-for-bit answer until then)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def kernel_weights_bisection(logw: np.ndarray, ess_min: float, out: np.ndarray) -> tuple[float, int]:
    """``(beta, exact passes)``; ``out`` as ``particle_filter.kernel_weights`` leaves it."""
    n = logw.shape[0]
    top = logw.max()
    lo, hi, beta = 0.0, 1.0, 1.0
    passes = 0
    for _ in range(40):
        s1 = 0.0
        s2 = 0.0
        for i in range(n):
            v = math.exp(beta * (logw[i] - top))
            out[i] = v
            s1 += v
            s2 += v * v
        passes += 1
        if s1 * s1 >= ess_min * s2:
            if beta == hi:
                return beta, passes
            lo = beta
        else:
            hi = beta
        beta = 0.5 * (lo + hi)
    for i in range(n):
        out[i] = math.exp(lo * (logw[i] - top))
    return lo, passes + 1
