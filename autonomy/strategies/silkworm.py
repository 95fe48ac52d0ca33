"""Silkworm-Moth (Ishida et al., the paper's section 3.1): surge upflow on every detection onset (and
again at the end of a surge while still detecting), cast crossflow when contact is lost, then a
widening square spiral around the last detection to reacquire. Fixed parameters from the scenario:
surge length l_s, cast angle alpha_c from upflow and cast length l_c, the number of cast legs and the
spiral growth.
No belief is needed (if one is given, Sensing still updates it).
"""

from __future__ import annotations

import math

import py_trees

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import composites, moves
from autonomy.strategies.branches import plume_search_branch, reactive_branch
from autonomy.strategies.leaves.base import Condition
from autonomy.strategies.leaves.decide import Decide
from autonomy.strategies.leaves.perceive import OdourDetected
from autonomy.strategies.records import Behaviour
from autonomy.strategies.state import Move

MOTH_KEYS = ("moth/casts", "moth/spiral_legs")


class SurgeUpflow(Decide):
    """l_s straight upflow; restarts the cast and spiral counts."""

    behaviour = Behaviour.SURGE
    WRITES = (*Decide.WRITES, *MOTH_KEYS)

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Surge Upflow", search, params, namespace=namespace)

    def decide(self) -> Move:
        for key in MOTH_KEYS:
            self.bb.set(key, 0)
        heading = moves.upflow_rad(self.search.flow_direction_rad)
        goal = moves.leg(self.helm.position_m(), heading, self.params.surge_length_m)
        return Move((goal,), {"length_m": self.params.surge_length_m, "angle_rad": heading})


class CastsLeft(Condition):
    READS = ("moth/casts",)

    def __init__(self, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Casts Left?", namespace=namespace)
        self.cast_legs = params.cast_legs

    def check(self) -> bool:
        return self.bb.get("moth/casts") < self.cast_legs


class CastCrossflow(Decide):
    """Legs at +-alpha_c from upflow, alternating, l_c long (the first one half as long, so that the cast
    is centred on where contact was lost)."""

    behaviour = Behaviour.CAST
    READS = (*Decide.READS, "moth/casts")
    WRITES = (*Decide.WRITES, "moth/casts")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Cast Crossflow", search, params, namespace=namespace)

    def decide(self) -> Move:
        k = self.bb.get("moth/casts")
        self.bb.set("moth/casts", k + 1)
        sign = 1 if k % 2 == 0 else -1
        length = self.params.cast_length_m / 2 if k == 0 else self.params.cast_length_m
        heading = moves.upflow_rad(self.search.flow_direction_rad) + sign * math.radians(self.params.cast_angle_deg)
        goal = moves.leg(self.helm.position_m(), heading, length)
        return Move((goal,), {"leg": k, "sign": sign, "length_m": length, "angle_rad": heading})


class SpiralLeg(Decide):
    """The paper's "increasing spirals to resample previous detection zones": back to where contact was
    last made, then a square spiral around it, starting upflow and turning left, each pair of legs
    ``spiral_step_m`` longer. Leg k's goal is the spiral's k-th corner (absolute, so the hull's
    acceptance radius does not make the spiral drift)."""

    behaviour = Behaviour.SPIRAL
    READS = (*Decide.READS, "moth/spiral_legs", "state/memory")
    WRITES = (*Decide.WRITES, "moth/spiral_legs")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str) -> None:
        super().__init__("Spiral Leg", search, params, namespace=namespace)

    def decide(self) -> Move:
        k = self.bb.get("moth/spiral_legs")
        self.bb.set("moth/spiral_legs", k + 1)
        here = self.helm.position_m()
        memory = self.bb.get("state/memory")
        centre = memory[-1].position_m if memory else here
        upflow = moves.upflow_rad(self.search.flow_direction_rad)
        goal = moves.spiral_corner(centre, k, self.params.spiral_step_m, upflow)
        return Move((goal,), {"leg": k, "length_m": moves.distance_m(here, goal),
                              "angle_rad": math.atan2(goal[1] - here[1], goal[0] - here[0])})


def build(search: SearchParams, params: StrategyParams, *, namespace: str) -> py_trees.behaviour.Behaviour:
    behaviours = composites.Selector("Moth Behaviours", memory=False, children=[
        composites.Sequence("Surge", memory=False, children=[
            OdourDetected(namespace=namespace), SurgeUpflow(search, params, namespace=namespace)]),
        composites.Sequence("Cast", memory=False, children=[
            CastsLeft(params, namespace=namespace), CastCrossflow(search, params, namespace=namespace)]),
        SpiralLeg(search, params, namespace=namespace),
    ])
    return composites.Selector("Silkworm-Moth", memory=False, children=[
        plume_search_branch(search, params, namespace),
        reactive_branch("Silkworm-Moth OSL", search, params, behaviours, on_onset=True, on_loss=False,
                        namespace=namespace),
    ])
