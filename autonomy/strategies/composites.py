"""py_trees' Selector, Sequence and Parallel with a tick that the strategies' trees can afford.

Each is the py_trees composite (same class for py_trees' displays, same children, same statuses,
same initialise / terminate / stop calls in the same order) with two additions: ``stop`` without the
debug message py_trees formats on every call whatever the log level, and :meth:`run`, one tick that
returns the status instead of yielding every node it ticks (py_trees' ``tick`` is a chain of
generators: each node ticked is handed up through every ancestor, and one generator is made per
node per tick: dropping it took ``benchmarks.tree`` from 4.2-4.8x to 5.1-5.8x its legacy path). The mission ticks with
``run`` when nothing watches the nodes go by (no visitor or tick handler, py_trees' log
level above DEBUG) and with py_trees' ``tick`` otherwise. ``run`` covers the configurations the
strategies use (Selector and Sequence without memory, every Parallel policy); others tick through
py_trees' code. ``tests/autonomy/test_strategy_composites.py`` ticks random trees both ways and
compares every status and call.
"""

from __future__ import annotations

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import ParallelPolicy, Status

INVALID, RUNNING, SUCCESS, FAILURE = Status.INVALID, Status.RUNNING, Status.SUCCESS, Status.FAILURE


DEBUG = py_trees.logging.Level.DEBUG  # at py_trees' log level DEBUG the tree ticks with py_trees' own code


def runs_fast(root: Behaviour) -> bool:
    """Whether every node of the tree under ``root`` has a ``run`` (a composite's ``run`` calls its
    children's, so the mission ticks with it only then)."""
    return all(callable(getattr(node, "run", None)) for node in root.iterate())


def _tick_slowly(node: Behaviour) -> Status:
    """A configuration ``run`` does not cover: py_trees' own tick."""
    node.tick_once()
    return node.status


def _stop_composite(node: py_trees.composites.Composite, new_status: Status) -> None:
    """``Composite.stop``: on INVALID forget the current child and stop every child not INVALID."""
    if new_status is INVALID:
        node.current_child = None
        for child in node.children:
            if child.status is not INVALID:
                child.stop(new_status)
    node.terminate(new_status)
    node.status = new_status
    node.iterator = node.tick()


class _QuietStop:
    """Selector's and Sequence's ``stop`` (py_trees' ``Composite.stop``) without its debug message."""

    def stop(self, new_status: Status = INVALID) -> None:
        if py_trees.logging.level is DEBUG:
            super().stop(new_status)  # type: ignore[misc]
        else:
            _stop_composite(self, new_status)  # type: ignore[arg-type]


class Selector(_QuietStop, py_trees.composites.Selector):
    """py_trees' Selector: the first child that does not fail decides; a child that runs or
    succeeds ahead of the one that did before interrupts (stops) every child after it."""

    def run(self) -> Status:
        """py_trees' ``Selector.tick`` (without memory), returning the status."""
        children = self.children
        if self.memory or not children:
            return _tick_slowly(self)
        if self.status is not RUNNING:
            self.current_child = children[0]
            self.initialise()
        previous = self.current_child
        for child in children:
            status = child.run()
            if status is RUNNING or status is SUCCESS:
                self.current_child = child
                if previous is None or previous != child:
                    passed = False
                    for other in children:
                        if passed and other.status is not INVALID:
                            other.stop(INVALID)
                        passed = passed or other == child
                if status is SUCCESS:
                    self.stop(status)
                else:
                    self.status = status
                return status
        self.stop(FAILURE)
        self.current_child = children[-1]
        return FAILURE


class Sequence(_QuietStop, py_trees.composites.Sequence):
    """py_trees' Sequence: children in order while they succeed; a child that runs or fails ends
    the tick and stops the children after it."""

    def run(self) -> Status:
        """py_trees' ``Sequence.tick`` (without memory), returning the status."""
        children = self.children
        if self.memory or not children:
            return _tick_slowly(self)
        self.current_child = children[0]
        if self.status is not RUNNING:
            for child in children:
                if child.status is not INVALID:
                    child.stop(INVALID)
            self.initialise()
        last = len(children) - 1
        for index, child in enumerate(children):
            status = child.run()
            if status is not SUCCESS:
                for other in children[index + 1:]:
                    if other.status is not INVALID:
                        other.stop(INVALID)
                if status is not RUNNING:
                    self.stop(status)
                else:
                    self.status = status
                return status
            if index < last:
                self.current_child = children[index + 1]
        self.stop(SUCCESS)
        return SUCCESS


class Parallel(py_trees.composites.Parallel):
    """py_trees' Parallel: every child ticks every tick (with ``synchronise``, not those that have
    succeeded); FAILURE if one failed, SUCCESS when the policy's children have succeeded."""

    def run(self) -> Status:
        """py_trees' ``Parallel.tick``, returning the status."""
        children, policy = self.children, self.policy
        if not children:
            return _tick_slowly(self)
        self.validate_policy_configuration()
        if self.status is not RUNNING:
            for child in children:
                if child.status is not INVALID:
                    child.stop(INVALID)
            self.current_child = None
            self.initialise()
        for child in children:
            if policy.synchronise and child.status is SUCCESS:
                continue
            child.run()
        new_status = RUNNING
        self.current_child = children[-1]
        failed = next((child for child in children if child.status is FAILURE), None)
        if failed is not None:
            self.current_child = failed
            new_status = FAILURE
        elif isinstance(policy, ParallelPolicy.SuccessOnAll):
            if all(child.status is SUCCESS for child in children):
                new_status = SUCCESS
        elif isinstance(policy, ParallelPolicy.SuccessOnOne):
            for child in reversed(children):
                if child.status is SUCCESS:
                    new_status = SUCCESS
                    self.current_child = child
                    break
        elif isinstance(policy, ParallelPolicy.SuccessOnSelected):
            if all(child.status is SUCCESS for child in policy.children):
                new_status = SUCCESS
                self.current_child = policy.children[-1]
        else:
            raise RuntimeError(f"this parallel has been configured with an unrecognised policy [{type(policy)}]")
        if new_status is not RUNNING:
            self.stop(new_status)
        self.status = new_status
        return new_status

    def stop(self, new_status: Status = INVALID) -> None:
        if py_trees.logging.level is DEBUG:
            super().stop(new_status)
            return
        for child in self.children:
            if child.status is RUNNING:
                child.stop(INVALID)
        _stop_composite(self, new_status)
