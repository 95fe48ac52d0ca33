"""End to end: ``osl sitl`` as its own process, driven by the real MAVSDK 4.x binding, a raw
pymavlink ground station and pyserial on the probe's pty; everything on 127.0.0.1.

One SITL process serves the whole module (the tests run in file order, like a mission:
discover, check health, set parameters and a fence, arm, go 20 m upstream, fly a mission,
offboard, hold, disarm, then the fuzz and the shutdown). It runs at ``SPEED`` x real time:
the physics is on the sim clock and MAVSDK's timers on the wall clock, so this changes only
how long the test takes (see README, "highest faithful speed").
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import serial
from mavsdk import ComponentType, Configuration, Mavsdk, log_subscribe
from mavsdk.autopilot import Autopilot as MavsdkAutopilot
from mavsdk.plugins.action import Action
from mavsdk.plugins.failure import Failure, FailureError, FailureType, FailureUnit
from mavsdk.plugins.geofence import Circle, FenceType, Geofence, GeofenceData, Point
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.mission_raw import MissionRaw
from mavsdk.plugins.offboard import Offboard, PositionNedYaw
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, Telemetry
from pymavlink.dialects.v20 import common as ml

from scenarios.catalog import load_scenario
from scenarios.sitl_app import SitlProcess
from sitl.geo import LocalFrame
from sitl.transports import free_port
from tests.support.fuzz import mavlink_frames, sensor_inputs
from tests.support.gcs import Gcs

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(240)]

SPEED = 4.0
SCENARIO = load_scenario("mondego")
FRAME = LocalFrame(SCENARIO.origin.lat_deg, SCENARIO.origin.lon_deg, SCENARIO.origin.alt_m)
START = (SCENARIO.start.x_m, SCENARIO.start.y_m)
UPSTREAM = (START[0] + 20.0, START[1])  # the river runs towards -x
FENCE = [(45.0, 6.0, 3.0), (SCENARIO.source.x_m, SCENARIO.source.y_m, SCENARIO.exclusion_radius_m)]
NAV_ACC_RAD = 1.0


def wait_for(predicate, timeout_s: float, poll_s: float = 0.05):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll_s)
    return predicate()


@pytest.fixture(scope="module")
def sitl(tmp_path_factory):
    log_dir = tmp_path_factory.mktemp("sitl-log")
    api_port, gcs_port = free_port(), free_port()
    gcs = Gcs(gcs_port)
    proc = SitlProcess(["--scenario", "mondego", "--speed", str(SPEED), "--mavlink", f"udpout://127.0.0.1:{api_port}",
                        "--gcs", f"udpout://127.0.0.1:{gcs_port}", "--sensor-out", "pty", "--log", str(log_dir)])
    proc.api_port, proc.gcs, proc.log_dir = api_port, gcs, log_dir
    yield proc
    proc.stop()
    gcs.sock.close()


class Drone:
    def __init__(self, port: int):
        log_subscribe(lambda level, msg, file, line: True)
        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        t0 = time.monotonic()
        self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        self.system = self.mavsdk.first_autopilot(10.0)
        self.discovery_s = time.monotonic() - t0
        assert self.system is not None, "MAVSDK found no autopilot"
        s = self.system
        self.tel, self.action, self.param = Telemetry(s), Action(s), Param(s)
        self.mission, self.mission_raw = Mission(s), MissionRaw(s)
        self.geofence, self.offboard = Geofence(s), Offboard(s)

    def local(self) -> tuple[float, float]:
        p = self.tel.position()
        x, y, _ = FRAME.to_local(p.latitude_deg, p.longitude_deg)
        return x, y

    def close(self):
        self.system.destroy()
        self.mavsdk.destroy()


@pytest.fixture(scope="module")
def drone(sitl):
    d = Drone(sitl.api_port)
    yield d
    d.close()


def outside_fence(x, y):
    return all(math.hypot(x - cx, y - cy) >= r for cx, cy, r in FENCE)


# --------------------------------------------------------------------------- the mission, in order


def test_discovered_as_a_px4_autopilot_within_3_s(drone):
    assert drone.discovery_s < 3.0
    assert drone.system.has_autopilot() and drone.system.autopilot_type() == MavsdkAutopilot.PX4


def test_every_health_flag_true(drone):
    assert wait_for(drone.tel.health_all_ok, 5.0)
    health = vars(drone.tel.health())
    assert all(health.values()), health
    home = drone.tel.home()
    assert (home.latitude_deg, home.longitude_deg) == pytest.approx((FRAME.lat_deg, FRAME.lon_deg), abs=1e-7)


def test_params_get_and_set(drone):
    assert drone.param.get_param_float("NAV_ACC_RAD") == pytest.approx(NAV_ACC_RAD)
    drone.param.set_param_float("GND_SPEED_TRIM", 0.6)
    assert drone.param.get_param_float("GND_SPEED_TRIM") == pytest.approx(0.6)
    drone.param.set_param_float("GND_SPEED_TRIM", 0.5)
    assert drone.param.get_param_int("GF_ACTION") == 2
    drone.param.set_param_int("GF_ACTION", 2)
    names = {p.name for p in drone.param.get_all_params().float_params} | {
        p.name for p in drone.param.get_all_params().int_params}
    assert {"NAV_ACC_RAD", "GND_SPEED_TRIM", "GF_ACTION", "COM_OF_LOSS_T", "BAT_CAPACITY"} <= names


def test_fence_upload_and_download(drone):
    preloaded = drone.geofence.download_geofence()
    assert [c.radius for c in preloaded.circles] == [pytest.approx(SCENARIO.exclusion_radius_m)]
    circles = []
    for cx, cy, r in FENCE:
        lat, lon, _ = FRAME.to_geodetic(cx, cy)
        circles.append(Circle(Point(lat, lon), r, FenceType.EXCLUSION))
    drone.geofence.upload_geofence(GeofenceData(circles=circles))
    back = drone.geofence.download_geofence()
    assert len(back.circles) == 2
    for c, (cx, cy, r) in zip(back.circles, FENCE, strict=True):
        x, y, _ = FRAME.to_local(c.point.latitude_deg, c.point.longitude_deg)
        assert (x, y, c.radius) == pytest.approx((cx, cy, r), abs=0.02)
    raw = drone.mission_raw.download_geofence()
    assert [(i.command, i.param1) for i in raw] == [(5004, pytest.approx(r)) for _, _, r in FENCE]


def test_arm(drone):
    drone.action.arm()
    assert wait_for(drone.tel.armed, 2.0)


def test_goto_20_m_upstream_is_reached_without_entering_a_fence(drone):
    lat, lon, alt = FRAME.to_geodetic(*UPSTREAM)
    drone.action.goto_location(lat, lon, alt, 0.0)
    track = []

    def arrived():
        track.append(drone.local())
        return math.dist(track[-1], UPSTREAM) <= NAV_ACC_RAD

    assert wait_for(arrived, 150.0 / SPEED, poll_s=0.1), track[-1]
    assert all(outside_fence(x, y) for x, y in track)
    assert drone.tel.flight_mode() == FlightMode.HOLD  # PX4 shows a reposition as Hold
    assert min(x for x, _ in track) >= START[0] - 2.0  # it made headway against the current


def test_mission_upload_start_progress_finished(drone):
    legs = [(UPSTREAM[0], 4.0), (UPSTREAM[0] - 4.0, 4.0), (UPSTREAM[0] - 4.0, 0.0)]
    items = []
    for i, (x, y) in enumerate(legs):
        lat, lon, _ = FRAME.to_geodetic(x, y)
        items.append(MissionItem(lat, lon, 0.0, 0.5 if i else 0.6, False, math.nan, math.nan, None, math.nan,
                                 math.nan, 1.0, math.nan, math.nan, None))
    drone.mission.upload_mission(MissionPlan(items))
    progress = []
    drone.mission.subscribe_mission_progress(lambda p, _ud: progress.append((p.current, p.total)))
    drone.mission.start_mission()
    assert wait_for(lambda: drone.tel.flight_mode() == FlightMode.MISSION, 2.0)
    assert wait_for(drone.mission.is_mission_finished, 200.0 / SPEED, poll_s=0.1)
    assert math.dist(drone.local(), legs[-1]) <= NAV_ACC_RAD + 0.5
    assert progress[-1] == (3, 3) and [c for c, _ in progress] == sorted(c for c, _ in progress)
    assert {1, 2} <= {c for c, _ in progress}
    raw = drone.mission_raw.download_mission()
    assert [i.command for i in raw].count(16) == 3


def test_offboard_start_and_stop(drone):
    x, y = drone.local()
    target = (x, y + 3.0)
    drone.offboard.set_position_ned(PositionNedYaw(target[1], target[0], 0.0, 0.0))
    drone.offboard.start()
    assert wait_for(drone.offboard.is_active, 2.0)
    assert wait_for(lambda: drone.tel.flight_mode() == FlightMode.OFFBOARD, 2.0)
    assert wait_for(lambda: math.dist(drone.local(), target) <= NAV_ACC_RAD, 80.0 / SPEED, poll_s=0.1)
    assert drone.offboard.is_active() and drone.tel.flight_mode() == FlightMode.OFFBOARD  # still streaming
    drone.offboard.stop()
    assert wait_for(lambda: drone.tel.flight_mode() == FlightMode.HOLD, 2.0)


def test_hold_keeps_station(drone):
    x, y = drone.local()
    lat, lon, alt = FRAME.to_geodetic(x + 15.0, y)
    drone.action.goto_location(lat, lon, alt, 0.0)
    time.sleep(4.0 / SPEED)
    drone.action.hold()
    time.sleep(4.0 / SPEED)  # let it come to rest
    here = drone.local()
    time.sleep(8.0 / SPEED)
    assert math.dist(drone.local(), here) < 1.5
    assert drone.tel.flight_mode() == FlightMode.HOLD


def test_disarm(drone):
    drone.action.disarm()
    assert wait_for(lambda: not drone.tel.armed(), 2.0)


def test_mavsdk_failure_plugin_gps_off_and_ok_gated_by_sys_failure_en(drone):
    """MAVSDK's Failure plugin reads SYS_FAILURE_EN when it starts: before the answer it sends the
    command (the SITL denies it: DENIED), after it refuses by itself (DISABLED) while it is 0."""
    with pytest.raises(FailureError, match="DENIED|DISABLED"):
        Failure(drone.system).inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
    drone.param.set_param_int("SYS_FAILURE_EN", 1)
    failure = Failure(drone.system)

    def injected() -> bool:
        try:
            failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        except FailureError:  # its read of SYS_FAILURE_EN has not come back yet
            return False
        return True

    assert wait_for(injected, 3.0, poll_s=0.2)
    assert wait_for(lambda: not drone.tel.health().is_global_position_ok, 5.0)
    with pytest.raises(FailureError):  # not something this boat can do
        failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 0)
    failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
    assert wait_for(drone.tel.health_all_ok, 5.0)
    drone.param.set_param_int("SYS_FAILURE_EN", 0)


# --------------------------------------------------------------------------- the other endpoints


def test_ground_station_link_and_ack_latency(sitl):
    hb = sitl.gcs.wait("HEARTBEAT", 3.0)
    assert hb is not None and (hb.get_srcSystem(), hb.get_srcComponent(), hb.type) == (1, 1, 11)
    latencies = [sitl.gcs.command_latency_s(ml.MAV_CMD_REQUEST_MESSAGE, 148) for _ in range(10)]
    assert all(result == ml.MAV_RESULT_ACCEPTED for _, result in latencies)
    assert max(t for t, _ in latencies) < 0.5  # MAVSDK's command timeout
    assert sitl.gcs.command_latency_s(31000)[1] == ml.MAV_RESULT_UNSUPPORTED


def test_probe_readings_and_commands_over_the_pty(sitl):
    path = sitl.ready["sensor"]
    assert path.startswith("/dev/")
    with serial.Serial(path, 9600, timeout=2.0) as port:
        port.reset_input_buffer()
        lines = [port.read_until(b"\r") for _ in range(3)]
        readings = [float(x) for x in lines]
        assert all(r >= SCENARIO.sensor.baseline_uScm - 5 * SCENARIO.sensor.noise_std_uScm for r in readings)
        port.write(b"C,0\r")
        assert wait_for(lambda: port.read_until(b"\r") == b"*OK\r", 2.0, poll_s=0.0)  # readings may come first
        port.reset_input_buffer()
        port.write(b"i\r")
        assert port.read_until(b"\r") == b"?i,EC,2.16\r" and port.read_until(b"\r") == b"*OK\r"
        port.write(b"R\r")
        assert float(port.read_until(b"\r")) > 0 and port.read_until(b"\r") == b"*OK\r"
        port.write(b"NOPE\r")
        assert port.read_until(b"\r") == b"*ER\r"
        port.write(b"C,1\r")
        assert port.read_until(b"\r") == b"*OK\r"


def test_fuzz_10000_frames_and_it_keeps_answering(sitl, drone):
    """In batches of 100 on the ground-station link, each followed by a command that must be acked
    (UNSUPPORTED) as MAVSDK needs it (0.5 s, 3 sends): the batch was handled and the process still answers."""
    frames = mavlink_frames(10_000, np.random.default_rng(8))
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for k in range(0, len(frames), 100):
            for frame in frames[k:k + 100]:
                raw.sendto(frame, sitl.gcs.peer)
            # acked as MAVSDK needs it: within 0.5 s of a send, 3 sends (a datagram can be lost in a full buffer)
            latency, result, tries = sitl.gcs.command(29000 + k // 100, timeout_s=0.5, tries=3)
            assert result == ml.MAV_RESULT_UNSUPPORTED, (k, latency, tries)
        for frame in frames[:500]:  # the API link too (its answers go to MAVSDK)
            raw.sendto(frame, tuple(sitl.ready["mavlink"]["api"]["local"]))
            time.sleep(0.0005)
    finally:
        raw.close()
    assert sitl.proc.poll() is None
    latency, result = sitl.gcs.command_latency_s(ml.MAV_CMD_REQUEST_MESSAGE, 148)
    assert result == ml.MAV_RESULT_ACCEPTED and latency < 0.5
    assert drone.param.get_param_float("NAV_ACC_RAD") == pytest.approx(NAV_ACC_RAD)
    assert drone.system.is_connected() and sitl.gcs.wait("HEARTBEAT", 2.0) is not None


def test_sigterm_shuts_down_cleanly_and_closes_the_logs(sitl):
    assert sitl.stop(signal.SIGTERM) == 0
    assert sitl.done is not None and sitl.done["mavlink_errors"] == 0
    assert sitl.done["mavlink_bad_frames"] > 5000  # the fuzz arrived and was thrown away
    assert sitl.done["real_time_factor"] == pytest.approx(SPEED, rel=0.1)
    tlog = Path(sitl.log_dir) / "sitl.tlog"
    dump = subprocess.run([sys.executable, str(Path(sys.executable).with_name("mavlogdump.py")), "--types",
                           "COMMAND_ACK,MISSION_ITEM_REACHED", str(tlog)], capture_output=True, text=True, timeout=60)
    assert dump.returncode == 0 and "COMMAND_ACK" in dump.stdout and "MISSION_ITEM_REACHED" in dump.stdout
    with (Path(sitl.log_dir) / "truth.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 100 and rows[-1]["mode"] == "HOLD"
    # armed, the hull never entered one (disarmed, from test_disarm on, it drifts with the river, which may
    # carry it through a circle: no autopilot can hold a boat without thrust)
    armed = [r for r in rows if r["armed"] == "1"]
    assert len(armed) > 100 and all(outside_fence(float(r["x_m"]), float(r["y_m"])) for r in armed)
    assert max(float(r["x_m"]) for r in rows) >= UPSTREAM[0] - NAV_ACC_RAD


def test_scheduled_faults_are_logged_and_bad_probe_input_never_stops_it(tmp_path):
    """Outage, GPS loss and a silent probe from the command line: each start and stop is a row of
    events.csv at its sim time, and GPS_RAW_INT shows the loss; meanwhile 2000 bad probe inputs
    (binary, bad arguments, a 1 MB line) leave the probe answering."""
    gcs = Gcs(free_port())
    args = ["--speed", "10", "--mavlink", f"udpout://127.0.0.1:{free_port()}", "--gcs",
            f"udpout://127.0.0.1:{gcs.sock.getsockname()[1]}", "--sensor-out", "tcp://127.0.0.1:0", "--log",
            str(tmp_path), "--outage", "40+5", "--gps-loss", "3+4", "--probe-fault", "silent@2+2",
            "--fault-links", "gcs"]
    try:
        with SitlProcess(args) as proc:
            assert gcs.wait("GPS_RAW_INT", 5.0, lambda m: m.fix_type == 0) is not None  # lost from 3 s sim
            host, port = proc.ready["sensor"].removeprefix("tcp://").split(":")
            with socket.create_connection((host, int(port)), timeout=5.0) as probe:
                for chunk in sensor_inputs(2000, np.random.default_rng(9)):
                    probe.sendall(chunk)
                probe.sendall(b"\r*\rC,0\r")
                time.sleep(0.5)
                probe.settimeout(0.2)
                with contextlib.suppress(TimeoutError):
                    while probe.recv(1 << 20):
                        pass
                probe.settimeout(5.0)
                probe.sendall(b"i\r")
                assert wait_for(lambda: b"?i,EC," in probe.recv(4096), 5.0, poll_s=0.0)
            boot_ms = []  # of the ATTITUDE messages that reach the ground station, until 47 s of sim time
            while not boot_ms or boot_ms[-1] < 47_000:
                batch = [m.time_boot_ms for m in gcs.receive(0.5) if m.get_type() == "ATTITUDE"]
                assert batch, "the gcs link went quiet for good"
                boot_ms += batch
            assert min(boot_ms) < 40_000 and not [t for t in boot_ms if 40_100 < t < 45_000]  # silent in the outage
            assert proc.stop() == 0
    finally:
        gcs.sock.close()
    assert proc.done["mavlink_errors"] == 0 and proc.done["faults"]["links"]["gcs"]["outage_down"] > 0
    with (tmp_path / "events.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["kind"].startswith("fault_")]
    got = [(r["kind"], float(r["time_s"]), r["text"].split(" (")[0]) for r in rows]
    assert got == [("fault_start", 2.0, "probe fault silent starts"), ("fault_start", 3.0, "GPS loss starts"),
                   ("fault_stop", 4.0, "probe fault silent ends"), ("fault_stop", 7.0, "GPS loss ends"),
                   ("fault_start", 40.0, "MAVLink outage on gcs starts"),
                   ("fault_stop", 45.0, "MAVLink outage on gcs ends")]


def test_sigint_shuts_down_cleanly(tmp_path):
    with SitlProcess(["--speed", "1", "--mavlink", f"udpout://127.0.0.1:{free_port()}", "--gcs", "none",
                      "--sensor-out", "tcp://127.0.0.1:0", "--log", str(tmp_path)]) as proc:
        time.sleep(0.5)
        assert proc.stop(signal.SIGINT) == 0
    assert proc.done is not None and (tmp_path / "sitl.tlog").stat().st_size > 0
    assert os.path.getsize(tmp_path / "truth.csv") > 0


def test_the_autonomy_ports_drive_the_sitl():
    """The boat's own code (MAVSDK vehicle port, EZO-EC serial port) against the SITL."""
    from autonomy.ezo_sensor import EzoConductivitySensor
    from autonomy.mavsdk_vehicle import MavsdkVehicle

    port = free_port()
    with SitlProcess(["--speed", "8", "--mavlink", f"udpout://127.0.0.1:{port}", "--gcs", "none",
                      "--sensor-out", "tcp://127.0.0.1:0"]) as proc:
        vehicle = MavsdkVehicle(f"udpin://127.0.0.1:{port}")
        url = proc.ready["sensor"].replace("tcp://", "socket://")
        sensor = EzoConductivitySensor(url, clock=lambda: vehicle.time_s, calibration=SCENARIO.field.probe)
        try:
            vehicle.connect()
            sensor.start()
            assert vehicle.position_m() == pytest.approx(START, abs=0.05)
            assert vehicle.acceptance_radius_m == pytest.approx(NAV_ACC_RAD)
            vehicle.arm()
            vehicle.goto(START[0] + 8.0, START[1])
            assert wait_for(vehicle.goal_reached, 60.0 / 8, poll_s=0.05)
            assert 12.0 < vehicle.time_s < 40.0  # the mission clock is the autopilot's (sim) time
            sample = sensor.latest()
            assert sample is not None and sample.time_s > 10.0 and sensor.stats.errors == 0
            vehicle.hold()
            vehicle.disarm()
        finally:
            sensor.close()
            vehicle.close()
