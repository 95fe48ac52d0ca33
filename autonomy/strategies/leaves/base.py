"""What every leaf is built on: a namespaced blackboard client, the ports it names, conditions,
and the time budget of a move.

Time is the mission clock only (``Vehicle.time_s``): every goal carries a time budget (its travel
time at the agent speed times ``move_timeout_factor`` plus ``move_timeout_margin_s``) after which it
is abandoned. py_trees' own timers read the wall clock and are not used.
"""

from __future__ import annotations

from typing import Any

import py_trees
from py_trees.common import Access, Status

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.moves import Point
from autonomy.strategies.state import NAMESPACE


class OslBehaviour(py_trees.behaviour.Behaviour):
    """A behaviour with a namespaced blackboard client and the ports it names in ``PORTS``."""

    READS: tuple[str, ...] = ()
    WRITES: tuple[str, ...] = ()
    PORTS: tuple[str, ...] = ("helm",)

    def __init__(self, name: str, *, namespace: str = NAMESPACE) -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name, namespace=namespace)
        for key in set(self.READS) - set(self.WRITES):
            self.bb.register_key(key, access=Access.READ)
        for key in self.WRITES:
            self.bb.register_key(key, access=Access.WRITE)

    def setup(self, **kwargs: Any) -> None:
        for port in self.PORTS:
            if kwargs.get(port) is None:
                raise ValueError(f"{self.name} ({type(self).__name__}) needs setup({port}=...)")
            setattr(self, port, kwargs[port])


class Condition(OslBehaviour):
    """SUCCESS when :meth:`check` holds, FAILURE otherwise."""

    def check(self) -> bool:
        raise NotImplementedError

    def update(self) -> Status:
        return Status.SUCCESS if self.check() else Status.FAILURE


def time_budget_s(start: Point, waypoints: tuple[Point, ...], search: SearchParams, params: StrategyParams) -> float:
    """How long a path may take on the mission clock before it is abandoned."""
    travel_s = moves.path_length_m(start, waypoints) / search.agent_speed_mps
    return params.move_timeout_factor * travel_s + params.move_timeout_margin_s
