"""What every leaf is built on: a namespaced blackboard client, the ports it names, conditions,
and the time budget of a move.

Each leaf registers the keys it reads and writes with its py_trees blackboard client (so that
py_trees' displays and the mission's clean-up see them) but reads and writes them through a
:class:`Board`: the same access rules, checked against a dictionary resolved once, instead of the
client's per-access name resolution and checks (several microseconds each, a dozen per tick).

Time is the mission clock only (``Vehicle.time_s``): every goal carries a time budget (its travel
time at the agent speed times ``move_timeout_factor`` plus ``move_timeout_margin_s``) after which it
is abandoned. py_trees' own timers read the wall clock and are not used.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

import py_trees
from py_trees.blackboard import Blackboard
from py_trees.common import Access, Status

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.composites import DEBUG
from autonomy.strategies.moves import Point
from autonomy.strategies.state import NAMESPACE


class Board:
    """A behaviour's registered blackboard keys, read and written in ``Blackboard.storage``.

    The keys and their access are those registered with ``client`` (``reads``, ``writes``), the
    names resolved (namespace, remapping) at construction. Reading a key not registered, or writing
    one registered read-only, raises AttributeError as the client does; reading a key not yet set
    raises KeyError. While py_trees' activity stream is enabled every access goes through the
    client, so that the stream records it."""

    __slots__ = ("client", "_reads", "_writes")

    def __init__(self, client: py_trees.blackboard.Client, reads: Iterable[str], writes: Iterable[str]) -> None:
        self.client = client
        self._writes = {key: client.remappings[client.absolute_name(key)] for key in writes}
        self._reads = {key: client.remappings[client.absolute_name(key)] for key in reads} | self._writes

    def get(self, key: str) -> Any:
        if Blackboard.activity_stream is not None:
            return self.client.get(key)
        name = self._reads.get(key)
        if name is None:
            raise AttributeError(f"client '{self.client.name}' does not have read/write access to '{key}'")
        try:
            return Blackboard.storage[name]
        except KeyError:
            raise KeyError(f"client '{self.client.name}' tried to access '{name}' but it does not yet exist "
                           f"on the blackboard") from None

    def set(self, key: str, value: Any) -> None:
        if Blackboard.activity_stream is not None:
            self.client.set(key, value)
            return
        name = self._writes.get(key)
        if name is None:
            raise AttributeError(f"client '{self.client.name}' does not have write access to '{key}'")
        Blackboard.storage[name] = value


class OslBehaviour(py_trees.behaviour.Behaviour):
    """A behaviour with a namespaced blackboard client (``client``, accessed through ``bb``, a
    :class:`Board`) and the ports it names in ``PORTS``."""

    READS: tuple[str, ...] = ()
    WRITES: tuple[str, ...] = ()
    PORTS: tuple[str, ...] = ("helm",)

    def __init__(self, name: str, *, namespace: str = NAMESPACE) -> None:
        super().__init__(name)
        self.client = self.attach_blackboard_client(name=name, namespace=namespace)
        for key in set(self.READS) - set(self.WRITES):
            self.client.register_key(key, access=Access.READ)
        for key in self.WRITES:
            self.client.register_key(key, access=Access.WRITE)
        self.bb = Board(self.client, self.READS, self.WRITES)

    def run(self) -> Status:
        """One tick, returning the status: py_trees' ``Behaviour.tick`` (initialise when not running, update,
        stop on a terminal status) without its generator and the debug messages it formats whatever the
        log level (:mod:`autonomy.strategies.composites`). An update that returns no Status raises
        TypeError (py_trees logs it and goes on INVALID)."""
        if self.status is not Status.RUNNING:
            self.initialise()
        new_status = self.update()
        if new_status.__class__ is not Status:
            raise TypeError(f"{self.name} ({type(self).__name__}).update() returned {new_status!r}, not a Status")
        if new_status is not Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        return new_status

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        """py_trees' ``Behaviour.tick`` protocol (yield self once ticked) around :meth:`run`, for trees ticked
        by py_trees' ``tick`` (visitors attached); py_trees' own tick while its log level is DEBUG."""
        if py_trees.logging.level is DEBUG:
            yield from super().tick()
            return
        self.run()
        yield self

    def stop(self, new_status: Status) -> None:
        """py_trees' ``Behaviour.stop`` (terminate, take the status, a fresh iterator) without its debug
        message; py_trees' own while its log level is DEBUG."""
        if py_trees.logging.level is DEBUG:
            super().stop(new_status)
            return
        self.terminate(new_status)
        self.status = new_status
        self.iterator = self.tick()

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
