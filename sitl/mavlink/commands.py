"""Commands: ``COMMAND_LONG``/``COMMAND_INT`` normalised, one ``COMMAND_ACK`` for each, and the
flight commands (arm, modes, reposition, speed, mission start/current/pause).

Every command addressed to us gets exactly one ack, at once (in the same loop turn): the
result of its handler, UNSUPPORTED when nobody handles it, DENIED with a STATUSTEXT reason
when a handler refuses. Other modules add their commands through ``Px4Frontend`` (the
telemetry requests, for instance).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as ml

from sitl.mavlink.mission_items import GLOBAL_FRAMES
from sitl.mavlink.px4 import FORCE_MAGIC, mode_from_px4
from sitl.vehicle_types import Ack, Mode

if TYPE_CHECKING:
    from sitl.mavlink.frontend import Px4Frontend
    from sitl.mavlink.link import Link

RESULTS = {"accepted": ml.MAV_RESULT_ACCEPTED, "denied": ml.MAV_RESULT_DENIED,
           "unsupported": ml.MAV_RESULT_UNSUPPORTED, "failed": ml.MAV_RESULT_FAILED}


@dataclass(frozen=True)
class Outcome:
    """What a command handler decided: the MAV_RESULT, a reason for a refusal, a reply to send after
    the ack, and what to do once the ack is out (``after``)."""

    result: int
    reason: str = ""
    reply: object | None = None
    after: Callable[[], None] | None = None


ACCEPTED = Outcome(ml.MAV_RESULT_ACCEPTED)
UNSUPPORTED = Outcome(ml.MAV_RESULT_UNSUPPORTED)


def denied(reason: str) -> Outcome:
    return Outcome(ml.MAV_RESULT_DENIED, reason)


def outcome_of(ack: Ack) -> Outcome:
    """The autopilot's answer as a command outcome."""
    return Outcome(RESULTS.get(ack.result, ml.MAV_RESULT_FAILED), ack.reason)


@dataclass
class Command:
    """A COMMAND_LONG or COMMAND_INT, normalised."""

    command: int
    params: tuple[float, ...]  # param1..param7; for COMMAND_INT, x/y are the raw integers
    frame: int | None  # None for COMMAND_LONG
    source: tuple[int, int]

    def p(self, i: int) -> float:
        return self.params[i - 1]


CommandHandler = Callable[["Link", Command], Outcome]


def int_arg(value: float, what: str, low: int = -(2**31), high: int = 2**31 - 1) -> int:
    """A command parameter that must be a whole number in [low, high]; ValueError (-> DENIED) otherwise."""
    if not (math.isfinite(value) and value == int(value) and low <= value <= high):
        raise ValueError(f"{what} must be a whole number in [{low}, {high}], got {value!r}")
    return int(value)


