"""How the fake PX4 identifies itself on MAVLink: ids, custom modes, capabilities, severities."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as ml

from sitl.vehicle_types import Mode

SYSTEM_ID = 1
COMPONENT_ID = 1
PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD = 4, 6
PX4_SUB_LOITER, PX4_SUB_MISSION = 3, 4
FORCE_MAGIC = 21196  # ARM_DISARM param2 that skips the pre-arm checks

CAPABILITIES = (
    ml.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | ml.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | ml.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | ml.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | ml.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | ml.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT | ml.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | ml.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | ml.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255  # "v1.15.0", official release
UID = int.from_bytes(b"OSL-SITL", "big")
SEVERITIES = {"emergency": 0, "alert": 1, "critical": 2, "error": 3, "warning": 4, "notice": 5, "info": 6,
              "debug": 7}


def px4_custom_mode(mode: Mode) -> int:
    if mode is Mode.MISSION:
        return (PX4_MAIN_AUTO << 16) | (PX4_SUB_MISSION << 24)
    if mode is Mode.OFFBOARD:
        return PX4_MAIN_OFFBOARD << 16
    return (PX4_MAIN_AUTO << 16) | (PX4_SUB_LOITER << 24)  # HOLD and REPOSITION show as Hold


def mode_from_px4(main: int, sub: int) -> Mode | None:
    if main == PX4_MAIN_AUTO and sub == PX4_SUB_LOITER:
        return Mode.HOLD
    if main == PX4_MAIN_AUTO and sub == PX4_SUB_MISSION:
        return Mode.MISSION
    if main == PX4_MAIN_OFFBOARD:
        return Mode.OFFBOARD
    return None


def for_us(target_system: int, target_component: int) -> bool:
    return target_system in (0, SYSTEM_ID) and target_component in (0, COMPONENT_ID)
