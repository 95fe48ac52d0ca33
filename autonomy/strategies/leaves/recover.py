"""Memory Recovery: back to the strongest remembered detection when the belief diverges."""

from __future__ import annotations

import math

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.leaves.base import Condition
from autonomy.strategies.leaves.decide import Decide
from autonomy.strategies.moves import Point
from autonomy.strategies.records import Behaviour
from autonomy.strategies.state import NAMESPACE, BeliefParameters, Contact, Move


class RecoveryConditions(Condition):
    """The agent within theta_2 of the estimate while U_t > theta_1 (a sign of belief divergence), and
    a remembered detection lies farther than theta_2 away and farther than theta_1 from every place
    already revisited (theta_1, the uncertainty the belief must reach to declare, is the resolution at
    which two detections are the same place)."""

    READS = ("state/parameters", "state/memory", "state/revisited")

    def __init__(self, search: SearchParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Recovery Conditions?", namespace=namespace)
        self.search = search

    def check(self) -> bool:
        p: BeliefParameters = self.bb.get("state/parameters")
        here = self.helm.position_m()
        if moves.distance_m(here, p.estimate_m) >= self.search.theta2_m or p.uncertainty_m <= self.search.theta1_m:
            return False
        return self.has_target(here)

    def has_target(self, here: Point) -> bool:
        """A remembered detection not yet revisited lies farther than theta_2 from ``here``."""
        return best_contact(self.bb.get("state/memory"), self.bb.get("state/revisited"), here,
                            self.search.theta2_m, self.search.theta1_m) is not None


def best_contact(memory: list[Contact], revisited: set[int], here: Point, min_distance_m: float,
                 visited_radius_m: float) -> int | None:
    """Index of the strongest remembered detection farther than ``min_distance_m`` from ``here`` and
    farther than ``visited_radius_m`` from every detection already revisited. Detections keep coming
    while the agent flies back and forth, so marking only the revisited one would let new detections
    at the same places refill the memory, and Memory Recovery would loop (issue 15: one S3 run
    alternated v_e and recovery 138 times until the time cap); a place is revisited once."""
    visited = [memory[i].position_m for i in revisited]
    best, best_c = None, -math.inf
    for i, contact in enumerate(memory):
        if contact.concentration_gpm3 <= best_c or moves.distance_m(here, contact.position_m) <= min_distance_m:
            continue
        if any(moves.distance_m(v, contact.position_m) <= visited_radius_m for v in visited):
            continue
        best, best_c = i, contact.concentration_gpm3
    return best


class ReturnToContact(Decide):
    """Memory Recovery: go back to the strongest remembered detection at a place not yet revisited."""

    behaviour = Behaviour.RECOVERY
    READS = (*Decide.READS, "state/memory")
    WRITES = (*Decide.WRITES, "state/revisited")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Return To Contact", search, params, namespace=namespace)

    def decide(self) -> Move | None:
        memory, revisited = self.bb.get("state/memory"), self.bb.get("state/revisited")
        index = best_contact(memory, revisited, self.helm.position_m(), self.search.theta2_m, self.search.theta1_m)
        if index is None:
            return None
        self.bb.set("state/revisited", revisited | {index})
        contact = memory[index]
        return Move((contact.position_m,), {"contact_concentration_gpm3": contact.concentration_gpm3,
                                            "contact_time_s": contact.time_s})
