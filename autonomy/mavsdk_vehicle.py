"""The Vehicle port over MAVSDK 4.x (PyPI ``mavsdk``: the native binding over libcmavsdk).

The same class drives the SITL and the real Pixhawk; only the URL changes
(``udpin://0.0.0.0:14540``, ``tcpout://host:5760``, ``serial:///dev/ttyACM0:921600``).
Telemetry arrives on MAVSDK's callback thread and is cached under a lock; positions are
converted between WGS84 and local ENU (origin: the site origin given, or home) here and
nowhere else in the autonomy. The mission clock is the autopilot's ``time_boot_ms`` (from
GLOBAL_POSITION_INT and SYSTEM_TIME), so it runs at the simulator's speed in SITL and at
real time on the boat.

Through a MAVLink outage the autopilot's clock goes on but is not heard: the mission clock then
runs on from the last time heard at the rate the autopilot's clock was measured to run against the
wall clock (its speed: 10 in a 10x SITL, 1 on the boat), and never goes back when the link returns
(it waits for the autopilot's clock to catch up). :attr:`silence_s` is how long, on that clock, the
autopilot has not been heard. Probe readings taken during an outage are thus stamped where they
belong, and the app pauses the search on ``silence_s`` (``autonomy.app.link.LinkWatch``).

A command MAVSDK reports as TIMEOUT (after its own retries; also NO_SYSTEM, CONNECTION_ERROR, BUSY) is
sent again while the link lives; a refusal (DENIED, UNSUPPORTED, INVALID_ARGUMENT ...) raises
:class:`VehicleError` saying "refused". A goto or hold that still times out (or is denied while the autopilot has had
no position for a second: GPS lost) is not an error: it is kept as pending and sent again by
:meth:`resend_pending` once the link, or the position, is back.
"""

from __future__ import annotations

import collections
import json
import math
import threading
import time
from dataclasses import dataclass

import pymap3d
from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk, log_subscribe
from mavsdk.plugins.action import Action
from mavsdk.plugins.geofence import Circle, FenceType, Geofence, GeofenceData, Point
from mavsdk.plugins.mavlink_direct import MavlinkDirect
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, Telemetry


@dataclass(frozen=True)
class GeoOrigin:
    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0


class VehicleError(RuntimeError):
    """The autopilot could not be reached or refused a command; the message says which."""


TRANSIENT = frozenset({"TIMEOUT", "NO_SYSTEM", "CONNECTION_ERROR", "BUSY"})  # the link's fault, not a refusal
COMMAND_TRIES = 3  # sends of one command while the link lives (each after MAVSDK's own retries)
RATE_WINDOW_WALL_S = 10.0  # the autopilot clock's rate is measured over this much recent wall time
DISCOVERY_SLICE_S = 0.25  # discovery waits in slices this long, so that Ctrl-C is honoured


