"""References for Infotaxis (``autonomy.strategies.infotaxis``): a plain numpy/scipy evaluation of the
expected-entropy formula, the numba loop over libm's ``erf`` that was the kernel until revision 6adc41e,
and the candidate search as it was until revision f665d9b (cells by ``np.unique``, the belief's
``predict`` and numpy's ``hypot`` per candidate): the benchmark's same-run baselines (``python -m
benchmarks.strategies``) and the tests' oracles."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.stats import norm

from autonomy.strategies import infotaxis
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


def source_cells_numpy(xy: np.ndarray, cell_m: float) -> tuple[np.ndarray, int]:
    """The cells numbered by ``np.unique`` (``infotaxis.source_cells`` counts instead, to the same numbers)."""
    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    _, cells = np.unique(ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1], return_inverse=True)
    return cells.astype(np.int64), int(cells.max()) + 1


def candidate_entropies_per_candidate(belief, points, search, params) -> tuple[list[float], float]:
    """``infotaxis.candidate_entropies`` one candidate at a time, as it was until revision f665d9b."""
    particles, weights = belief.particles, belief.weights
    cells, n_cells = source_cells_numpy(particles[:, :2], params.infotaxis_cell_m)
    edges = infotaxis.outcome_edges(search, params.infotaxis_outcomes)
    values = []
    for x, y in points:
        found = np.hypot(particles[:, 0] - x, particles[:, 1] - y) < search.theta2_m
        values.append(infotaxis.expected_entropy(belief.predict(x, y, particles), weights, found, cells, n_cells,
                                                 edges, search.sigma_m_gpm3))
    return values, infotaxis.entropy(weights, cells, n_cells)
