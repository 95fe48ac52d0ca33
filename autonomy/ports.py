"""The two ports through which the autonomy meets the world.

Implementations: MAVSDK + pyserial (the SITL and the real boat) and in-process adapters
(fast campaigns). Positions are local ENU metres with the origin at home; time is the
mission clock in seconds, taken from the vehicle (simulated or the autopilot's own), never
from the wall clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

Point = tuple[float, float]


@dataclass(frozen=True)
class Sample:
    """One conductivity-probe reading, already converted to tracer concentration."""

    time_s: float
    concentration_gpm3: float
    position_m: Point | None = None  # where the boat was when it arrived; None: where it is when taken


@runtime_checkable
class Vehicle(Protocol):
    """Where the boat is and where it should go. ``goto`` never blocks."""

    @property
    def time_s(self) -> float:
        """The mission clock."""
        ...

    def position_m(self) -> tuple[float, float]:
        """Current (x east, y north) in metres from home."""
        ...

    def heading_rad(self) -> float:
        """Current heading, ENU (0: facing east, counter-clockwise positive)."""
        ...

    def goto(self, x_m: float, y_m: float) -> None:
        """Start moving to (x_m, y_m) at the search speed; replaces any earlier goal."""
        ...

    def goal_reached(self) -> bool:
        """True while there is no goal or the boat is at it: :func:`at_goal` with the vehicle's own
        acceptance radius. A query: it changes nothing."""
        ...

    def hold(self) -> None:
        """Stop and keep station."""
        ...


@runtime_checkable
class ConductivitySensor(Protocol):
    """The probe, as concentration above the clean-water baseline. ``drain`` is what a search
    consumes (every reading, stamped on the mission clock on arrival); ``latest`` is for display."""

    def latest(self) -> Sample | None:
        """The newest sample, or None before the first one."""
        ...

    def drain(self) -> list[Sample]:
        """Every sample since the last call, oldest first, each exactly once (none dropped)."""
        ...


def at_goal(position_m: Point, goal_m: Point | None, acceptance_radius_m: float) -> bool:
    """The one definition of "goal reached" of every Vehicle: no goal, or within the acceptance
    radius of it (the autopilot's ``NAV_ACC_RAD``; 0 for the paper's point agent, which lands on its
    goals exactly). A fence hold short of the goal is not arrival."""
    if goal_m is None:
        return True
    return math.dist(position_m, goal_m) <= acceptance_radius_m + 1e-9
