"""Hybrid Fast-Cognitive (the paper's section 4): detection-triggered switching between the
source-directed vector v_e (in contact: c_t >= tau_d within the last ``contact_hold_s``) and the
crossflow vector v_x (otherwise), both parameterised by the belief, with Plume Search, Memory
Recovery and Source Declaration.

    ? Hybrid Fast-Cognitive
    ├── → Initial Plume Search          Sensing, Evaluating Odour State, Plume Not Found?, Zig-Zag Upflow
    └── ‖ Hybrid OSL                    the reactive branch: every child ticks every tick
        ├── Sensing
        ├── Evaluating Odour State
        ├── ? Trigger Conditions        arrival, time budget spent, contact onset or loss
        │   ├── No Decision Due?
        │   └── → Deliberative          belief-derived parameters, then the behaviour
        └── Moving

Plume Not Found? holds again once ``plume_lost_s`` has passed without a detection, or as soon as the
crossflow vector repeats itself (a goal within ``crossflow_cycle_m`` of the one two decisions back, both legs
flown to arrival): ours, not the paper's, the way out of a crossflow search that never re-acquires the plume.
The zig-zag then runs from where the agent is, the belief and the memory kept.

A change of contact makes Trigger Conditions fire on the reading that shows it (a detection after
no contact, or the reading that finds the newest detection ``contact_hold_s`` old); the deliberative
branch decides in the same tick and Moving sends the new goal at once.
"""

from __future__ import annotations

import math

import py_trees

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import composites, moves
from autonomy.strategies.branches import declaration_branch, plume_search_branch, reactive_branch, recovery_branch
from autonomy.strategies.leaves.decide import Decide, DeriveParameters, next_crossflow_sign, uncertainty_ratio
from autonomy.strategies.leaves.perceive import EvaluatingOdourState, OdourDetected
from autonomy.strategies.moves import Point
from autonomy.strategies.records import Behaviour, Trigger
from autonomy.strategies.state import Move


class SourceDirectedVector(Decide):
    """v_e: towards the estimated source, ``source_step_sigmas`` x sigma_y long. Not within theta_2 of the
    estimate (FAILURE, so that the crossflow vector explores): there the agent has reached what v_e
    aims at, and if the belief were converged the declaration would have been taken; with U_t > theta_1
    and nothing left for Memory Recovery, steps towards the estimate would be metre-long shuffles on
    the spot, each reading fed to the belief as if new (issue 15: hundreds of one-metre decisions)."""

    behaviour = Behaviour.SOURCE_DIRECTED

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Source-Directed Vector v_e", search, params, namespace=namespace)

    def decide(self) -> Move | None:
        p, here = self.parameters, self.helm.position_m()
        if moves.distance_m(here, p.estimate_m) < self.search.theta2_m:
            return None
        goal, length, angle = moves.source_directed_goal(here, p.estimate_m, p.plume_width_m,
                                                         self.search.flow_direction_rad, self.params)
        return Move((goal,), {"length_m": length, "angle_rad": angle, "plume_width_m": p.plume_width_m})


