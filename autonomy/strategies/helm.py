"""The helm: the one place behaviours command the vehicle."""

from __future__ import annotations

from autonomy.ports import Vehicle
from autonomy.strategies.moves import Point


class Helm:
    """The one place behaviours command the vehicle.

    A goal goes out at once; a cancel is held until the end of the tick and dropped if another
    behaviour sends a goal in the same tick, so a move pre-empted by a new decision never stops the
    boat in between. A behaviour cancels only the goal it sent (``by``): a selector stops the branch
    it leaves after the branch it enters has sent its goal. Sending the goal already being followed
    again is a no-op.
    """

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.goal_m: Point | None = None
        self._cancel_pending = False
        self._sender: object = None

    @property
    def time_s(self) -> float:
        return self.vehicle.time_s

    def position_m(self) -> Point:
        x, y = self.vehicle.position_m()
        return (float(x), float(y))

    def goto(self, goal_m: Point, *, by: object = None) -> None:
        self._cancel_pending = False
        self._sender = by
        if goal_m != self.goal_m:
            self.vehicle.goto(float(goal_m[0]), float(goal_m[1]))
            self.goal_m = goal_m

    def goal_reached(self) -> bool:
        return self.goal_m is not None and self.vehicle.goal_reached()

    def cancel(self, *, by: object = None) -> None:
        """Stop at the end of the tick; with ``by``, only if ``by`` sent the goal being followed."""
        if self.goal_m is not None and (by is None or by is self._sender):
            self._cancel_pending = True

    def end_tick(self) -> None:
        if self._cancel_pending:
            self.vehicle.hold()
            self.goal_m = None
            self._cancel_pending = False
