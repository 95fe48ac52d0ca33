"""The fake PX4 is as strict as PX4: arguments and parameter values out of range are refused
with the value unchanged and a reason, no input makes a traceback, the fence bits, STATUSTEXT
chunks, the mode rules, and MAVLink FTP refused at once."""

from __future__ import annotations

import logging
import math

import pytest
from pymavlink.dialects.v20 import common as ml

from sitl.autopilot import FenceCircle, Mode
from sitl.mavlink.frontend import STATUSTEXT_LEN, statustext_chunks
from sitl.mavlink.parameters import decode_param, encode_param
from tests.support.mavlink_bench import MISSION, e7, upload, waypoint

GEOFENCE = ml.MAV_SYS_STATUS_GEOFENCE


def param_set(bench, name, value, ptype=ml.MAV_PARAM_TYPE_REAL32):
    """PARAM_SET (integers bytewise, as PX4); the value in force after it, and the STATUSTEXTs."""
    raw = value if ptype == ml.MAV_PARAM_TYPE_REAL32 else encode_param(value, ptype)
    out = bench.send(ml.MAVLink_param_set_message(1, 1, name.encode(), raw, ptype))
    values = [m for m in out if m.get_type() == "PARAM_VALUE" and m.param_id == name]
    assert len(values) == 1, out
    return decode_param(values[0].param_value, values[0].param_type), bench.texts(out)


@pytest.mark.parametrize("value", [1e30, 0.01, -1.0, math.nan])
def test_nav_acc_rad_out_of_px4_range_is_refused_unchanged(bench, value):
    now, texts = param_set(bench, "NAV_ACC_RAD", value)
    assert now == pytest.approx(1.0) and bench.ap.get_param("NAV_ACC_RAD") == 1.0
    assert texts and texts[0].startswith("NAV_ACC_RAD:")


def test_link_parameters_have_ranges_too(bench):
    int32 = ml.MAV_PARAM_TYPE_INT32
    now, texts = param_set(bench, "NAV_DLL_ACT", 7, int32)
    assert now == 1 and "out of range" in texts[0]
    assert param_set(bench, "SYS_FAILURE_EN", 1, int32)[0] == 1
    now, texts = param_set(bench, "SYS_FAILURE_EN", 2, int32)
    assert now == 1 and "out of range" in texts[0]


@pytest.mark.parametrize("speed", [1e-30, math.nan, math.inf, 0.0, -3.0, 9.0])
def test_change_speed_refuses_what_px4_refuses(bench, speed):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    result, out = bench.command(ml.MAV_CMD_DO_CHANGE_SPEED, 1, speed, -1)
    assert result == ml.MAV_RESULT_DENIED and any("speed must be in" in t for t in bench.texts(out))