class Commands:
    """The command dispatcher and the flight commands."""

    def __init__(self, fe: Px4Frontend) -> None:
        self.fe = fe
        self.table: dict[int, CommandHandler] = {
            ml.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm,
            ml.MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            ml.MAV_CMD_DO_REPOSITION: self._cmd_reposition,
            ml.MAV_CMD_DO_CHANGE_SPEED: self._cmd_change_speed,
            ml.MAV_CMD_MISSION_START: self._cmd_mission_start,
            ml.MAV_CMD_DO_SET_MISSION_CURRENT: self._cmd_set_mission_current,
            ml.MAV_CMD_DO_PAUSE_CONTINUE: self._cmd_pause_continue,
        }

    def handlers(self) -> dict[str, Callable]:
        return {"COMMAND_LONG": self._on_command_long, "COMMAND_INT": self._on_command_int,
                "SET_MODE": self._on_set_mode}

    def _on_command_long(self, link: Link, msg, source) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self.run(link, Command(msg.command, params, None, source))

    def _on_command_int(self, link: Link, msg, source) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
        self.run(link, Command(msg.command, params, msg.frame, source))

    def run(self, link: Link, cmd: Command) -> None:
        """Every command addressed to us gets exactly one COMMAND_ACK, at once."""
        handler = self.table.get(cmd.command)
        if handler is None:
            outcome = UNSUPPORTED
        else:
            try:
                outcome = handler(link, cmd)
            except (ValueError, OverflowError) as exc:
                outcome = denied(f"command {cmd.command}: {exc}")
        self.fe.send(link, ml.MAVLink_command_ack_message(cmd.command, outcome.result, 0, 0, *cmd.source))
        if outcome.reply is not None:
            self.fe.send(link, outcome.reply)
        if outcome.after is not None:
            outcome.after()
        if outcome.reason and outcome.result != ml.MAV_RESULT_ACCEPTED:
            self.fe.statustext(outcome.reason, ml.MAV_SEVERITY_WARNING if outcome.result == ml.MAV_RESULT_DENIED
                               else ml.MAV_SEVERITY_ERROR)

    # ----------------------------------------------------------------- arming and modes

    def _cmd_arm(self, link: Link, cmd: Command) -> Outcome:
        force = cmd.p(2) == FORCE_MAGIC
        if cmd.p(1) == 1:
            if not force and (reason := self.fe.failures.blocks_navigation()):
                return denied(f"Arming denied: {reason}")
            return outcome_of(self.fe.ap.arm(force=force))
        if cmd.p(1) == 0:
            return outcome_of(self.fe.ap.disarm())
        return denied("arm/disarm: param1 must be 0 or 1")

    def set_mode(self, mode: Mode | None) -> Outcome:
        if mode is None:
            return denied("mode not available on this boat (Hold, Mission, Offboard)")
        if mode is not Mode.HOLD and (reason := self.fe.failures.blocks_navigation()):
            return denied(f"{mode.name.capitalize()} rejected: {reason}")
        if mode is Mode.OFFBOARD:
            if not self.fe.offboard.fresh():
                return denied("Offboard rejected: no offboard setpoints")
            self.fe.offboard.lost = False
        if mode is Mode.MISSION:
            return outcome_of(self.fe.ap.start_mission())
        return outcome_of(self.fe.ap.set_mode(mode))

    def _cmd_set_mode(self, link: Link, cmd: Command) -> Outcome:
        base = int_arg(cmd.p(1), "DO_SET_MODE base mode (param1)", 0, 255)
        if not base & ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return denied("only PX4 custom modes are supported")
        main = int_arg(cmd.p(2), "DO_SET_MODE main mode (param2)", 0, 255)
        sub = int_arg(cmd.p(3), "DO_SET_MODE sub mode (param3)", 0, 255) if math.isfinite(cmd.p(3)) else 0
        return self.set_mode(mode_from_px4(main, sub))

    def _on_set_mode(self, link: Link, msg, source) -> None:
        """The deprecated SET_MODE message (MAVProxy's ``mode`` command)."""
        main, sub = (msg.custom_mode >> 16) & 0xFF, (msg.custom_mode >> 24) & 0xFF
        outcome = self.set_mode(mode_from_px4(main, sub))
        self.fe.send(link, ml.MAVLink_command_ack_message(ml.MAV_CMD_DO_SET_MODE, outcome.result, 0, 0, *source))
        if outcome.reason and outcome.result != ml.MAV_RESULT_ACCEPTED:
            self.fe.statustext(outcome.reason, ml.MAV_SEVERITY_WARNING)

    # ----------------------------------------------------------------- goals and speed

    def _command_position(self, cmd: Command) -> tuple[float, float] | None:
        """The (x, y) of a command's param5/param6: degrees (float32) in COMMAND_LONG, degrees * 1e7
        in a global-frame COMMAND_INT; None when not given (NaN, INT32_MAX or 0, 0)."""
        lat, lon = cmd.p(5), cmd.p(6)
        if cmd.frame is None:
            if not (math.isfinite(lat) and math.isfinite(lon)):
                return None
            lat, lon = lat * 1e7, lon * 1e7
        else:
            if cmd.frame not in GLOBAL_FRAMES:
                raise ValueError(f"frame {cmd.frame} not supported (use a global frame)")
            if lat >= 2**31 - 1 or lon >= 2**31 - 1:
                return None
        if lat == 0 and lon == 0:
            return None
        if abs(lat) > 90e7 or abs(lon) > 180e7:
            raise ValueError(f"position out of range: lat {lat / 1e7:g} deg, lon {lon / 1e7:g} deg")
        return self.fe.frame.from_e7(int(lat), int(lon))

    def _cmd_reposition(self, link: Link, cmd: Command) -> Outcome:
        if reason := self.fe.failures.blocks_navigation():
            return denied(f"Reposition rejected: {reason}")
        target = self._command_position(cmd)
        status = self.fe.ap.status()
        if target is None:
            target = (status.x_m, status.y_m)
        speed = cmd.p(1)
        speed_mps = float(speed) if math.isfinite(speed) and speed > 0 else None
        return outcome_of(self.fe.ap.reposition(target[0], target[1], speed_mps))

    def _cmd_change_speed(self, link: Link, cmd: Command) -> Outcome:
        """param1 speed type (0 airspeed, 1 ground speed or unset: the boat's speed; 2, 3 climb and
        descent: not on a boat), param2 m/s (-1 no change, -2 back to GND_SPEED_TRIM)."""
        kind, speed = cmd.p(1), cmd.p(2)
        if not (kind in (0, 1) or math.isnan(kind)):
            return denied(f"DO_CHANGE_SPEED: speed type (param1) must be 0 or 1 on a boat, got {kind!r}")
        if speed == -1:
            return ACCEPTED
        if speed == -2:
            return outcome_of(self.fe.ap.set_speed(self.fe.parameters.get("GND_SPEED_TRIM")))
        return outcome_of(self.fe.ap.set_speed(float(speed)))

    # ----------------------------------------------------------------- mission

    def _cmd_mission_start(self, link: Link, cmd: Command) -> Outcome:
        if reason := self.fe.failures.blocks_navigation():
            return denied(f"Mission rejected: {reason}")
        first = cmd.p(1)
        if math.isfinite(first) and first > 0:
            ack = self.fe.missions.set_current(int_arg(first, "MISSION_START first item (param1)", 0, 65535))
            if not ack.ok:
                return outcome_of(ack)
        return outcome_of(self.fe.ap.start_mission())

    def _cmd_set_mission_current(self, link: Link, cmd: Command) -> Outcome:
        seq = cmd.p(1)
        if seq == -1:
            return ACCEPTED  # -1: no change
        return outcome_of(self.fe.missions.set_current(int_arg(seq, "mission item (param1)", 0, 65535)))

    def _cmd_pause_continue(self, link: Link, cmd: Command) -> Outcome:
        if cmd.p(1) == 0:
            return outcome_of(self.fe.ap.hold())
        return outcome_of(self.fe.ap.start_mission())
