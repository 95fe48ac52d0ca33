"""Local ENU <-> WGS84/NED at the MAVLink boundary."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sitl.geo import (
    LocalFrame,
    compass_cdeg,
    enu_to_ned,
    enu_yaw_to_ned,
    ned_to_enu,
    ned_yaw_to_enu,
    wrap_pi,
)

MONDEGO = LocalFrame(40.2010, -8.4235, 20.0)
metres = st.floats(-2000.0, 2000.0, allow_nan=False)


@given(metres, metres)
def test_round_trip_through_geodetic(x, y):
    lat, lon, alt = MONDEGO.to_geodetic(x, y)
    x2, y2, z2 = MONDEGO.to_local(lat, lon, alt)
    assert x2 == pytest.approx(x, abs=1e-6) and y2 == pytest.approx(y, abs=1e-6) and z2 == pytest.approx(0, abs=1e-6)


@given(metres, metres)
def test_round_trip_through_mavlink_integers_within_quantisation(x, y):
    lat_e7, lon_e7, _ = MONDEGO.to_e7(x, y)
    x2, y2 = MONDEGO.from_e7(lat_e7, lon_e7)
    # 1e-7 degree is 1.1 cm of latitude; half of it is the rounding error
    assert abs(x2 - x) < 0.01 and abs(y2 - y) < 0.01


def test_axes_and_scale_against_the_meridian_arc():
    # WGS84 meridian radius of curvature at 40.2 deg: M = a(1-e^2)/(1-e^2 sin^2)^1.5
    a, e2 = 6378137.0, 6.69437999014e-3
    phi = math.radians(MONDEGO.lat_deg)
    m = a * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5
    n = a / math.sqrt(1 - e2 * math.sin(phi) ** 2)
    lat, lon, _ = MONDEGO.to_geodetic(0.0, 100.0)  # 100 m north
    assert lon == pytest.approx(MONDEGO.lon_deg, abs=1e-12)
    assert math.radians(lat - MONDEGO.lat_deg) * m == pytest.approx(100.0, rel=1e-5)
    lat, lon, _ = MONDEGO.to_geodetic(100.0, 0.0)  # 100 m east
    assert math.radians(lon - MONDEGO.lon_deg) * n * math.cos(phi) == pytest.approx(100.0, rel=1e-5)
    assert lat == pytest.approx(MONDEGO.lat_deg, abs=1e-8)


def test_missing_altitude_means_the_surface():
    lat, lon, _ = MONDEGO.to_geodetic(30.0, -20.0)
    x, y, z = MONDEGO.to_local(lat, lon, float("nan"))
    assert (x, y) == pytest.approx((30.0, -20.0), abs=1e-6) and abs(z) < 1e-3


@pytest.mark.parametrize(("enu", "ned"), [(0.0, math.pi / 2), (math.pi / 2, 0.0), (math.pi, -math.pi / 2),
                                          (-math.pi / 2, -math.pi)])
def test_yaw_conventions(enu, ned):
    assert enu_yaw_to_ned(enu) == pytest.approx(ned)
    assert wrap_pi(ned_yaw_to_enu(ned) - enu) == pytest.approx(0.0, abs=1e-12)


@given(st.floats(-10.0, 10.0))
def test_yaw_round_trip(yaw):
    assert wrap_pi(ned_yaw_to_enu(enu_yaw_to_ned(yaw)) - yaw) == pytest.approx(0.0, abs=1e-9)


def test_vectors_and_compass():
    assert enu_to_ned(1.0, 2.0, 3.0) == (2.0, 1.0, -3.0)
    assert ned_to_enu(*enu_to_ned(1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)
    assert compass_cdeg(enu_yaw_to_ned(0.0)) == 9000  # facing east
    assert compass_cdeg(enu_yaw_to_ned(math.pi / 2)) == 0  # facing north
    assert compass_cdeg(-1e-9) == 0 and compass_cdeg(math.radians(-90)) == 27000


def test_bad_origin_and_bad_positions_are_refused():
    with pytest.raises(ValueError, match="origin out of range"):
        LocalFrame(91.0, 0.0)
    with pytest.raises(ValueError, match="not a geodetic position"):
        MONDEGO.to_local(float("nan"), 0.0)
