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
    """Compact grid-cell index of each particle's (x_s, y_s) and the number of occupied cells."""
    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    _, cells = np.unique(ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1], return_inverse=True)
    return cells.astype(np.int64), int(cells.max()) + 1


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
    values = []
    for x, y in points:
        found = np.hypot(particles[:, 0] - x, particles[:, 1] - y) < search.theta2_m
        values.append(expected_entropy(belief.predict(x, y, particles), weights, found, cells, n_cells, edges,
                                       search.sigma_m_gpm3))
    return values, entropy(weights, cells, n_cells)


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
