"""The Weighted strategy's contact filter (against the forward algorithm by enumeration and the
chain's matrix exponential) and its map of readings."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.linalg import expm

from autonomy.strategies.contact import ContactFilter, ReadingMap

PARAMS = {"mean_in_s": 20.0, "mean_out_s": 60.0, "p_detect_in": 0.3, "p_detect_out": 0.01}


def _transition(dt_s: float) -> np.ndarray:
    """P[i, j] = P(state j after dt | state i), states (in, out), from the chain's generator."""
    leave, enter = 1.0 / PARAMS["mean_in_s"], 1.0 / PARAMS["mean_out_s"]
    return expm(np.array([[-leave, leave], [enter, -enter]]) * dt_s)


def _by_enumeration(times: list[float], detections: list[bool], p_in0: float) -> float:
    """P(in at the last reading | all readings) summing over every path of hidden states."""
    emit = {True: (PARAMS["p_detect_in"], PARAMS["p_detect_out"]),
            False: (1 - PARAMS["p_detect_in"], 1 - PARAMS["p_detect_out"])}
    total = np.zeros(2)
    for path in itertools.product((0, 1), repeat=len(times)):
        w = (p_in0, 1 - p_in0)[path[0]] * emit[detections[0]][path[0]]
        for k in range(1, len(times)):
            w *= _transition(times[k] - times[k - 1])[path[k - 1], path[k]] * emit[detections[k]][path[k]]
        total[path[-1]] += w
    return total[0] / total.sum()


def test_prediction_is_the_chain_matrix_exponential():
    f = ContactFilter(**PARAMS, p_in=0.8)
    for dt in (0.0, 0.5, 7.0, 300.0):
        expected = np.array([0.8, 0.2]) @ _transition(dt)
        assert f.predict(dt) == pytest.approx(expected[0], abs=1e-12)
    assert f.predict(1e6) == pytest.approx(20.0 / 80.0)


def test_filter_matches_the_forward_algorithm_by_enumeration():
    rng = np.random.default_rng(4)
    for _ in range(5):
        times = list(np.cumsum(rng.uniform(0.2, 3.0, 7)))
        detections = list(rng.random(7) < 0.4)
        f = ContactFilter(**PARAMS, p_in=0.1)
        for t, d in zip(times, detections, strict=True):
            got = f.update(t, bool(d))
        assert got == pytest.approx(_by_enumeration(times, detections, 0.1), rel=1e-10)


def test_one_miss_in_a_patchy_plume_is_not_a_loss_of_contact():
    f = ContactFilter(**PARAMS)
    t = 0.0
    for _ in range(4):
        t += 0.5
        f.update(t, True)
    before = f.p_in
    assert before > 0.9
    after_miss = f.update(t + 0.5, False)
    assert 0.5 < after_miss < before
    misses = 1
    while f.p_in >= 0.5:
        misses += 1
        f.update(t + 0.5 * misses, False)
    assert 3 <= misses <= 20  # a run of misses ends contact, seconds rather than a fixed hold


def test_bad_filter_parameters_are_refused():
    with pytest.raises(ValueError, match="mean_in_s must be a finite number > 0"):
        ContactFilter(**{**PARAMS, "mean_in_s": 0.0})
    with pytest.raises(ValueError, match="p_detect_out .* must be below p_detect_in"):
        ContactFilter(**{**PARAMS, "p_detect_out": 0.5})
    f = ContactFilter(**PARAMS)
    f.update(2.0, False)
    with pytest.raises(ValueError, match="time order"):
        f.update(1.0, True)


def test_map_cells_decay_with_age():
    m = ReadingMap((0.0, 10.0, 0.0, 6.0), cell_m=2.0, decay_s=10.0)
    assert m.shape == (3, 5)
    m.add(0.0, (1.0, 1.0), True)
    m.add(0.0, (1.5, 0.5), False)
    m.add(5.0, (9.0, 5.0), True)
    hits, misses = m.weights(10.0)
    assert hits[0, 0] == pytest.approx(math.exp(-1.0)) and misses[0, 0] == pytest.approx(math.exp(-1.0))
    assert hits[2, 4] == pytest.approx(math.exp(-0.5))
    assert hits.sum() == pytest.approx(math.exp(-1.0) + math.exp(-0.5))
    m.add(10.0, (50.0, 50.0), True)
    assert m.outside == 1


def test_map_strongest_and_promise():
    m = ReadingMap((0.0, 20.0, 0.0, 20.0), cell_m=2.0, decay_s=100.0)
    for k in range(3):
        m.add(float(k), (15.0, 15.0), True)
    m.add(3.0, (5.0, 5.0), True)
    for k in range(4):
        m.add(4.0 + k, (5.0, 15.0), False)
    here = (1.0, 1.0)
    assert m.centre(m.strongest(10.0, exclude=set(), farther_than_m=0.0, here=here)) == (15.0, 15.0)
    top = m.cell((15.0, 15.0))
    assert m.centre(m.strongest(10.0, exclude={top}, farther_than_m=0.0, here=here)) == (5.0, 5.0)
    assert m.strongest(10.0, exclude={top}, farther_than_m=10.0, here=here) is None
    assert m.promise(10.0, (15.0, 15.0), 3.0) > 2.5
    assert m.promise(10.0, (5.0, 15.0), 3.0) < -3.5
    assert m.promise(10.0, (10.0, 0.0), 1.0) == 0.0


def test_bad_map_is_refused():
    with pytest.raises(ValueError, match="cell_m > 0"):
        ReadingMap((0.0, 1.0, 0.0, 1.0), cell_m=0.0, decay_s=1.0)
