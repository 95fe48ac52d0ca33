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
from autonomy.strategies.leaves.decide import Decide, DeriveParameters, next_crossflow_sign
from autonomy.strategies.leaves.perceive import OdourDetected
from autonomy.strategies.moves import Point
from autonomy.strategies.records import Behaviour
from autonomy.strategies.state import Move


class SourceDirectedVector(Decide):
    """v_e: towards the estimated source, ``source_step_sigmas`` x sigma_y long."""

    behaviour = Behaviour.SOURCE_DIRECTED

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Source-Directed Vector v_e", search, params, namespace=namespace)

    def decide(self) -> Move:
        p = self.parameters
        goal, length, angle = moves.source_directed_goal(self.helm.position_m(), p.estimate_m, p.plume_width_m,
                                                         self.search.flow_direction_rad, self.params)
        return Move((goal,), {"length_m": length, "angle_rad": angle, "plume_width_m": p.plume_width_m})


class CrossflowVector(Decide):
    """v_x: alpha_e +- gamma, alternating sides, as long as the distance to the farther estimated
    plume boundary. A leg that would end outside the prior's crossflow band (the source lies in it, so
    its plume does too) turns to the other side; if that side leaves the band as well, the leg is
    shortened to end on the band's edge."""

    behaviour = Behaviour.CROSSFLOW
    WRITES = (*Decide.WRITES, "state/crossflow_sign")
    READS = (*Decide.READS, "state/crossflow_sign")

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
        return Move((goal,), {"length_m": length, "angle_rad": angle, "sign": sign,
                              "far_edge_distance_m": p.far_edge_distance_m})

    def choose_sign(self, here: Point) -> int:
        """The side of this leg: the other side of the last one (the first: the farther boundary)."""
        return next_crossflow_sign(self.bb.get("state/crossflow_sign"), here, self.parameters,
                                   self.search.flow_direction_rad)

    def _goal(self, here: Point, sign: int) -> tuple[Point, float, float]:
        return moves.crossflow_goal(here, self.parameters.estimate_m, self.parameters.far_edge_distance_m, sign,
                                    self.search.flow_direction_rad, self.params)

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
    deliberative = composites.Sequence("Deliberative", memory=False, children=[
        DeriveParameters(namespace=namespace),
        composites.Selector("Behaviour Selection", memory=False, children=[
            declaration_branch(search, params, namespace, approach=True), recovery_branch(search, params, namespace),
            switch]),
    ])
    return composites.Selector("Hybrid Fast-Cognitive", memory=False, children=[
        plume_search_branch(search, params, namespace),
        reactive_branch("Hybrid OSL", search, params, deliberative, on_onset=True, on_loss=True,
                        namespace=namespace),
    ])

