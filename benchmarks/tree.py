"""Time of one tick of each strategy's behaviour tree (``perf_counter``), the belief's update taken out.

The stream: the scripted steady-plume world of the strategy tests (``benchmarks.strategies``: Q = 200
g/s, the agent 80 m downflow and 10 m aside, 0.5 m/s, readings at 2 Hz, N = 5000 particles), one
mission tick per reading. Each tick is timed with ``perf_counter``; the time the belief spends in
``update`` (timed the same way, by a thin proxy) is subtracted, so what is left is the tree: the
py_trees composites, the leaves, the blackboard, the helm and, on a decision tick, the belief summary
and the decision. Ticks that recorded a decision are reported apart from the others.

The baseline, in the same process and on the same stream: the tree as it was ticked before it was
made cheaper (``legacy``): every leaf reads and writes the blackboard through its py_trees
``Client`` (access checks, key remapping and activity stream on each get and set) and the mission
ticks ``BehaviourTree.tick`` (which walks the whole tree again after the tick for visitors). Both
paths must take the same decisions; the benchmark checks it. Also printed: what the clock the
episodes give the mission (``time.process_time``, a system call on this VM) adds per tick, since the
mission reads it twice per tick to measure the paper's computation time.

Then where a Hybrid tick goes: the time in each leaf class's ``update`` per call and per tick (the
rest of a tick is py_trees' protocol around the leaves: initialise, stop, terminate, the composites).

Target: a tick without a decision costs at most 30 us (median), so that the tree no longer dominates
an episode (the world's step between two readings of an S2 episode costs ~2 ms of CPU here).
Run: python -m benchmarks.tree [episodes]
"""

from __future__ import annotations

import statistics
import sys
import time
import timeit
import types
from collections.abc import Iterator
from typing import Any

import numpy as np

from autonomy.belief.particle_filter import ParticleBelief
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import Mission, MissionStatus
from autonomy.strategies.leaves.base import OslBehaviour
from tests.support.strategy import KinematicAgent, ScriptedSensor, StaticPlume

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
GEOMETRY = {"water_depth_m": 20.0, "sensor_depth_m": 0.0, "source_depth_m": 0.0}
PLUME = StaticPlume(source_m=(140.0, 0.0), q_gps=200.0)
STRATEGIES = ("hybrid", "fast_cognitive", "infotaxis", "silkworm")
TARGET_US = 30.0


class TimedBelief:
    """The belief, with the processor time of its updates accumulated in ``spent_s``."""

    def __init__(self, belief: ParticleBelief) -> None:
        self._belief = belief
        self.spent_s = 0.0

    def update(self, x_m: float, y_m: float, concentration_gpm3: float) -> bool:
        t0 = time.perf_counter()
        ok = self._belief.update(x_m, y_m, concentration_gpm3)
        self.spent_s += time.perf_counter() - t0
        return ok

    def __getattr__(self, name: str) -> Any:
        return getattr(self._belief, name)


def make_legacy(mission: Mission) -> None:
    """The old path on one mission: py_trees' own tick and stop on every node, the blackboard through
    the py_trees clients, BehaviourTree.tick."""
    for node in mission.tree.root.iterate():
        library = next(cls for cls in type(node).__mro__ if cls.__module__.startswith("py_trees."))
        node.tick = types.MethodType(library.tick, node)
        node.stop = types.MethodType(library.stop, node)
        if isinstance(node, OslBehaviour):
            node.bb = node.client
    mission._tick_tree = mission.tree.tick


def episode(strategy: str, seed: int, legacy: bool) -> tuple[list[float], list[float], list[tuple]]:
    """One scripted episode: tree-only microseconds of the ticks without and with a decision, and the
    decisions (time, behaviour, goal) for the comparison of the two paths."""
    agent, sensor = KinematicAgent(60.0, -10.0), ScriptedSensor()
    belief = None if strategy == "silkworm" else TimedBelief(
        ParticleBelief(SEARCH, rng=np.random.default_rng(seed), **GEOMETRY))
    mission = Mission(strategy, agent, sensor, belief, SEARCH, StrategyParams(), cpu_clock=time.perf_counter)
    if legacy:
        make_legacy(mission)
    plain, deciding = [], []
    dt_s, substeps = 0.1, 5
    while agent.time_s < 1800.0:
        sensor.push(agent.time_s, PLUME.concentration(*agent.position_m()))
        before_decisions, before_belief = len(mission.record), belief.spent_s if belief else 0.0
        t0 = time.perf_counter()
        status = mission.tick()
        tick_s = time.perf_counter() - t0 - ((belief.spent_s - before_belief) if belief else 0.0)
        (deciding if len(mission.record) > before_decisions else plain).append(1e6 * tick_s)
        if status is not MissionStatus.RUNNING:
            break
        for _ in range(substeps):
            agent.step(dt_s)
        if np.hypot(agent.x - PLUME.source_m[0], agent.y - PLUME.source_m[1]) <= 2.0:
            break
    mission.stop()
    return plain, deciding, [(d.time_s, str(d.behaviour), d.goal_m) for d in mission.record]


