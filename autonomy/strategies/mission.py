"""The strategy factory and the mission: one behaviour tree ticked on the mission clock.

The caller (the episode runner, the MAVSDK mission) owns time: it advances the world, then calls
:meth:`Mission.tick`, typically once per conductivity sample or faster. A mission ends when the
source is declared or the tree fails (the reason is in :attr:`Mission.failure`); Silkworm-Moth
never declares, so its caller ends it with :meth:`Mission.stop` (source reached, caps).
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from typing import Any, ClassVar

import py_trees
from py_trees.common import Access, Status

from autonomy.config import SearchParams, StrategyParams
from autonomy.ports import ConductivitySensor, Vehicle
from autonomy.strategies import composites, fast_cognitive, hybrid, infotaxis, silkworm, weighted
from autonomy.strategies import policy as policies
from autonomy.strategies.helm import Helm
from autonomy.strategies.records import DecisionRecord
from autonomy.strategies.state import KEYS, NAMESPACE

Builder = Callable[..., py_trees.behaviour.Behaviour]

STRATEGIES: dict[str, Builder] = {
    "hybrid": hybrid.build,
    "fast_cognitive": fast_cognitive.build,
    "silkworm": silkworm.build,
    "infotaxis": infotaxis.build,
    "weighted": weighted.build,
}
NEEDS_BELIEF = frozenset({"hybrid", "fast_cognitive", "infotaxis", "weighted"})


def needs_belief(name: str) -> bool:
    """Whether strategy ``name`` (built in, or a ``policy:...``) flies on a belief."""
    return name in NEEDS_BELIEF or policies.is_policy(name)


def check_strategy(name: str) -> str:
    """``name`` if it is a built-in strategy or a policy that loads; a clear ValueError otherwise."""
    if policies.is_policy(name):
        policies.load_policy(name)
    elif name not in STRATEGIES:
        raise ValueError(f"unknown strategy {name!r}; known: {', '.join(STRATEGIES)}, "
                         f"or {policies.PREFIX}package.module:callable")
    return name


def strategy_argument(value: str) -> str:
    """argparse's ``type=`` for ``--strategy``: a built-in name or a policy that loads."""
    import argparse

    try:
        return check_strategy(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def create_tree(name: str, search: SearchParams, strategy_params: StrategyParams, *,
                namespace: str = NAMESPACE, policy: policies.Policy | None = None) -> py_trees.trees.BehaviourTree:
    """The behaviour tree of strategy ``name`` (one of :data:`STRATEGIES`, or ``policy:package.module:callable``:
    the callable, or ``policy`` if given, flown in the Hybrid's tree), configured but not set up: it renders
    without a boat; :class:`Mission` binds the ports."""
    if policies.is_policy(name):
        root = policies.build(search, strategy_params, namespace=namespace,
                              policy=policy if policy is not None else policies.load_policy(name))
        return py_trees.trees.BehaviourTree(root)
    check_strategy(name)
    return py_trees.trees.BehaviourTree(STRATEGIES[name](search, strategy_params, namespace=namespace))


class MissionStatus(enum.StrEnum):
    RUNNING = "running"
    DECLARED = "declared"
    FAILED = "failed"
    STOPPED = "stopped"


class Mission:
    """One search with one strategy. ``belief`` may be None for ``silkworm`` only. ``policy`` is the
    callable of a ``policy:...`` strategy when the caller holds it already (see :func:`create_tree`).

    ``cpu_clock`` measures the processor time of each tick and decision for the reports; it never
    feeds a decision. One namespace holds one mission at a time; missions running side by side in one
    process need distinct namespaces.
    """

    _active: ClassVar[set[str]] = set()

    def __init__(self, strategy: str, vehicle: Vehicle, sensor: ConductivitySensor, belief: Any,
                 search: SearchParams, strategy_params: StrategyParams, *, namespace: str = NAMESPACE,
                 cpu_clock: Callable[[], float] = time.perf_counter, policy: policies.Policy | None = None) -> None:
        if needs_belief(strategy) and belief is None:
            raise ValueError(f"strategy {strategy!r} needs a belief")
        if namespace in Mission._active:
            raise RuntimeError(f"blackboard namespace {namespace!r} is in use by another mission")
        self.strategy = strategy
        self.namespace = namespace
        self.cpu_clock = cpu_clock
        self.record = DecisionRecord()
        self.helm = Helm(vehicle)
        self.compute_s = 0.0
        self.ticks = 0
        self.status = MissionStatus.RUNNING
        self.failure: str | None = None  # why the mission failed, once it has
        self._closed = False
        self.tree = create_tree(strategy, search, strategy_params, namespace=namespace, policy=policy)
        self._runs_fast = composites.runs_fast(self.tree.root)
        Mission._active.add(namespace)
        try:
            _clear_namespace(namespace)
            self._bb = py_trees.blackboard.Client(name=f"Mission {namespace}", namespace=namespace)
            for key, (_, initial) in KEYS.items():
                self._bb.register_key(key, access=Access.WRITE)
                self._bb.set(key, initial())
            self._bb.set("state/started_s", float(vehicle.time_s))
            self.tree.setup(helm=self.helm, sensor=sensor, belief=belief, record=self.record, cpu_clock=cpu_clock)
        except BaseException:
            self.close()
            raise

    def tick(self) -> MissionStatus:
        """Tick the tree once at the vehicle's current time."""
        if self.status is not MissionStatus.RUNNING:
            return self.status
        t0 = self.cpu_clock()
        self._tick_tree()
        self.helm.end_tick()
        self.compute_s += self.cpu_clock() - t0
        self.ticks += 1
        root = self.tree.root.status
        if root == Status.SUCCESS:
            self._finish(MissionStatus.DECLARED)
        elif root == Status.FAILURE:
            if self._bb.get("state/failure") is None:
                self._bb.set("state/failure", f"{self.tree.root.name}: no behaviour could act "
                                              f"({self.tree.root.tip().name} failed)")
            self._finish(MissionStatus.FAILED)
        return self.status

    def _tick_tree(self) -> None:
        """One tick of the tree: ``BehaviourTree.tick`` when a visitor or handler is attached to it (it walks
        the whole tree again afterwards, for them), else the root's tick alone, by the nodes' ``run``
        (:mod:`autonomy.strategies.composites`) unless py_trees logs at DEBUG."""
        tree = self.tree
        if tree.visitors or tree.pre_tick_handlers or tree.post_tick_handlers:
            tree.tick()
            return
        if self._runs_fast and py_trees.logging.level is not composites.DEBUG:
            tree.root.run()
        else:
            tree.root.tick_once()
        tree.count += 1

    @property
    def declared_source_m(self) -> tuple[float, float] | None:
        return None if self.record.declaration is None else self.record.declaration.source_m

    def stop(self) -> None:
        """End the mission from outside (source reached, caps): interrupt the tree and hold."""
        if self.status is MissionStatus.RUNNING:
            self.tree.interrupt()
            self._finish(MissionStatus.STOPPED)

    def _finish(self, status: MissionStatus) -> None:
        self.failure = self._bb.get("state/failure")
        self.status = status
        if status is not MissionStatus.DECLARED:
            self.helm.cancel()
            self.helm.end_tick()
        self.close()

    def close(self) -> None:
        """Release the blackboard keys and clients of this mission (done when it ends)."""
        if self._closed:
            return
        self._closed = True
        for node in self.tree.root.iterate():
            for client in node.blackboards:
                client.unregister(clear=True)
        if hasattr(self, "_bb"):
            self._bb.unregister(clear=True)
        _clear_namespace(self.namespace)
        Mission._active.discard(self.namespace)

    def __enter__(self) -> Mission:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def __repr__(self) -> str:
        return f"Mission({self.strategy!r}, {self.status}, {len(self.record)} decisions, {self.ticks} ticks)"


def _clear_namespace(namespace: str) -> None:
    prefix = namespace.rstrip("/") + "/"
    for key in [k for k in py_trees.blackboard.Blackboard.storage if k.startswith(prefix)]:
        py_trees.blackboard.Blackboard.unset(key)
