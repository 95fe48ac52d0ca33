"""Infotaxis (Vergassola, Villermaux and Shraiman, Nature 2007) on the particle belief: at each goal
arrival, of ``infotaxis_directions`` candidate moves of ``infotaxis_step_m`` (and the estimated source
when it is nearer than a step), take the one that minimises the expected entropy of the source
position after a reading there.

Entropy is that of the belief's (x_s, y_s) marginal on a grid of ``infotaxis_cell_m`` cells. The
reading z at a candidate r follows the belief's Gaussian likelihood, z ~ N(C(theta_i; r), sigma_m^2),
binned into ``infotaxis_outcomes`` outcomes: below tau_d, then bins sigma_m wide. With f(r) the
probability that the source lies within theta_2 of r (found: entropy 0), the expected entropy is

    E[S](r) = sum_k Z_k H(u_k / Z_k),  u_ik = w_i (1 - f_i) P(bin k | theta_i),  Z_k = sum_i u_ik,

which is Vergassola's expected entropy change plus the current entropy. The Source Declaration
behaviour of the Fast-Cognitive family ends the search, as for the other belief-based strategies.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees
from numba import njit

from autonomy.belief.batch_exp import normal_cdf_inline
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import composites, moves
from autonomy.strategies.branches import declaration_branch, plume_search_branch, reactive_branch
from autonomy.strategies.leaves.decide import Decide, DeriveParameters
from autonomy.strategies.records import Behaviour
from autonomy.strategies.state import Move


def outcome_edges(search: SearchParams, n_outcomes: int) -> np.ndarray:
    """Inner edges of the reading bins: tau_d, tau_d + sigma_m, ... (``n_outcomes - 1`` of them)."""
    return search.tau_d_gpm3 + search.sigma_m_gpm3 * np.arange(n_outcomes - 1, dtype=np.float64)


def source_cells(xy: np.ndarray, cell_m: float) -> tuple[np.ndarray, int]:
    """Compact grid-cell index of each particle's (x_s, y_s) and the number of occupied cells: the
    occupied cells numbered in the order of their key ``i * (j_max + 1) + j`` (``np.unique``'s order)."""
    xy = np.asarray(xy, dtype=np.float64)
    cells = np.empty(xy.shape[0], dtype=np.int64)
    return cells, int(_source_cells(xy[:, 0], xy[:, 1], float(cell_m), cells))


@njit(cache=True)
def _source_cells(x: np.ndarray, y: np.ndarray, cell_m: float, cells: np.ndarray) -> int:
    """:func:`source_cells` by counting instead of sorting: each key's rank among the occupied keys,
    from a table over the keys' range (a sort when that range is much larger than the cloud)."""
    n = x.shape[0]
    x_min, y_min = x.min(), y.min()
    j = np.empty(n, dtype=np.int64)
    for p in range(n):  # (x - min) / cell, floored, as numpy computes it
        cells[p] = int(math.floor((x[p] - x_min) / cell_m))
        j[p] = int(math.floor((y[p] - y_min) / cell_m))
    i_max, width = cells.max(), j.max() + 1
    for p in range(n):
        cells[p] = cells[p] * width + j[p]
    n_keys = (i_max + 1) * width
    if n_keys > 16 * n:
        keys = np.unique(cells)
        ranks = np.searchsorted(keys, cells)
        cells[:] = ranks
        return keys.shape[0]
    rank = np.zeros(n_keys, dtype=np.int64)
    for p in range(n):
        rank[cells[p]] = 1
    occupied = 0
    for key in range(n_keys):
        seen = rank[key]
        rank[key] = occupied
        occupied += seen
    for p in range(n):
        cells[p] = rank[cells[p]]
    return occupied


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _expected_entropy(conc: np.ndarray, weights: np.ndarray, found: np.ndarray, cells: np.ndarray, n_cells: int,
                      edges: np.ndarray, sigma: float) -> float:
    n, n_out = conc.size, edges.size + 1
    mass = np.empty(n)  # w_i (1 - f_i): a found particle (or one of no weight) reads nothing
    for i in range(n):
        mass[i] = 0.0 if found[i] or weights[i] <= 0.0 else weights[i]
    acc = np.zeros((n_out, n_cells))
    inv_sigma = 1.0 / sigma
    below = np.zeros(n)  # P(reading < edges[k - 1] | theta_i)
    cdf = np.empty(n)
    for k in range(n_out - 1):
        for i in range(n):  # vectorised: the normal CDF is plain arithmetic
            cdf[i] = normal_cdf_inline((edges[k] - conc[i]) * inv_sigma)
        row = acc[k]
        for i in range(n):
            row[cells[i]] += mass[i] * (cdf[i] - below[i])
        below, cdf = cdf, below
    row = acc[n_out - 1]
    for i in range(n):
        row[cells[i]] += mass[i] * (1.0 - below[i])
    return binned_entropy(acc)


@njit(cache=True)
def binned_entropy(acc: np.ndarray) -> float:
    """``sum_k Z_k H(u_k / Z_k)`` of the (outcome, cell) masses ``acc``: the expected entropy once the
    masses are binned."""
    total = 0.0
    for k in range(acc.shape[0]):
        z = 0.0
        s = 0.0
        for c in range(acc.shape[1]):
            a = acc[k, c]
            if a > 0.0:
                z += a
                s += a * math.log(a)
        if z > 0.0:
            total += z * math.log(z) - s
    return total


def expected_entropy(conc: np.ndarray, weights: np.ndarray, found: np.ndarray, cells: np.ndarray, n_cells: int,
                     edges: np.ndarray, sigma_m_gpm3: float) -> float:
    """Expected entropy (nats) of the source-position marginal after one reading at a candidate whose
    predicted concentrations per particle are ``conc``; ``found`` marks particles within theta_2.
    Cost: ``len(edges)`` normal CDFs per particle (:func:`autonomy.belief.batch_exp.normal_cdf_inline`, in
    vectorised loops: ~5 ns each, against ~30 for libm's ``erf``) and one log per occupied (outcome, cell)
    pair."""
    return float(_expected_entropy(np.ascontiguousarray(conc, dtype=np.float64),
                                   np.ascontiguousarray(weights, dtype=np.float64),
                                   np.ascontiguousarray(found, dtype=np.bool_), cells, n_cells,
                                   np.ascontiguousarray(edges, dtype=np.float64), float(sigma_m_gpm3)))


def entropy(weights: np.ndarray, cells: np.ndarray, n_cells: int) -> float:
    """Entropy (nats) of the source-position marginal on the cell grid."""
    mass = np.bincount(cells, weights=weights, minlength=n_cells)
    mass = mass[mass > 0] / mass.sum()
    return float(-(mass * np.log(mass)).sum())


def candidate_entropies(belief, points: list[moves.Point], search: SearchParams, params: StrategyParams
                        ) -> tuple[list[float], float]:
    """The expected entropy after a reading at each of ``points``, and the entropy now (nats)."""
    particles, weights = belief.particles, belief.weights
    cells, n_cells = source_cells(particles[:, :2], params.infotaxis_cell_m)
    edges = outcome_edges(search, params.infotaxis_outcomes)
    xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    values = _candidate_entropies(belief.predict_cloud(xy), np.ascontiguousarray(weights, dtype=np.float64),
                                  np.ascontiguousarray(particles[:, 0]), np.ascontiguousarray(particles[:, 1]), xy,
                                  float(search.theta2_m), cells, n_cells, edges, float(search.sigma_m_gpm3))
    return [float(v) for v in values], entropy(weights, cells, n_cells)


@njit(cache=True)
def _candidate_entropies(conc: np.ndarray, weights: np.ndarray, x_s: np.ndarray, y_s: np.ndarray, points: np.ndarray,
                         theta2: float, cells: np.ndarray, n_cells: int, edges: np.ndarray, sigma: float) -> np.ndarray:
    """:func:`expected_entropy` at each candidate ``points[p]`` (``conc[p]`` the particles' predictions there),
    the particles within ``theta2`` of it found."""
    values = np.empty(points.shape[0])
    found = np.empty(x_s.shape[0], dtype=np.bool_)
    for p in range(points.shape[0]):
        for i in range(x_s.shape[0]):
            found[i] = math.hypot(x_s[i] - points[p, 0], y_s[i] - points[p, 1]) < theta2
        values[p] = _expected_entropy(conc[p], weights, found, cells, n_cells, edges, sigma)
    return values


class InfotaxisStep(Decide):
    """The candidate move minimising the expected entropy."""

    behaviour = Behaviour.INFOTAXIS
    PORTS = (*Decide.PORTS, "belief")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Infotaxis Step", search, params, namespace=namespace)

    def candidates(self, here: moves.Point) -> list[moves.Point]:
        """``infotaxis_directions`` steps of ``infotaxis_step_m``, the first upflow, and the estimated
        source itself when it is nearer than a step but not yet within theta_2 (else a lattice of fixed
        steps may never come within theta_2 of it)."""
        upflow = moves.upflow_rad(self.search.flow_direction_rad)
        n, step = self.params.infotaxis_directions, self.params.infotaxis_step_m
        points = [moves.leg(here, upflow + 2 * math.pi * j / n, step) for j in range(n)]
        estimate = self.parameters.estimate_m
        if self.search.theta2_m <= moves.distance_m(here, estimate) < step:
            points.append(estimate)
        return points

    def decide(self) -> Move:
        here = self.helm.position_m()
        points = self.candidates(here)
        values, now = candidate_entropies(self.belief, points, self.search, self.params)
        best = int(np.argmin(values))
        goal = points[best]
        return Move((goal,), {"expected_entropy_nats": values[best], "entropy_nats": now,
                              "candidate": best, "length_m": moves.distance_m(here, goal),
                              "angle_rad": math.atan2(goal[1] - here[1], goal[0] - here[0])})


def build(search: SearchParams, params: StrategyParams, *, namespace: str) -> py_trees.behaviour.Behaviour:
    deliberative = composites.Sequence("Deliberative", memory=False, children=[
        DeriveParameters(namespace=namespace),
        composites.Selector("Behaviour Selection", memory=False, children=[
            declaration_branch(search, params, namespace), InfotaxisStep(search, params, namespace=namespace)]),
    ])
    return composites.Selector("Infotaxis", memory=False, children=[
        plume_search_branch(search, params, namespace),
        reactive_branch("Infotaxis OSL", search, params, deliberative, on_onset=False, on_loss=False,
                        namespace=namespace),
    ])
