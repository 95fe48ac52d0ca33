"""Fast-Cognitive (Magalhães et al. 2025, the paper's section 3.2): one blended move per goal arrival,
v_t = (1 - alpha) v_e + alpha v_x with alpha = U_t / U_1 (U_1: the uncertainty at the first
decision), and the same Plume Search, Memory Recovery and Source Declaration as the hybrid.
Detections never pre-empt a move. A decision is labelled source-directed when its v_e term is the
longer of the two, crossflow otherwise.
"""

from __future__ import annotations

import py_trees

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import composites, moves
from autonomy.strategies.branches import declaration_branch, plume_search_branch, reactive_branch, recovery_branch
from autonomy.strategies.leaves.decide import Decide, DeriveParameters, next_crossflow_sign, uncertainty_ratio
from autonomy.strategies.records import Behaviour
from autonomy.strategies.state import Move


class FastCognitiveVector(Decide):
    """v_t = (1 - alpha) v_e + alpha v_x, alpha = U_t / U_1 clipped to [0, 1]."""

    behaviour = Behaviour.CROSSFLOW
    READS = (*Decide.READS, "state/crossflow_sign", "state/u1_m")
    WRITES = (*Decide.WRITES, "state/crossflow_sign")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Fast-Cognitive Vector v_t", search, params, namespace=namespace)

    def decide(self) -> Move:
        p, here, flow = self.parameters, self.helm.position_m(), self.search.flow_direction_rad
        alpha = uncertainty_ratio(p.uncertainty_m, self.bb.get("state/u1_m"))
        sign = next_crossflow_sign(self.bb.get("state/crossflow_sign"), here, p, flow)
        self.bb.set("state/crossflow_sign", sign)
        goal, length, angle = moves.fast_cognitive_goal(here, p.estimate_m, p.plume_width_m, p.far_edge_distance_m,
                                                        sign, alpha, flow, self.params)
        l_e = moves.source_directed_step_m(here, p.estimate_m, p.plume_width_m, self.params)
        l_x = moves.clamp_step(p.far_edge_distance_m, self.params)
        behaviour = Behaviour.SOURCE_DIRECTED if (1 - alpha) * l_e >= alpha * l_x else Behaviour.CROSSFLOW
        return Move((goal,), {"alpha": alpha, "length_m": length, "angle_rad": angle, "sign": sign,
                              "l_e_m": l_e, "l_x_m": l_x}, behaviour)


def build(search: SearchParams, params: StrategyParams, *, namespace: str) -> py_trees.behaviour.Behaviour:
    deliberative = composites.Sequence("Deliberative", memory=False, children=[
        DeriveParameters(namespace=namespace),
        composites.Selector("Behaviour Selection", memory=False, children=[
            declaration_branch(search, params, namespace, approach=True), recovery_branch(search, params, namespace),
            FastCognitiveVector(search, params, namespace=namespace)]),
    ])
    return composites.Selector("Fast-Cognitive", memory=False, children=[
        plume_search_branch(search, params, namespace),
        reactive_branch("Fast-Cognitive OSL", search, params, deliberative, on_onset=False, on_loss=False,
                        namespace=namespace),
    ])
