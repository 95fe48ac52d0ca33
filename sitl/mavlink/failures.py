"""Failures in force on the fake PX4, and ``MAV_CMD_INJECT_FAILURE`` as PX4 takes it.

A failure (``gps``, ``mavlink_signal``, ``gyro``, ``accel``, ``mag``) is in force while any
source holds it: the command (source "command") or a scheduled fault (``sitl.faults``,
source "schedule"). Their effects, as PX4's:

- ``gps``: GPS_RAW_INT reports no GPS (fix_type 0, no position, eph/epv unknown),
  GLOBAL_POSITION_INT and LOCAL_POSITION_NED stop (PX4's estimator publishes no position it
  does not have), the SYS_STATUS GPS and pre-arm health bits clear; an armed boat fails safe
  to Hold and stays there after the GPS returns (PX4's failsafe waits for a new command); arming,
  goto, Mission and Offboard are denied while it lasts;
- ``mavlink_signal``: the vehicle stops sending on every link (it still listens);
- ``gyro``, ``accel``, ``mag``: that SYS_STATUS health bit (and pre-arm) clears, arming is denied.

The command is gated by ``SYS_FAILURE_EN`` (0 by default: DENIED, as PX4). Units and types
PX4's simulator does not implement either are refused UNSUPPORTED with a reason.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as ml

from sitl.mavlink.commands import ACCEPTED, Command, Outcome, denied, int_arg

if TYPE_CHECKING:
    from sitl.mavlink.frontend import Px4Frontend
    from sitl.mavlink.link import Link

UNITS = {
    ml.FAILURE_UNIT_SENSOR_GPS: "gps",
    ml.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL: "mavlink_signal",
    ml.FAILURE_UNIT_SENSOR_GYRO: "gyro",
    ml.FAILURE_UNIT_SENSOR_ACCEL: "accel",
    ml.FAILURE_UNIT_SENSOR_MAG: "mag",
}
HEALTH_BITS = {
    "gps": ml.MAV_SYS_STATUS_SENSOR_GPS,
    "gyro": ml.MAV_SYS_STATUS_SENSOR_3D_GYRO,
    "accel": ml.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
    "mag": ml.MAV_SYS_STATUS_SENSOR_3D_MAG,
}
TYPE_NAMES = {ml.FAILURE_TYPE_OK: "ok", ml.FAILURE_TYPE_OFF: "off", ml.FAILURE_TYPE_STUCK: "stuck",
              ml.FAILURE_TYPE_GARBAGE: "garbage", ml.FAILURE_TYPE_WRONG: "wrong", ml.FAILURE_TYPE_SLOW: "slow",
              ml.FAILURE_TYPE_DELAYED: "delayed", ml.FAILURE_TYPE_INTERMITTENT: "intermittent"}


class Failures:
    def __init__(self, fe: Px4Frontend) -> None:
        self.fe = fe
        self._sources: dict[str, set[str]] = {}

    def __contains__(self, unit: str) -> bool:
        return bool(self._sources.get(unit))

    def commands(self) -> dict[int, Callable[[Link, Command], Outcome]]:
        return {ml.MAV_CMD_INJECT_FAILURE: self._cmd_inject}

    def set(self, unit: str, source: str, on: bool) -> None:
        """Hold (``on``) or release failure ``unit`` for ``source``; the effects start and end here."""
        before = unit in self
        holders = self._sources.setdefault(unit, set())
        if on:
            holders.add(source)
        else:
            holders.discard(source)
        now = unit in self
        if now == before:
            return
        if unit == "gps":
            if now:
                self.fe.statustext("GPS lost: no global position", ml.MAV_SEVERITY_CRITICAL)
                if self.fe.ap.status().armed:
                    self.fe.ap.failsafe("GPS lost: no global position")
            else:
                self.fe.statustext("GPS regained", ml.MAV_SEVERITY_INFO)
        elif unit != "mavlink_signal":
            self.fe.statustext(f"{unit} {'failed' if now else 'recovered'}",
                               ml.MAV_SEVERITY_CRITICAL if now else ml.MAV_SEVERITY_INFO)

    def health_lost(self) -> int:
        """SYS_STATUS health bits the failures in force clear (with pre-arm when any does)."""
        bits = 0
        for unit, bit in HEALTH_BITS.items():
            if unit in self:
                bits |= bit
        return bits | ml.MAV_SYS_STATUS_PREARM_CHECK if bits else 0

    def blocks_navigation(self) -> str:
        """Why the boat cannot arm or go anywhere now, or ""."""
        if "gps" in self:
            return "no global position (GPS lost)"
        failed = [u for u in ("gyro", "accel", "mag") if u in self]
        return f"{', '.join(failed)} failed" if failed else ""

    def _cmd_inject(self, link: Link, cmd: Command) -> Outcome:
        if self.fe.parameters.get("SYS_FAILURE_EN") != 1:
            return denied("Failure injection disabled (SYS_FAILURE_EN 0)")
        unit_id = int_arg(cmd.p(1), "failure unit (param1)", 0, 255)
        kind = int_arg(cmd.p(2), "failure type (param2)", 0, 255)
        unit = UNITS.get(unit_id)
        if unit is None or kind not in (ml.FAILURE_TYPE_OK, ml.FAILURE_TYPE_OFF):
            what = unit or f"unit {unit_id}"
            return Outcome(ml.MAV_RESULT_UNSUPPORTED, f"failure injection: {what} {TYPE_NAMES.get(kind, kind)} "
                           "not supported (gps, mavlink_signal, gyro, accel, mag: off or ok)")
        on = kind == ml.FAILURE_TYPE_OFF
        if unit == "mavlink_signal":  # acked first, then silent
            return Outcome(ml.MAV_RESULT_ACCEPTED, after=lambda: self.set(unit, "command", on))
        self.set(unit, "command", on)
        return ACCEPTED
