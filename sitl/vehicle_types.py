"""The values the simulated vehicles speak in: modes, command answers, mission items, fence
circles, events and status snapshots (local ENU metres, simulated seconds)."""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Mode(enum.Enum):
    """Flight modes. PX4 flies a DO_REPOSITION in AUTO.LOITER, so MAVLink shows REPOSITION as Hold."""

    HOLD = "hold"
    MISSION = "mission"
    REPOSITION = "reposition"
    OFFBOARD = "offboard"


@dataclass(frozen=True)
class Ack:
    """The answer to a command: ``result`` is "accepted", "denied", "unsupported" or "failed"."""

    ok: bool
    result: str
    reason: str = ""

    @classmethod
    def accepted(cls, reason: str = "") -> Ack:
        return cls(True, "accepted", reason)

    @classmethod
    def denied(cls, reason: str) -> Ack:
        return cls(False, "denied", reason)

    @classmethod
    def unsupported(cls, reason: str) -> Ack:
        return cls(False, "unsupported", reason)


@dataclass(frozen=True)
class Waypoint:
    """A mission item. None means: the autopilot's NAV_ACC_RAD / the speed flown so far."""

    x_m: float
    y_m: float
    acceptance_radius_m: float | None = None
    speed_mps: float | None = None
    hold_s: float = 0.0


@dataclass(frozen=True)
class FenceCircle:
    """An exclusion circle: the hull must never enter it."""

    x_m: float
    y_m: float
    radius_m: float


@dataclass(frozen=True)
class Event:
    """Something the vehicle reports; ``severity`` is a MAVLink severity name in lower case
    ("info", "notice", "warning", "critical"); ``seq`` is set for mission items."""

    time_s: float
    kind: str
    text: str
    severity: str = "info"
    seq: int | None = None


@dataclass(frozen=True)
class Status:
    """A snapshot of the vehicle. ``goal`` is the active navigation target (None in a plain
    HOLD); after a fence hold it is the goal that was refused, with ``goal_reached`` False and
    ``fence_hold`` True."""

    time_s: float
    x_m: float
    y_m: float
    heading_rad: float
    vx_mps: float
    vy_mps: float
    yaw_rate_radps: float
    armed: bool
    mode: Mode
    goal: tuple[float, float] | None
    goal_reached: bool
    mission_current: int
    mission_count: int
    mission_finished: bool
    battery_voltage_v: float
    battery_current_a: float
    battery_remaining: float
    energy_used_wh: float
    thrust_left_n: float
    thrust_right_n: float
    fence_hold: bool
