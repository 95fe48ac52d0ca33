"""The initial plume search: a zig-zag upflow over the prior's search box."""

from __future__ import annotations

import math

from py_trees.common import Status

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.leaves.base import OslBehaviour, time_budget_s
from autonomy.strategies.moves import Point
from autonomy.strategies.records import Behaviour, DecisionRecord, Trigger
from autonomy.strategies.state import NAMESPACE


class ZigZagUpflow(OslBehaviour):
    """Initial plume search: legs at +-``zigzag_angle_deg`` from upflow across the whole crossflow width
    of the prior's search box, each ending on the box's crossflow edge farther from the agent (so the
    first leg crosses the box even from a start outside it), until the plume is found. A leg that
    would pass the box's upflow end turns the zig-zag downflow (and back again at the downflow end),
    so the search stays over the prior. Each leg is a recorded decision; the leg is cancelled when
    the behaviour is interrupted."""

    READS = ("state/concentration_gpm3", "state/detected")
    PORTS = ("helm", "record", "cpu_clock")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Zig-Zag Upflow", namespace=namespace)
        self.search, self.params = search, params
        self.along = 1  # +1 zig-zagging upflow, -1 downflow
        self.deadline_s = math.inf
        self.record: DecisionRecord

    def initialise(self) -> None:
        self.along = 1
        self._start_leg(Trigger.START)

    def _start_leg(self, trigger: Trigger) -> None:
        t0 = self.cpu_clock()
        here = self.helm.position_m()
        goal, heading, self.along = zigzag_leg(here, self.along, self.search, self.params)
        now = self.helm.time_s
        self.deadline_s = now + time_budget_s(here, (goal,), self.search, self.params)
        self.helm.goto(goal, by=self)
        length = moves.distance_m(here, goal)
        self.record.add(time_s=now, position_m=here, behaviour=Behaviour.PLUME_SEARCH, trigger=trigger,
                        waypoints_m=(goal,), concentration_gpm3=self.bb.get("state/concentration_gpm3"),
                        detected=self.bb.get("state/detected"), compute_s=self.cpu_clock() - t0,
                        detail={"along": self.along, "heading_rad": heading, "length_m": length})
        self.feedback_message = f"leg to ({goal[0]:.1f}, {goal[1]:.1f})"

    def update(self) -> Status:
        reached = self.helm.goal_reached()
        if reached or self.helm.time_s > self.deadline_s:
            self._start_leg(Trigger.ARRIVAL if reached else Trigger.TIMEOUT)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.helm.cancel(by=self)


def zigzag_leg(here: Point, along: int, search: SearchParams, params: StrategyParams) -> tuple[Point, float, int]:
    """The next plume-search leg from ``here``: ``(goal, heading, along)``. The leg runs at
    ``zigzag_angle_deg`` from upflow (``along`` = +1) or downflow (-1) to the crossflow edge of the
    prior box farther from the agent; ``along`` flips when that leg would leave the box along the flow.
    A leg shorter than ``zigzag_leg_m`` (a box narrower than that) is stretched to it."""
    up = moves.upflow_rad(search.flow_direction_rad)
    (up_low, up_high), (low, high) = moves.box_extent(search.prior_x_m, search.prior_y_m, search.flow_direction_rad)
    here_up, here_cross = moves.flow_coordinates(here, search.flow_direction_rad)
    target = high if high - here_cross >= here_cross - low else low
    side = 1 if target >= here_cross else -1
    a = math.radians(params.zigzag_angle_deg)
    length = max(abs(target - here_cross) / math.sin(a), params.zigzag_leg_m)
    advance = length * math.cos(a)
    if along > 0 and here_up + advance > up_high:
        along = -1
    elif along < 0 and here_up - advance < up_low:
        along = 1
    heading = (up if along > 0 else up + math.pi) + along * side * a
    return moves.leg(here, heading, length), heading, along
