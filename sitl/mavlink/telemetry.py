"""Telemetry: the streamed messages, their default rates per link kind, and how each is built.

``STREAMS`` is the table: message id -> default rate on a ground-station link, rate on the API
(onboard) link, and the builder that makes the message from one ``Snapshot`` of the vehicle.
Rates 0 are sent on request only (``REQUEST_MESSAGE``). Streams run on the wall clock, per
link, at the rate ``SET_MESSAGE_INTERVAL`` set (0: back to the link's default; -1: off).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as ml

from sitl.geo import compass_cdeg, enu_yaw_to_ned
from sitl.mavlink.commands import ACCEPTED, UNSUPPORTED, Command, Outcome, denied, int_arg
from sitl.mavlink.px4 import CAPABILITIES, FLIGHT_SW_VERSION, UID, px4_custom_mode
from sitl.vehicle_types import Mode, Status

if TYPE_CHECKING:
    from sitl.mavlink.frontend import Px4Frontend
    from sitl.mavlink.link import Link

SENSORS = (
    ml.MAV_SYS_STATUS_SENSOR_3D_GYRO | ml.MAV_SYS_STATUS_SENSOR_3D_ACCEL | ml.MAV_SYS_STATUS_SENSOR_3D_MAG
    | ml.MAV_SYS_STATUS_SENSOR_GPS | ml.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | ml.MAV_SYS_STATUS_AHRS
    | ml.MAV_SYS_STATUS_SENSOR_BATTERY | ml.MAV_SYS_STATUS_PREARM_CHECK
)
MAX_STREAM_HZ = 200.0


@dataclass
class Snapshot:
    """One status, with what every telemetry message derives from it."""

    status: Status
    lat_e7: int
    lon_e7: int
    alt_mm: int
    vn_mps: float
    ve_mps: float
    yaw_ned_rad: float
    boot_ms: int


class Telemetry:
    """Builds and streams the messages of ``STREAMS`` for a front-end, and answers the commands
    that ask for them."""

    def __init__(self, fe: Px4Frontend) -> None:
        self.fe = fe

    def snapshot(self, st: Status | None = None) -> Snapshot:
        st = self.fe.ap.status() if st is None else st
        lat_e7, lon_e7, alt = self.fe.frame.to_e7(st.x_m, st.y_m)
        return Snapshot(st, lat_e7, lon_e7, int(round(alt * 1000)), st.vy_mps, st.vx_mps,
                        enu_yaw_to_ned(st.heading_rad), int(st.time_s * 1000))

    def build(self, msg_id: int, snapshot: Snapshot | None = None):
        """The message ``msg_id`` now, or None if it is not one of ours."""
        stream = STREAMS.get(msg_id)
        if stream is None:
            return None
        return stream.build(self, self.snapshot() if snapshot is None else snapshot)

    def stream(self, now: float, status: Status) -> None:
        """Send every stream that is due on every link."""
        snapshot = None
        for link in self.fe.links:
            for msg_id, period in link.intervals_s.items():
                if period <= 0 or now < link.next_due[msg_id]:
                    continue
                # keep the cadence; after a stall, restart it instead of bursting
                due = link.next_due[msg_id] + period
                link.next_due[msg_id] = due if due > now else now + period
                if snapshot is None:
                    snapshot = self.snapshot(status)
                msg = self.build(msg_id, snapshot)
                if msg is not None:
                    self.fe.send(link, msg)

    # ----------------------------------------------------------------- commands

    def commands(self) -> dict[int, Callable[[Link, Command], Outcome]]:
        return {
            ml.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            ml.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            ml.MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_get_message_interval,
            ml.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_request_version,
            ml.MAV_CMD_GET_HOME_POSITION: self._cmd_get_home,
        }

    def _cmd_request_message(self, link: Link, cmd: Command) -> Outcome:
        msg_id = int_arg(cmd.p(1), "message id (param1)", 0, 2**24 - 1)
        if msg_id not in STREAMS:
            return UNSUPPORTED
        msg = self.build(msg_id)
        return Outcome(ml.MAV_RESULT_FAILED, "no such message now") if msg is None else Outcome(
            ml.MAV_RESULT_ACCEPTED, reply=msg)

    def _cmd_set_message_interval(self, link: Link, cmd: Command) -> Outcome:
        msg_id, interval_us = int_arg(cmd.p(1), "message id (param1)", 0, 2**24 - 1), cmd.p(2)
        if msg_id not in STREAMS:
            return UNSUPPORTED
        if not math.isfinite(interval_us):
            return denied(f"SET_MESSAGE_INTERVAL: interval (param2) must be a number of microseconds, "
                          f"got {interval_us!r}")
        if interval_us == 0:
            period = link.default_period_s(msg_id)
        elif interval_us < 0:
            period = 0.0
        else:
            period = max(interval_us * 1e-6, 1.0 / MAX_STREAM_HZ)
        link.intervals_s[msg_id] = period
        link.next_due[msg_id] = self.fe.wall()
        return ACCEPTED

    def _cmd_get_message_interval(self, link: Link, cmd: Command) -> Outcome:
        msg_id = int_arg(cmd.p(1), "message id (param1)", 0, 2**24 - 1)
        if msg_id not in STREAMS:
            return UNSUPPORTED
        period = link.intervals_s[msg_id]
        return Outcome(ml.MAV_RESULT_ACCEPTED,
                       reply=ml.MAVLink_message_interval_message(msg_id, round(period * 1e6) if period > 0 else -1))

    def _cmd_request_version(self, link: Link, cmd: Command) -> Outcome:
        return Outcome(ml.MAV_RESULT_ACCEPTED, reply=self.build(ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION))

    def _cmd_get_home(self, link: Link, cmd: Command) -> Outcome:
        return Outcome(ml.MAV_RESULT_ACCEPTED, reply=self.build(ml.MAVLINK_MSG_ID_HOME_POSITION))


# --------------------------------------------------------------------- builders


def _heartbeat(t: Telemetry, s: Snapshot):
    st = s.status
    base = ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | ml.MAV_MODE_FLAG_STABILIZE_ENABLED
    if st.mode in (Mode.MISSION, Mode.HOLD, Mode.REPOSITION):
        base |= ml.MAV_MODE_FLAG_AUTO_ENABLED | ml.MAV_MODE_FLAG_GUIDED_ENABLED
    elif st.mode is Mode.OFFBOARD:
        base |= ml.MAV_MODE_FLAG_GUIDED_ENABLED
    if st.armed:
        base |= ml.MAV_MODE_FLAG_SAFETY_ARMED
    state = ml.MAV_STATE_ACTIVE if st.armed else ml.MAV_STATE_STANDBY
    return ml.MAVLink_heartbeat_message(ml.MAV_TYPE_SURFACE_BOAT, ml.MAV_AUTOPILOT_PX4, base,
                                        px4_custom_mode(st.mode), state, 3)


def _sys_status(t: Telemetry, s: Snapshot):
    """Sensor bits present / enabled / healthy. GEOFENCE: present always, enabled while a fence
    is loaded and GF_ACTION acts on it, healthy unless the hull is inside a circle (a breach)."""
    st = s.status
    ap = t.fe.ap
    armable = st.armed or ap.prearm_check() is None  # MAVSDK's is_armable
    health = (SENSORS if armable else SENSORS & ~ml.MAV_SYS_STATUS_PREARM_CHECK) & ~t.fe.failures.health_lost()
    present, enabled = SENSORS | ml.MAV_SYS_STATUS_GEOFENCE, SENSORS
    if ap.fence and t.fe.parameters.get("GF_ACTION", 0.0) > 0:
        enabled |= ml.MAV_SYS_STATUS_GEOFENCE
    if not any(math.hypot(st.x_m - c.x_m, st.y_m - c.y_m) < c.radius_m for c in ap.fence):
        health |= ml.MAV_SYS_STATUS_GEOFENCE
    return ml.MAVLink_sys_status_message(
        present, enabled, health, 250, _clamp_u16(st.battery_voltage_v * 1000),
        _clamp_i16(st.battery_current_a * 100), _percent(st.battery_remaining), 0, 0, 0, 0, 0, 0)


def _gps_raw_int(t: Telemetry, s: Snapshot):
    st = s.status
    if "gps" in t.fe.failures:  # GPS off: fix type 0, no position, accuracies unknown
        return ml.MAVLink_gps_raw_int_message(int(st.time_s * 1e6), ml.GPS_FIX_TYPE_NO_GPS, 0, 0, 0, 65535, 65535,
                                              65535, 65535, 0, 0, 0, 0, 0, 0, 0)
    speed = math.hypot(s.vn_mps, s.ve_mps)
    cog = compass_cdeg(math.atan2(s.ve_mps, s.vn_mps)) if speed > 0.05 else 65535
    return ml.MAVLink_gps_raw_int_message(
        int(st.time_s * 1e6), ml.GPS_FIX_TYPE_3D_FIX, s.lat_e7, s.lon_e7, s.alt_mm, 70, 110,
        _clamp_u16(speed * 100), cog, 14, s.alt_mm, 400, 700, 100, 0, 0)


def _global_position_int(t: Telemetry, s: Snapshot):
    if "gps" in t.fe.failures:
        return None  # no global position estimate: PX4 publishes none
    return ml.MAVLink_global_position_int_message(
        s.boot_ms, s.lat_e7, s.lon_e7, s.alt_mm, s.alt_mm - int(round(t.fe.frame.alt_m * 1000)),
        _clamp_i16(s.vn_mps * 100), _clamp_i16(s.ve_mps * 100), 0, compass_cdeg(s.yaw_ned_rad))


def _local_position_ned(t: Telemetry, s: Snapshot):
    if "gps" in t.fe.failures:
        return None
    st = s.status
    return ml.MAVLink_local_position_ned_message(s.boot_ms, st.y_m, st.x_m, 0.0, s.vn_mps, s.ve_mps, 0.0)


def _attitude(t: Telemetry, s: Snapshot):
    return ml.MAVLink_attitude_message(s.boot_ms, 0.0, 0.0, s.yaw_ned_rad, 0.0, 0.0, -s.status.yaw_rate_radps)


def _attitude_quaternion(t: Telemetry, s: Snapshot):
    half = s.yaw_ned_rad / 2.0
    return ml.MAVLink_attitude_quaternion_message(s.boot_ms, math.cos(half), 0.0, 0.0, math.sin(half),
                                                  0.0, 0.0, -s.status.yaw_rate_radps, (0.0, 0.0, 0.0, 0.0))


def _vfr_hud(t: Telemetry, s: Snapshot):
    st = s.status
    speed = math.hypot(s.vn_mps, s.ve_mps)
    max_n = t.fe.parameters.get("ASV_THR_FWD", 0.0)
    # throttle: mean thrust as a percentage of full forward thrust
    throttle = int(min(100.0, 50.0 * (abs(st.thrust_left_n) + abs(st.thrust_right_n)) / max_n)) if max_n > 0 else 0
    return ml.MAVLink_vfr_hud_message(speed, speed, compass_cdeg(s.yaw_ned_rad) // 100, throttle,
                                      s.alt_mm / 1000.0, 0.0)


def _extended_sys_state(t: Telemetry, s: Snapshot):
    landed = ml.MAV_LANDED_STATE_IN_AIR if s.status.armed else ml.MAV_LANDED_STATE_ON_GROUND
    return ml.MAVLink_extended_sys_state_message(ml.MAV_VTOL_STATE_UNDEFINED, landed)


def _battery_status(t: Telemetry, s: Snapshot):
    st = s.status
    cells = [_clamp_u16(st.battery_voltage_v * 1000)] + [65535] * 9
    consumed_mah = t.fe.parameters.get("BAT_CAPACITY", 0.0) * (1.0 - st.battery_remaining)
    return ml.MAVLink_battery_status_message(
        0, ml.MAV_BATTERY_FUNCTION_ALL, ml.MAV_BATTERY_TYPE_LIPO, 32767, cells,
        _clamp_i16(st.battery_current_a * 100), int(consumed_mah), int(st.energy_used_wh * 36),
        _percent(st.battery_remaining))


def _system_time(t: Telemetry, s: Snapshot):
    return ml.MAVLink_system_time_message(int((t.fe.boot_unix_s + s.status.time_s) * 1e6), s.boot_ms)


def _mission_current(t: Telemetry, s: Snapshot):
    return ml.MAVLink_mission_current_message(*t.fe.missions.state(s.status))


def _home_position(t: Telemetry, s: Snapshot):
    lat, lon, alt = t.fe.frame.to_e7(0.0, 0.0)
    return ml.MAVLink_home_position_message(lat, lon, int(round(alt * 1000)), 0.0, 0.0, 0.0,
                                            (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, int(s.status.time_s * 1e6))


def _autopilot_version(t: Telemetry, s: Snapshot):
    return ml.MAVLink_autopilot_version_message(
        CAPABILITIES, FLIGHT_SW_VERSION, FLIGHT_SW_VERSION, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, UID)


@dataclass(frozen=True)
class Stream:
    """A telemetry message: default rate on a ground-station link and on the API (onboard) link, builder."""

    default_hz: float
    onboard_hz: float
    build: Callable[[Telemetry, Snapshot], object]


# The API link streams as PX4's onboard mode: position fast enough that a client closing the loop
# over MAVLink reacts within ~20 ms (its reaction is wall time: x speed in sim time).
STREAMS: dict[int, Stream] = {
    ml.MAVLINK_MSG_ID_HEARTBEAT: Stream(1.0, 1.0, _heartbeat),
    ml.MAVLINK_MSG_ID_SYS_STATUS: Stream(2.0, 2.0, _sys_status),
    ml.MAVLINK_MSG_ID_GPS_RAW_INT: Stream(5.0, 5.0, _gps_raw_int),
    ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: Stream(10.0, 50.0, _global_position_int),
    ml.MAVLINK_MSG_ID_LOCAL_POSITION_NED: Stream(10.0, 30.0, _local_position_ned),
    ml.MAVLINK_MSG_ID_ATTITUDE: Stream(20.0, 50.0, _attitude),
    ml.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: Stream(10.0, 10.0, _attitude_quaternion),
    ml.MAVLINK_MSG_ID_VFR_HUD: Stream(4.0, 4.0, _vfr_hud),
    ml.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: Stream(1.0, 1.0, _extended_sys_state),
    ml.MAVLINK_MSG_ID_BATTERY_STATUS: Stream(1.0, 1.0, _battery_status),
    ml.MAVLINK_MSG_ID_SYSTEM_TIME: Stream(1.0, 1.0, _system_time),
    ml.MAVLINK_MSG_ID_MISSION_CURRENT: Stream(1.0, 1.0, _mission_current),
    ml.MAVLINK_MSG_ID_HOME_POSITION: Stream(0.0, 0.0, _home_position),
    ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION: Stream(0.0, 0.0, _autopilot_version),
}
DEFAULT_RATES_HZ = {msg_id: s.default_hz for msg_id, s in STREAMS.items()}
ONBOARD_RATES_HZ = {msg_id: s.onboard_hz for msg_id, s in STREAMS.items()}


def _clamp_u16(value: float) -> int:
    return 65535 if not math.isfinite(value) else max(0, min(65534, int(round(value))))


def _clamp_i16(value: float) -> int:
    return -1 if not math.isfinite(value) else max(-32767, min(32767, int(round(value))))


def _percent(fraction: float) -> int:
    return -1 if not math.isfinite(fraction) else max(0, min(100, int(round(fraction * 100))))