def test_change_speed_no_change_default_and_bad_speed_type(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert bench.command(ml.MAV_CMD_DO_CHANGE_SPEED, 1, -1, -1)[0] == ml.MAV_RESULT_ACCEPTED
    assert bench.command(ml.MAV_CMD_DO_CHANGE_SPEED, 1, -2, -1)[0] == ml.MAV_RESULT_ACCEPTED
    assert bench.command(ml.MAV_CMD_DO_CHANGE_SPEED, math.nan, 1.0, -1)[0] == ml.MAV_RESULT_ACCEPTED
    result, out = bench.command(ml.MAV_CMD_DO_CHANGE_SPEED, 2, 1.0, -1)
    assert result == ml.MAV_RESULT_DENIED and any("speed type" in t for t in bench.texts(out))


def test_reposition_outside_the_globe_or_too_slow_is_denied(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    result, out = bench.command(ml.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, int(91e7), 0, 0, as_int=True)
    assert result == ml.MAV_RESULT_DENIED and any("out of range" in t for t in bench.texts(out))
    result, _ = bench.command(ml.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, 40.0, 181.0, 0)
    assert result == ml.MAV_RESULT_DENIED
    lat, lon = e7(5.0, 0.0)
    assert bench.command(ml.MAV_CMD_DO_REPOSITION, 1e-30, 1, 0, 0, lat, lon, 0, as_int=True)[0] == \
        ml.MAV_RESULT_DENIED
    assert bench.ap.status().mode is Mode.HOLD


@pytest.mark.parametrize("params", [(math.nan, 4, 3), (129, math.nan, 3), (129, 1e30, 3), (129.5, 4, 3)])
def test_set_mode_with_garbage_arguments_is_denied_with_a_reason(bench, params):
    result, out = bench.command(ml.MAV_CMD_DO_SET_MODE, *params)
    assert result == ml.MAV_RESULT_DENIED and any("whole number" in t for t in bench.texts(out))


def test_message_interval_and_request_with_garbage_are_denied(bench):
    for params in ((math.nan, 1e5), (ml.MAVLINK_MSG_ID_ATTITUDE, math.nan), (1e30, 1e5)):
        assert bench.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, *params)[0] == ml.MAV_RESULT_DENIED, params
    assert bench.link.intervals_s[ml.MAVLINK_MSG_ID_ATTITUDE] == pytest.approx(0.05)
    assert bench.command(ml.MAV_CMD_REQUEST_MESSAGE, math.inf)[0] == ml.MAV_RESULT_DENIED


def test_global_setpoints_off_the_globe_are_counted_and_logged_in_one_line(bench, caplog):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    with caplog.at_level(logging.DEBUG, logger="sitl.mavlink"):
        for lat, lon in ((int(95e7), 0), (0, int(-200e7)), (2**31 - 1, 2**31 - 1)):
            bench.send(ml.MAVLink_set_position_target_global_int_message(0, 1, 1, 6, 0xDF8, lat, lon, 0, 0, 0, 0,
                                                                         0, 0, 0, 0, 0))
    assert bench.fe.offboard.rejected == 3 and bench.fe.errors == 0
    assert not any(r.exc_info for r in caplog.records)  # no traceback
    assert sum("setpoint ignored" in t for t in bench.texts()) == 1  # said once
    assert bench.command(ml.MAV_CMD_DO_SET_MODE, 129, 6, 0)[0] == ml.MAV_RESULT_DENIED  # no setpoint was taken


def test_a_handler_failure_is_counted_and_logged_in_one_line(bench, caplog, monkeypatch):
    def broken(*_args):
        raise RuntimeError("boom")

    monkeypatch.setitem(bench.fe._handlers, "PING", broken)
    with caplog.at_level(logging.DEBUG, logger="sitl.mavlink"):
        bench.send(ml.MAVLink_ping_message(1, 2, 0, 0))
    assert bench.fe.errors == 1
    assert [r.getMessage() for r in caplog.records] == ["error handling PING from api: RuntimeError: boom"]
    assert not caplog.records[0].exc_info


def test_mission_item_off_the_globe_is_refused_with_the_param_code(bench):
    bad = list(waypoint(0, 5, 0))
    bad[9] = int(95e7)
    assert upload(bench, [tuple(bad)]) == ml.MAV_MISSION_INVALID_PARAM5_X
    assert bench.fe.errors == 0 and bench.ap.mission_items == ()


def sys_status(bench):
    bench.run(0.6)
    return bench.last("SYS_STATUS")


def test_geofence_bits_present_enabled_and_healthy(bench):
    m = sys_status(bench)
    assert m.onboard_control_sensors_present & GEOFENCE and m.onboard_control_sensors_health & GEOFENCE
    assert not m.onboard_control_sensors_enabled & GEOFENCE  # no fence loaded
    bench.fe.preload_fence([FenceCircle(20.0, 0.0, 3.0)])
    m = sys_status(bench)
    assert m.onboard_control_sensors_enabled & GEOFENCE and m.onboard_control_sensors_health & GEOFENCE
    bench.fe.preload_fence([FenceCircle(0.0, 0.0, 3.0)])  # the hull is inside it: a breach
    m = sys_status(bench)
    assert m.onboard_control_sensors_enabled & GEOFENCE and not m.onboard_control_sensors_health & GEOFENCE


def test_statustext_chunks_end_at_word_boundaries():
    text = b"battery critical: 6% remaining, voltage 13.91 V, current 12.345 A, hold at 40.20123456,-8.42262"
    chunks = statustext_chunks(text)
    assert b"".join(chunks) == text and all(len(c) <= STATUSTEXT_LEN for c in chunks)
    assert all(c.endswith(b" ") for c in chunks[:-1])  # never inside a number
    assert statustext_chunks(b"x" * 120) == [b"x" * 50, b"x" * 50, b"x" * 20]


def test_long_statustext_goes_out_in_word_chunks(bench):
    text = "path to (12.3, 45.6) enters exclusion circle 0 at (120.5, 33.25) r 2.5 m: holding now please"
    bench.fe.statustext(text)
    parts = [m for m in bench.drain() if m.get_type() == "STATUSTEXT"]
    assert len({m.id for m in parts}) == 1 and [m.chunk_seq for m in parts] == list(range(len(parts)))
    assert "".join(m.text for m in parts) == text
    assert all(m.text.endswith(" ") for m in parts[:-1])


def test_mission_mode_while_disarmed_is_accepted_as_px4_does(bench):
    assert upload(bench, [waypoint(0, 6, 0)]) == ml.MAV_MISSION_ACCEPTED
    assert bench.command(ml.MAV_CMD_DO_SET_MODE, 1, 4, 4)[0] == ml.MAV_RESULT_ACCEPTED
    bench.run(0.5)
    hb = bench.last("HEARTBEAT")
    assert hb.custom_mode == MISSION and not hb.base_mode & ml.MAV_MODE_FLAG_SAFETY_ARMED
    assert bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == ml.MAV_RESULT_ACCEPTED
    bench.run(20.0)
    assert bench.ap.status().mission_finished


def test_ftp_request_gets_a_nak_at_once(bench):
    open_ro = bytes([7, 0, 0, 4, 18, 0, 0, 0, 0, 0, 0, 0]) + b"@PARAM/param.pck"
    out = bench.send(ml.MAVLink_file_transfer_protocol_message(0, 1, 1, list(open_ro.ljust(251, b"\0"))))
    naks = [m for m in out if m.get_type() == "FILE_TRANSFER_PROTOCOL"]
    assert len(naks) == 1 and (naks[0].target_system, naks[0].target_component) == (245, 190)
    p = bytes(naks[0].payload)
    seq, opcode, size, req_opcode, error = int.from_bytes(p[0:2], "little"), p[3], p[4], p[5], p[12]
    assert (seq, opcode, size, req_opcode, error) == (8, 129, 1, 4, 10)  # NAK FileNotFound for OpenFileRO
    out = bench.send(ml.MAVLink_file_transfer_protocol_message(0, 1, 1, list(bytes(p))))  # a NAK is not answered
    assert not [m for m in out if m.get_type() == "FILE_TRANSFER_PROTOCOL"]
