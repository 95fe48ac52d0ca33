"""Offboard position setpoints (``SET_POSITION_TARGET_LOCAL_NED`` / ``_GLOBAL_INT``) and their
watchdog: in Offboard, setpoints older than ``COM_OF_LOSS_T`` (wall clock) call the failsafe."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as ml

from sitl.geo import ned_to_enu
from sitl.mavlink.mission_items import GLOBAL_FRAMES
from sitl.vehicle_types import Mode, Status

if TYPE_CHECKING:
    from sitl.mavlink.frontend import Px4Frontend
    from sitl.mavlink.link import Link

POSITION_IGNORED = 0b111  # type_mask bits: x, y, z ignored


class Offboard:
    def __init__(self, fe: Px4Frontend) -> None:
        self.fe = fe
        self.last_setpoint_wall: float | None = None
        self.lost = False
        self.rejected = 0  # setpoints that were not a position

    def handlers(self) -> dict[str, Callable]:
        return {"SET_POSITION_TARGET_LOCAL_NED": self._on_target_local,
                "SET_POSITION_TARGET_GLOBAL_INT": self._on_target_global}

    def fresh(self) -> bool:
        """A setpoint came within ``COM_OF_LOSS_T``."""
        return self.last_setpoint_wall is not None and (
            self.fe.wall() - self.last_setpoint_wall <= self.fe.parameters.get("COM_OF_LOSS_T"))

    def watchdog(self, now: float, status: Status) -> None:
        timeout = self.fe.parameters.get("COM_OF_LOSS_T")
        if status.mode is Mode.OFFBOARD and not self.lost and (
                self.last_setpoint_wall is None or now - self.last_setpoint_wall > timeout):
            self.lost = True
            self.fe.ap.failsafe("offboard setpoints lost")

    def _on_target_local(self, link: Link, msg, source) -> None:
        if msg.type_mask & POSITION_IGNORED == POSITION_IGNORED:
            self.fe.warn_once("offboard-mask", "Offboard: only position setpoints are supported")
            return
        if msg.coordinate_frame == ml.MAV_FRAME_LOCAL_NED:
            x, y, _ = ned_to_enu(msg.x, msg.y)
        elif msg.coordinate_frame == ml.MAV_FRAME_LOCAL_OFFSET_NED:
            st = self.fe.ap.status()
            dx, dy, _ = ned_to_enu(msg.x, msg.y)
            x, y = st.x_m + dx, st.y_m + dy
        else:
            self.fe.warn_once(f"offboard-frame-{msg.coordinate_frame}",
                              f"Offboard: frame {msg.coordinate_frame} not supported (LOCAL_NED, LOCAL_OFFSET_NED)")
            return
        self._setpoint(x, y)

    def _on_target_global(self, link: Link, msg, source) -> None:
        if msg.type_mask & POSITION_IGNORED == POSITION_IGNORED:
            self.fe.warn_once("offboard-mask", "Offboard: only position setpoints are supported")
            return
        if msg.coordinate_frame not in GLOBAL_FRAMES:
            self.fe.warn_once(f"offboard-frame-{msg.coordinate_frame}",
                              f"Offboard: frame {msg.coordinate_frame} not supported (a global frame)")
            return
        try:
            x, y = self.fe.frame.from_e7(msg.lat_int, msg.lon_int)
        except ValueError as exc:
            self.rejected += 1
            self.fe.warn_once("offboard-position", f"Offboard: setpoint ignored: {exc}")
            return
        self._setpoint(x, y)

    def _setpoint(self, x_m: float, y_m: float) -> None:
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            self.rejected += 1
            return
        self.fe.ap.set_offboard_setpoint(x_m, y_m)
        self.last_setpoint_wall = self.fe.wall()
        self.lost = False
