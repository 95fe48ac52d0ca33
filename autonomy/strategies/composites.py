"""py_trees' Selector, Sequence and Parallel with the tick that the strategies' trees can afford.

Each is the py_trees composite (same class for py_trees' displays, same children, same statuses,
same initialise / terminate / stop calls in the same order) with ``tick`` and ``stop`` rewritten
without what costs most in them per tick and serves no strategy: the debug messages formatted on
every tick whatever the log level, and ``itertools.islice``. Only the configurations the
strategies use are rewritten (Selector and Sequence without memory, every Parallel policy);
others, and every tick while py_trees' log level is DEBUG, run py_trees' own code.
``tests/autonomy/test_strategy_composites.py`` ticks random trees built both ways and compares
every status and call.
"""

from __future__ import annotations

from collections.abc import Iterator

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import ParallelPolicy, Status

INVALID, RUNNING, SUCCESS, FAILURE = Status.INVALID, Status.RUNNING, Status.SUCCESS, Status.FAILURE


DEBUG = py_trees.logging.Level.DEBUG  # at py_trees' log level DEBUG the tree ticks with py_trees' own code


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

    def tick(self) -> Iterator[Behaviour]:
        if self.memory or not self.children or py_trees.logging.level is DEBUG:
            yield from super().tick()
            return
        children = self.children
        if self.status is not RUNNING:
            self.current_child = children[0]
            self.initialise()
        previous = self.current_child
        for child in children:
            for node in child.tick():
                yield node
                if node is not child:
                    continue
                status = node.status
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
                    yield self
                    return
        self.stop(FAILURE)
        self.current_child = children[-1]
        yield self


class Sequence(_QuietStop, py_trees.composites.Sequence):
    """py_trees' Sequence: children in order while they succeed; a child that runs or fails ends
    the tick and stops the children after it."""

    def tick(self) -> Iterator[Behaviour]:
        if self.memory or not self.children or py_trees.logging.level is DEBUG:
            yield from super().tick()
            return
        children = self.children
        self.current_child = children[0]
        if self.status is not RUNNING:
            for child in children:
                if child.status is not INVALID:
                    child.stop(INVALID)
            self.initialise()
        last = len(children) - 1
        for index, child in enumerate(children):
            for node in child.tick():
                yield node
                if node is not child or node.status is SUCCESS:
                    continue
                for other in children[index + 1:]:
                    if other.status is not INVALID:
                        other.stop(INVALID)
                if node.status is not RUNNING:
                    self.stop(node.status)
                else:
                    self.status = node.status
                yield self
                return
            if index < last:
                self.current_child = children[index + 1]
        self.stop(SUCCESS)
        yield self


class Parallel(py_trees.composites.Parallel):
    """py_trees' Parallel: every child ticks every tick (with ``synchronise``, not those that have
    succeeded); FAILURE if one failed, SUCCESS when the policy's children have succeeded."""

    def tick(self) -> Iterator[Behaviour]:
        if not self.children or py_trees.logging.level is DEBUG:
            yield from super().tick()
            return
        self.validate_policy_configuration()
        children, policy = self.children, self.policy
        if self.status is not RUNNING:
            for child in children:
                if child.status is not INVALID:
                    child.stop(INVALID)
            self.current_child = None
            self.initialise()
        for child in children:
            if policy.synchronise and child.status is SUCCESS:
                continue
            yield from child.tick()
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
        yield self

    def stop(self, new_status: Status = INVALID) -> None:
        if py_trees.logging.level is DEBUG:
            super().stop(new_status)
            return
        for child in self.children:
            if child.status is RUNNING:
                child.stop(INVALID)
        _stop_composite(self, new_status)
