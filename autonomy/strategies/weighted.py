"""Weighted Fast-Cognitive: the paper's future work ("probabilistic behaviour weighting based on
detection history and spatial mapping of concentrations"), built on the Hybrid's tree.

Three changes to the Hybrid (``hybrid.py``):

- contact is a probability, not a switch: a two-state filter over in-plume / out-of-plume with
  intermittency rates (:class:`autonomy.strategies.contact.ContactFilter`) gives P(in the plume)
  after every reading, and each decision's step is the blend P x v_e + (1 - P) x v_x of the
  source-directed and the crossflow vectors (labelled source-directed when P >= 1/2). Decisions are
  triggered, as the Hybrid's, by arrival, a spent time budget, and P crossing 1/2 either way;
- a map of the readings (:class:`autonomy.strategies.contact.ReadingMap`: detections and
  non-detections per cell, fading with age) chooses the crossflow side (the side whose goal has the
  more promising evidence, when either has recent detections near it; otherwise the sides alternate
  as the Hybrid's) and Memory Recovery's target (the cell with the most recent detections, instead
  of the strongest single reading);
- the declaration can be withdrawn: while the declaration ellipse is flown, a belief that diverges
  (U_t above ``withdraw_uncertainty_factor`` x theta_1, or the estimate theta_2 away from the
  ellipse's centre) ends it with a ``withdrawal`` decision and the search goes on.

    ? Weighted Fast-Cognitive
    ├── → Initial Plume Search          Sensing, Evaluating Contact, Plume Not Found?, Zig-Zag Upflow
    └── ‖ Weighted OSL
        ├── Sensing
        ├── Evaluating Contact          the contact filter and the map
        ├── ? Trigger Conditions
        │   ├── No Decision Due? (Withdrawable)
        │   └── → Deliberative          belief-derived parameters, declaration, map recovery, blend
        └── Moving
"""

from __future__ import annotations

import math
from typing import Any

import py_trees

from autonomy.belief import metrics
from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import composites, moves
from autonomy.strategies.branches import declaration_branch, plume_search_branch, reactive_branch
from autonomy.strategies.contact import ContactFilter, ReadingMap
from autonomy.strategies.hybrid import CrossflowVector
from autonomy.strategies.leaves.decide import Decide, DeriveParameters, NoDecisionDue
from autonomy.strategies.leaves.perceive import EvaluatingOdourState
from autonomy.strategies.leaves.recover import RecoveryConditions
from autonomy.strategies.moves import Point
from autonomy.strategies.records import Behaviour, Trigger
from autonomy.strategies.state import Move, Plan

CONTACT_THRESHOLD = 0.5  # P(in the plume) at which contact begins and ends (decision triggers, labels)
MAP_MARGIN_M = 20.0  # the map covers the prior's box and this much around it


class EvaluatingContact(EvaluatingOdourState):
    """Evaluating Odour State with contact from the filter: P(in the plume) >= 1/2. Every valid
    reading also goes on the map at the agent's position."""

    WRITES = (*EvaluatingOdourState.WRITES, "weighted/filter", "weighted/map", "weighted/p_contact")
    READS = (*EvaluatingOdourState.READS, "weighted/filter", "weighted/map")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__(search, namespace=namespace)
        self.name = "Evaluating Contact"
        self.params = params
        (x0, x1), (y0, y1) = search.prior_x_m, search.prior_y_m
        self.extent = (x0 - MAP_MARGIN_M, x1 + MAP_MARGIN_M, y0 - MAP_MARGIN_M, y1 + MAP_MARGIN_M)

    def in_contact(self, sample: Any, detected: bool) -> bool:
        f: ContactFilter | None = self.bb.get("weighted/filter")
        m: ReadingMap | None = self.bb.get("weighted/map")
        if f is None:
            q = self.params
            f = ContactFilter(mean_in_s=q.contact_mean_in_s, mean_out_s=q.contact_mean_out_s,
                              p_detect_in=q.contact_p_detect_in, p_detect_out=q.contact_p_detect_out)
            m = ReadingMap(self.extent, q.map_cell_m, q.map_decay_s)
            self.bb.set("weighted/filter", f)
            self.bb.set("weighted/map", m)
        p = f.update(sample.time_s, detected)
        m.add(sample.time_s, self.helm.position_m(), detected)
        self.bb.set("weighted/p_contact", p)
        return p >= CONTACT_THRESHOLD


class WithdrawableDecisionDue(NoDecisionDue):
    """No Decision Due?, and a withdrawal while the declaration ellipse is flown: U_t above
    ``withdraw_uncertainty_factor`` x theta_1, or the estimate theta_2 or more from the ellipse's centre."""

    READS = (*NoDecisionDue.READS, "weighted/withdrawals")
    WRITES = (*NoDecisionDue.WRITES, "weighted/withdrawals")
    PORTS = (*NoDecisionDue.PORTS, "belief", "record")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__(on_onset=True, on_loss=True, namespace=namespace)
        self.search, self.factor = search, params.withdraw_uncertainty_factor

    def due(self) -> Trigger | None:
        trigger = super().due()
        plan: Plan | None = self.bb.get("plan")
        if trigger is not None or plan is None or plan.behaviour is not Behaviour.DECLARATION:
            return trigger
        detail = self.record[plan.decision].detail
        centre = (detail["centre_x_m"], detail["centre_y_m"])
        estimate = metrics.estimate_mean(self.belief)
        moved = math.dist((float(estimate[0]), float(estimate[1])), centre) >= self.search.theta2_m
        if moved or metrics.uncertainty_m(self.belief) > self.factor * self.search.theta1_m:
            self.bb.set("weighted/withdrawals", self.bb.get("weighted/withdrawals") + 1)
            return Trigger.WITHDRAWAL
        return None


