"""The Infotaxis expected-entropy kernel against a plain numpy/scipy reference and analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from autonomy.belief import ParticleBelief
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import infotaxis
from tests.support.infotaxis_reference import (
    candidate_entropies_per_candidate,
    expected_entropy_libm,
    expected_entropy_reference,
    source_cells_numpy,
)

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))


def random_case(rng, n=400):
    xy = np.column_stack([rng.uniform(50, 200, n), rng.uniform(-15, 15, n)])
    weights = rng.random(n) ** 3
    weights /= weights.sum()
    conc = rng.exponential(8.0, n) * (rng.random(n) < 0.6)
    found = rng.random(n) < 0.05
    return xy, weights, conc, found


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("n_outcomes", [2, 8])
def test_kernel_matches_the_reference(seed, n_outcomes):
    rng = np.random.default_rng(seed)
    xy, weights, conc, found = random_case(rng)
    cells, n_cells = infotaxis.source_cells(xy, 5.0)
    edges = infotaxis.outcome_edges(SEARCH, n_outcomes)
    got = infotaxis.expected_entropy(conc, weights, found, cells, n_cells, edges, SEARCH.sigma_m_gpm3)
    want = expected_entropy_reference(conc, weights, found, cells, n_cells, edges, SEARCH.sigma_m_gpm3)
    assert got == pytest.approx(want, rel=1e-10)
    # and the libm-erf loop it replaced, to the rounding of the two normal CDFs (a few 1e-16 each)
    libm = expected_entropy_libm(conc, weights, found, cells, n_cells, edges, SEARCH.sigma_m_gpm3)
    assert got == pytest.approx(libm, rel=1e-13)


def test_an_uninformative_reading_leaves_the_entropy_given_not_found():
    rng = np.random.default_rng(3)
    xy, weights, _, found = random_case(rng)
    cells, n_cells = infotaxis.source_cells(xy, 5.0)
    conc = np.full(len(weights), 4.0)  # every particle predicts the same reading
    edges = infotaxis.outcome_edges(SEARCH, 8)
    got = infotaxis.expected_entropy(conc, weights, found, cells, n_cells, edges, SEARCH.sigma_m_gpm3)
    not_found = weights * ~found
    p_found = weights[found].sum()
    assert got == pytest.approx((1 - p_found) * infotaxis.entropy(not_found, cells, n_cells))


def test_a_decisive_reading_removes_the_entropy():
    xy = np.array([[60.0, 0.0], [61.0, 0.0], [100.0, 0.0], [101.0, 0.0]])
    weights = np.full(4, 0.25)
    cells, n_cells = infotaxis.source_cells(xy, 0.5)
    assert n_cells == 4
    edges = infotaxis.outcome_edges(SEARCH, 8)
    conc = np.array([0.0, 20.0, 40.0, 60.0])  # 2 sigma_m apart: the bin tells the particle
    got = infotaxis.expected_entropy(conc, weights, np.zeros(4, bool), cells, n_cells, edges, 0.01)
    assert got == pytest.approx(0.0, abs=1e-9)
    assert infotaxis.entropy(weights, cells, n_cells) == pytest.approx(np.log(4))
    # finding the source is the end of uncertainty too
    everything_found = infotaxis.expected_entropy(np.zeros(4), weights, np.ones(4, bool), cells, n_cells, edges, 1.0)
    assert everything_found == 0.0


def test_source_cells_are_compact():
    xy = np.array([[0.0, 0.0], [0.4, 0.4], [3.0, 0.0], [0.0, 3.0], [3.2, 0.1]])
    cells, n = infotaxis.source_cells(xy, 1.0)
    assert n == 3
    assert cells[0] == cells[1] and cells[2] == cells[4] and len({cells[0], cells[2], cells[3]}) == 3


@pytest.mark.parametrize("spread_m", [0.3, 5.0, 40.0, 1e5])  # the last one's key range takes the sort
def test_source_cells_number_the_cells_as_np_unique_does(spread_m):
    rng = np.random.default_rng(int(spread_m * 10))
    xy = np.column_stack([rng.normal(140.0, spread_m, 3000), rng.normal(0.0, spread_m / 3, 3000)])
    xy[:500] = xy[500:1000]  # shared cells
    cells, n = infotaxis.source_cells(xy, 1.0)
    want, n_want = source_cells_numpy(xy, 1.0)
    assert n == n_want and np.array_equal(cells, want)


def test_the_candidate_search_is_the_per_candidate_one_bit_for_bit():
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(8), water_depth_m=3.0, sensor_depth_m=0.5,
                            source_depth_m=0.5)
    for x in np.linspace(60.0, 180.0, 40):
        belief.update(x, 1.0, 3.0)
    belief.force_resample()
    points = [(100.0, 0.0), (105.0, 0.0), (100.0, 5.0), (belief.particles[0, 0], belief.particles[0, 1])]
    got = infotaxis.candidate_entropies(belief, points, SEARCH, StrategyParams())
    assert got == candidate_entropies_per_candidate(belief, points, SEARCH, StrategyParams())
    assert 0.0 <= min(got[0]) and max(got[0]) <= got[1] + 1e-12  # a reading never adds entropy, on average
