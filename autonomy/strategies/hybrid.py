"""Hybrid Fast-Cognitive (the paper's section 4): detection-triggered switching between the
source-directed vector v_e (c_t >= tau_d) and the crossflow vector v_x (otherwise), both
parameterised by the belief, with Plume Search, Memory Recovery and Source Declaration.

    ? Hybrid Fast-Cognitive
    ├── → Initial Plume Search          Sensing, Evaluating Odour State, Plume Not Found?, Zig-Zag Upflow
    └── ‖ Hybrid OSL                    the reactive branch: every child ticks every tick
        ├── Sensing
        ├── Evaluating Odour State
        ├── ? Trigger Conditions        arrival, time budget spent, detection onset or loss
        │   ├── No Decision Due?
        │   └── → Deliberative          belief-derived parameters, then the behaviour
        └── Moving

A change of detection state makes Trigger Conditions fire on the reading that shows it; the
deliberative branch decides in the same tick and Moving sends the new goal at once.
"""

from __future__ import annotations

import py_trees

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.behaviours import (
    Decide,
    DeriveParameters,
    Move,
    OdourDetected,
    declaration_branch,
    next_crossflow_sign,
    plume_search_branch,
    reactive_branch,
    recovery_branch,
)
from autonomy.strategies.records import Behaviour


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
    plume boundary."""

    behaviour = Behaviour.CROSSFLOW
    WRITES = (*Decide.WRITES, "state/crossflow_sign")
    READS = (*Decide.READS, "state/crossflow_sign")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Crossflow Vector v_x", search, params, namespace=namespace)

    def decide(self) -> Move:
        p, here = self.parameters, self.helm.position_m()
        sign = next_crossflow_sign(self.bb.get("state/crossflow_sign"), here, p, self.search.flow_direction_rad)
        self.bb.set("state/crossflow_sign", sign)
        goal, length, angle = moves.crossflow_goal(here, p.estimate_m, p.far_edge_distance_m, sign,
                                                   self.search.flow_direction_rad, self.params)
        return Move((goal,), {"length_m": length, "angle_rad": angle, "sign": sign,
                              "far_edge_distance_m": p.far_edge_distance_m})


def build(search: SearchParams, params: StrategyParams, *, namespace: str) -> py_trees.behaviour.Behaviour:
    switch = py_trees.composites.Selector("Detection Switch", memory=False, children=[
        py_trees.composites.Sequence("Source-Directed", memory=False, children=[
            OdourDetected(namespace=namespace), SourceDirectedVector(search, params, namespace=namespace)]),
        CrossflowVector(search, params, namespace=namespace),
    ])
    deliberative = py_trees.composites.Sequence("Deliberative", memory=False, children=[
        DeriveParameters(namespace=namespace),
        py_trees.composites.Selector("Behaviour Selection", memory=False, children=[
            declaration_branch(search, params, namespace, approach=True), recovery_branch(search, params, namespace),
            switch]),
    ])
    return py_trees.composites.Selector("Hybrid Fast-Cognitive", memory=False, children=[
        plume_search_branch(search, params, namespace),
        reactive_branch("Hybrid OSL", search, params, deliberative, on_onset=True, on_loss=True,
                        namespace=namespace),
    ])

