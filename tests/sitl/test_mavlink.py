"""The PX4 MAVLink front-end, in process: the real autopilot core behind it, a memory link in
front of it and pymavlink as the client, on a fake wall clock (no sockets, no sleeping)."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as ml

from sitl.autopilot import FenceCircle, Mode
from sitl.mavlink.parameters import decode_param, encode_param
from sitl.mavlink.px4 import CAPABILITIES, mode_from_px4, px4_custom_mode
from tests.support.mavlink_bench import (
    FRAME,
    HOLD,
    MISSION,
    OFFBOARD,
    Bench,
    MemoryTransport,
    download,
    e7,
    speed_item,
    upload,
    waypoint,
)

# --------------------------------------------------------------------------- identity and telemetry


def test_heartbeat_identity_and_hold_mode(bench):
    out = bench.run(1.0)
    hb = [m for m in out if m.get_type() == "HEARTBEAT"]
    assert hb and all(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in hb)
    m = hb[-1]
    assert (m.type, m.autopilot, m.custom_mode) == (ml.MAV_TYPE_SURFACE_BOAT, ml.MAV_AUTOPILOT_PX4, HOLD)
    assert m.base_mode & ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and not m.base_mode & ml.MAV_MODE_FLAG_SAFETY_ARMED
    assert m.system_status == ml.MAV_STATE_STANDBY


def test_default_stream_rates_on_the_wall_clock(bench):
    out = bench.run(10.0)
    count = {}
    for m in out:
        count[m.get_type()] = count.get(m.get_type(), 0) + 1
    assert 9 <= count["HEARTBEAT"] <= 11
    assert 95 <= count["GLOBAL_POSITION_INT"] <= 105
    assert 18 <= count["SYS_STATUS"] <= 22 and 190 <= count["ATTITUDE"] <= 210
    for name in ("GPS_RAW_INT", "LOCAL_POSITION_NED", "EXTENDED_SYS_STATE", "BATTERY_STATUS", "SYSTEM_TIME",
                 "MISSION_CURRENT", "VFR_HUD", "ATTITUDE_QUATERNION"):
        assert count.get(name, 0) >= 9, name
    assert "HOME_POSITION" not in count and "AUTOPILOT_VERSION" not in count


def test_the_api_link_streams_position_at_onboard_rates():
    bench = Bench()
    fast = bench.fe.add_link("api", MemoryTransport(), onboard=True)
    assert fast.intervals_s[ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT] == pytest.approx(0.02)
    assert bench.link.intervals_s[ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT] == pytest.approx(0.1)
    assert bench.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 0)[0] == 0
    assert bench.link.intervals_s[ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT] == pytest.approx(0.1)  # its own default


def test_telemetry_values_match_the_autopilot(bench):
    bench = Bench(start=(30.0, -12.0, math.pi / 2))  # facing north
    out = bench.run(1.0)
    st = bench.ap.status()
    gp = [m for m in out if m.get_type() == "GLOBAL_POSITION_INT"][-1]
    x, y, _ = FRAME.to_local(gp.lat / 1e7, gp.lon / 1e7)
    assert (x, y) == pytest.approx((st.x_m, st.y_m), abs=0.02)
    assert gp.hdg in (0, 35999, 1) and abs(gp.alt - 20000) <= 1 and abs(gp.relative_alt) <= 1
    lp = [m for m in out if m.get_type() == "LOCAL_POSITION_NED"][-1]
    assert (lp.x, lp.y, lp.z) == pytest.approx((st.y_m, st.x_m, 0.0), abs=1e-3)
    att = [m for m in out if m.get_type() == "ATTITUDE"][-1]
    assert att.yaw == pytest.approx(0.0, abs=1e-3)
    sys_status = [m for m in out if m.get_type() == "SYS_STATUS"][-1]
    needed = ml.MAV_SYS_STATUS_SENSOR_GPS | ml.MAV_SYS_STATUS_PREARM_CHECK
    assert sys_status.onboard_control_sensors_present & needed == needed
    assert sys_status.onboard_control_sensors_health & needed == needed
    assert sys_status.voltage_battery == pytest.approx(st.battery_voltage_v * 1000, abs=1)
    gps = [m for m in out if m.get_type() == "GPS_RAW_INT"][-1]
    assert gps.fix_type == 3 and gps.satellites_visible > 6
    t = [m for m in out if m.get_type() == "SYSTEM_TIME"][-1]
    assert t.time_boot_ms <= int(st.time_s * 1000) and t.time_unix_usec == pytest.approx(
        (1.8e9 + t.time_boot_ms / 1000) * 1e6, abs=1000)
    ext = [m for m in out if m.get_type() == "EXTENDED_SYS_STATE"][-1]
    assert ext.landed_state == ml.MAV_LANDED_STATE_ON_GROUND
    bat = [m for m in out if m.get_type() == "BATTERY_STATUS"][-1]
    assert bat.voltages[0] == pytest.approx(st.battery_voltage_v * 1000, abs=1)
    assert bat.battery_remaining == round(st.battery_remaining * 100)


def test_requested_messages_home_and_version(bench):
    result, out = bench.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert result == ml.MAV_RESULT_ACCEPTED
    version = [m for m in out if m.get_type() == "AUTOPILOT_VERSION"]
    assert len(version) == 1 and version[0].capabilities & ml.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert version[0].capabilities == CAPABILITIES
    assert [m.get_type() for m in out].index("COMMAND_ACK") < [m.get_type() for m in out].index("AUTOPILOT_VERSION")
    result, out = bench.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_HOME_POSITION)
    home = [m for m in out if m.get_type() == "HOME_POSITION"][0]
    assert (home.latitude, home.longitude, home.altitude) == (402010000, -84235000, 20000)
    result, out = bench.command(ml.MAV_CMD_GET_HOME_POSITION)
    assert result == ml.MAV_RESULT_ACCEPTED and any(m.get_type() == "HOME_POSITION" for m in out)
    result, _ = bench.command(ml.MAV_CMD_REQUEST_MESSAGE, 9999)
    assert result == ml.MAV_RESULT_UNSUPPORTED


def test_set_message_interval(bench):
    assert bench.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 200000)[0] == 0
    assert bench.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, ml.MAVLINK_MSG_ID_ATTITUDE, -1)[0] == 0
    assert bench.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, ml.MAVLINK_MSG_ID_HOME_POSITION, 500000)[0] == 0
    result, out = bench.command(ml.MAV_CMD_GET_MESSAGE_INTERVAL, ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)
    assert [m.interval_us for m in out if m.get_type() == "MESSAGE_INTERVAL"] == [200000]
    out = bench.run(10.0)
    count = {}
    for m in out:
        count[m.get_type()] = count.get(m.get_type(), 0) + 1
    assert 48 <= count["GLOBAL_POSITION_INT"] <= 52 and "ATTITUDE" not in count
    assert 19 <= count["HOME_POSITION"] <= 21
    assert bench.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, 12345, 1000)[0] == ml.MAV_RESULT_UNSUPPORTED


def test_ping_and_timesync(bench):
    bench.run(0.5)
    out = bench.send(ml.MAVLink_ping_message(123456, 7, 0, 0))
    ping = [m for m in out if m.get_type() == "PING"]
    assert len(ping) == 1 and (ping[0].seq, ping[0].target_system, ping[0].target_component) == (7, 245, 190)
    out = bench.send(ml.MAVLink_timesync_message(0, 987654321))
    ts = [m for m in out if m.get_type() == "TIMESYNC"][0]
    assert ts.ts1 == 987654321 and ts.tc1 == pytest.approx(bench.ap.status().time_s * 1e9, rel=1e-6)


# --------------------------------------------------------------------------- commands


def test_every_command_is_acked_unknown_ones_unsupported(bench):
    for cmd in (ml.MAV_CMD_NAV_TAKEOFF, ml.MAV_CMD_NAV_LAND, ml.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 31999):
        assert bench.command(cmd)[0] == ml.MAV_RESULT_UNSUPPORTED
        assert bench.command(cmd, as_int=True)[0] == ml.MAV_RESULT_UNSUPPORTED


def test_commands_for_other_components_are_ignored(bench):
    out = bench.send(ml.MAVLink_command_long_message(1, 100, ml.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    assert not [m for m in out if m.get_type() == "COMMAND_ACK"] and not bench.ap.status().armed
    out = bench.send(ml.MAVLink_command_long_message(7, 1, ml.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    assert not [m for m in out if m.get_type() == "COMMAND_ACK"]


def test_arm_disarm_and_heartbeat(bench):
    result, out = bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1, math.nan, math.nan)
    assert result == ml.MAV_RESULT_ACCEPTED and bench.ap.status().armed
    hb = [m for m in out if m.get_type() == "HEARTBEAT"]
    assert hb and hb[-1].base_mode & ml.MAV_MODE_FLAG_SAFETY_ARMED and hb[-1].system_status == ml.MAV_STATE_ACTIVE
    bench.run(1.5)
    assert bench.last("EXTENDED_SYS_STATE").landed_state == ml.MAV_LANDED_STATE_IN_AIR
    assert bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 0)[0] == ml.MAV_RESULT_ACCEPTED
    assert not bench.ap.status().armed


def test_arm_denied_inside_an_exclusion_circle_with_a_reason_and_prearm_bit(bench):
    bench.ap.upload_fence([FenceCircle(0.0, 0.0, 5.0)])
    bench.run(1.0)
    health = bench.last("SYS_STATUS").onboard_control_sensors_health
    assert not health & ml.MAV_SYS_STATUS_PREARM_CHECK
    result, out = bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == ml.MAV_RESULT_DENIED and not bench.ap.status().armed
    assert any("exclusion circle" in t for t in bench.texts(out))
    assert bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196)[0] == ml.MAV_RESULT_ACCEPTED  # forced


def test_modes_and_reposition_in_both_command_styles(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    lat, lon = e7(20.0, 5.0)
    # MAVSDK goto_location: COMMAND_INT DO_REPOSITION, frame 0, p1 NaN, p2 1 (change mode), lat/lon * 1e7
    result, _ = bench.command(ml.MAV_CMD_DO_REPOSITION, math.nan, 1, 0, math.nan, lat, lon, 20.0, as_int=True)
    st = bench.ap.status()
    assert result == ml.MAV_RESULT_ACCEPTED and st.mode is Mode.REPOSITION
    assert st.goal == pytest.approx((20.0, 5.0), abs=0.02)
    bench.run(1.0)
    assert bench.last("HEARTBEAT").custom_mode == HOLD  # PX4 flies a reposition in AUTO.LOITER
    lat, lon = e7(-10.0, 3.0)
    result, _ = bench.command(ml.MAV_CMD_DO_REPOSITION, 1.0, 1, 0, math.nan, lat, lon, 20.0, as_int=True, frame=5)
    assert result == 0 and bench.ap.status().goal == pytest.approx((-10.0, 3.0), abs=0.02)
    # COMMAND_LONG carries degrees in float32: ~0.4 m of resolution at this latitude
    result, _ = bench.command(ml.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, lat / 1e7 + 1e-4, lon / 1e7, 20.0)
    assert result == 0 and bench.ap.status().goal == pytest.approx((-10.0, 3.0 + 11.1), abs=0.5)
    assert bench.command(ml.MAV_CMD_DO_SET_MODE, 129, 4, 3)[0] == ml.MAV_RESULT_ACCEPTED
    assert bench.ap.status().mode is Mode.HOLD
    result, out = bench.command(ml.MAV_CMD_DO_SET_MODE, 129, 1, 0)  # MANUAL
    assert result == ml.MAV_RESULT_DENIED and bench.texts(out)
    result, _ = bench.command(ml.MAV_CMD_DO_SET_MODE, 129, 4, 4)  # Mission without a mission
    assert result == ml.MAV_RESULT_DENIED


def test_reposition_denied_when_disarmed(bench):
    lat, lon = e7(20.0, 5.0)
    result, out = bench.command(ml.MAV_CMD_DO_REPOSITION, math.nan, 1, 0, math.nan, lat, lon, 20.0, as_int=True)
    assert result == ml.MAV_RESULT_DENIED and any("disarmed" in t for t in bench.texts(out))


def test_change_speed(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert bench.command(ml.MAV_CMD_DO_CHANGE_SPEED, 1, 1.2, -1)[0] == ml.MAV_RESULT_ACCEPTED
    assert bench.command(ml.MAV_CMD_DO_CHANGE_SPEED, 1, 9.0, -1)[0] == ml.MAV_RESULT_DENIED  # > GND_SPEED_MAX


# --------------------------------------------------------------------------- missions and fences


@pytest.mark.parametrize("frame", [0, 3, 5, 6])
def test_mission_upload_download_in_every_global_frame_style(bench, frame):
    items = [waypoint(0, 10, 0, frame, hold=0.5), speed_item(1, 1.0), waypoint(2, 10, 10, frame, radius=2.0)]
    assert upload(bench, items) == ml.MAV_MISSION_ACCEPTED
    wps = bench.ap.mission_items
    assert len(wps) == 2
    assert (wps[0].x_m, wps[0].y_m, wps[0].hold_s, wps[0].speed_mps) == pytest.approx((10, 0, 0.5, None), abs=0.02)
    assert (wps[1].x_m, wps[1].y_m, wps[1].acceptance_radius_m, wps[1].speed_mps) == pytest.approx(
        (10, 10, 2.0, 1.0), abs=0.02)
    back = download(bench)
    assert [(m.seq, m.frame, m.command, m.x, m.y) for m in back] == [(i[0], i[1], i[2], i[9], i[10]) for i in items]
    assert [m.current for m in back] == [1, 0, 0]


def test_mission_float_items_both_ways(bench):
    items = [waypoint(0, 15, -5, 3), waypoint(1, 20, 5, 3)]
    assert upload(bench, items, use_float=True) == ml.MAV_MISSION_ACCEPTED
    assert bench.ap.mission_items[1].x_m == pytest.approx(20.0, abs=0.5)  # float32 degrees
    back = download(bench, use_float=True)
    assert [m.get_type() for m in back] == ["MISSION_ITEM", "MISSION_ITEM"]
    assert back[1].x == pytest.approx(items[1][9] / 1e7, abs=1e-5)


def test_mission_with_unsupported_items_is_refused(bench):
    takeoff = (0, 3, ml.MAV_CMD_NAV_TAKEOFF, 1, 1, 0, 0, 0, 0, *e7(1, 1), 10.0)
    assert upload(bench, [takeoff]) == ml.MAV_MISSION_UNSUPPORTED
    assert bench.ap.mission_items == ()
    assert any("not supported" in t for t in bench.texts())


def test_mission_runs_with_progress_and_finish(bench):
    items = [waypoint(0, 6, 0), speed_item(1, 1.0), waypoint(2, 6, 6), speed_item(3, 0.5)]
    assert upload(bench, items) == ml.MAV_MISSION_ACCEPTED
    bench.run(1.0)
    current = bench.last("MISSION_CURRENT")
    assert (current.seq, current.total, current.mission_state) == (0, 4, ml.MISSION_STATE_NOT_STARTED)
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert bench.command(ml.MAV_CMD_DO_SET_MODE, 129, 4, 4)[0] == ml.MAV_RESULT_ACCEPTED
    bench.run(1.0)
    assert bench.last("HEARTBEAT").custom_mode == MISSION
    assert bench.last("MISSION_CURRENT").mission_state == ml.MISSION_STATE_ACTIVE
    bench.run(60.0)
    reached = [m.seq for m in bench.messages if m.get_type() == "MISSION_ITEM_REACHED"]
    assert reached == [0, 2, 3]  # the last item closes the mission (MAVSDK's "finished")
    current = bench.last("MISSION_CURRENT")
    assert (current.seq, current.mission_state) == (3, ml.MISSION_STATE_COMPLETE)
    assert bench.ap.status().mission_finished


def test_mission_start_command_and_set_current(bench):
    items = [waypoint(0, 6, 0), speed_item(1, 1.0), waypoint(2, 6, 6)]
    upload(bench, items)
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert bench.command(ml.MAV_CMD_MISSION_START, 2, 2)[0] == ml.MAV_RESULT_ACCEPTED  # ArduPilot style
    assert bench.ap.status().mode is Mode.MISSION and bench.ap.status().mission_current == 1
    bench.run(0.5)
    assert bench.last("MISSION_CURRENT").seq == 2
    bench.send(ml.MAVLink_mission_set_current_message(1, 1, 0))
    assert bench.ap.status().mission_current == 0 and bench.last("MISSION_CURRENT").seq == 0
    assert bench.command(ml.MAV_CMD_DO_SET_MISSION_CURRENT, 7)[0] == ml.MAV_RESULT_DENIED


def test_clear_all(bench):
    upload(bench, [waypoint(0, 6, 0)])
    upload(bench, [fence_item(0, 30, 30, 3.0)], mission_type=1)
    out = bench.send(ml.MAVLink_mission_clear_all_message(1, 1, 255))
    assert [m.type for m in out if m.get_type() == "MISSION_ACK"] == [ml.MAV_MISSION_ACCEPTED]
    assert bench.ap.mission_items == () and bench.ap.fence == ()
    assert download(bench) == [] and download(bench, 1) == []


def fence_item(seq, x, y, radius, command=ml.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION):
    return (seq, 0, command, 0, 1, radius, 0.0, 0.0, 0.0, *e7(x, y), 0.0)


def test_fence_upload_download_and_unsupported_kinds(bench):
    assert upload(bench, [fence_item(0, 30, 0, 4.0), fence_item(1, -20, 10, 2.5)], 1) == ml.MAV_MISSION_ACCEPTED
    fence = bench.ap.fence
    assert [(c.x_m, c.y_m, c.radius_m) for c in fence] == [pytest.approx((30, 0, 4.0), abs=0.02),
                                                          pytest.approx((-20, 10, 2.5), abs=0.02)]
    back = download(bench, 1)
    assert [(m.command, m.param1) for m in back] == [(5004, 4.0), (5004, 2.5)]
    assert upload(bench, [fence_item(0, 30, 0, 4.0, ml.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)], 1) == \
        ml.MAV_MISSION_UNSUPPORTED
    assert len(bench.ap.fence) == 2  # the refused upload left the fence alone


def test_rally_points_are_stored(bench):
    rally = [(0, 0, ml.MAV_CMD_NAV_RALLY_POINT, 0, 1, 0, 0, 0, 0, *e7(5, 5), 0.0)]
    assert upload(bench, rally, 2) == ml.MAV_MISSION_ACCEPTED
    assert [m.command for m in download(bench, 2)] == [ml.MAV_CMD_NAV_RALLY_POINT]


def test_lost_items_are_requested_again_and_a_dead_upload_is_cancelled(bench):
    out = bench.send(ml.MAVLink_mission_count_message(1, 1, 2, 0))
    assert [m.seq for m in out if m.get_type() == "MISSION_REQUEST_INT"] == [0]
    out = bench.run(0.6)
    assert [m.seq for m in out if m.get_type() == "MISSION_REQUEST_INT"] == [0]  # retried after 0.5 s
    out = bench.run(3.0)
    acks = [m for m in out if m.get_type() == "MISSION_ACK"]
    assert [a.type for a in acks] == [ml.MAV_MISSION_OPERATION_CANCELLED]


def test_preloaded_fence_is_downloadable(bench):
    bench.fe.preload_fence([FenceCircle(75.0, 0.0, 2.0)])
    back = download(bench, 1)
    assert len(back) == 1 and back[0].command == 5004 and back[0].param1 == 2.0
    assert bench.ap.fence[0].x_m == pytest.approx(75.0, abs=0.02)


def test_fence_breach_predicted_is_reported(bench):
    upload(bench, [fence_item(0, 10, 0, 2.0)], 1)
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    lat, lon = e7(20.0, 0.0)
    bench.command(ml.MAV_CMD_DO_REPOSITION, math.nan, 1, 0, math.nan, lat, lon, 20.0, as_int=True)
    bench.run(40.0)
    assert any("enters exclusion circle" in t for t in bench.texts())
    st = bench.ap.status()
    assert st.fence_hold and math.hypot(st.x_m - 10, st.y_m) > 2.0


# --------------------------------------------------------------------------- offboard and failsafes


def setpoint_ned(north, east):
    return ml.MAVLink_set_position_target_local_ned_message(0, 1, 1, ml.MAV_FRAME_LOCAL_NED, 0x9F8, north, east,
                                                            0.0, 0, 0, 0, 0, 0, 0, 0, 0)


def test_offboard_needs_fresh_setpoints_and_falls_back_when_they_stop(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    result, out = bench.command(ml.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    assert result == ml.MAV_RESULT_DENIED and any("setpoint" in t for t in bench.texts(out))
    bench.send(setpoint_ned(5.0, 8.0))
    assert bench.command(ml.MAV_CMD_DO_SET_MODE, 129, 6, 0)[0] == ml.MAV_RESULT_ACCEPTED
    st = bench.ap.status()
    assert st.mode is Mode.OFFBOARD and st.goal == pytest.approx((8.0, 5.0))
    for _ in range(10):  # 20 Hz setpoints keep it alive
        bench.send(setpoint_ned(5.0, 8.0))
        bench.run(0.05)
    assert bench.ap.status().mode is Mode.OFFBOARD
    assert bench.last("HEARTBEAT").custom_mode == OFFBOARD
    bench.run(1.5)  # COM_OF_LOSS_T = 1 s of wall time without setpoints
    assert bench.ap.status().mode is Mode.HOLD
    assert any("offboard setpoints lost" in t for t in bench.texts())


def test_offboard_global_setpoints(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    lat, lon = e7(-4.0, 7.0)
    bench.send(ml.MAVLink_set_position_target_global_int_message(0, 1, 1, 6, 0xDF8, lat, lon, 0, 0, 0, 0, 0, 0, 0,
                                                                 0, 0))
    assert bench.command(ml.MAV_CMD_DO_SET_MODE, 129, 6, 0)[0] == ml.MAV_RESULT_ACCEPTED
    assert bench.ap.status().goal == pytest.approx((-4.0, 7.0), abs=0.02)


def test_lost_ground_link_triggers_the_failsafe(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    lat, lon = e7(50.0, 0.0)
    bench.command(ml.MAV_CMD_DO_REPOSITION, math.nan, 1, 0, math.nan, lat, lon, 20.0, as_int=True)
    for _ in range(5):
        bench.send(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
        bench.run(1.0)
    assert bench.ap.status().mode is Mode.REPOSITION
    bench.run(11.0)  # COM_DL_LOSS_T = 10 s
    assert bench.ap.status().mode is Mode.HOLD
    assert any("data link lost" in t for t in bench.texts())
    bench.send(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    bench.run(0.1)
    assert any("regained" in t for t in bench.texts())


def test_ground_link_loss_counts_sim_time_with_a_wall_floor(bench):
    """At 10x, 10 s of sim silence is 1 s of wall time: not a loss until 3 s of wall (30 s sim) pass;
    and 20 s of wall at a standstill (sim paused) is not one either."""
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    bench.send(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    for _ in range(20):  # 10x: 1 s wall, 10 s sim per round
        bench.ap.step(10.0)
        bench.wall_s += 1.0
        bench.fe.service()
        bench.fe.on_events(bench.ap.pop_events())
        lost = any("data link lost" in t for t in bench.texts(bench.drain()))
        if lost:
            break
    assert lost and 2.9 < bench.wall_s - 100.0 < 4.1
    bench.send(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    bench.wall_s += 20.0
    bench.fe.service()
    assert not any("lost" in t for t in bench.texts(bench.drain()))


def test_set_mode_message_from_a_ground_station(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    upload(bench, [waypoint(0, 6, 0)])
    out = bench.send(ml.MAVLink_set_mode_message(1, ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MISSION))
    assert [m.result for m in out if m.get_type() == "COMMAND_ACK"] == [0]
    assert bench.ap.status().mode is Mode.MISSION


# --------------------------------------------------------------------------- parameters


def params_by_name(messages):
    return {m.param_id: m for m in messages if m.get_type() == "PARAM_VALUE"}


def test_param_list_read_and_set(bench):
    out = bench.send(ml.MAVLink_param_request_list_message(1, 1))
    values = params_by_name(out)
    names = bench.ap.param_names()
    assert set(names) <= set(values) and {"NAV_DLL_ACT", "MIS_TAKEOFF_ALT"} <= set(values)
    assert len(values) == values["NAV_ACC_RAD"].param_count
    assert sorted(m.param_index for m in values.values()) == list(range(len(values)))
    assert values["NAV_ACC_RAD"].param_value == pytest.approx(bench.ap.get_param("NAV_ACC_RAD"))
    gf = values["GF_ACTION"]
    assert gf.param_type == ml.MAV_PARAM_TYPE_INT32 and decode_param(gf.param_value, 6) == 2  # bytewise
    out = bench.send(ml.MAVLink_param_request_read_message(1, 1, b"GND_SPEED_TRIM", -1))
    assert params_by_name(out)["GND_SPEED_TRIM"].param_value == pytest.approx(0.5)
    out = bench.send(ml.MAVLink_param_set_message(1, 1, b"NAV_ACC_RAD", 2.5, ml.MAV_PARAM_TYPE_REAL32))
    assert params_by_name(out)["NAV_ACC_RAD"].param_value == pytest.approx(2.5)
    assert bench.ap.get_param("NAV_ACC_RAD") == pytest.approx(2.5)
    out = bench.send(ml.MAVLink_param_set_message(1, 1, b"GF_ACTION", encode_param(1, 6), 6))
    assert decode_param(params_by_name(out)["GF_ACTION"].param_value, 6) == 1 and bench.ap.get_param("GF_ACTION") == 1
    out = bench.send(ml.MAVLink_param_set_message(1, 1, b"NAV_ACC_RAD", -1.0, ml.MAV_PARAM_TYPE_REAL32))
    assert params_by_name(out)["NAV_ACC_RAD"].param_value == pytest.approx(2.5)  # refused: the old value
    assert any("NAV_ACC_RAD" in t for t in bench.texts(out))
    out = bench.send(ml.MAVLink_param_set_message(1, 1, b"NO_SUCH_PARAM", 1.0, 9))
    assert not params_by_name(out) and any("unknown parameter" in t for t in bench.texts(out))
    index = values["COM_OF_LOSS_T"].param_index
    out = bench.send(ml.MAVLink_param_request_read_message(1, 1, b"", index))
    assert list(params_by_name(out)) == ["COM_OF_LOSS_T"]


def test_param_encoding_round_trip():
    for value in (0, 1, -7, 2**20):
        assert decode_param(encode_param(value, ml.MAV_PARAM_TYPE_INT32), ml.MAV_PARAM_TYPE_INT32) == value
    assert encode_param(2.5, ml.MAV_PARAM_TYPE_REAL32) == 2.5
    assert struct.pack("<f", encode_param(1, 6)) == struct.pack("<i", 1)


def test_mode_encoding_round_trip():
    for mode in (Mode.HOLD, Mode.MISSION, Mode.OFFBOARD):
        cm = px4_custom_mode(mode)
        assert mode_from_px4((cm >> 16) & 0xFF, (cm >> 24) & 0xFF) is mode
    assert px4_custom_mode(Mode.REPOSITION) == HOLD == 50593792
    assert mode_from_px4(1, 0) is None


# --------------------------------------------------------------------------- robustness


def test_statustext_chunks_long_texts(bench):
    bench.fe.statustext("x" * 120, ml.MAV_SEVERITY_WARNING)
    chunks = [m for m in bench.drain() if m.get_type() == "STATUSTEXT"]
    assert [m.chunk_seq for m in chunks] == [0, 1, 2] and len({m.id for m in chunks}) == 1 and chunks[0].id > 0
    assert "".join(m.text for m in chunks) == "x" * 120


@pytest.mark.parametrize("datagram", [True, False], ids=["udp", "stream"])
def test_garbage_truncated_and_corrupted_frames_never_stop_it(datagram):
    bench = Bench(datagram=datagram)
    rng = np.random.default_rng(3)
    good = bytes(ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
                 .pack(bench.client))
    for i in range(2000):
        kind = i % 4
        if kind == 0:
            frame = rng.bytes(int(rng.integers(1, 300)))
        elif kind == 1:
            frame = good[: int(rng.integers(1, len(good)))]
        elif kind == 2:
            b = bytearray(good)
            b[int(rng.integers(1, len(b)))] ^= 1 << int(rng.integers(0, 8))
            frame = bytes(b)
        else:
            frame = bytes([0xFD]) + rng.bytes(int(rng.integers(9, 280)))
        bench.send_raw(frame)
    bench.drain()
    assert bench.fe.errors == 0 and bench.link.bad > 1000
    if not datagram:  # a stream may still hold a frame that claims up to 280 bytes: flush it out
        bench.send_raw(b"\0" * 300)
        bench.drain()
    result, out = bench.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert result == ml.MAV_RESULT_ACCEPTED
    assert bench.run(1.0)