class CrossflowVector(Decide):
    """v_x: alpha_e +- gamma_t, alternating sides, as long as the distance to the farther estimated
    plume boundary; gamma_t = ``crossflow_angle_deg`` at the first decision, narrowing with U_t / U_1
    towards ``crossflow_angle_min_deg`` (the paper: wider deviations under high uncertainty, motion
    increasingly source-directed as the belief converges). A leg that would end outside the prior's
    crossflow band (the source lies in it, so its plume does too) turns to the other side; if that side
    leaves the band as well, the leg is shortened to end on the band's edge."""

    behaviour = Behaviour.CROSSFLOW
    WRITES = (*Decide.WRITES, "state/crossflow_sign", "state/plume_found")
    READS = (*Decide.READS, "state/crossflow_sign", "state/u1_m")
    LEAVES_CYCLES = True
    """A leg that closes a 2-cycle (:meth:`closes_cycle`) un-finds the plume, so that the tree's Initial Plume
    Search runs again after it (the Hybrid's tree and the policies' built on it; Weighted, whose legs are
    blends, keeps the plain vector)."""

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Crossflow Vector v_x", search, params, namespace=namespace)
        _, self.band_m = moves.box_extent(search.prior_x_m, search.prior_y_m, search.flow_direction_rad)

    def decide(self) -> Move:
        p, here = self.parameters, self.helm.position_m()
        sign = self.choose_sign(here)
        goal, length, angle = self._goal(here, sign)
        if self._outside_m(goal) > 0:
            other = self._goal(here, -sign)
            if self._outside_m(other[0]) < self._outside_m(goal):
                sign, (goal, length, angle) = -sign, other
        if self._outside_m(goal) > 0:
            length = moves.clamp_step(self._length_to_band_m(here, angle), self.params)
            goal = moves.leg(here, angle, length)
        self.bb.set("state/crossflow_sign", sign)
        cycle = self.LEAVES_CYCLES and self.closes_cycle(goal)
        if cycle:
            self.bb.set("state/plume_found", False)
        return Move((goal,), {"length_m": length, "angle_rad": angle, "sign": sign,
                              "far_edge_distance_m": p.far_edge_distance_m, "closes_cycle": cycle})

    def closes_cycle(self, goal: Point) -> bool:
        """Whether ``goal`` repeats the goal two decisions back (within ``crossflow_cycle_m``), the last two
        decisions both crossflow legs flown to arrival: v_x near a diffuse estimate whose legs cancel (issue 15,
        S2 and mondego: 20 legs and more between the same two points, no reading there new), broken before only
        by ``plume_lost_s``."""
        radius, record = self.params.crossflow_cycle_m, self.record
        if radius <= 0 or len(record) < 2:
            return False
        last, before = record[-1], record[-2]
        return (last.behaviour == before.behaviour == Behaviour.CROSSFLOW
                and last.trigger == before.trigger == Trigger.ARRIVAL
                and moves.distance_m(goal, before.goal_m) < radius)

    def choose_sign(self, here: Point) -> int:
        """The side of this leg: the other side of the last one (the first: the farther boundary)."""
        return next_crossflow_sign(self.bb.get("state/crossflow_sign"), here, self.parameters,
                                   self.search.flow_direction_rad)

    def _goal(self, here: Point, sign: int) -> tuple[Point, float, float]:
        p = self.parameters
        gamma = moves.crossflow_angle_deg(uncertainty_ratio(p.uncertainty_m, self.bb.get("state/u1_m")), self.params)
        return moves.crossflow_goal(here, p.estimate_m, p.far_edge_distance_m, sign, self.search.flow_direction_rad,
                                    self.params, gamma)

    def _outside_m(self, point: Point) -> float:
        """How far ``point`` lies outside the crossflow band (0 inside)."""
        cross = moves.flow_coordinates(point, self.search.flow_direction_rad)[1]
        low, high = self.band_m
        return max(low - cross, cross - high, 0.0)

    def _length_to_band_m(self, here: Point, angle: float) -> float:
        """Distance along ``angle`` from ``here`` to the band edge it heads for (0 if it heads away)."""
        cross = moves.flow_coordinates(here, self.search.flow_direction_rad)[1]
        rate = moves.flow_coordinates((math.cos(angle), math.sin(angle)), self.search.flow_direction_rad)[1]
        edge = self.band_m[1] if rate > 0 else self.band_m[0]
        return max((edge - cross) / rate, 0.0) if abs(rate) > 1e-9 else math.inf


def build(search: SearchParams, params: StrategyParams, *, namespace: str) -> py_trees.behaviour.Behaviour:
    switch = composites.Selector("Detection Switch", memory=False, children=[
        composites.Sequence("Source-Directed", memory=False, children=[
            OdourDetected(namespace=namespace), SourceDirectedVector(search, params, namespace=namespace)]),
        CrossflowVector(search, params, namespace=namespace),
    ])
    return tree(search, params, switch, namespace=namespace)


def tree(search: SearchParams, params: StrategyParams, switch: py_trees.behaviour.Behaviour, *, namespace: str,
         name: str = "Hybrid Fast-Cognitive", reactive_name: str = "Hybrid OSL") -> py_trees.behaviour.Behaviour:
    """The Hybrid's tree around ``switch``, the node that picks the behaviour when neither Source
    Declaration nor Memory Recovery applies (the Detection Switch, or a policy's)."""
    deliberative = composites.Sequence("Deliberative", memory=False, children=[
        DeriveParameters(namespace=namespace),
        composites.Selector("Behaviour Selection", memory=False, children=[
            declaration_branch(search, params, namespace, approach=True), recovery_branch(search, params, namespace),
            switch]),
    ])

    def evaluate() -> EvaluatingOdourState:  # both branches lose the plume after plume_lost_s
        return EvaluatingOdourState(search, contact_hold_s=params.contact_hold_s, plume_lost_s=params.plume_lost_s,
                                    namespace=namespace)

    return composites.Selector(name, memory=False, children=[
        plume_search_branch(search, params, namespace, evaluate=evaluate),
        reactive_branch(reactive_name, search, params, deliberative, on_onset=True, on_loss=True,
                        namespace=namespace, evaluate=evaluate),
    ])