def measure(strategy: str, episodes: int) -> dict[str, Any]:
    """Both paths, episode by episode interleaved (so that the load of the machine falls on both)."""
    out = {path: ([], []) for path in ("new", "legacy")}
    same = True
    for seed in range(episodes):
        runs = {path: episode(strategy, seed, path == "legacy") for path in ("legacy", "new")}
        same &= runs["new"][2] == runs["legacy"][2]
        for path, (plain, deciding, _) in runs.items():
            out[path][0].extend(plain)
            out[path][1].extend(deciding)
    return {"same": same, **out}


def leaf_breakdown(strategy: str, episodes: int) -> list[tuple[str, float, float]]:
    """Where a tick goes: each leaf class's ``update`` timed (perf_counter) over the strategy's episodes,
    as (class, microseconds per call, microseconds per tick), the belief's update taken out of Sensing's."""
    spent: dict[str, float] = {}
    calls: dict[str, int] = {}
    originals = {}

    def timed(cls: type) -> Any:
        update = cls.update

        def wrapper(self: OslBehaviour) -> Any:
            belief = getattr(self, "belief", None)
            before = belief.spent_s if isinstance(belief, TimedBelief) else 0.0
            t0 = time.perf_counter()
            status = update(self)
            dt = time.perf_counter() - t0
            if isinstance(belief, TimedBelief):
                dt -= belief.spent_s - before
            spent[cls.__name__] = spent.get(cls.__name__, 0.0) + dt
            calls[cls.__name__] = calls.get(cls.__name__, 0) + 1
            return status
        return wrapper

    def leaf_classes(base: type) -> Iterator[type]:
        for sub in base.__subclasses__():
            yield sub
            yield from leaf_classes(sub)

    for cls in set(leaf_classes(OslBehaviour)):
        if "update" in cls.__dict__:
            originals[cls] = cls.__dict__["update"]
            cls.update = timed(cls)
    ticks = 0
    try:
        for seed in range(episodes):
            plain, deciding, _ = episode(strategy, seed, False)
            ticks += len(plain) + len(deciding)
    finally:
        for cls, update in originals.items():
            cls.update = update
    rows = [(name, 1e6 * spent[name] / calls[name], 1e6 * spent[name] / ticks) for name in spent]
    return sorted(rows, key=lambda row: -row[2])


def clock_cost_us(clock, n: int = 2000) -> float:
    return 1e6 * timeit.timeit(clock, number=n) / n


def main(episodes: int) -> None:
    episode("hybrid", 0, False)  # compile the belief's kernels
    print(f"tree-only time per tick (perf_counter; belief update taken out), {episodes} scripted episodes each")
    print(f"{'strategy':15s} {'ticks':>6s} {'us/tick med':>11s} {'mean':>7s} {'legacy med':>10s} {'ratio':>6s} "
          f"{'decisions':>9s} {'us/dec med':>10s} {'legacy':>8s} {'same':>5s}")
    worst = 0.0
    for strategy in STRATEGIES:
        r = measure(strategy, episodes)
        new_plain, new_dec = r["new"]
        old_plain, old_dec = r["legacy"]
        med, old_med = statistics.median(new_plain), statistics.median(old_plain)
        worst = max(worst, med)
        print(f"{strategy:15s} {len(new_plain):6d} {med:11.1f} {statistics.mean(new_plain):7.1f} {old_med:10.1f} "
              f"{old_med / med:5.1f}x {len(new_dec):9d} {statistics.median(new_dec):10.0f} "
              f"{statistics.median(old_dec):8.0f} {'yes' if r['same'] else 'NO':>5s}")
        if not r["same"]:
            raise SystemExit(f"{strategy}: the two paths took different decisions")
    process_us, perf_us = clock_cost_us(time.process_time), clock_cost_us(time.perf_counter)
    print(f"\nclock reads per call: time.process_time {process_us:.1f} us, time.perf_counter {perf_us:.2f} us; "
          f"the mission reads its clock twice per tick: +{2 * process_us:.0f} us per tick with process_time")
    print("\nwhere a Hybrid tick goes: each leaf class's update (perf_counter around it, the belief's update taken "
          "out; Condition and Decide stand for the leaves that inherit their update)")
    for name, per_call, per_tick in leaf_breakdown("hybrid", episodes):
        print(f"  {name:28s} {per_call:7.2f} us per call {per_tick:7.2f} us per tick")
    verdict = "met" if worst <= TARGET_US else "MISSED"
    print(f"target: median tree tick without a decision <= {TARGET_US:g} us: worst strategy {worst:.1f} us "
          f"-> {verdict}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
