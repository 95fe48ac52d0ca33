"""Mission items, vehicle side: what an uploaded item is and what the autopilot makes of it.

Items are kept as uploaded (``RawItem``, in the ``MISSION_ITEM_INT`` convention: global
frames carry degrees * 1e7, local frames metres * 1e4) so a download returns exactly what
was sent, in either global frame style (``GLOBAL``/``GLOBAL_INT``,
``GLOBAL_RELATIVE_ALT``/``..._INT``; the altitude is ignored on the water). The float
``MISSION_ITEM`` variant is converted on the way in and out.

Missions (type 0) become ``Waypoint`` lists: ``NAV_WAYPOINT`` (p1 hold s, p2 acceptance
radius), ``NAV_LOITER_TIME`` (p1 hold s), ``NAV_RETURN_TO_LAUNCH`` (a waypoint at home),
``NAV_DELAY`` (adds its p1 to the previous waypoint's hold), ``DO_CHANGE_SPEED`` (p2 m/s for
the legs that follow; -2 back to cruise), and gimbal/camera items that a boat without them
skips. Fences (type 1) become ``FenceCircle`` lists from ``NAV_FENCE_CIRCLE_EXCLUSION``
(p1 radius); inclusion circles and polygons are refused (``MAV_MISSION_UNSUPPORTED``).
Rally points (type 2) are stored and returned but not used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import common as ml

from sitl.geo import DEG_E7, LocalFrame, ned_to_enu
from sitl.vehicle_types import FenceCircle, Waypoint

GLOBAL_FRAMES = frozenset({
    ml.MAV_FRAME_GLOBAL, ml.MAV_FRAME_GLOBAL_INT, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, ml.MAV_FRAME_GLOBAL_TERRAIN_ALT, ml.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})
LOCAL_SCALE = 1e4  # MISSION_ITEM_INT local frames: metres * 1e4
SKIPPED_COMMANDS = frozenset({
    ml.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, ml.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, ml.MAV_CMD_DO_MOUNT_CONTROL,
    ml.MAV_CMD_IMAGE_START_CAPTURE, ml.MAV_CMD_IMAGE_STOP_CAPTURE, ml.MAV_CMD_VIDEO_START_CAPTURE,
    ml.MAV_CMD_VIDEO_STOP_CAPTURE, ml.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
})
MAX_ITEMS = 1000


class MissionError(ValueError):
    """An item the vehicle cannot take; ``code`` is the MAV_MISSION_RESULT to answer."""

    def __init__(self, code: int, text: str) -> None:
        super().__init__(text)
        self.code = code


@dataclass(frozen=True)
class RawItem:
    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int

    @classmethod
    def from_message(cls, msg) -> RawItem:
        """From MISSION_ITEM_INT, or MISSION_ITEM (float degrees or metres)."""
        if msg.get_type() == "MISSION_ITEM":
            if msg.frame in GLOBAL_FRAMES:
                x, y = _to_int(msg.x * DEG_E7), _to_int(msg.y * DEG_E7)
            else:
                x, y = _to_int(msg.x * LOCAL_SCALE), _to_int(msg.y * LOCAL_SCALE)
        else:
            x, y = msg.x, msg.y
        return cls(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1, msg.param2,
                   msg.param3, msg.param4, x, y, msg.z, msg.mission_type)

    def item_int(self, target: tuple[int, int]) -> ml.MAVLink_mission_item_int_message:
        return ml.MAVLink_mission_item_int_message(
            target[0], target[1], self.seq, self.frame, self.command, self.current, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z, self.mission_type)

    def item_float(self, target: tuple[int, int]) -> ml.MAVLink_mission_item_message:
        scale = DEG_E7 if self.frame in GLOBAL_FRAMES else LOCAL_SCALE
        return ml.MAVLink_mission_item_message(
            target[0], target[1], self.seq, self.frame, self.command, self.current, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4, self.x / scale, self.y / scale, self.z,
            self.mission_type)

    def position(self, frame: LocalFrame) -> tuple[float, float]:
        """The item's (x, y) in local ENU metres."""
        if self.frame in GLOBAL_FRAMES:
            try:
                return frame.from_e7(self.x, self.y)
            except ValueError as exc:
                code = ml.MAV_MISSION_INVALID_PARAM5_X if abs(self.x) > 90 * DEG_E7 else ml.MAV_MISSION_INVALID_PARAM6_Y
                raise MissionError(code, f"item {self.seq}: {exc}") from None
        if self.frame == ml.MAV_FRAME_LOCAL_NED:
            east, north, _ = ned_to_enu(self.x / LOCAL_SCALE, self.y / LOCAL_SCALE)
            return east, north
        if self.frame == ml.MAV_FRAME_LOCAL_ENU:
            return self.x / LOCAL_SCALE, self.y / LOCAL_SCALE
        raise MissionError(ml.MAV_MISSION_UNSUPPORTED_FRAME, f"item {self.seq}: frame {self.frame} not supported")