def _recovery_target(bb, search: SearchParams, here: Point, now_s: float) -> tuple[int, int] | None:
    m: ReadingMap | None = bb.get("weighted/map")
    if m is None:
        return None
    return m.strongest(now_s, exclude=bb.get("weighted/recovered_cells"), farther_than_m=search.theta2_m, here=here)


class MapRecoveryConditions(RecoveryConditions):
    """The Hybrid's sign of divergence (within theta_2 of the estimate while U_t > theta_1), and a map
    cell with detections, not yet gone back to, farther than theta_2."""

    READS = ("state/parameters", "weighted/map", "weighted/recovered_cells")

    def __init__(self, search: SearchParams, *, namespace: str) -> None:
        super().__init__(search, namespace=namespace)
        self.name = "Recovery Conditions? (map)"

    def has_target(self, here: Point) -> bool:
        return _recovery_target(self.bb, self.search, here, self.helm.time_s) is not None


class ReturnToMapContact(Decide):
    """Memory Recovery on the map: to the centre of the cell with the most (decayed) detections."""

    behaviour = Behaviour.RECOVERY
    READS = (*Decide.READS, "weighted/map", "weighted/recovered_cells")
    WRITES = (*Decide.WRITES, "weighted/recovered_cells")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Return To Mapped Contact", search, params, namespace=namespace)

    def decide(self) -> Move | None:
        cell = _recovery_target(self.bb, self.search, self.helm.position_m(), self.helm.time_s)
        if cell is None:
            return None
        self.bb.set("weighted/recovered_cells", self.bb.get("weighted/recovered_cells") | {cell})
        hits, _ = self.bb.get("weighted/map").weights(self.helm.time_s)
        return Move((self.bb.get("weighted/map").centre(cell),), {"cell_detections": float(hits[cell])})


class WeightedVector(CrossflowVector):
    """P x v_e + (1 - P) x v_x: the crossflow vector on the map's side (the Hybrid's, band and all),
    blended with the source-directed vector by the contact probability P."""

    READS = (*CrossflowVector.READS, "weighted/p_contact", "weighted/map")
    LEAVES_CYCLES = False  # its goals are blends of v_e and v_x: the rule was measured on the Hybrid's only

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__(search, params, namespace=namespace)
        self.name = "Weighted Vector P v_e + (1 - P) v_x"

    def choose_sign(self, here: Point) -> int:
        """The side whose goal the map finds more promising, when one has recent detections near it
        (more detections than misses); otherwise the Hybrid's alternation."""
        m: ReadingMap | None = self.bb.get("weighted/map")
        if m is not None:
            left, right = (m.promise(self.helm.time_s, self._goal(here, s)[0], self.params.map_radius_m)
                           for s in (1, -1))
            if max(left, right) > 0 and abs(left - right) > 1e-9:
                return 1 if left > right else -1
        return super().choose_sign(here)

    def decide(self) -> Move:
        crossflow = super().decide()
        p_contact = float(self.bb.get("weighted/p_contact"))
        p, here = self.parameters, self.helm.position_m()
        source_goal, *_ = moves.source_directed_goal(here, p.estimate_m, p.plume_width_m,
                                                     self.search.flow_direction_rad, self.params)
        goal, length, angle = moves.blend_goal(here, source_goal, crossflow.waypoints_m[0], p_contact, self.params)
        behaviour = Behaviour.SOURCE_DIRECTED if p_contact >= CONTACT_THRESHOLD else Behaviour.CROSSFLOW
        return Move((goal,), {**crossflow.detail, "length_m": length, "angle_rad": angle, "p_contact": p_contact},
                    behaviour=behaviour)


def build(search: SearchParams, params: StrategyParams, *, namespace: str) -> py_trees.behaviour.Behaviour:
    def evaluate() -> EvaluatingContact:
        return EvaluatingContact(search, params, namespace=namespace)

    recovery = composites.Sequence("Memory Recovery (map)", memory=False, children=[
        MapRecoveryConditions(search, namespace=namespace), ReturnToMapContact(search, params, namespace=namespace)])
    deliberative = composites.Sequence("Deliberative", memory=False, children=[
        DeriveParameters(namespace=namespace),
        composites.Selector("Behaviour Selection", memory=False, children=[
            declaration_branch(search, params, namespace, approach=True), recovery,
            WeightedVector(search, params, namespace=namespace)]),
    ])
    return composites.Selector("Weighted Fast-Cognitive", memory=False, children=[
        plume_search_branch(search, params, namespace, evaluate=evaluate),
        reactive_branch("Weighted OSL", search, params, deliberative, on_onset=True, on_loss=True,
                        namespace=namespace, evaluate=evaluate,
                        due=WithdrawableDecisionDue(search, params, namespace=namespace)),
    ])
