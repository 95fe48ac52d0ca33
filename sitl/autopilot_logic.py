"""The autopilot logic every simulated vehicle shares: the PX4-like command surface and its
bookkeeping.

Arming, modes, the mission, reposition and offboard targets, the exclusion fence, parameters
and the event log live here; how the vehicle moves is the subclass's business
(:class:`sitl.autopilot.Autopilot`: hull, thrusters and guidance; :class:`sitl.kinematic.KinematicAgent`:
a point moving straight to its goal). Subclasses implement ``_navigate`` (a new target),
``_advance`` (move by whole ticks, calling ``_supervise`` after every guidance tick) and the
pose/battery readers. Local ENU metres and simulated seconds throughout.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from sitl import guidance as gd
from sitl.autopilot_params import INTEGER_FIELDS, AutopilotParams
from sitl.clock import SimClock
from sitl.vehicle_types import Ack, Event, FenceCircle, Mode, Status, Waypoint

MIN_SPEED_MPS = 0.05  # slowest commandable speed: below it the ground-speed loop only sees GPS noise


def _finite(*values: float) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in values)


class AutopilotLogic:
    """Commands, modes, mission, fence, parameters and events; motion is left to subclasses."""

    def __init__(self, params: AutopilotParams, start: tuple[float, float, float], rate_hz: float,
                 guidance_rate_hz: float):
        if not isinstance(params, AutopilotParams):
            raise TypeError(f"params must be AutopilotParams, got {type(params).__name__}")
        if len(start) != 3 or not _finite(*start):
            raise ValueError(f"start must be (x_m, y_m, heading_rad), finite, got {start!r}")
        ratio = rate_hz / guidance_rate_hz if guidance_rate_hz > 0 else 0.0
        if not (guidance_rate_hz > 0 and ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
            raise ValueError(f"physics_rate_hz ({rate_hz}) must be a whole multiple of guidance_rate_hz "
                             f"({guidance_rate_hz})")
        self._clock = SimClock(rate_hz)
        self._ticks = 0  # advanced by the subclass as it moves, so events carry the time they happen
        self._ticks_per_guidance = round(ratio)
        self.guidance_dt_s = 1.0 / guidance_rate_hz
        self._params = params
        self._armed = False
        self._mode = Mode.HOLD
        self._mission: list[Waypoint] = []
        self._mission_current = 0
        self._mission_finished = False
        self._item_hold_until_s: float | None = None
        self._reposition_goal: tuple[float, float] | None = None
        self._offboard_setpoint: tuple[float, float] | None = None
        self._goal: tuple[float, float] | None = None
        self._goal_reached = True
        self._leg_start: tuple[float, float] = (float(start[0]), float(start[1]))
        self._fence: list[FenceCircle] = []
        self._fence_hold = False
        self._fence_warned: set[tuple[int, tuple[float, float] | None]] = set()
        self._speed_mps = params.cruise_speed_mps
        self._events: list[Event] = []
        self._battery_level_reported = 0  # 1: low reported, 2: critical reported

    # ------------------------------------------------------------------ subclass interface

    def _navigate(self, kind: float, a: tuple[float, float] | None, b: tuple[float, float] | None) -> None:
        """Point the motion at a new target: NAV_IDLE, NAV_STATION at b, or NAV_TRACK from a to b."""
        raise NotImplementedError

    def _advance(self, n_ticks: int) -> None:
        """Move by ``n_ticks`` ticks, calling ``_supervise(fence_index)`` after each guidance tick."""
        raise NotImplementedError

    def _pose(self) -> tuple[float, float, float]:
        raise NotImplementedError

    def _battery_remaining(self) -> float:
        raise NotImplementedError

    def _params_changed(self) -> None:
        """Hook: the parameters were changed (e.g. re-pack gains)."""

    def _reach_radius(self, radius_m: float) -> float:
        """The distance at which a goal of acceptance ``radius_m`` counts as reached."""
        return radius_m

    # ------------------------------------------------------------------ time

    @property
    def time_s(self) -> float:
        return self._ticks / self._clock.rate_hz

    @property
    def params(self) -> AutopilotParams:
        return self._params

    def step(self, dt_s: float) -> None:
        """Advance by ``dt_s`` of sim time in whole physics ticks (the remainder is kept)."""
        self._advance(self._clock.advance(dt_s))

    def pop_events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    # ------------------------------------------------------------------ arming and modes

    def prearm_check(self) -> str | None:
        """Why arming would be denied now (battery critical, hull inside an exclusion circle), or None."""
        remaining = self._battery_remaining()
        if remaining < self._params.battery_critical_threshold:
            return f"battery critical: {remaining:.0%} remaining"
        x, y, _ = self._pose()
        for i, c in enumerate(self._fence):
            if math.hypot(x - c.x_m, y - c.y_m) < c.radius_m:
                return f"inside exclusion circle {i}"
        return None

    def arm(self, force: bool = False) -> Ack:
        if self._armed:
            return Ack.accepted("already armed")
        if not force and (reason := self.prearm_check()) is not None:
            return Ack.denied(reason)
        self._armed = True
        self._emit("armed", "armed" + (" (forced)" if force else ""))
        if self._mode is Mode.MISSION:  # as PX4: arming in a selected mode flies it
            self._fly_item(from_here=True)
        elif self._mode is Mode.OFFBOARD and self._offboard_setpoint is not None:
            self._go_to(self._offboard_setpoint)
        else:
            self._enter_hold("armed")
        return Ack.accepted()

    def disarm(self) -> Ack:
        if not self._armed:
            return Ack.accepted("already disarmed")
        self._armed = False
        self._set_mode(Mode.HOLD, "disarmed")
        self._goal, self._goal_reached, self._fence_hold = None, True, False
        self._navigate(gd.NAV_IDLE, None, None)
        self._emit("disarmed", "disarmed")
        return Ack.accepted()

    def set_mode(self, mode: Mode) -> Ack:
        if not isinstance(mode, Mode):
            return Ack.unsupported(f"unknown mode {mode!r}")
        if mode is Mode.HOLD:
            self._enter_hold("commanded")
            return Ack.accepted()
        if mode is Mode.MISSION:
            if not self._mission:
                return Ack.denied("no mission uploaded")
            if self._mission_finished:
                self._mission_current, self._mission_finished = 0, False
            self._set_mode(Mode.MISSION, "commanded")
            if self._armed:  # disarmed, as PX4: Mission is selected and flown on arming
                self._fly_item(from_here=True)
            return Ack.accepted()
        if mode is Mode.REPOSITION:
            if not self._armed:
                return Ack.denied("cannot enter REPOSITION: disarmed")
            if self._reposition_goal is None:
                return Ack.denied("no reposition target: use reposition(x_m, y_m)")
            self._set_mode(Mode.REPOSITION, "commanded")
            self._go_to(self._reposition_goal)
            return Ack.accepted()
        if self._offboard_setpoint is None:
            return Ack.denied("no offboard setpoint")
        self._set_mode(Mode.OFFBOARD, "commanded")
        if self._armed:
            self._go_to(self._offboard_setpoint)
        return Ack.accepted()

    def hold(self) -> Ack:
        return self.set_mode(Mode.HOLD)

    def start_mission(self) -> Ack:
        return self.set_mode(Mode.MISSION)

    def failsafe(self, reason: str) -> None:
        """A front-end's watchdog fired (lost ground link, lost offboard): report and hold."""
        self._emit("failsafe", f"failsafe: {reason}", "critical")
        if self._armed:
            self._enter_hold(f"failsafe: {reason}")

    # ------------------------------------------------------------------ goals

    def reposition(self, x_m: float, y_m: float, speed_mps: float | None = None) -> Ack:
        if not _finite(x_m, y_m):
            return Ack.denied(f"reposition target must be finite, got ({x_m!r}, {y_m!r})")
        if speed_mps is not None and (reason := self._bad_speed(speed_mps)):
            return Ack.denied(reason)
        if not self._armed:
            return Ack.denied("cannot reposition: disarmed")
        if speed_mps is not None:
            self._speed_mps = float(speed_mps)
        self._reposition_goal = (float(x_m), float(y_m))
        self._set_mode(Mode.REPOSITION, "reposition")
        self._go_to(self._reposition_goal)
        return Ack.accepted()

    def set_speed(self, speed_mps: float) -> Ack:
        if reason := self._bad_speed(speed_mps):
            return Ack.denied(reason)
        self._speed_mps = float(speed_mps)
        if self._goal is not None and not self._goal_reached and not self._fence_hold:
            self._retarget()
        return Ack.accepted()

    def set_offboard_setpoint(self, x_m: float, y_m: float) -> None:
        if not _finite(x_m, y_m):
            raise ValueError(f"offboard setpoint must be finite, got ({x_m!r}, {y_m!r})")
        setpoint = (float(x_m), float(y_m))
        if setpoint == self._offboard_setpoint:
            return
        self._offboard_setpoint = setpoint
        if self._mode is Mode.OFFBOARD:
            self._go_to(setpoint)

    # ------------------------------------------------------------------ mission

    def upload_mission(self, items: Sequence[Waypoint]) -> Ack:
        items = list(items)
        for i, w in enumerate(items):
            if not isinstance(w, Waypoint):
                return Ack.denied(f"item {i}: expected a Waypoint, got {type(w).__name__}")
            if not _finite(w.x_m, w.y_m, w.hold_s) or w.hold_s < 0:
                return Ack.denied(f"item {i}: position and hold_s must be finite, hold_s >= 0")
            if w.acceptance_radius_m is not None and not (_finite(w.acceptance_radius_m) and w.acceptance_radius_m > 0):
                return Ack.denied(f"item {i}: acceptance_radius_m must be positive, got {w.acceptance_radius_m!r}")
            if w.speed_mps is not None and (reason := self._bad_speed(w.speed_mps)):
                return Ack.denied(f"item {i}: {reason}")
        self._mission = items
        self._mission_current, self._mission_finished, self._item_hold_until_s = 0, False, None
        if self._mode is Mode.MISSION:
            if items:
                self._fly_item(from_here=True)
            else:
                self._enter_hold("mission cleared")
        return Ack.accepted()

    def clear_mission(self) -> None:
        self.upload_mission([])

    @property
    def mission_items(self) -> tuple[Waypoint, ...]:
        return tuple(self._mission)

    def set_mission_current(self, seq: int) -> Ack:
        if isinstance(seq, bool) or not isinstance(seq, int | np.integer) or not 0 <= seq < len(self._mission):
            return Ack.denied(f"mission item {seq!r} does not exist (mission has {len(self._mission)} items)")
        self._mission_current, self._mission_finished, self._item_hold_until_s = int(seq), False, None
        if self._mode is Mode.MISSION:
            self._fly_item(from_here=True)
        return Ack.accepted()

    # ------------------------------------------------------------------ fence

    def upload_fence(self, circles: Sequence[FenceCircle]) -> Ack:
        circles = list(circles)
        for i, c in enumerate(circles):
            if not isinstance(c, FenceCircle):
                return Ack.denied(f"circle {i}: expected a FenceCircle, got {type(c).__name__}")
            if not _finite(c.x_m, c.y_m, c.radius_m) or c.radius_m <= 0:
                return Ack.denied(f"circle {i}: centre must be finite and radius_m positive")
        self._fence = circles
        self._fence_warned.clear()
        self._fence_changed()
        return Ack.accepted()

    def clear_fence(self) -> None:
        self.upload_fence([])

    @property
    def fence(self) -> tuple[FenceCircle, ...]:
        return tuple(self._fence)

    def _fence_changed(self) -> None:
        """Hook: the fence was replaced."""

    # ------------------------------------------------------------------ parameters

    def param_names(self) -> list[str]:
        return sorted(AutopilotParams.names())

    def get_param(self, name: str) -> float:
        field_name = AutopilotParams.names().get(name)
        if field_name is None:
            raise KeyError(f"unknown parameter {name!r}")
        return float(getattr(self._params, field_name))

    def set_param(self, name: str, value: float) -> Ack:
        field_name = AutopilotParams.names().get(name)
        if field_name is None:
            return Ack.denied(f"unknown parameter {name!r}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            return Ack.denied(f"{name}: expected a number, got {value!r}")
        if field_name in INTEGER_FIELDS:
            if not float(value).is_integer():
                return Ack.denied(f"{name}: expected an integer, got {value!r}")
            value = int(value)
        try:
            self._params = dataclasses.replace(self._params, **{field_name: value})
        except ValueError as exc:
            return Ack.denied(str(exc))
        self._params_changed()
        return Ack.accepted()

    # ------------------------------------------------------------------ internals

    def _bad_speed(self, speed_mps: float) -> str:
        if not (_finite(speed_mps) and MIN_SPEED_MPS <= speed_mps <= self._params.max_speed_mps):
            return (f"speed must be in [{MIN_SPEED_MPS:g}, {self._params.max_speed_mps:g}] m/s (GND_SPEED_MAX), "
                    f"got {speed_mps!r}")
        return ""

    def _emit(self, kind: str, text: str, severity: str = "info", seq: int | None = None) -> None:
        self._events.append(Event(self.time_s, kind, text, severity, seq))

    def _set_mode(self, mode: Mode, reason: str) -> None:
        if mode is not self._mode:
            self._emit("mode_changed", f"{self._mode.name} -> {mode.name} ({reason})")
            self._mode = mode

    def _enter_hold(self, reason: str, fence_hold: bool = False) -> None:
        self._set_mode(Mode.HOLD, reason)
        self._item_hold_until_s = None
        self._fence_hold = fence_hold
        if not fence_hold:
            self._goal, self._goal_reached = None, True
        if self._armed:
            x, y, _ = self._pose()
            self._navigate(gd.NAV_STATION, None, (x, y))
        else:
            self._navigate(gd.NAV_IDLE, None, None)

    def _go_to(self, goal: tuple[float, float], start: tuple[float, float] | None = None) -> None:
        """Track from ``start`` (default: here) to ``goal``; it is not reached yet."""
        if start is None:
            x, y, _ = self._pose()
            start = (x, y)
        self._goal, self._goal_reached, self._fence_hold = goal, False, False
        self._leg_start = start
        self._navigate(gd.NAV_TRACK, start, goal)

    def _retarget(self) -> None:
        """Re-send the present leg (the commanded speed changed)."""
        self._navigate(gd.NAV_TRACK, self._leg_start, self._goal)

    def _fly_item(self, from_here: bool) -> None:
        item = self._mission[self._mission_current]
        if item.speed_mps is not None:
            self._speed_mps = item.speed_mps
        start = None
        if not from_here and self._mission_current > 0:
            prev = self._mission[self._mission_current - 1]
            start = (float(prev.x_m), float(prev.y_m))
        self._go_to((float(item.x_m), float(item.y_m)), start)

    def _within(self, goal: tuple[float, float], radius_m: float) -> bool:
        x, y, _ = self._pose()
        return math.hypot(goal[0] - x, goal[1] - y) <= self._reach_radius(radius_m)

    def _supervise(self, fence_index: int) -> None:
        """After a guidance tick: fence reports, goals and mission items reached, battery."""
        if fence_index >= 0 and self._goal is not None and not self._goal_reached:
            self._fence_predicted(fence_index)
        if self._mode in (Mode.REPOSITION, Mode.OFFBOARD) and not self._goal_reached and self._goal is not None:
            if self._within(self._goal, self._params.nav_acc_rad_m):
                self._goal_reached = True
                self._emit("goal_reached", f"goal ({self._goal[0]:.1f}, {self._goal[1]:.1f}) reached")
                self._navigate(gd.NAV_STATION, None, self._goal)
        elif self._mode is Mode.MISSION and not self._mission_finished:
            self._supervise_mission()
        self._supervise_battery()

    def _supervise_mission(self) -> None:
        seq = self._mission_current
        item = self._mission[seq]
        if self._item_hold_until_s is not None:
            if self.time_s + 1e-9 >= self._item_hold_until_s:
                self._item_hold_until_s = None
                self._next_item()
            return
        radius = item.acceptance_radius_m if item.acceptance_radius_m is not None else self._params.nav_acc_rad_m
        if not self._within((item.x_m, item.y_m), radius):
            return
        self._emit("mission_item_reached", f"mission item {seq} reached", seq=seq)
        if item.hold_s > 0:
            self._item_hold_until_s = self.time_s + item.hold_s
            self._goal_reached = True
            self._navigate(gd.NAV_STATION, None, (item.x_m, item.y_m))
        else:
            self._next_item()

    def _next_item(self) -> None:
        if self._mission_current + 1 < len(self._mission):
            self._mission_current += 1
            self._fly_item(from_here=False)
            return
        last = self._mission[-1]
        self._mission_finished = True
        self._goal_reached = True
        self._emit("mission_finished", f"mission finished ({len(self._mission)} items)")
        self._navigate(gd.NAV_STATION, None, (last.x_m, last.y_m))

    def _fence_predicted(self, index: int) -> None:
        c = self._fence[index]
        goal = self._goal
        where = f"exclusion circle {index} at ({c.x_m:.1f}, {c.y_m:.1f}) r {c.radius_m:g} m"
        to = f"({goal[0]:.1f}, {goal[1]:.1f})"
        if self._params.gf_action == 1:
            key = (index, goal)
            if key not in self._fence_warned:
                self._fence_warned.add(key)
                self._emit("fence_breach_predicted", f"path to {to} enters {where} (GF_ACTION 1: warning only)",
                           "warning")
            return
        self._emit("fence_breach_predicted", f"path to {to} enters {where}: holding", "warning")
        self._enter_hold("fence", fence_hold=True)

    def _supervise_battery(self) -> None:
        remaining = self._battery_remaining()
        p = self._params
        if self._battery_level_reported < 2 and remaining < p.battery_critical_threshold:
            self._battery_level_reported = 2
            self._emit("battery_low", f"battery critical: {remaining:.0%} remaining", "critical")
        elif self._battery_level_reported < 1 and remaining < p.battery_low_threshold:
            self._battery_level_reported = 1
            self._emit("battery_low", f"battery low: {remaining:.0%} remaining", "warning")

    @property
    def armed(self) -> bool:
        return self._armed

    def position_m(self) -> tuple[float, float]:
        """The hull's local position (x east, y north, m): the one ``status()`` reports, without building it."""
        x, y, _ = self._pose()
        return x, y

    def _status(self, *, heading_rad: float, vx: float, vy: float, yaw_rate: float, volts: float, amps: float,
                energy_wh: float, thrust_left: float, thrust_right: float) -> Status:
        x, y, _ = self._pose()
        return Status(
            time_s=self.time_s, x_m=x, y_m=y, heading_rad=heading_rad, vx_mps=vx, vy_mps=vy,
            yaw_rate_radps=yaw_rate, armed=self._armed, mode=self._mode, goal=self._goal,
            goal_reached=self._goal_reached, mission_current=self._mission_current,
            mission_count=len(self._mission), mission_finished=self._mission_finished,
            battery_voltage_v=volts, battery_current_a=amps, battery_remaining=self._battery_remaining(),
            energy_used_wh=energy_wh, thrust_left_n=thrust_left, thrust_right_n=thrust_right,
            fence_hold=self._fence_hold,
        )
