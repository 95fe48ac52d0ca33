"""The strategies' composites and leaves against py_trees' own: random trees of scripted leaves, built
with py_trees' classes and twice with ours, ticked (and now and then interrupted) side by side, ours by
their ``run`` and by py_trees' ``tick``; every status, current child, yielded node and initialise /
update / terminate call agrees."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from py_trees.common import ParallelPolicy, Status

from autonomy.strategies import composites
from autonomy.strategies.leaves.base import OslBehaviour

STATUSES = (Status.SUCCESS, Status.FAILURE, Status.RUNNING)


def scripted(base: type) -> type:
    class Scripted(base):
        """A leaf returning a random status drawn from its own stream, logging each call."""

        def __init__(self, name: str, seed: int, log: list) -> None:
            super().__init__(name)
            self.rng, self.log = np.random.default_rng(seed), log

        def initialise(self) -> None:
            self.log.append(("initialise", self.name))

        def update(self) -> Status:
            status = STATUSES[int(self.rng.integers(3))]
            self.log.append(("update", self.name, status))
            return status

        def terminate(self, new_status: Status) -> None:
            self.log.append(("terminate", self.name, new_status))

    return Scripted


PLAIN, OURS = scripted(py_trees.behaviour.Behaviour), scripted(OslBehaviour)
LIBRARY = {"selector": py_trees.composites.Selector, "sequence": py_trees.composites.Sequence,
           "parallel": py_trees.composites.Parallel}
STRATEGIES = {"selector": composites.Selector, "sequence": composites.Sequence, "parallel": composites.Parallel}


def build(rng: np.random.Generator, kinds: dict, leaf: type, log: list, depth: int = 0) -> py_trees.behaviour.Behaviour:
    """A random tree; the same ``rng`` state gives the same shape whatever ``kinds`` and ``leaf``."""
    n = int(rng.integers(1, 10_000))
    if depth == 3 or (depth > 0 and rng.random() < 0.35):
        return leaf(f"leaf{n}", n, log)
    kind = ("selector", "sequence", "parallel")[int(rng.integers(3))]
    children = [build(rng, kinds, leaf, log, depth + 1) for _ in range(int(rng.integers(1, 5)))]
    if kind != "parallel":
        return kinds[kind](f"{kind}{n}", memory=False, children=children)
    which = int(rng.integers(3))
    synchronise = bool(rng.random() < 0.5)
    if which == 0:
        policy = ParallelPolicy.SuccessOnAll(synchronise=synchronise)
    elif which == 1:
        policy = ParallelPolicy.SuccessOnOne()
    else:
        chosen = [c for c in children if rng.random() < 0.6] or children[:1]
        policy = ParallelPolicy.SuccessOnSelected(chosen, synchronise=synchronise)
    return kinds[kind](f"{kind}{n}", policy=policy, children=children)


def snapshot(root: py_trees.behaviour.Behaviour) -> list[tuple]:
    return [(node.name, node.status, getattr(node, "current_child", None) and node.current_child.name)
            for node in root.iterate()]


def run_side_by_side(seed: int, ticks: int) -> None:
    logs: tuple[list, list, list] = ([], [], [])
    reference = build(np.random.default_rng(seed), LIBRARY, PLAIN, logs[0])
    ours = build(np.random.default_rng(seed), STRATEGIES, OURS, logs[1])
    ticked = build(np.random.default_rng(seed), STRATEGIES, OURS, logs[2])  # ours through py_trees' tick
    assert composites.runs_fast(ours) and not composites.runs_fast(reference)
    interrupts = np.random.default_rng(seed + 1)
    for tick in range(ticks):
        if interrupts.random() < 0.1:
            for root in (reference, ours, ticked):
                root.stop(Status.INVALID)
        yielded = [n.name for n in reference.tick()]
        assert [n.name for n in ticked.tick()] == yielded, f"seed {seed} tick {tick}: yielded nodes differ"
        assert ours.run() is reference.status, f"seed {seed} tick {tick}: run() returned another status"
        for root, log in ((ours, logs[1]), (ticked, logs[2])):
            assert snapshot(root) == snapshot(reference), f"seed {seed} tick {tick}: statuses differ"
            assert log == logs[0], f"seed {seed} tick {tick}: calls differ"
    assert logs[0], "the leaves were never called"


@pytest.mark.parametrize("seed", range(40))
def test_composites_and_leaf_tick_match_py_trees(seed):
    run_side_by_side(seed, ticks=30)


def test_py_trees_debug_logging_runs_py_trees_own_stop(monkeypatch, capsys):
    monkeypatch.setattr(py_trees.logging, "level", py_trees.logging.Level.DEBUG)
    run_side_by_side(3, ticks=5)
    assert "stop(" in capsys.readouterr().out  # py_trees' debug messages were printed


def test_a_leaf_update_returning_no_status_is_refused():
    class Broken(OslBehaviour):
        def update(self):
            return "SUCCESS"

    with pytest.raises(TypeError, match="Broken.*returned 'SUCCESS', not a Status"):
        Broken("broken").run()
    with pytest.raises(TypeError, match="Broken.*returned 'SUCCESS', not a Status"):
        Broken("broken").tick_once()  # the same through py_trees' tick protocol
