"""Episode seeding: reproducible, independent, strategy-free keys."""

from __future__ import annotations

import numpy as np
import pytest

from autonomy.seeding import CHILDREN, EpisodeSeed


def test_same_key_same_streams():
    a = EpisodeSeed(7, 2, 11).generators()
    b = EpisodeSeed(7, 2, 11).generators()
    assert list(a) == list(CHILDREN)
    for name in CHILDREN:
        assert np.array_equal(a[name].random(8), b[name].random(8))


def test_children_and_runs_are_independent_streams():
    seeds = [EpisodeSeed(7, s, r) for s in range(2) for r in range(3)]
    firsts = {g.random() for s in seeds for g in s.generators().values()}
    assert len(firsts) == len(seeds) * len(CHILDREN)


def test_child_stream_does_not_depend_on_the_others():
    assert EpisodeSeed(1, 0, 0).generator("filter").random() == EpisodeSeed(1, 0, 0).generators()["filter"].random()


def test_bad_keys():
    with pytest.raises(ValueError, match="run_index"):
        EpisodeSeed(1, 0, -1)
    with pytest.raises(KeyError, match="unknown generator"):
        EpisodeSeed(1, 0, 0).generator("wind")