class MavsdkVehicle:
    """A :class:`autonomy.ports.Vehicle` on a MAVLink autopilot, through MAVSDK."""

    def __init__(self, url: str, *, origin: GeoOrigin | None = None, speed_mps: float = 0.5,
                 acceptance_radius_m: float | None = None, quiet: bool = True) -> None:
        self.url = url
        self.origin = origin
        self.speed_mps = speed_mps
        self.acceptance_radius_m = acceptance_radius_m
        self._quiet = quiet
        self._lock = threading.Lock()
        self._lat = self._lon = math.nan
        self._alt = 0.0
        self._heading_deg = math.nan
        self._boot_ms: int | None = None
        self._t0_ms: int | None = None
        self._armed = False
        self._mode = FlightMode.UNKNOWN
        self._goal: tuple[float, float] | None = None
        self._pending: tuple[str, object] | None = None  # a goto/hold that timed out: (name, call)
        self._heard: collections.deque[tuple[float, int]] = collections.deque()  # (wall s, boot ms)
        self._rate = 1.0  # autopilot seconds per wall second, measured
        self._position_wall_s: float | None = None  # when the last position came (wall)
        self._high_s = 0.0  # the mission clock never goes below what it has shown
        self._mavsdk: Mavsdk | None = None
        self.commands_sent: dict[str, int] = {}  # accepted commands by name, for the mission log
        self.commands_timed_out: dict[str, int] = {}  # sends that timed out, by name
        self._system = None

    # -- connection ----------------------------------------------------------------------------
    def connect(self, *, discovery_timeout_s: float = 10.0, health_timeout_s: float = 15.0,
                on_stage=lambda stage: None) -> MavsdkVehicle:
        """Discover the autopilot, then wait for its health checks, position and clock; ``on_stage``
        is told "discovery", then "health"."""
        on_stage("discovery")
        if self._quiet:
            log_subscribe(lambda level, message, file, line: True)
        self._mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        result = self._mavsdk.add_any_connection(self.url)
        if result != ConnectionResult.SUCCESS:
            raise VehicleError(f"cannot open MAVLink connection {self.url!r}: {result.name}")
        deadline = time.monotonic() + discovery_timeout_s  # a link-level wait, in slices for Ctrl-C
        while self._system is None and time.monotonic() < deadline:
            self._system = self._mavsdk.first_autopilot(min(DISCOVERY_SLICE_S, max(0.0, deadline - time.monotonic())))
        if self._system is None:
            raise VehicleError(f"no autopilot (component 1) heard on {self.url!r} within {discovery_timeout_s:g} s")
        on_stage("health")
        s = self._system
        self.telemetry, self.action, self.geofence, self.param = Telemetry(s), Action(s), Geofence(s), Param(s)
        self.direct = MavlinkDirect(s)
        self.telemetry.subscribe_position(self._on_position)
        self.telemetry.subscribe_heading(self._on_heading)
        self.telemetry.subscribe_armed(self._on_armed)
        self.telemetry.subscribe_flight_mode(self._on_mode)
        for name in ("GLOBAL_POSITION_INT", "ATTITUDE", "SYSTEM_TIME"):  # ATTITUDE: the clock without a GPS
            self.direct.subscribe_message(name, self._on_boot_time)
        self._wait(lambda: self.telemetry.health_all_ok() and self._boot_ms is not None and not math.isnan(self._lat),
                   health_timeout_s, "health checks, position and autopilot time")
        if self.origin is None:
            home = self.telemetry.home()
            self.origin = GeoOrigin(home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)
        if self.acceptance_radius_m is None:
            self.acceptance_radius_m = float(self.param.get_param_float("NAV_ACC_RAD"))
        with self._lock:
            self._t0_ms = self._boot_ms
        return self

    def _wait(self, predicate, timeout_s: float, what: str) -> None:
        tick = threading.Event()
        for _ in range(max(1, int(timeout_s / 0.05))):  # a wall-clock bound on a link-level wait
            if predicate():
                return
            tick.wait(0.05)
        if not predicate():
            raise VehicleError(f"{self.url}: timed out after {timeout_s:g} s waiting for {what}")

    def close(self) -> None:
        if self._system is not None:
            self._system.destroy()
            self._system = None
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None

    def __enter__(self) -> MavsdkVehicle:
        return self.connect()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- telemetry callbacks (MAVSDK's thread) -------------------------------------------------
    def _on_position(self, position, _user_data=None) -> None:
        now = time.monotonic()
        with self._lock:
            self._position_wall_s = now
            self._lat, self._lon = position.latitude_deg, position.longitude_deg
            self._alt = position.absolute_altitude_m

    def _on_heading(self, heading, _user_data=None) -> None:
        with self._lock:
            self._heading_deg = heading.heading_deg

    def _on_armed(self, armed, _user_data=None) -> None:
        with self._lock:
            self._armed = bool(armed)

    def _on_mode(self, mode, _user_data=None) -> None:
        with self._lock:
            self._mode = FlightMode(mode)

    def _on_boot_time(self, message, _user_data=None) -> None:
        try:
            boot_ms = int(json.loads(message.fields_json)["time_boot_ms"])
        except (ValueError, KeyError, TypeError):
            return
        now = time.monotonic()
        with self._lock:
            if self._boot_ms is None or boot_ms >= self._boot_ms:
                self._boot_ms = boot_ms
                heard = self._heard
                heard.append((now, boot_ms))
                while len(heard) > 2 and now - heard[1][0] > RATE_WINDOW_WALL_S:
                    heard.popleft()
                (w0, b0), (w1, b1) = heard[0], heard[-1]
                if w1 - w0 > 0.5 and b1 > b0:
                    self._rate = (b1 - b0) / 1000.0 / (w1 - w0)

    # -- frames (the one WGS84 <-> ENU boundary of the autonomy) ------------------------------
    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        o = self.origin
        e, n, _ = pymap3d.geodetic2enu(lat_deg, lon_deg, o.alt_m, o.lat_deg, o.lon_deg, o.alt_m)
        return float(e), float(n)

    def to_global(self, x_m: float, y_m: float) -> tuple[float, float]:
        o = self.origin
        lat, lon, _ = pymap3d.enu2geodetic(x_m, y_m, 0.0, o.lat_deg, o.lon_deg, o.alt_m)
        return float(lat), float(lon)

    # -- the Vehicle port ------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        """The mission clock: the autopilot's time since connect, run on at its measured rate between
        and through the messages that carry it (see the module docstring), never decreasing."""
        now = time.monotonic()
        with self._lock:
            if self._boot_ms is None or self._t0_ms is None:
                return 0.0
            heard_s = (self._boot_ms - self._t0_ms) / 1000.0
            estimate = heard_s + self._rate * (now - self._heard[-1][0]) if self._heard else heard_s
            self._high_s = max(self._high_s, estimate)
            return self._high_s

    @property
    def clock_zero_s(self) -> float | None:
        """The autopilot's own time (``time_boot_ms``, s) at mission time 0: mission time + this is the
        autopilot's log time (the SITL's sim time). None before connect."""
        with self._lock:
            return None if self._t0_ms is None else self._t0_ms / 1000.0

    @property
    def silence_s(self) -> float:
        """Mission seconds since the autopilot's clock was last heard (0 before connect)."""
        with self._lock:
            if not self._heard:
                return 0.0
            return self._rate * (time.monotonic() - self._heard[-1][0])

    @property
    def position_age_s(self) -> float:
        """Mission seconds since the last position (GPS lost: it grows while the clock runs)."""
        with self._lock:
            if self._position_wall_s is None:
                return 0.0
            return self._rate * (time.monotonic() - self._position_wall_s)

    @property
    def clock_rate(self) -> float:
        """The autopilot's clock against the wall clock, as measured (10 in a 10x SITL)."""
        with self._lock:
            return self._rate

    def position_m(self) -> tuple[float, float]:
        with self._lock:
            lat, lon = self._lat, self._lon
        return self.to_local(lat, lon)

    def heading_rad(self) -> float:
        with self._lock:
            heading_deg = self._heading_deg
        return math.remainder(math.pi / 2 - math.radians(heading_deg), 2 * math.pi)  # NED compass -> ENU yaw

    @property
    def armed(self) -> bool:
        with self._lock:
            return self._armed

    @property
    def flight_mode(self) -> FlightMode:
        with self._lock:
            return self._mode

    def goto(self, x_m: float, y_m: float) -> None:
        lat, lon = self.to_global(x_m, y_m)
        x0, y0 = self.position_m()
        yaw_ned_deg = math.degrees(math.atan2(x_m - x0, y_m - y0)) % 360.0
        self._goal = (x_m, y_m)
        self._command("goto_location", lambda: self.action.goto_location(lat, lon, self.origin.alt_m, yaw_ned_deg),
                      tolerate_timeout=True)

    def goal_reached(self) -> bool:
        if self._goal is None:
            return True
        return math.dist(self.position_m(), self._goal) <= self.acceptance_radius_m

    def hold(self) -> None:
        self._goal = None
        self._command("hold", self.action.hold, tolerate_timeout=True)

    @property
    def pending(self) -> str | None:
        """The goto or hold that timed out and waits to be sent again, if any."""
        return None if self._pending is None else self._pending[0]

    def resend_pending(self) -> None:
        """Send again the last goto or hold that timed out (once the link is back)."""
        if self._pending is not None:
            name, call = self._pending
            self._command(name, call, tolerate_timeout=True)

    # -- mission set-up ------------------------------------------------------------------------
    def arm(self) -> None:
        self._command("arm", self.action.arm)
        self._command("set_current_speed", lambda: self.action.set_current_speed(self.speed_mps))

    def disarm(self) -> None:
        self._command("disarm", self.action.disarm)

    def upload_exclusion(self, x_m: float, y_m: float, radius_m: float) -> None:
        """Upload the circle as the autopilot's exclusion fence."""
        lat, lon = self.to_global(x_m, y_m)
        data = GeofenceData(circles=[Circle(Point(lat, lon), float(radius_m), FenceType.EXCLUSION)])
        self._command("upload_geofence", lambda: self.geofence.upload_geofence(data))

    def _command(self, name: str, call, *, tolerate_timeout: bool = False) -> None:
        """Send a command: again after a timeout while the link lives (up to COMMAND_TRIES sends);
        a refusal raises. A goto or hold (``tolerate_timeout``) that still times out becomes the
        pending command; any other raises VehicleError saying it timed out."""
        tries = 0
        while True:
            tries += 1
            try:
                call()
            except Exception as exc:  # ActionError, GeofenceError ...: MavsdkError subclasses with .result
                result = getattr(getattr(exc, "result", None), "name", None)
                if result not in TRANSIENT and not (tolerate_timeout and self.position_age_s > 1.0):
                    what = f"refused: {result}" if result is not None else f"failed: {exc}"
                    raise VehicleError(f"{self.url}: {name} {what}") from None
                self.commands_timed_out[name] = self.commands_timed_out.get(name, 0) + 1
                if tries < COMMAND_TRIES and self.silence_s < self._rate * 1.0:  # heard within a wall second
                    continue
                if tolerate_timeout:
                    self._pending = (name, call)
                    return
                raise VehicleError(f"{self.url}: {name} timed out ({result}, {tries} sends; "
                                   f"autopilot last heard {self.silence_s:.1f} s ago)") from None
            self.commands_sent[name] = self.commands_sent.get(name, 0) + 1
            if name in ("goto_location", "hold"):  # the newest goal or hold supersedes a pending one
                self._pending = None
            return
