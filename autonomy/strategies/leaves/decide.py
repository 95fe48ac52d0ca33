"""Deciding: the trigger conditions, the belief-derived parameters and the base of every decision
leaf (record the decision, make it the plan)."""

from __future__ import annotations

import math
from typing import Any

from py_trees.common import Status

from autonomy.belief import metrics
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.leaves.base import OslBehaviour, time_budget_s
from autonomy.strategies.moves import Point
from autonomy.strategies.records import Behaviour, DecisionRecord, Trigger
from autonomy.strategies.state import NAMESPACE, BeliefParameters, Due, Move, Plan


class NoDecisionDue(OslBehaviour):
    """Trigger conditions. SUCCESS while the current plan goes on; FAILURE, with the reason written to
    ``state/due``, when a decision is due: no plan yet, the plan's last waypoint reached, its time
    budget spent, or (for a pre-emptible plan) a detection onset (``on_onset``) or a loss of contact
    (``on_loss``) since it was decided."""

    READS = ("plan", "plan_waypoint", "state/contact", "state/onsets")
    WRITES = ("state/due",)
    PORTS = ("helm", "cpu_clock")

    def __init__(self, *, on_onset: bool, on_loss: bool, namespace: str = NAMESPACE) -> None:
        super().__init__("No Decision Due?", namespace=namespace)
        self.on_onset, self.on_loss = on_onset, on_loss

    def due(self) -> Trigger | None:
        plan: Plan | None = self.bb.get("plan")
        if plan is None:
            return Trigger.START
        if self.bb.get("plan_waypoint") == len(plan.waypoints_m) - 1 and self.helm.goal_reached():
            return Trigger.ARRIVAL
        if self.helm.time_s > plan.deadline_s:
            return Trigger.TIMEOUT
        if plan.preemptible:
            onset = self.on_onset and self.bb.get("state/onsets") > plan.onsets
            loss = self.on_loss and plan.detected and not self.bb.get("state/contact")
            if onset or loss:
                return Trigger.DETECTION
        return None

    def update(self) -> Status:
        trigger = self.due()
        if trigger is None:
            self.bb.set("state/due", None)
            return Status.SUCCESS
        self.bb.set("state/due", Due(trigger, self.cpu_clock()))
        self.feedback_message = f"decision due: {trigger}"
        return Status.FAILURE


class Decide(OslBehaviour):
    """A decision leaf: :meth:`decide` returns the waypoints and the numbers behind them, or None when
    it does not apply (FAILURE, so that a selector tries the next). The decision is recorded with the
    processor time since the trigger was noticed, and becomes the plan that Moving follows."""

    behaviour: Behaviour
    preemptible = True
    READS = ("state/due", "state/contact", "state/onsets", "state/concentration_gpm3", "state/summary",
             "state/parameters")
    WRITES = ("plan",)
    PORTS = ("helm", "record", "cpu_clock")

    def __init__(self, name: str, search: SearchParams, params: StrategyParams, *,
                 namespace: str = NAMESPACE) -> None:
        super().__init__(name, namespace=namespace)
        self.search, self.params = search, params
        self.record: DecisionRecord

    def decide(self) -> Move | None:
        raise NotImplementedError

    def update(self) -> Status:
        move = self.decide()
        if move is None:
            return Status.FAILURE
        self.commit(move)
        return Status.SUCCESS

    def commit(self, move: Move) -> None:
        behaviour = move.behaviour or self.behaviour
        due: Due = self.bb.get("state/due")
        now, here = self.helm.time_s, self.helm.position_m()
        detected = bool(self.bb.get("state/contact"))
        decision = self.record.add(
            time_s=now, position_m=here, behaviour=behaviour, trigger=due.trigger, waypoints_m=move.waypoints_m,
            concentration_gpm3=self.bb.get("state/concentration_gpm3"), detected=detected,
            belief=self.bb.get("state/summary"), compute_s=self.cpu_clock() - due.cpu_s, detail=move.detail)
        self.bb.set("plan", Plan(
            decision=decision.index, behaviour=behaviour, waypoints_m=decision.waypoints_m, issued_s=now,
            deadline_s=now + time_budget_s(here, decision.waypoints_m, self.search, self.params),
            detected=detected, onsets=self.bb.get("state/onsets"), preemptible=self.preemptible))
        self.feedback_message = f"{behaviour} to ({decision.goal_m[0]:.1f}, {decision.goal_m[1]:.1f})"

    @property
    def parameters(self) -> BeliefParameters:
        return self.bb.get("state/parameters")


class DeriveParameters(OslBehaviour):
    """The deliberative branch's first step: the belief summary at the agent (kept for the decision
    record) and the parameters the decisions use; at the first decision, U_1 (the uncertainty
    alpha = U_t / U_1 is measured against)."""

    READS = ("state/u1_m",)
    WRITES = ("state/summary", "state/parameters", "state/u1_m")
    PORTS = ("helm", "belief")

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Belief-Derived Parameters", namespace=namespace)

    def update(self) -> Status:
        x, y = self.helm.position_m()
        summary = metrics.summary(self.belief, x, y)
        self.bb.set("state/summary", summary)
        self.bb.set("state/parameters", parameters_from_summary(summary))
        if math.isnan(self.bb.get("state/u1_m")):
            self.bb.set("state/u1_m", float(summary.uncertainty_m))
        return Status.SUCCESS


def uncertainty_ratio(uncertainty_m: float, u1_m: float) -> float:
    """alpha = U_t / U_1, clipped to [0, 1]: 1 before U_1 is known (NaN), 0 when it is 0."""
    if math.isnan(u1_m):
        return 1.0
    return min(max(uncertainty_m / u1_m, 0.0), 1.0) if u1_m > 0 else 0.0


def parameters_from_summary(summary: Any) -> BeliefParameters:
    """The decision inputs from a ``metrics.BeliefSummary``. Where the estimated plume has no edges on the
    agent's crosswind line (the agent level with or upstream of the estimated source, or the modelled
    axis below tau_d there) the "farther boundary" is the axis point itself, a metre or less away, and
    every crossflow leg was the 1 m minimum (issue 15: 1700 one-metre legs in one S2 run until the time
    cap); there the crossflow length is U_t instead, the distance within which the belief places the
    source."""
    edges = summary.boundaries
    far = float(edges.farther_distance_m) if edges.half_width_m > 0 else float(summary.uncertainty_m)
    return BeliefParameters(estimate_m=(float(summary.mean[0]), float(summary.mean[1])),
                            uncertainty_m=float(summary.uncertainty_m), source_std_m=tuple(summary.source_std_m),
                            plume_width_m=float(summary.plume_width_m), far_edge_m=tuple(edges.farther_xy_m),
                            far_edge_distance_m=far)


def next_crossflow_sign(previous: int, here: Point, p: BeliefParameters, flow_direction_rad: float) -> int:
    """Crossflow deviations alternate sides; the first turns towards the farther estimated plume boundary."""
    if previous:
        return -previous
    return moves.side_of(here, moves.source_angle_rad(here, p.estimate_m, flow_direction_rad), p.far_edge_m)
