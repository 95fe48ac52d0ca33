"""exp_batch: the vectorisable exp against numpy's, including its edges."""

from __future__ import annotations

import numpy as np

from autonomy.belief.batch_exp import EXP_FLUSH, exp_batch


def _exp(x: np.ndarray) -> np.ndarray:
    out = np.array(x, dtype=np.float64)
    exp_batch(out, out.size)
    return out


def test_matches_numpy_within_two_ulp():
    rng = np.random.default_rng(0)
    x = np.concatenate([np.linspace(EXP_FLUSH + 1e-9, 709.78, 200_001), rng.uniform(-40.0, 0.0, 100_000),
                        rng.uniform(-1e-6, 1e-6, 1000), [0.0, -0.0, 1.0, -1.0, np.log(2.0)]])
    got, ref = _exp(x), np.exp(x)
    assert np.max(np.abs(got - ref) / ref) <= 2 * np.finfo(float).eps


def test_flushes_below_the_floor_and_overflows_to_inf():
    got = _exp(np.array([EXP_FLUSH, EXP_FLUSH - 1.0, -1e300, -np.inf, 709.79, 800.0, 1e300, np.inf]))
    assert np.array_equal(got[:4], np.zeros(4))
    assert np.all(np.isinf(got[4:])) and np.all(got[4:] > 0)


def test_only_the_first_n_are_touched():
    x = np.array([0.0, 1.0, 2.0])
    exp_batch(x, 2)
    assert x[2] == 2.0 and x[0] == 1.0
