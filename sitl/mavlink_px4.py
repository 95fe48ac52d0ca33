"""The MAVLink 2 front-end: the autopilot core presented as a PX4 surface boat.

One ``Px4Frontend`` serves any number of links (the API link for MAVSDK, a ground-station
link for QGroundControl or MAVProxy). It is HEARTBEAT-visible as system 1, component 1,
autopilot PX4, type SURFACE_BOAT, and speaks the subset of PX4's protocol that MAVSDK 4.x
and ground stations use (see ``../shared/research/sitl-anchors.md``):

- telemetry streams at PX4-like default rates, per link (the API link at PX4's onboard
  rates: position at 50 Hz), changed by ``SET_MESSAGE_INTERVAL``; single messages by
  ``REQUEST_MESSAGE``;
- a ``COMMAND_ACK`` for every ``COMMAND_LONG``/``COMMAND_INT`` addressed to us (UNSUPPORTED
  for what a boat does not do), with a STATUSTEXT giving the reason of a denial;
- PX4 custom modes in the heartbeat: Hold (AUTO.LOITER, also while repositioning), Mission
  (AUTO.MISSION), Offboard;
- the mission protocol for missions, fences and rally points (``sitl.mission_protocol``);
- offboard position setpoints (``SET_POSITION_TARGET_LOCAL_NED``/``_GLOBAL_INT``);
- a parameter server over the autopilot's parameters and the link's own (``NAV_DLL_ACT``,
  ``MIS_TAKEOFF_ALT``), PX4-style: integers bytewise in the float field;
- the watchdogs the autopilot leaves to its front-ends: offboard setpoints older than
  ``COM_OF_LOSS_T`` and no ground-station heartbeat for ``COM_DL_LOSS_T`` call
  ``autopilot.failsafe``.

Time: everything here runs on the wall clock (``wall()``: heartbeats, stream rates, command
acks, mission transfer retries, the offboard and data-link watchdogs), because MAVSDK's
timers do; the vehicle's own clock is the autopilot's sim time, shown in ``time_boot_ms``,
``SYSTEM_TIME`` (``boot_unix_s`` + sim time) and ``TIMESYNC``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as ml

from sitl.autopilot import Ack, Autopilot, Event, FenceCircle, Mode, Status
from sitl.geo import LocalFrame, compass_cdeg, enu_yaw_to_ned, ned_to_enu
from sitl.links import TcpLink, TlogWriter, UdpLink
from sitl.mission_protocol import GLOBAL_FRAMES, MAX_ITEMS, MissionError, RawItem, Upload, to_fence, to_mission

log = logging.getLogger("sitl.mavlink")

SYSTEM_ID = 1
COMPONENT_ID = 1
PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD = 4, 6
PX4_SUB_LOITER, PX4_SUB_MISSION = 3, 4
FORCE_MAGIC = 21196

# Default stream rates (Hz) on a ground-station link; 0 = on request only.
DEFAULT_RATES_HZ: dict[int, float] = {
    ml.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    ml.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    ml.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    ml.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
    ml.MAVLINK_MSG_ID_ATTITUDE: 20.0,
    ml.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    ml.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    ml.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    ml.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    ml.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    ml.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    ml.MAVLINK_MSG_ID_HOME_POSITION: 0.0,
    ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION: 0.0,
}
# On the API (onboard) link, as PX4's onboard mode: position fast enough that a client closing
# the loop over MAVLink reacts within ~20 ms (its reaction is wall time: x speed in sim time).
ONBOARD_RATES_HZ: dict[int, float] = {
    **DEFAULT_RATES_HZ,
    ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0,
    ml.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
    ml.MAVLINK_MSG_ID_ATTITUDE: 50.0,
}
CAPABILITIES = (
    ml.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | ml.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | ml.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | ml.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | ml.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | ml.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT | ml.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | ml.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | ml.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
SENSORS = (
    ml.MAV_SYS_STATUS_SENSOR_3D_GYRO | ml.MAV_SYS_STATUS_SENSOR_3D_ACCEL | ml.MAV_SYS_STATUS_SENSOR_3D_MAG
    | ml.MAV_SYS_STATUS_SENSOR_GPS | ml.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | ml.MAV_SYS_STATUS_AHRS
    | ml.MAV_SYS_STATUS_SENSOR_BATTERY | ml.MAV_SYS_STATUS_PREARM_CHECK
)
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255  # "v1.15.0", official release
UID = int.from_bytes(b"OSL-SITL", "big")
MAX_READS = 64  # datagrams handled per readable socket per loop turn
MISSION_RETRY_S = 0.5
MISSION_RETRIES = 5
STATUSTEXT_LEN = 50
RESULTS = {"accepted": ml.MAV_RESULT_ACCEPTED, "denied": ml.MAV_RESULT_DENIED,
           "unsupported": ml.MAV_RESULT_UNSUPPORTED, "failed": ml.MAV_RESULT_FAILED}
SEVERITIES = {"emergency": 0, "alert": 1, "critical": 2, "error": 3, "warning": 4, "notice": 5, "info": 6,
              "debug": 7}

# Parameters of the link layer itself (PX4 names), and which of all parameters are integers.
LINK_PARAMS: dict[str, float] = {
    "NAV_DLL_ACT": 1.0,  # data-link loss (COM_DL_LOSS_T) action: 0 only warn, anything else holds
    "MIS_TAKEOFF_ALT": 0.0,  # read by MAVSDK's Action plugin; meaningless on the water
}
INT_PARAMS = frozenset({"NAV_DLL_ACT", "GF_ACTION"})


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


def encode_param(value: float, param_type: int) -> float:
    """PX4 bytewise encoding: integer bits carried in the float field."""
    if param_type == ml.MAV_PARAM_TYPE_REAL32:
        return float(value)
    return struct.unpack("<f", struct.pack("<i", int(round(value))))[0]


def decode_param(raw: float, param_type: int) -> float:
    if param_type in (ml.MAV_PARAM_TYPE_REAL32, ml.MAV_PARAM_TYPE_REAL64):
        return float(raw)
    (bits,) = struct.unpack("<i", struct.pack("<f", raw))
    if param_type in (ml.MAV_PARAM_TYPE_UINT8, ml.MAV_PARAM_TYPE_UINT16):
        bits &= 0xFF if param_type == ml.MAV_PARAM_TYPE_UINT8 else 0xFFFF
    return float(bits)


@dataclass(frozen=True)
class Outcome:
    """What a command handler decided: the MAV_RESULT, a reason for a refusal, a reply to send after the ack."""

    result: int
    reason: str = ""
    reply: object | None = None


ACCEPTED = Outcome(ml.MAV_RESULT_ACCEPTED)
UNSUPPORTED = Outcome(ml.MAV_RESULT_UNSUPPORTED)


def denied(reason: str) -> Outcome:
    return Outcome(ml.MAV_RESULT_DENIED, reason)


@dataclass
class Command:
    """A COMMAND_LONG or COMMAND_INT, normalised."""

    command: int
    params: tuple[float, ...]  # param1..param7; for COMMAND_INT, x/y are the raw integers
    frame: int | None  # None for COMMAND_LONG
    source: tuple[int, int]

    def p(self, i: int) -> float:
        return self.params[i - 1]


@dataclass
class Link:
    """One MAVLink endpoint and its protocol state."""

    name: str
    transport: UdpLink | TcpLink
    default_rates_hz: dict[int, float] = field(default_factory=lambda: dict(DEFAULT_RATES_HZ))
    tx: ml.MAVLink = field(init=False)
    rx: ml.MAVLink = field(init=False)
    intervals_s: dict[int, float] = field(default_factory=dict)  # msg id -> period (0: off)
    next_due: dict[int, float] = field(default_factory=dict)
    received: int = 0
    bad: int = 0

    def __post_init__(self) -> None:
        self.tx = ml.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self.reset_parser()
        for msg_id in self.default_rates_hz:
            self.intervals_s[msg_id] = self.default_period_s(msg_id)

    def default_period_s(self, msg_id: int) -> float:
        hz = self.default_rates_hz[msg_id]
        return 1.0 / hz if hz > 0 else 0.0

    def reset_parser(self) -> None:
        self.rx = ml.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self.rx.robust_parsing = True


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


class Px4Frontend:
    def __init__(self, autopilot: Autopilot, frame: LocalFrame, *, boot_unix_s: float,
                 tlog: TlogWriter | None = None, wall: Callable[[], float] = time.monotonic,
                 unix: Callable[[], float] = time.time) -> None:
        self.ap = autopilot
        self.frame = frame
        self.boot_unix_s = boot_unix_s
        self.tlog = tlog
        self.wall = wall
        self.unix = unix
        self.links: list[Link] = []
        self.params = dict(LINK_PARAMS)
        self._uploads: dict[int, Upload] = {}
        self._stored: dict[int, list[RawItem]] = {0: [], 1: [], 2: []}
        self._waypoint_seqs: list[int] = []
        self._last_reached_seq = -1
        self._mission_started = False
        self._last_mission_current: tuple[int, int, int, int] | None = None
        self._last_setpoint_wall: float | None = None
        self._offboard_lost = False
        self._gcs_heartbeat_wall: float | None = None
        self._link_lost = False
        self._statustext_id = 0
        self._warned: set[str] = set()
        self.errors = 0

    # ----------------------------------------------------------------- links

    def add_link(self, name: str, transport: UdpLink | TcpLink, onboard: bool = False) -> Link:
        """A new endpoint; ``onboard`` (the API link) streams at ``ONBOARD_RATES_HZ``."""
        link = Link(name, transport, dict(ONBOARD_RATES_HZ if onboard else DEFAULT_RATES_HZ))
        now = self.wall()
        for msg_id in link.intervals_s:
            link.next_due[msg_id] = now
        self.links.append(link)
        return link

    def fds(self) -> dict[int, Link]:
        return {fd: link for link in self.links for fd in link.transport.fds()}

    def on_readable(self, link: Link, fd: int) -> None:
        """Handle what is waiting on ``fd`` (up to ``MAX_READS`` datagrams or chunks per call)."""
        for _ in range(MAX_READS):
            data = link.transport.read(fd)
            if link.transport.reconnected:
                link.transport.reconnected = False
                link.reset_parser()
            if not data:
                return
            self._receive(link, data)

    def _receive(self, link: Link, data: bytes) -> None:
        try:
            messages = link.rx.parse_buffer(data) or []
        except Exception:  # never let a parser failure escape: drop the buffer and go on
            link.bad += 1
            link.reset_parser()
            return
        if link.transport.datagram:
            link.reset_parser()  # a datagram is whole: never let a truncated one swallow the next
        for msg in messages:
            if msg.get_type() == "BAD_DATA" or msg.get_type().startswith("UNKNOWN"):
                link.bad += 1
                continue
            link.received += 1
            if self.tlog is not None:
                self.tlog.write(bytes(msg.get_msgbuf()), self.unix())
            try:
                self._dispatch(link, msg)
            except Exception:
                self.errors += 1
                log.exception("error handling %s from %s", msg.get_type(), link.name)

    def send(self, link: Link, msg) -> None:
        try:
            frame = bytes(msg.pack(link.tx))
        except Exception:
            self.errors += 1
            log.exception("cannot pack %s", msg.get_type())
            return
        link.transport.send(frame)
        if self.tlog is not None:
            self.tlog.write(frame, self.unix())

    def broadcast(self, msg) -> None:
        for link in self.links:
            self.send(link, msg)

    def statustext(self, text: str, severity: int = ml.MAV_SEVERITY_INFO) -> None:
        """A STATUSTEXT to every link, in 50-byte chunks (with an id) when longer."""
        data = text.encode("ascii", "replace")
        if len(data) <= STATUSTEXT_LEN:
            self.broadcast(ml.MAVLink_statustext_message(severity, data, 0, 0))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")
        for seq, chunk in enumerate(chunks):
            self.broadcast(ml.MAVLink_statustext_message(severity, chunk, self._statustext_id, seq))

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.statustext(text, ml.MAV_SEVERITY_WARNING)

    # ----------------------------------------------------------------- periodic work

    def service(self) -> None:
        """Streams that are due, watchdogs, transfer retries, mission progress."""
        now = self.wall()
        for link in self.links:
            link.transport.maintain(now)
        self._watchdogs(now, self.ap.status())
        self._mission_transfer_timeouts(now)
        status = self.ap.status()
        self._mission_progress(status)
        snapshot = None
        for link in self.links:
            for msg_id, period in link.intervals_s.items():
                if period <= 0 or now < link.next_due[msg_id]:
                    continue
                # keep the cadence; after a stall, restart it instead of bursting
                due = link.next_due[msg_id] + period
                link.next_due[msg_id] = due if due > now else now + period
                if snapshot is None:
                    snapshot = self._snapshot(status)
                msg = self._build(msg_id, snapshot)
                if msg is not None:
                    self.send(link, msg)

    def next_due_wall(self) -> float:
        due = [t for link in self.links for m, t in link.next_due.items() if link.intervals_s[m] > 0]
        return min(due, default=self.wall() + 1.0)

    def _watchdogs(self, now: float, status: Status) -> None:
        timeout = self._param("COM_OF_LOSS_T")
        if status.mode is Mode.OFFBOARD and not self._offboard_lost and (
                self._last_setpoint_wall is None or now - self._last_setpoint_wall > timeout):
            self._offboard_lost = True
            self.ap.failsafe("offboard setpoints lost")
        hb = self._gcs_heartbeat_wall
        lost = hb is not None and now - hb > self._param("COM_DL_LOSS_T")
        if lost and not self._link_lost:
            self._link_lost = True
            if status.armed and self._param("NAV_DLL_ACT") != 0:
                self.ap.failsafe("data link lost")
            else:
                self.statustext("Data link lost", ml.MAV_SEVERITY_WARNING)
        elif not lost and self._link_lost:
            self._link_lost = False
            self.statustext("Data link regained", ml.MAV_SEVERITY_INFO)

    # ----------------------------------------------------------------- autopilot events

    def on_events(self, events: list[Event]) -> None:
        for ev in events:
            try:
                self._on_event(ev)
            except Exception:
                self.errors += 1
                log.exception("error forwarding event %s", ev)

    def _on_event(self, ev: Event) -> None:
        kind = ev.kind
        if kind == "mission_item_reached":
            index = ev.seq
            if index is not None and 0 <= index < len(self._waypoint_seqs):
                self._reached(self._waypoint_seqs[index])
        elif kind == "mission_finished":
            items = self._stored[0]
            if items:
                self._reached(items[-1].seq)
        if kind in ("mode_changed", "armed", "disarmed"):  # show it at once, not at the next 1 Hz beat
            self.broadcast(self._build(ml.MAVLINK_MSG_ID_HEARTBEAT, self._snapshot(self.ap.status())))
        if ev.text and kind not in ("mission_item_reached",):
            self.statustext(ev.text, SEVERITIES.get(ev.severity, ml.MAV_SEVERITY_INFO))

    def _reached(self, seq: int) -> None:
        if seq != self._last_reached_seq:
            self._last_reached_seq = seq
            self.broadcast(ml.MAVLink_mission_item_reached_message(seq))

    # ----------------------------------------------------------------- telemetry

    def _snapshot(self, st: Status) -> Snapshot:
        lat_e7, lon_e7, alt = self.frame.to_e7(st.x_m, st.y_m)
        return Snapshot(st, lat_e7, lon_e7, int(round(alt * 1000)), st.vy_mps, st.vx_mps,
                        enu_yaw_to_ned(st.heading_rad), int(st.time_s * 1000))

    def _mission_state(self, st: Status) -> tuple[int, int, int, int]:
        """(seq, total, mission_state, mission_mode) for MISSION_CURRENT."""
        items = self._stored[0]
        total = len(items)
        in_mission = st.mode is Mode.MISSION
        if not total:
            return 0, 0, ml.MISSION_STATE_NO_MISSION, int(in_mission)
        if st.mission_finished:
            return items[-1].seq, total, ml.MISSION_STATE_COMPLETE, int(in_mission)
        i = st.mission_current
        seq = self._waypoint_seqs[i] if 0 <= i < len(self._waypoint_seqs) else 0
        if in_mission:
            state = ml.MISSION_STATE_ACTIVE
        else:
            state = ml.MISSION_STATE_PAUSED if self._mission_started else ml.MISSION_STATE_NOT_STARTED
        return seq, total, state, int(in_mission)

    def _mission_progress(self, st: Status) -> None:
        if st.mode is Mode.MISSION:
            self._mission_started = True
        current = self._mission_state(st)
        if current != self._last_mission_current:
            self._last_mission_current = current
            self.broadcast(ml.MAVLink_mission_current_message(*current))

    def _build(self, msg_id: int, s: Snapshot):
        st = s.status
        if msg_id == ml.MAVLINK_MSG_ID_HEARTBEAT:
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
        if msg_id == ml.MAVLINK_MSG_ID_SYS_STATUS:
            armable = st.armed or self.ap.prearm_check() is None  # MAVSDK's is_armable
            health = SENSORS if armable else SENSORS & ~ml.MAV_SYS_STATUS_PREARM_CHECK
            return ml.MAVLink_sys_status_message(
                SENSORS, SENSORS, health, 250, _clamp_u16(st.battery_voltage_v * 1000),
                _clamp_i16(st.battery_current_a * 100), _percent(st.battery_remaining), 0, 0, 0, 0, 0, 0)
        if msg_id == ml.MAVLINK_MSG_ID_GPS_RAW_INT:
            speed = math.hypot(s.vn_mps, s.ve_mps)
            cog = compass_cdeg(math.atan2(s.ve_mps, s.vn_mps)) if speed > 0.05 else 65535
            return ml.MAVLink_gps_raw_int_message(
                int(st.time_s * 1e6), ml.GPS_FIX_TYPE_3D_FIX, s.lat_e7, s.lon_e7, s.alt_mm, 70, 110,
                _clamp_u16(speed * 100), cog, 14, s.alt_mm, 400, 700, 100, 0, 0)
        if msg_id == ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            return ml.MAVLink_global_position_int_message(
                s.boot_ms, s.lat_e7, s.lon_e7, s.alt_mm, s.alt_mm - int(round(self.frame.alt_m * 1000)),
                _clamp_i16(s.vn_mps * 100), _clamp_i16(s.ve_mps * 100), 0, compass_cdeg(s.yaw_ned_rad))
        if msg_id == ml.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            return ml.MAVLink_local_position_ned_message(s.boot_ms, st.y_m, st.x_m, 0.0, s.vn_mps, s.ve_mps, 0.0)
        if msg_id == ml.MAVLINK_MSG_ID_ATTITUDE:
            return ml.MAVLink_attitude_message(s.boot_ms, 0.0, 0.0, s.yaw_ned_rad, 0.0, 0.0, -st.yaw_rate_radps)
        if msg_id == ml.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
            half = s.yaw_ned_rad / 2.0
            return ml.MAVLink_attitude_quaternion_message(s.boot_ms, math.cos(half), 0.0, 0.0, math.sin(half),
                                                          0.0, 0.0, -st.yaw_rate_radps, (0.0, 0.0, 0.0, 0.0))
        if msg_id == ml.MAVLINK_MSG_ID_VFR_HUD:
            speed = math.hypot(s.vn_mps, s.ve_mps)
            return ml.MAVLink_vfr_hud_message(speed, speed, compass_cdeg(s.yaw_ned_rad) // 100, self._throttle(st),
                                              s.alt_mm / 1000.0, 0.0)
        if msg_id == ml.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            landed = ml.MAV_LANDED_STATE_IN_AIR if st.armed else ml.MAV_LANDED_STATE_ON_GROUND
            return ml.MAVLink_extended_sys_state_message(ml.MAV_VTOL_STATE_UNDEFINED, landed)
        if msg_id == ml.MAVLINK_MSG_ID_BATTERY_STATUS:
            cells = [_clamp_u16(st.battery_voltage_v * 1000)] + [65535] * 9
            consumed_mah = self._param("BAT_CAPACITY", 0.0) * (1.0 - st.battery_remaining)
            return ml.MAVLink_battery_status_message(
                0, ml.MAV_BATTERY_FUNCTION_ALL, ml.MAV_BATTERY_TYPE_LIPO, 32767, cells,
                _clamp_i16(st.battery_current_a * 100), int(consumed_mah), int(st.energy_used_wh * 36),
                _percent(st.battery_remaining))
        if msg_id == ml.MAVLINK_MSG_ID_SYSTEM_TIME:
            return ml.MAVLink_system_time_message(int((self.boot_unix_s + st.time_s) * 1e6), s.boot_ms)
        if msg_id == ml.MAVLINK_MSG_ID_MISSION_CURRENT:
            return ml.MAVLink_mission_current_message(*self._mission_state(st))
        if msg_id == ml.MAVLINK_MSG_ID_HOME_POSITION:
            lat, lon, alt = self.frame.to_e7(0.0, 0.0)
            return ml.MAVLink_home_position_message(lat, lon, int(round(alt * 1000)), 0.0, 0.0, 0.0,
                                                    (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, int(st.time_s * 1e6))
        if msg_id == ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return ml.MAVLink_autopilot_version_message(
                CAPABILITIES, FLIGHT_SW_VERSION, FLIGHT_SW_VERSION, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, UID)
        return None

    def _throttle(self, st: Status) -> int:
        """VFR_HUD throttle: mean thrust as a percentage of full forward thrust."""
        max_n = self._param("ASV_THR_FWD", 0.0)
        if max_n <= 0:
            return 0
        return int(min(100.0, 50.0 * (abs(st.thrust_left_n) + abs(st.thrust_right_n)) / max_n))

    # ----------------------------------------------------------------- dispatch

    def _dispatch(self, link: Link, msg) -> None:
        mtype = msg.get_type()
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        if source == (SYSTEM_ID, COMPONENT_ID):
            return  # our own frames echoed back (a loop in the network)
        handler = self._HANDLERS.get(mtype)
        if handler is None:
            return
        target = (getattr(msg, "target_system", 0), getattr(msg, "target_component", 0))
        if mtype not in ("HEARTBEAT", "PING", "TIMESYNC") and not _for_us(*target):
            return
        handler(self, link, msg, source)

    def _on_heartbeat(self, link: Link, msg, source) -> None:
        self._gcs_heartbeat_wall = self.wall()  # any other system's heartbeat: the ground link is up

    def _on_ping(self, link: Link, msg, source) -> None:
        if msg.target_system == 0 and msg.target_component == 0:
            self.send(link, ml.MAVLink_ping_message(msg.time_usec, msg.seq, source[0], source[1]))

    def _on_timesync(self, link: Link, msg, source) -> None:
        if msg.tc1 == 0:
            self.send(link, ml.MAVLink_timesync_message(int(self.ap.status().time_s * 1e9), msg.ts1))

    # ----------------------------------------------------------------- commands

    def _on_command_long(self, link: Link, msg, source) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._command(link, Command(msg.command, params, None, source))

    def _on_command_int(self, link: Link, msg, source) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
        self._command(link, Command(msg.command, params, msg.frame, source))

    def _command(self, link: Link, cmd: Command) -> None:
        """Every command addressed to us gets exactly one COMMAND_ACK, at once."""
        handler = self._COMMANDS.get(cmd.command)
        if handler is None:
            outcome = UNSUPPORTED
        else:
            try:
                outcome = handler(self, link, cmd)
            except (ValueError, OverflowError) as exc:
                outcome = denied(f"command {cmd.command}: {exc}")
        self.send(link, ml.MAVLink_command_ack_message(cmd.command, outcome.result, 0, 0, *cmd.source))
        if outcome.reply is not None:
            self.send(link, outcome.reply)
        if outcome.reason and outcome.result != ml.MAV_RESULT_ACCEPTED:
            self.statustext(outcome.reason, ml.MAV_SEVERITY_WARNING if outcome.result == ml.MAV_RESULT_DENIED
                            else ml.MAV_SEVERITY_ERROR)

    @staticmethod
    def _ack(ack: Ack) -> Outcome:
        return Outcome(RESULTS.get(ack.result, ml.MAV_RESULT_FAILED), ack.reason)

    def _cmd_arm(self, link: Link, cmd: Command):
        force = cmd.p(2) == FORCE_MAGIC
        if cmd.p(1) == 1:
            return self._ack(self.ap.arm(force=force))
        if cmd.p(1) == 0:
            return self._ack(self.ap.disarm())
        return denied("arm/disarm: param1 must be 0 or 1")

    def _set_mode(self, mode: Mode | None) -> Outcome:
        if mode is None:
            return denied("mode not available on this boat (Hold, Mission, Offboard)")
        if mode is Mode.OFFBOARD:
            fresh = self._last_setpoint_wall is not None and (
                self.wall() - self._last_setpoint_wall <= self._param("COM_OF_LOSS_T"))
            if not fresh:
                return denied("Offboard rejected: no offboard setpoints")
            self._offboard_lost = False
        if mode is Mode.MISSION:
            return self._ack(self.ap.start_mission())
        return self._ack(self.ap.set_mode(mode))

    def _cmd_set_mode(self, link: Link, cmd: Command):
        if not int(cmd.p(1)) & ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return denied("only PX4 custom modes are supported")
        return self._set_mode(mode_from_px4(int(cmd.p(2)), int(cmd.p(3))))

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
        return self.frame.from_e7(int(lat), int(lon))

    def _cmd_reposition(self, link: Link, cmd: Command):
        target = self._command_position(cmd)
        status = self.ap.status()
        if target is None:
            target = (status.x_m, status.y_m)
        speed = cmd.p(1)
        speed_mps = float(speed) if math.isfinite(speed) and speed > 0 else None
        return self._ack(self.ap.reposition(target[0], target[1], speed_mps))

    def _cmd_change_speed(self, link: Link, cmd: Command):
        speed = cmd.p(2)
        if speed == -2:
            return self._ack(self.ap.set_speed(self._param("GND_SPEED_TRIM")))
        if not (math.isfinite(speed) and speed > 0):
            return ACCEPTED  # -1: no change
        return self._ack(self.ap.set_speed(float(speed)))

    def _cmd_mission_start(self, link: Link, cmd: Command):
        first = cmd.p(1)
        if math.isfinite(first) and first > 0:
            outcome = self._set_current(int(first))
            if outcome.result != ml.MAV_RESULT_ACCEPTED:
                return outcome
        return self._ack(self.ap.start_mission())

    def _set_current(self, seq: int) -> Outcome:
        for i, s in enumerate(self._waypoint_seqs):
            if s >= seq:
                return self._ack(self.ap.set_mission_current(i))
        return denied(f"no mission item at or after {seq}")

    def _cmd_set_mission_current(self, link: Link, cmd: Command):
        seq = cmd.p(1)
        if not math.isfinite(seq) or seq < 0:
            return ACCEPTED
        return self._set_current(int(seq))

    def _cmd_pause_continue(self, link: Link, cmd: Command):
        if cmd.p(1) == 0:
            return self._ack(self.ap.hold())
        return self._ack(self.ap.start_mission())

    def _cmd_request_message(self, link: Link, cmd: Command):
        msg_id = int(cmd.p(1))
        msg = self._build(msg_id, self._snapshot(self.ap.status())) if msg_id in DEFAULT_RATES_HZ else None
        return UNSUPPORTED if msg is None else Outcome(ml.MAV_RESULT_ACCEPTED, reply=msg)

    def _cmd_set_message_interval(self, link: Link, cmd: Command):
        msg_id, interval_us = int(cmd.p(1)), cmd.p(2)
        if msg_id not in DEFAULT_RATES_HZ:
            return UNSUPPORTED
        if interval_us == 0:
            period = link.default_period_s(msg_id)
        elif interval_us < 0:
            period = 0.0
        else:
            period = max(interval_us * 1e-6, 0.005)  # at most 200 Hz
        link.intervals_s[msg_id] = period
        link.next_due[msg_id] = self.wall()
        return ACCEPTED

    def _cmd_get_message_interval(self, link: Link, cmd: Command):
        msg_id = int(cmd.p(1))
        if msg_id not in DEFAULT_RATES_HZ:
            return UNSUPPORTED
        period = link.intervals_s[msg_id]
        return Outcome(ml.MAV_RESULT_ACCEPTED,
                       reply=ml.MAVLink_message_interval_message(msg_id, round(period * 1e6) if period > 0 else -1))

    def _cmd_request_version(self, link: Link, cmd: Command):
        snapshot = self._snapshot(self.ap.status())
        return Outcome(ml.MAV_RESULT_ACCEPTED, reply=self._build(ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION, snapshot))

    def _cmd_get_home(self, link: Link, cmd: Command):
        snapshot = self._snapshot(self.ap.status())
        return Outcome(ml.MAV_RESULT_ACCEPTED, reply=self._build(ml.MAVLINK_MSG_ID_HOME_POSITION, snapshot))

    # ----------------------------------------------------------------- offboard

    def _on_target_local(self, link: Link, msg, source) -> None:
        if msg.type_mask & 0b111 == 0b111:
            self._warn_once("offboard-mask", "Offboard: only position setpoints are supported")
            return
        if msg.coordinate_frame == ml.MAV_FRAME_LOCAL_NED:
            x, y, _ = ned_to_enu(msg.x, msg.y)
        elif msg.coordinate_frame == ml.MAV_FRAME_LOCAL_OFFSET_NED:
            st = self.ap.status()
            dx, dy, _ = ned_to_enu(msg.x, msg.y)
            x, y = st.x_m + dx, st.y_m + dy
        else:
            self._warn_once(f"offboard-frame-{msg.coordinate_frame}",
                            f"Offboard: frame {msg.coordinate_frame} not supported (LOCAL_NED, LOCAL_OFFSET_NED)")
            return
        self._setpoint(x, y)

    def _on_target_global(self, link: Link, msg, source) -> None:
        if msg.type_mask & 0b111 == 0b111:
            self._warn_once("offboard-mask", "Offboard: only position setpoints are supported")
            return
        x, y = self.frame.from_e7(msg.lat_int, msg.lon_int)
        self._setpoint(x, y)

    def _setpoint(self, x_m: float, y_m: float) -> None:
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return
        self.ap.set_offboard_setpoint(x_m, y_m)
        self._last_setpoint_wall = self.wall()
        self._offboard_lost = False

    def _on_set_mode(self, link: Link, msg, source) -> None:
        """The deprecated SET_MODE message (MAVProxy's ``mode`` command)."""
        main, sub = (msg.custom_mode >> 16) & 0xFF, (msg.custom_mode >> 24) & 0xFF
        outcome = self._set_mode(mode_from_px4(main, sub))
        self.send(link, ml.MAVLink_command_ack_message(ml.MAV_CMD_DO_SET_MODE, outcome.result, 0, 0, *source))
        if outcome.reason and outcome.result != ml.MAV_RESULT_ACCEPTED:
            self.statustext(outcome.reason, ml.MAV_SEVERITY_WARNING)

    # ----------------------------------------------------------------- parameters

    def _all_params(self) -> list[str]:
        names = list(self.ap.param_names())
        return names + sorted(n for n in self.params if n not in names)

    def _param(self, name: str, default: float | None = None) -> float:
        if name in self.params:
            return self.params[name]
        try:
            return float(self.ap.get_param(name))
        except (KeyError, ValueError):
            if default is None:
                raise
            return default

    def _param_value(self, link: Link, name: str, names: list[str]) -> None:
        ptype = ml.MAV_PARAM_TYPE_INT32 if name in INT_PARAMS else ml.MAV_PARAM_TYPE_REAL32
        value = encode_param(self._param(name), ptype)
        self.send(link, ml.MAVLink_param_value_message(name.encode(), value, ptype, len(names), names.index(name)))

    def _on_param_request_list(self, link: Link, msg, source) -> None:
        names = self._all_params()
        for name in names:
            self._param_value(link, name, names)

    def _on_param_request_read(self, link: Link, msg, source) -> None:
        names = self._all_params()
        name = _param_name(msg.param_id)
        if msg.param_index >= 0:
            if msg.param_index >= len(names):
                return
            name = names[msg.param_index]
        if name in names:
            self._param_value(link, name, names)
        else:
            self._warn_once(f"param-{name}", f"unknown parameter {name}")

    def _on_param_set(self, link: Link, msg, source) -> None:
        names = self._all_params()
        name = _param_name(msg.param_id)
        if name not in names:
            self.statustext(f"unknown parameter {name}", ml.MAV_SEVERITY_WARNING)
            return
        value = decode_param(msg.param_value, msg.param_type)
        if not math.isfinite(value):
            self.statustext(f"{name}: value must be finite", ml.MAV_SEVERITY_WARNING)
        elif name in self.params:
            self.params[name] = value
        else:
            ack = self.ap.set_param(name, value)
            if not ack.ok:
                self.statustext(f"{name}: {ack.reason}", ml.MAV_SEVERITY_WARNING)
        self._param_value(link, name, names)  # the value now in force

    # ----------------------------------------------------------------- mission protocol

    def _mission_ack(self, link: Link, target: tuple[int, int], mission_type: int, code: int) -> None:
        self.send(link, ml.MAVLink_mission_ack_message(target[0], target[1], code, mission_type))

    def _on_mission_count(self, link: Link, msg, source) -> None:
        mtype = msg.mission_type
        if mtype not in self._stored:
            self._mission_ack(link, source, mtype, ml.MAV_MISSION_UNSUPPORTED)
            return
        if msg.count > MAX_ITEMS:
            self._mission_ack(link, source, mtype, ml.MAV_MISSION_NO_SPACE)
            return
        if msg.count == 0:
            self._mission_ack(link, source, mtype, self._commit(mtype, []))
            return
        self._uploads[mtype] = Upload(link, source, mtype, msg.count, [], self.wall())
        self._request_item(self._uploads[mtype])

    def _request_item(self, up: Upload) -> None:
        up.last_request_wall_s = self.wall()
        self.send(up.link, ml.MAVLink_mission_request_int_message(up.partner[0], up.partner[1], up.next_seq,
                                                                    up.mission_type))

    def _on_mission_item(self, link: Link, msg, source) -> None:
        up = self._uploads.get(msg.mission_type)
        if up is None or up.link is not link:
            stored = self._stored.get(msg.mission_type)
            if stored and msg.seq == stored[-1].seq:  # our ACK was lost: say it again
                self._mission_ack(link, source, msg.mission_type, ml.MAV_MISSION_ACCEPTED)
            return
        if msg.seq != up.next_seq:
            self._request_item(up)
            return
        try:
            up.items.append(RawItem.from_message(msg))
        except (ValueError, OverflowError):
            del self._uploads[msg.mission_type]
            self._mission_ack(link, source, msg.mission_type, ml.MAV_MISSION_INVALID)
            return
        up.retries = 0
        if up.next_seq < up.count:
            self._request_item(up)
            return
        del self._uploads[msg.mission_type]
        self._mission_ack(link, source, msg.mission_type, self._commit(msg.mission_type, up.items))

    def _commit(self, mission_type: int, items: list[RawItem]) -> int:
        """Hand a complete upload to the autopilot; the MAV_MISSION_RESULT."""
        try:
            if mission_type == ml.MAV_MISSION_TYPE_MISSION:
                plan = to_mission(items, self.frame)
                ack = self.ap.upload_mission(plan.waypoints) if items else self._clear(mission_type)
                if ack.ok:
                    self._waypoint_seqs = plan.waypoint_seqs
                    self._last_reached_seq = -1
                    self._mission_started = False
            elif mission_type == ml.MAV_MISSION_TYPE_FENCE:
                circles = to_fence(items, self.frame)
                ack = self.ap.upload_fence(circles) if items else self._clear(mission_type)
            else:
                ack = Ack(True, "accepted", "")
        except MissionError as exc:
            self.statustext(str(exc), ml.MAV_SEVERITY_WARNING)
            return exc.code
        if not ack.ok:
            self.statustext(ack.reason, ml.MAV_SEVERITY_WARNING)
            return ml.MAV_MISSION_DENIED if ack.result == "denied" else ml.MAV_MISSION_ERROR
        self._stored[mission_type] = items
        self._last_mission_current = None
        return ml.MAV_MISSION_ACCEPTED

    def preload_fence(self, circles: list[FenceCircle]) -> None:
        """A fence that is on the vehicle from the start (downloadable like an uploaded one)."""
        items = []
        for seq, c in enumerate(circles):
            lat, lon, _ = self.frame.to_e7(c.x_m, c.y_m)
            items.append(RawItem(seq, ml.MAV_FRAME_GLOBAL_INT, ml.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 0, 1,
                                 c.radius_m, 0.0, 0.0, 0.0, lat, lon, 0.0, ml.MAV_MISSION_TYPE_FENCE))
        code = self._commit(ml.MAV_MISSION_TYPE_FENCE, items)
        if code != ml.MAV_MISSION_ACCEPTED:
            raise ValueError(f"the autopilot refused the preloaded fence (MAV_MISSION_RESULT {code})")

    def _clear(self, mission_type: int) -> Ack:
        if mission_type == ml.MAV_MISSION_TYPE_MISSION:
            self.ap.clear_mission()
            self._waypoint_seqs = []
            self._last_reached_seq = -1
            self._mission_started = False
        elif mission_type == ml.MAV_MISSION_TYPE_FENCE:
            self.ap.clear_fence()
        self._stored[mission_type] = []
        self._last_mission_current = None
        return Ack(True, "accepted", "")

    def _mission_transfer_timeouts(self, now: float) -> None:
        for mtype, up in list(self._uploads.items()):
            if now - up.last_request_wall_s < MISSION_RETRY_S:
                continue
            if up.retries >= MISSION_RETRIES:
                del self._uploads[mtype]
                self._mission_ack(up.link, up.partner, mtype, ml.MAV_MISSION_OPERATION_CANCELLED)
                continue
            up.retries += 1
            self._request_item(up)

    def _on_mission_request_list(self, link: Link, msg, source) -> None:
        items = self._stored.get(msg.mission_type)
        if items is None:
            self._mission_ack(link, source, msg.mission_type, ml.MAV_MISSION_UNSUPPORTED)
            return
        self.send(link, ml.MAVLink_mission_count_message(source[0], source[1], len(items), msg.mission_type))

    def _item_for_download(self, msg, source, link: Link) -> RawItem | None:
        items = self._stored.get(msg.mission_type)
        if items is None or not 0 <= msg.seq < len(items):
            self._mission_ack(link, source, msg.mission_type, ml.MAV_MISSION_INVALID_SEQUENCE)
            return None
        item = items[msg.seq]
        if msg.mission_type == ml.MAV_MISSION_TYPE_MISSION:
            current = self._mission_state(self.ap.status())[0]
            item = dataclasses.replace(item, current=int(item.seq == current))
        return item

    def _on_mission_request_int(self, link: Link, msg, source) -> None:
        item = self._item_for_download(msg, source, link)
        if item is not None:
            self.send(link, item.item_int(source))

    def _on_mission_request(self, link: Link, msg, source) -> None:
        item = self._item_for_download(msg, source, link)
        if item is not None:
            self.send(link, item.item_float(source))

    def _on_mission_clear_all(self, link: Link, msg, source) -> None:
        types = list(self._stored) if msg.mission_type == ml.MAV_MISSION_TYPE_ALL else [msg.mission_type]
        if any(t not in self._stored for t in types):
            self._mission_ack(link, source, msg.mission_type, ml.MAV_MISSION_UNSUPPORTED)
            return
        for t in types:
            self._uploads.pop(t, None)
            self._clear(t)
        self._mission_ack(link, source, msg.mission_type, ml.MAV_MISSION_ACCEPTED)

    def _on_mission_set_current(self, link: Link, msg, source) -> None:
        outcome = self._set_current(msg.seq)
        if outcome.result != ml.MAV_RESULT_ACCEPTED:
            self.statustext(outcome.reason or "cannot set the current mission item", ml.MAV_SEVERITY_WARNING)
        self._last_mission_current = None
        self._mission_progress(self.ap.status())

    def _on_mission_ack(self, link: Link, msg, source) -> None:
        """The end of a download; nothing to do."""

    _HANDLERS: dict[str, Callable] = {
        "HEARTBEAT": _on_heartbeat,
        "PING": _on_ping,
        "TIMESYNC": _on_timesync,
        "COMMAND_LONG": _on_command_long,
        "COMMAND_INT": _on_command_int,
        "SET_MODE": _on_set_mode,
        "SET_POSITION_TARGET_LOCAL_NED": _on_target_local,
        "SET_POSITION_TARGET_GLOBAL_INT": _on_target_global,
        "PARAM_REQUEST_LIST": _on_param_request_list,
        "PARAM_REQUEST_READ": _on_param_request_read,
        "PARAM_SET": _on_param_set,
        "MISSION_COUNT": _on_mission_count,
        "MISSION_ITEM_INT": _on_mission_item,
        "MISSION_ITEM": _on_mission_item,
        "MISSION_REQUEST_LIST": _on_mission_request_list,
        "MISSION_REQUEST_INT": _on_mission_request_int,
        "MISSION_REQUEST": _on_mission_request,
        "MISSION_CLEAR_ALL": _on_mission_clear_all,
        "MISSION_SET_CURRENT": _on_mission_set_current,
        "MISSION_ACK": _on_mission_ack,
    }
    _COMMANDS: dict[int, Callable] = {
        ml.MAV_CMD_COMPONENT_ARM_DISARM: _cmd_arm,
        ml.MAV_CMD_DO_SET_MODE: _cmd_set_mode,
        ml.MAV_CMD_DO_REPOSITION: _cmd_reposition,
        ml.MAV_CMD_DO_CHANGE_SPEED: _cmd_change_speed,
        ml.MAV_CMD_MISSION_START: _cmd_mission_start,
        ml.MAV_CMD_DO_SET_MISSION_CURRENT: _cmd_set_mission_current,
        ml.MAV_CMD_DO_PAUSE_CONTINUE: _cmd_pause_continue,
        ml.MAV_CMD_REQUEST_MESSAGE: _cmd_request_message,
        ml.MAV_CMD_SET_MESSAGE_INTERVAL: _cmd_set_message_interval,
        ml.MAV_CMD_GET_MESSAGE_INTERVAL: _cmd_get_message_interval,
        ml.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _cmd_request_version,
        ml.MAV_CMD_GET_HOME_POSITION: _cmd_get_home,
    }


def _for_us(target_system: int, target_component: int) -> bool:
    return target_system in (0, SYSTEM_ID) and target_component in (0, COMPONENT_ID)


def _param_name(raw: bytes | str) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0].strip()


def _clamp_u16(value: float) -> int:
    return 65535 if not math.isfinite(value) else max(0, min(65534, int(round(value))))


def _clamp_i16(value: float) -> int:
    return -1 if not math.isfinite(value) else max(-32767, min(32767, int(round(value))))


def _percent(fraction: float) -> int:
    return -1 if not math.isfinite(fraction) else max(0, min(100, int(round(fraction * 100))))


