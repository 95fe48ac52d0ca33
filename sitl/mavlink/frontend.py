"""The MAVLink 2 front-end: the autopilot presented as a PX4 surface boat.

One ``Px4Frontend`` serves any number of links (the API link for MAVSDK, a ground-station
link for QGroundControl or MAVProxy). It is HEARTBEAT-visible as system 1, component 1,
autopilot PX4, type SURFACE_BOAT, and speaks the subset of PX4's protocol that MAVSDK 4.x
and ground stations use. This module holds the links, the receive path and dispatch, the
outgoing path (``send``, ``broadcast``, ``statustext``), the periodic work and the data-link
watchdog; the rest is one room per job:

- ``telemetry``: the streamed messages and their rates, per link (``STREAMS``);
- ``commands``: one COMMAND_ACK for every COMMAND_LONG/COMMAND_INT, the flight commands;
- ``parameters``: the parameter server, PX4-style;
- ``mission_transfer`` / ``mission_items``: the mission protocol for missions, fences, rally points;
- ``offboard``: position setpoints and their watchdog;
- ``failures``: failures in force (GPS, MAVLink signal, sensors) and ``MAV_CMD_INJECT_FAILURE``;
- ``ftp``: MAVLink FTP, answered with a NAK.

Time: the link runs on the wall clock (``wall()``: heartbeats, stream rates, command acks,
mission transfer retries, the offboard watchdog), because MAVSDK's timers do; the data-link
watchdog counts ``COM_DL_LOSS_T`` in sim time with a wall-clock floor (``_datalink_watchdog``);
the vehicle's own clock is the autopilot's sim time, shown in ``time_boot_ms``,
``SYSTEM_TIME`` (``boot_unix_s`` + sim time) and ``TIMESYNC``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as ml

from sitl.autopilot import Autopilot
from sitl.geo import LocalFrame
from sitl.mavlink.commands import Commands
from sitl.mavlink.failures import Failures
from sitl.mavlink.ftp import FtpRefusal
from sitl.mavlink.link import Link
from sitl.mavlink.mission_transfer import MissionTransfer
from sitl.mavlink.offboard import Offboard
from sitl.mavlink.parameters import ParameterServer
from sitl.mavlink.px4 import COMPONENT_ID, SEVERITIES, SYSTEM_ID, for_us
from sitl.mavlink.telemetry import DEFAULT_RATES_HZ, ONBOARD_RATES_HZ, Telemetry
from sitl.mavlink.tlog import TlogWriter
from sitl.transports import TcpLink, UdpLink
from sitl.vehicle_types import Event, FenceCircle, Status

log = logging.getLogger("sitl.mavlink")

MAX_READS = 64  # datagrams handled per readable socket per loop turn
STATUSTEXT_LEN = 50
DATALINK_WALL_FLOOR_S = 3.0
UNADDRESSED = frozenset({"HEARTBEAT", "PING", "TIMESYNC"})  # messages without a target


def statustext_chunks(data: bytes, size: int = STATUSTEXT_LEN) -> list[bytes]:
    """``data`` in pieces of at most ``size`` bytes, each ending after a space where there is one
    (a word longer than ``size`` is cut): joined again they are ``data``."""
    chunks = []
    while len(data) > size:
        cut = data.rfind(b" ", 0, size) + 1
        if cut <= 0:
            cut = size
        chunks.append(data[:cut])
        data = data[cut:]
    chunks.append(data)
    return chunks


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
        self.telemetry = Telemetry(self)
        self.commands = Commands(self)
        self.parameters = ParameterServer(self)
        self.missions = MissionTransfer(self)
        self.offboard = Offboard(self)
        self.ftp = FtpRefusal(self)
        self.failures = Failures(self)
        self.commands.table.update(self.telemetry.commands())
        self.commands.table.update(self.failures.commands())
        self._handlers: dict[str, Callable] = {
            "HEARTBEAT": self._on_heartbeat, "PING": self._on_ping, "TIMESYNC": self._on_timesync,
            **self.commands.handlers(), **self.offboard.handlers(), **self.parameters.handlers(),
            **self.missions.handlers(), **self.ftp.handlers(),
        }
        self._gcs_heartbeat_wall: float | None = None
        self._gcs_heartbeat_sim = 0.0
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
            except Exception as exc:  # counted, one line: no input may stop the loop or flood the log
                self.errors += 1
                log.warning("error handling %s from %s: %s: %s", msg.get_type(), link.name, type(exc).__name__, exc)

    def _dispatch(self, link: Link, msg) -> None:
        mtype = msg.get_type()
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        if source == (SYSTEM_ID, COMPONENT_ID):
            return  # our own frames echoed back (a loop in the network)
        handler = self._handlers.get(mtype)
        if handler is None:
            return
        target = (getattr(msg, "target_system", 0), getattr(msg, "target_component", 0))
        if mtype not in UNADDRESSED and not for_us(*target):
            return
        handler(link, msg, source)

    # ----------------------------------------------------------------- sending

    def send(self, link: Link, msg) -> None:
        if "mavlink_signal" in self.failures:
            return  # an injected MAVLink signal failure: the vehicle says nothing
        try:
            frame = bytes(msg.pack(link.tx))
        except Exception as exc:
            self.errors += 1
            log.warning("cannot pack %s: %s: %s", msg.get_type(), type(exc).__name__, exc)
            return
        link.transport.send(frame)
        if self.tlog is not None:
            self.tlog.write(frame, self.unix())

    def broadcast(self, msg) -> None:
        for link in self.links:
            self.send(link, msg)

    def statustext(self, text: str, severity: int = ml.MAV_SEVERITY_INFO) -> None:
        """A STATUSTEXT to every link; longer than 50 bytes: chunks with an id, cut at spaces."""
        data = text.encode("ascii", "replace")
        if len(data) <= STATUSTEXT_LEN:
            self.broadcast(ml.MAVLink_statustext_message(severity, data, 0, 0))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = statustext_chunks(data)
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")  # a full last chunk would leave the receiver waiting for more
        for seq, chunk in enumerate(chunks):
            self.broadcast(ml.MAVLink_statustext_message(severity, chunk, self._statustext_id, seq))

    def warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.statustext(text, ml.MAV_SEVERITY_WARNING)

    def preload_fence(self, circles: list[FenceCircle]) -> None:
        """A fence that is on the vehicle from the start (downloadable like an uploaded one)."""
        self.missions.preload_fence(circles)

    # ----------------------------------------------------------------- periodic work

    def service(self) -> None:
        """Streams that are due, watchdogs, transfer retries, mission progress."""
        now = self.wall()
        for link in self.links:
            link.transport.maintain(now)
            for data in link.transport.due_inbound(now):
                self._receive(link, data)
        status = self.ap.status()
        self.offboard.watchdog(now, status)
        self._datalink_watchdog(now, status)
        self.missions.retry(now)
        status = self.ap.status()
        self.missions.progress(status)
        self.telemetry.stream(now, status)

    def next_due_wall(self) -> float:
        due = [t for link in self.links for m, t in link.next_due.items() if link.intervals_s[m] > 0]
        return min(due, default=self.wall() + 1.0)

    def _datalink_watchdog(self, now: float, status: Status) -> None:
        """No ground-station heartbeat for ``COM_DL_LOSS_T``: hold (``NAV_DLL_ACT`` != 0) or warn.

        The timeout is the vehicle's (sim time), so an outage of sim time T trips it at the same
        point of a mission at any speed; but heartbeats come at 1 Hz of wall time, so silence
        shorter than ``DATALINK_WALL_FLOOR_S`` of wall time (three missed heartbeats, MAVSDK's own
        heartbeat timeout) is never a loss, however fast the SITL runs."""
        if self._gcs_heartbeat_wall is None:
            lost = False
        else:
            silent_sim_s = status.time_s - self._gcs_heartbeat_sim
            silent_wall_s = now - self._gcs_heartbeat_wall
            lost = silent_sim_s > self.parameters.get("COM_DL_LOSS_T") and silent_wall_s > DATALINK_WALL_FLOOR_S
        if lost and not self._link_lost:
            self._link_lost = True
            if status.armed and self.parameters.get("NAV_DLL_ACT") != 0:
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
            except Exception as exc:
                self.errors += 1
                log.warning("error forwarding event %s: %s: %s", ev.kind, type(exc).__name__, exc)

    def _on_event(self, ev: Event) -> None:
        self.missions.on_event(ev)
        if ev.kind in ("mode_changed", "armed", "disarmed"):  # show it at once, not at the next 1 Hz beat
            self.broadcast(self.telemetry.build(ml.MAVLINK_MSG_ID_HEARTBEAT))
        if ev.text and ev.kind != "mission_item_reached":
            self.statustext(ev.text, SEVERITIES.get(ev.severity, ml.MAV_SEVERITY_INFO))

    # ----------------------------------------------------------------- link-level messages

    def _on_heartbeat(self, link: Link, msg, source) -> None:
        self._gcs_heartbeat_wall = self.wall()  # any other system's heartbeat: the ground link is up
        self._gcs_heartbeat_sim = self.ap.status().time_s

    def _on_ping(self, link: Link, msg, source) -> None:
        if msg.target_system == 0 and msg.target_component == 0:
            self.send(link, ml.MAVLink_ping_message(msg.time_usec, msg.seq, source[0], source[1]))

    def _on_timesync(self, link: Link, msg, source) -> None:
        if msg.tc1 == 0:
            self.send(link, ml.MAVLink_timesync_message(int(self.ap.status().time_s * 1e9), msg.ts1))