def _to_int(value: float) -> int:
    if not math.isfinite(value):
        return 0x7FFFFFFF  # INT32_MAX: "not set"
    return max(-(2**31), min(2**31 - 1, int(round(value))))


@dataclass(frozen=True)
class MissionPlan:
    """A converted mission: the waypoints and, for each, the seq of the item it came from."""

    waypoints: list[Waypoint]
    waypoint_seqs: list[int]


def to_mission(items: list[RawItem], frame: LocalFrame) -> MissionPlan:
    waypoints: list[Waypoint] = []
    seqs: list[int] = []
    speed: float | None = None
    for item in items:
        cmd = item.command
        if cmd in (ml.MAV_CMD_NAV_WAYPOINT, ml.MAV_CMD_NAV_LOITER_TIME, ml.MAV_CMD_NAV_RETURN_TO_LAUNCH):
            if cmd == ml.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                x, y, hold, radius = 0.0, 0.0, 0.0, None
            else:
                x, y = item.position(frame)
                hold = item.param1 if math.isfinite(item.param1) and item.param1 > 0 else 0.0
                radius = None
                if cmd == ml.MAV_CMD_NAV_WAYPOINT and math.isfinite(item.param2) and item.param2 > 0:
                    radius = float(item.param2)
            waypoints.append(Waypoint(x, y, acceptance_radius_m=radius, speed_mps=speed, hold_s=float(hold)))
            seqs.append(item.seq)
        elif cmd == ml.MAV_CMD_NAV_DELAY:
            if not waypoints or not (math.isfinite(item.param1) and item.param1 >= 0):
                raise MissionError(ml.MAV_MISSION_INVALID_PARAM1, f"item {item.seq}: NAV_DELAY needs a waypoint "
                                   "before it and a delay >= 0 s in param1")
            waypoints[-1] = replace(waypoints[-1], hold_s=waypoints[-1].hold_s + float(item.param1))
        elif cmd == ml.MAV_CMD_DO_CHANGE_SPEED:
            if math.isfinite(item.param2) and item.param2 > 0:
                speed = float(item.param2)
            elif item.param2 == -2:
                speed = None
        elif cmd in SKIPPED_COMMANDS:
            continue
        else:
            raise MissionError(ml.MAV_MISSION_UNSUPPORTED, f"item {item.seq}: command {cmd} not supported on this boat")
    return MissionPlan(waypoints, seqs)


def to_fence(items: list[RawItem], frame: LocalFrame) -> list[FenceCircle]:
    circles = []
    for item in items:
        if item.command != ml.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION:
            raise MissionError(ml.MAV_MISSION_UNSUPPORTED,
                               f"fence item {item.seq}: only circular exclusion fences (5004) are supported")
        if not (math.isfinite(item.param1) and item.param1 > 0):
            raise MissionError(ml.MAV_MISSION_INVALID_PARAM1, f"fence item {item.seq}: radius must be > 0 m")
        x, y = item.position(frame)
        circles.append(FenceCircle(x, y, float(item.param1)))
    return circles
