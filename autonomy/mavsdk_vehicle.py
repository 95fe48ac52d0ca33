"""The Vehicle port over MAVSDK 4.x (PyPI ``mavsdk``: the native binding over libcmavsdk).

The same class drives the SITL and the real Pixhawk; only the URL changes
(``udpin://0.0.0.0:14540``, ``tcpout://host:5760``, ``serial:///dev/ttyACM0:921600``).
Telemetry arrives on MAVSDK's callback thread and is cached under a lock; positions are
converted between WGS84 and local ENU (origin: the site origin given, or home) here and
nowhere else in the autonomy. The mission clock is the autopilot's ``time_boot_ms`` (from
GLOBAL_POSITION_INT and SYSTEM_TIME), so it runs at the simulator's speed in SITL and at
real time on the boat.
"""

from __future__ import annotations

import json
import math
import threading
from dataclasses import dataclass

import pymap3d
from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk, log_subscribe
from mavsdk.plugins.action import Action, ActionError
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
        self._mavsdk: Mavsdk | None = None
        self.commands_sent: dict[str, int] = {}  # accepted commands by name, for the mission log
        self._system = None

    # -- connection ----------------------------------------------------------------------------
    def connect(self, *, discovery_timeout_s: float = 10.0, health_timeout_s: float = 15.0) -> MavsdkVehicle:
        if self._quiet:
            log_subscribe(lambda level, message, file, line: True)
        self._mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        result = self._mavsdk.add_any_connection(self.url)
        if result != ConnectionResult.SUCCESS:
            raise VehicleError(f"cannot open MAVLink connection {self.url!r}: {result.name}")
        self._system = self._mavsdk.first_autopilot(discovery_timeout_s)
        if self._system is None:
            raise VehicleError(f"no autopilot (component 1) heard on {self.url!r} within {discovery_timeout_s:g} s")
        s = self._system
        self.telemetry, self.action, self.geofence, self.param = Telemetry(s), Action(s), Geofence(s), Param(s)
        self.direct = MavlinkDirect(s)
        self.telemetry.subscribe_position(self._on_position)
        self.telemetry.subscribe_heading(self._on_heading)
        self.telemetry.subscribe_armed(self._on_armed)
        self.telemetry.subscribe_flight_mode(self._on_mode)
        for name in ("GLOBAL_POSITION_INT", "SYSTEM_TIME"):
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
        with self._lock:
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
        with self._lock:
            if self._boot_ms is None or boot_ms >= self._boot_ms:
                self._boot_ms = boot_ms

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
        with self._lock:
            if self._boot_ms is None or self._t0_ms is None:
                return 0.0
            return (self._boot_ms - self._t0_ms) / 1000.0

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
        self._command("goto_location", lambda: self.action.goto_location(lat, lon, self.origin.alt_m, yaw_ned_deg))
        self._goal = (x_m, y_m)

    def goal_reached(self) -> bool:
        if self._goal is None:
            return True
        return math.dist(self.position_m(), self._goal) <= self.acceptance_radius_m

    def hold(self) -> None:
        self._command("hold", self.action.hold)
        self._goal = None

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

    def _command(self, name: str, call) -> None:
        try:
            call()
            self.commands_sent[name] = self.commands_sent.get(name, 0) + 1
        except ActionError as exc:
            raise VehicleError(f"{self.url}: {name} refused: {exc}") from None
        except Exception as exc:  # the plugins raise their own MavsdkError subclasses
            raise VehicleError(f"{self.url}: {name} failed: {exc}") from None
