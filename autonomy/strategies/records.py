"""The decision record: every movement decision a strategy takes, and the counts the paper reports.

A decision is taken when a strategy picks a new goal: a plume-search leg, a source-directed or
crossflow move, a memory recovery, a declaration ellipse, a Silkworm-Moth surge, cast or spiral
leg, or an Infotaxis step. The counts of the paper's Table 3 (decisions, behaviour switches and
continuations, crossflow and source-directed decisions) are derived from the record, over the
decisions taken after the plume was found (plume-search legs are recorded but not counted).
"""

from __future__ import annotations

import enum
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any


class Behaviour(enum.StrEnum):
    """What a decision does; the values are the labels stored in records and logs."""

    PLUME_SEARCH = "plume_search"
    SOURCE_DIRECTED = "source_directed"
    CROSSFLOW = "crossflow"
    RECOVERY = "recovery"
    DECLARATION = "declaration"
    SURGE = "surge"
    CAST = "cast"
    SPIRAL = "spiral"
    INFOTAXIS = "infotaxis"
    POLICY_LEG = "policy_leg"  # a motion-level policy's leg (autonomy.strategies.policy)


class Trigger(enum.StrEnum):
    """Why a decision was taken."""

    START = "start"  # no goal yet (the first decision of a branch)
    ARRIVAL = "arrival"  # the previous goal was reached
    DETECTION = "detection"  # the detection state changed and pre-empted the move
    TIMEOUT = "timeout"  # the previous goal was not reached in its time budget (mission clock)
    WITHDRAWAL = "withdrawal"  # the belief diverged while the declaration ellipse was flown (Weighted)


@dataclass(frozen=True)
class Decision:
    """One movement decision.

    ``belief`` is the belief summary at decision time (``autonomy.belief.metrics.BeliefSummary``),
    None for strategies without a belief. ``compute_s`` is the processor time spent deciding (belief
    metrics and goal), measured for reporting only; it never feeds a decision. ``detail`` holds the
    numbers behind the goal (step length, angle, alpha, crossflow sign, expected entropy, ...).
    """

    index: int
    time_s: float
    position_m: tuple[float, float]
    behaviour: Behaviour
    trigger: Trigger
    waypoints_m: tuple[tuple[float, float], ...]
    concentration_gpm3: float
    detected: bool
    belief: Any
    compute_s: float
    detail: Mapping[str, float] = field(default_factory=dict)

    @property
    def goal_m(self) -> tuple[float, float]:
        """The final waypoint of the decision."""
        return self.waypoints_m[-1]

    def row(self) -> dict[str, Any]:
        """The decision as ``decisions.jsonl`` and campaign records hold it (JSON-ready, floats exact)."""
        return {"index": self.index, "time_s": self.time_s, "position_m": list(self.position_m),
                "behaviour": str(self.behaviour), "trigger": str(self.trigger),
                "waypoints_m": [list(w) for w in self.waypoints_m], "concentration_gpm3": self.concentration_gpm3}


@dataclass(frozen=True)
class Declaration:
    """The source declared at the end of a search."""

    time_s: float
    position_m: tuple[float, float]
    source_m: tuple[float, float]
    uncertainty_m: float
    belief: Any


@dataclass(frozen=True)
class DecisionCounts:
    """The paper's decision counts (Table 3), over the decisions after the plume was found.

    A switch is a decision whose behaviour differs from the previous counted decision, a
    continuation one that repeats it, so ``switches + continuations == decisions - 1``.
    """

    decisions: int
    switches: int
    continuations: int
    crossflow: int
    source_directed: int
    by_behaviour: Mapping[str, int]
    plume_search_legs: int


class DecisionRecord:
    """An append-only list of decisions and, at the end, the declaration (if any)."""

    def __init__(self) -> None:
        self._decisions: list[Decision] = []
        self.declaration: Declaration | None = None

    def __len__(self) -> int:
        return len(self._decisions)

    def __iter__(self):
        return iter(self._decisions)

    def __getitem__(self, i: int) -> Decision:
        return self._decisions[i]

    @property
    def decisions(self) -> tuple[Decision, ...]:
        return tuple(self._decisions)

    def add(self, *, time_s: float, position_m: tuple[float, float], behaviour: Behaviour, trigger: Trigger,
            waypoints_m: tuple[tuple[float, float], ...], concentration_gpm3: float, detected: bool,
            belief: Any = None, compute_s: float = 0.0, detail: Mapping[str, float] | None = None) -> Decision:
        if not waypoints_m:
            raise ValueError("a decision needs at least one waypoint")
        decision = Decision(
            index=len(self._decisions), time_s=float(time_s), position_m=(float(position_m[0]), float(position_m[1])),
            behaviour=Behaviour(behaviour), trigger=Trigger(trigger),
            waypoints_m=tuple((float(x), float(y)) for x, y in waypoints_m),
            concentration_gpm3=float(concentration_gpm3), detected=bool(detected), belief=belief,
            compute_s=float(compute_s), detail=dict(detail or {}),
        )
        self._decisions.append(decision)
        return decision

    def declare(self, declaration: Declaration) -> None:
        if self.declaration is not None:
            raise RuntimeError("the source was already declared")
        self.declaration = declaration

    def counts(self) -> DecisionCounts:
        counted = [d.behaviour for d in self._decisions if d.behaviour is not Behaviour.PLUME_SEARCH]
        switches = sum(1 for a, b in zip(counted, counted[1:], strict=False) if a is not b)
        by_behaviour = Counter(str(b) for b in counted)
        return DecisionCounts(
            decisions=len(counted),
            switches=switches,
            continuations=max(len(counted) - 1, 0) - switches,
            crossflow=by_behaviour.get(Behaviour.CROSSFLOW, 0),
            source_directed=by_behaviour.get(Behaviour.SOURCE_DIRECTED, 0),
            by_behaviour=dict(by_behaviour),
            plume_search_legs=len(self._decisions) - len(counted),
        )

    def compute_s(self) -> float:
        """Total processor time spent in decisions."""
        return sum(d.compute_s for d in self._decisions)
