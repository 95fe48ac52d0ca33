"""References for the Infotaxis expected-entropy kernel (``autonomy.strategies.infotaxis``): a plain
numpy/scipy evaluation of its formula, and the numba loop over libm's ``erf`` that was the kernel until
revision 6adc41e (the benchmark's same-run baseline, ``python -m benchmarks.strategies``)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.stats import norm

from autonomy.strategies.infotaxis import binned_entropy


def expected_entropy_reference(conc, weights, found, cells, n_cells, edges, sigma) -> float:
    """sum_k Z_k H(u_k / Z_k), u_ik = w_i (1 - f_i) P(bin k | theta_i), in numpy and scipy."""
    bounds = np.concatenate([[-np.inf], edges, [np.inf]])
    total = 0.0
    for k in range(len(bounds) - 1):
        p = norm.cdf((bounds[k + 1] - conc) / sigma) - norm.cdf((bounds[k] - conc) / sigma)
        u = weights * (~found) * p
        z = u.sum()
        if z <= 0:
            continue
        mass = np.bincount(cells, weights=u, minlength=n_cells) / z
        mass = mass[mass > 0]
        total += z * -(mass * np.log(mass)).sum()
    return total


@njit(cache=True)
def expected_entropy_libm(conc, weights, found, cells, n_cells, edges, sigma) -> float:
    """The same binning with one libm ``erf`` per particle and bin edge (~30 ns each on the project's machine),
    then the kernel's own entropy of the bins."""
    n_out = edges.size + 1
    acc = np.zeros((n_out, n_cells))
    scale = 1.0 / (sigma * math.sqrt(2.0))
    for i in range(conc.size):
        w = weights[i]
        if found[i] or w <= 0.0:
            continue
        c = cells[i]
        below = 0.0
        for k in range(n_out - 1):
            cdf = 0.5 * (1.0 + math.erf((edges[k] - conc[i]) * scale))
            acc[k, c] += w * (cdf - below)
            below = cdf
        acc[n_out - 1, c] += w * (1.0 - below)
    return binned_entropy(acc)
