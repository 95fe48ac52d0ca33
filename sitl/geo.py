"""The one place where local ENU metres meet WGS84 and NED (the MAVLink boundary).

Everything inside the stack is local ENU: x east, y north, z up, in metres from the local
origin (home), headings counter-clockwise from east. MAVLink speaks WGS84 latitude and
longitude (degrees, often as integers of 1e-7 degrees), altitude above mean sea level, and
NED vectors and compass headings (clockwise from north). Conversions use pymap3d's exact
ellipsoidal formulas on the WGS84 ellipsoid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymap3d

DEG_E7 = 1e7  # MAVLink integer degrees: value * 1e7


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def enu_yaw_to_ned(yaw_enu_rad: float) -> float:
    """ENU yaw (0 east, counter-clockwise) to NED yaw (0 north, clockwise), in [-pi, pi)."""
    return wrap_pi(math.pi / 2.0 - yaw_enu_rad)


def ned_yaw_to_enu(yaw_ned_rad: float) -> float:
    """NED yaw (0 north, clockwise) to ENU yaw (0 east, counter-clockwise), in [-pi, pi)."""
    return wrap_pi(math.pi / 2.0 - yaw_ned_rad)


def enu_to_ned(x_east: float, y_north: float, z_up: float = 0.0) -> tuple[float, float, float]:
    """A vector (position or velocity) from ENU to NED components."""
    return y_north, x_east, -z_up


def ned_to_enu(x_north: float, y_east: float, z_down: float = 0.0) -> tuple[float, float, float]:
    """A vector (position or velocity) from NED to ENU components."""
    return y_east, x_north, -z_down


def compass_cdeg(yaw_ned_rad: float) -> int:
    """A NED yaw as MAVLink centidegrees in [0, 36000)."""
    return int(round(math.degrees(yaw_ned_rad) * 100.0)) % 36000


@dataclass(frozen=True)
class LocalFrame:
    """A local ENU tangent plane anchored at a geodetic origin (lat, lon, alt AMSL)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        if not (-90.0 <= self.lat_deg <= 90.0 and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"origin out of range: lat {self.lat_deg} deg, lon {self.lon_deg} deg")
        if not all(math.isfinite(v) for v in (self.lat_deg, self.lon_deg, self.alt_m)):
            raise ValueError("origin must be finite")

    def to_geodetic(self, x_m: float, y_m: float, z_m: float = 0.0) -> tuple[float, float, float]:
        """Local ENU metres to (lat_deg, lon_deg, alt_m AMSL)."""
        lat, lon, alt = pymap3d.enu2geodetic(x_m, y_m, z_m, self.lat_deg, self.lon_deg, self.alt_m)
        return float(lat), float(lon), float(alt)

    def to_local(self, lat_deg: float, lon_deg: float, alt_m: float | None = None) -> tuple[float, float, float]:
        """(lat, lon[, alt AMSL]) to local ENU metres; a missing altitude means the origin's."""
        if not (math.isfinite(lat_deg) and math.isfinite(lon_deg)) or abs(lat_deg) > 90.0 or abs(lon_deg) > 180.0:
            raise ValueError(f"not a geodetic position: lat {lat_deg} deg, lon {lon_deg} deg")
        alt = self.alt_m if alt_m is None or not math.isfinite(alt_m) else alt_m
        e, n, u = pymap3d.geodetic2enu(lat_deg, lon_deg, alt, self.lat_deg, self.lon_deg, self.alt_m)
        return float(e), float(n), float(u)

    def to_e7(self, x_m: float, y_m: float) -> tuple[int, int, float]:
        """Local ENU metres to MAVLink (lat*1e7, lon*1e7, alt_m AMSL) at the water surface."""
        lat, lon, alt = self.to_geodetic(x_m, y_m, 0.0)
        return int(round(lat * DEG_E7)), int(round(lon * DEG_E7)), alt

    def from_e7(self, lat_e7: int, lon_e7: int) -> tuple[float, float]:
        """MAVLink (lat*1e7, lon*1e7) to local (x_m, y_m) on the water surface."""
        x, y, _ = self.to_local(lat_e7 / DEG_E7, lon_e7 / DEG_E7)
        return x, y
