"""exp_batch / exp_inline: the vectorisable exp against numpy's, including its edges; the normal CDF against scipy's."""

from __future__ import annotations

from decimal import Decimal, localcontext

import numpy as np
from scipy.special import ndtr

from autonomy.belief.batch_exp import EXP32_FLUSH, EXP_FLUSH, EXP_POLY, exp32_batch, exp_batch, normal_cdf_batch


def _exp(x: np.ndarray) -> np.ndarray:
    out = np.array(x, dtype=np.float64)
    exp_batch(out, out.size)
    return out


def test_matches_numpy_within_one_ulp_over_the_whole_range():
    rng = np.random.default_rng(0)
    x = np.concatenate([np.linspace(EXP_FLUSH + 1e-9, 709.78, 2_000_001), rng.uniform(-40.0, 0.0, 500_000),
                        rng.uniform(EXP_FLUSH, 0.0, 500_000), rng.uniform(-1e-6, 1e-6, 1000),
                        [0.0, -0.0, 1.0, -1.0, np.log(2.0), -np.log(2.0) / 2, np.log(2.0) / 2]])
    got, ref = _exp(x), np.exp(x)
    assert np.max(np.abs(got - ref) / ref) <= np.finfo(float).eps  # 2.2e-16, well inside 1e-15


def test_polynomial_is_exp_to_double_precision_on_the_reduced_range():
    # in exact (50-digit) arithmetic, so that only the coefficients are judged, not the rounding
    with localcontext() as ctx:
        ctx.prec = 50
        half_ln2 = Decimal(2).ln() / 2
        worst = Decimal(0)
        for j in range(801):
            r = -half_ln2 + 2 * half_ln2 * j / 800
            p = Decimal(0)
            for c in reversed(EXP_POLY):
                p = p * r + Decimal(c)
            worst = max(worst, abs(p / r.exp() - 1))
    assert worst < Decimal("2e-17")  # a tenth of an ulp


def test_flushes_below_the_floor_and_overflows_to_inf():
    got = _exp(np.array([EXP_FLUSH, EXP_FLUSH - 1.0, -745.0, -1e300, -np.inf, np.nan, 709.79, 800.0, 1e300, np.inf]))
    assert np.array_equal(got[:6], np.zeros(6))
    assert np.all(np.isinf(got[6:])) and np.all(got[6:] > 0)


def test_only_the_first_n_are_touched():
    x = np.array([0.0, 1.0, 2.0])
    exp_batch(x, 2)
    assert x[2] == 2.0 and x[0] == 1.0


def test_float32_exp_within_two_ulp_flushes_and_overflows():
    rng = np.random.default_rng(1)
    x = np.concatenate([np.linspace(EXP32_FLUSH + 1e-3, 88.7, 1_000_001), rng.uniform(-20.0, 0.0, 100_000),
                        rng.uniform(-1e-4, 1e-4, 1000), [0.0, 1.0, -1.0]]).astype(np.float32)
    got = x.copy()
    exp32_batch(got, got.size)
    ref = np.exp(x.astype(np.float64))
    assert got.dtype == np.float32
    assert np.max(np.abs(got / ref - 1)) <= 2 * np.finfo(np.float32).eps / 2  # 2 ulp of 2^-24: 1.2e-7
    edge = np.array([EXP32_FLUSH, -87.0, -1e30, -np.inf, np.nan, 88.8, 1e30, np.inf], dtype=np.float32)
    exp32_batch(edge, edge.size)
    assert np.array_equal(edge[:5], np.zeros(5)) and np.all(np.isposinf(edge[5:]))


def _cdf(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    out = np.empty_like(x)
    normal_cdf_batch(x, out)
    return out


def test_normal_cdf_matches_scipy_in_absolute_and_relative_terms():
    rng = np.random.default_rng(0)
    # every range of Cody's approximation (|x| / sqrt 2 at 0.5 and 4) and both sides of each boundary
    joins = (np.sqrt(2.0) * np.array([0.5, 4.0])[:, None] + np.array([-1e-12, 0.0, 1e-12])).ravel()
    x = np.concatenate([np.linspace(-38.0, 38.0, 1_000_001), rng.normal(0.0, 3.0, 300_000), joins])
    x = np.concatenate([x, -x])
    got, ref = _cdf(x), ndtr(x)
    assert np.max(np.abs(got - ref)) <= 2 * np.finfo(float).eps  # 4.4e-16 absolute: what bin probabilities need
    tail = (ref > 1e-250) & (x < 0)
    assert np.max(np.abs(got[tail] / ref[tail] - 1)) < 5e-15  # and the small values are accurate too


def test_normal_cdf_edges():
    got = _cdf(np.array([0.0, -0.0, np.inf, -np.inf, -40.0, 40.0, np.nan]))
    assert got[:6].tolist() == [0.5, 0.5, 1.0, 0.0, 0.0, 1.0]
    assert np.isnan(got[6])
    x = np.linspace(-8.0, 8.0, 100_001)
    assert np.all(np.diff(_cdf(x)) >= 0.0)  # monotone, also across the ranges' joins
