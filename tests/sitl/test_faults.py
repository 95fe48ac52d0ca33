"""Faults the SITL injects: configuration, loss / delay / outages on a loopback link, probe
faults on a loopback TCP port, GPS loss and MAV_CMD_INJECT_FAILURE; seeded and logged."""

from __future__ import annotations

import csv
import math
import re
import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as ml

from sitl.ezo import EzoEc
from sitl.faults import FaultInjector, Faults, Window, parse_windows
from sitl.faulty_link import FaultyLink
from sitl.mavlink.parameters import encode_param
from sitl.serial_ports import ProbeLog, SensorBoard, TcpPort
from sitl.transports import LinkUrl, UdpLink, free_port
from sitl.vehicle_types import Mode
from tests.support.mavlink_bench import e7

# --------------------------------------------------------------------------- configuration


def test_no_faults_by_default_and_windows_parse():
    assert not Faults().any and Faults().link_names == ("api", "gcs")
    f = Faults(outages="300+30, 100+5", probe="silent@200+15,garbage@400+20", gps_loss="50.5+10", links="api")
    assert f.any and f.link_names == ("api",) and f.on_link("api1") and not f.on_link("gcs")
    assert f.outage_windows == (Window(100, 5), Window(300, 30))
    assert [str(w) for w in f.probe_windows] == ["silent@200+15", "garbage@400+20"]
    assert f.gps_windows[0].end_s == pytest.approx(60.5)


@pytest.mark.parametrize("kwargs, message", [
    ({"outages": "100"}, "faults.outages: '100': expected T+D"),
    ({"outages": "100+0"}, "expected T+D"),
    ({"outages": "-1+5"}, "expected T+D"),
    ({"gps_loss": "x+5"}, "faults.gps_loss"),
    ({"probe": "melted@10+5"}, "KIND one of silent, stuck, garbage, disconnect"),
    ({"links": "radio"}, "faults.links"),
    ({"loss_up": 1.5}, "faults.loss_up"),
    ({"latency_s": -0.1}, "faults.latency_s"),
])
def test_bad_fault_settings_are_refused_naming_the_key(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        Faults(**kwargs)


def test_windows_need_a_kind_only_for_probe_faults():
    assert parse_windows("", "x") == ()
    with pytest.raises(ValueError, match="KIND@T"):
        parse_windows("10+5", "faults.probe", ("silent",))


# --------------------------------------------------------------------------- links on loopback


class Clock:
    def __init__(self):
        self.wall_s = 0.0

    def __call__(self):
        return self.wall_s


def loopback(faults: Faults, seed: int, clock=None):
    """A FaultyLink (udpin on 127.0.0.1) and a client socket sending to it."""
    injector = FaultInjector(faults, np.random.default_rng(seed))
    port = free_port()
    link = FaultyLink(UdpLink(LinkUrl("udpin", "127.0.0.1", port)), "api", injector, clock or time.monotonic)
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    client.settimeout(1.0)
    return injector, link, client, ("127.0.0.1", port)


def receive_all(link, n_expected_max: int, wait_s: float = 0.5) -> list[bytes]:
    got, deadline = [], time.monotonic() + wait_s
    fd = link.fds()[0]
    while time.monotonic() < deadline and len(got) < n_expected_max:
        data = link.read(fd)
        if data:
            got.append(data)
        else:
            time.sleep(0.001)
    return got


def uplink_pattern(seed: int, n: int = 300, loss: float = 0.3) -> list[int]:
    _, link, client, addr = loopback(Faults(loss_up=loss), seed)
    got = []
    try:
        for i in range(n):
            client.sendto(i.to_bytes(2, "little"), addr)
            deadline = time.monotonic() + 1.0  # read each one before the next: no socket buffer overflow
            while len(got) + link.stats.lost_up <= i and time.monotonic() < deadline:
                data = link.read(link.fds()[0])
                if data:
                    got.append(data)
    finally:
        link.close()
        client.close()
    assert link.stats.lost_up + len(got) == n  # every datagram either arrived or was counted lost
    return [int.from_bytes(d, "little") for d in got]


def test_uplink_loss_drops_the_fraction_and_a_seed_reproduces_the_pattern():
    a, b, c = uplink_pattern(3), uplink_pattern(3), uplink_pattern(4)
    assert a == b  # same seed, same datagrams: the same ones dropped
    assert a != c
    assert 0.6 < len(a) / 300 < 0.8  # 30 % lost (binomial, n = 300: +-4 sigma is +-0.1)
    assert a == sorted(a)  # loss never reorders


def test_downlink_loss_and_outage_on_a_loopback_link():
    injector, link, client, _ = loopback(Faults(loss_down=0.5, outages="10+5"), seed=1)
    try:
        client.sendto(b"hello", link.local_address)  # udpin answers whoever spoke last
        assert receive_all(link, 1) == [b"hello"]
        for i in range(200):
            link.send(i.to_bytes(2, "little"))
        client.settimeout(0.2)
        got = []
        try:
            while True:
                got.append(client.recvfrom(100)[0])
        except TimeoutError:
            pass
        assert len(got) + link.stats.lost_down == 200 and 60 < len(got) < 140
        injector.update(10.0)  # the outage: nothing either way
        assert injector.outage
        link.send(b"x")
        client.sendto(b"y", link.local_address)
        assert receive_all(link, 1, wait_s=0.2) == [] and link.stats.outage_up == 1 and link.stats.outage_down == 1
        injector.update(15.0)
        assert not injector.outage
        client.sendto(b"z", link.local_address)
        assert receive_all(link, 1) == [b"z"]
    finally:
        link.close()
        client.close()
    kinds = [(e.kind, e.time_s) for e in injector.events]
    assert kinds == [("fault_start", 10.0), ("fault_stop", 15.0)]


def test_latency_and_jitter_hold_datagrams_on_the_wall_clock_in_order():
    clock = Clock()
    _, link, client, addr = loopback(Faults(latency_s=0.1, jitter_s=0.05), seed=2, clock=clock)
    try:
        for i in range(20):
            client.sendto(bytes([i]), addr)
        assert receive_all(link, 20, wait_s=0.3) == []  # all held
        assert link.stats.delayed == 20
        clock.wall_s = 0.099
        assert link.due_inbound(clock.wall_s) == []
        clock.wall_s = 0.2
        assert link.due_inbound(clock.wall_s) == [bytes([i]) for i in range(20)]  # all due, in order
        link.send(b"out")  # and the other way
        link.maintain(0.25)
        client.settimeout(0.05)
        with pytest.raises(TimeoutError):
            client.recvfrom(10)
    finally:
        link.close()
        client.close()


# --------------------------------------------------------------------------- the probe


class Probe:
    """A sensor board on a TCP port on 127.0.0.1 reading 12.5, 13.5, ... with a client connected."""

    def __init__(self, faults: Faults, log: ProbeLog | None = None):
        self.injector = FaultInjector(faults, np.random.default_rng(5))
        self.values = iter(np.arange(12.5, 1000.0))
        read = self.injector.stuck_reading(lambda: float(next(self.values)))
        self.board = SensorBoard(TcpPort("127.0.0.1", 0), EzoEc(read, default_interval_s=1.0), self.injector, log)
        self.client = socket.create_connection(self.board.port.address, timeout=1.0)
        self.client.settimeout(0.05)
        self.pump(0.0)

    def pump(self, time_s: float) -> None:
        deadline = time.monotonic() + 0.05
        while time.monotonic() < deadline:
            for fd in list(self.board.fds()):
                self.board.on_readable(fd, time_s)
            time.sleep(0.005)

    def lines(self, t0: float, t1: float) -> list[bytes]:
        """Run the board from sim time t0 to t1 (s) and return what the client got."""
        for t in np.arange(t0, t1, 0.25):
            self.injector.update(float(t))
            self.board.poll(float(t))
            self.pump(float(t))
        data = b""
        try:
            while chunk := self.client.recv(65536):
                data += chunk
        except TimeoutError:
            pass
        return data.split(b"\r")[:-1]

    def close(self):
        self.client.close()
        self.board.close()


@pytest.fixture
def probe_factory():
    made = []

    def make(probe: str, log: ProbeLog | None = None) -> Probe:
        made.append(Probe(Faults(probe=probe), log))
        return made[-1]

    yield make
    for p in made:
        p.close()


def test_probe_silent_for_a_window(probe_factory):
    p = probe_factory("silent@3+4")
    before, during, after = p.lines(0.25, 3.0), p.lines(3.0, 7.0), p.lines(7.0, 10.0)
    assert len(before) == 2 and during == [] and len(after) == 3  # readings at 1, 2 | 3-6 silent | 7, 8, 9 s
    assert p.board.readings_sent == 5
    assert [e.kind for e in p.injector.events] == ["fault_start", "fault_stop"]


def test_probe_csv_records_every_reading_and_what_the_faults_did(probe_factory, tmp_path):
    p = probe_factory("silent@3+2, garbage@5+2, stuck@7+2", ProbeLog(tmp_path / "probe.csv", wall=lambda: 1.7e9))
    received = p.lines(0.25, 11.0)
    with (tmp_path / "probe.csv").open() as f:  # flushed per row: readable while the board runs
        rows = list(csv.DictReader(f))
    assert [(r["time_s"], r["sent"], r["fault"]) for r in rows] == [
        ("1.000", "1", ""), ("2.000", "1", ""), ("3.000", "0", "silent"), ("4.000", "0", "silent"),
        ("5.000", "0", "garbage"), ("6.000", "0", "garbage"), ("7.000", "1", "stuck"), ("8.000", "1", "stuck"),
        ("9.000", "1", ""), ("10.000", "1", "")]
    assert all(r["wall_unix_s"] == "1700000000.000" for r in rows)
    readings = [line.decode() for line in received if not line.startswith(b"?")]
    assert readings == [r["value_uScm"] for r in rows if r["sent"] == "1"]  # the values the client got
    assert [r["value_uScm"] for r in rows[:7]] == ["12.50", "13.50", "14.50", "15.50", "16.50", "17.50", "18.50"]
    assert rows[7]["value_uScm"] == "18.50"  # stuck
    assert p.board.readings_sent == 6


def test_probe_stuck_value(probe_factory):
    p = probe_factory("stuck@3+4")
    p.lines(0.25, 3.0)
    during = p.lines(3.0, 7.0)
    assert len(during) == 4 and len(set(during)) == 1  # the value froze
    after = p.lines(7.0, 9.0)
    assert len(set(after)) == 2 and after[0] != during[0]


def test_probe_garbage_lines(probe_factory):
    p = probe_factory("garbage@2+5")
    p.lines(0.25, 2.0)
    sent = p.board.readings_sent
    during = p.lines(2.0, 7.0)
    assert len(during) == 5 and all(line.startswith(b"?") for line in during)
    for line in during:
        with pytest.raises(ValueError):
            float(line)
    assert p.board.readings_sent == sent  # garbage is not a reading sent


def test_probe_disconnect_drops_the_client_and_refuses_new_ones(probe_factory):
    p = probe_factory("disconnect@2+3")
    p.lines(0.25, 2.0)
    p.lines(2.0, 2.5)
    p.client.settimeout(1.0)
    assert p.client.recv(100) == b""  # the board hung up
    again = socket.create_connection(p.board.port.address, timeout=1.0)
    try:
        p.pump(2.6)
        again.settimeout(1.0)
        assert again.recv(100) == b""  # and hangs up on a new client while it lasts
    finally:
        again.close()
    p.lines(2.5, 5.0)
    p.injector.update(5.0)  # over
    p.client = socket.create_connection(p.board.port.address, timeout=1.0)
    p.client.settimeout(0.05)
    p.pump(5.0)
    assert len(p.lines(5.0, 8.0)) == 3


# --------------------------------------------------------------------------- GPS and injected failures


def enable_failure_injection(bench):
    bench.send(ml.MAVLink_param_set_message(1, 1, b"SYS_FAILURE_EN", encode_param(1, ml.MAV_PARAM_TYPE_INT32),
                                            ml.MAV_PARAM_TYPE_INT32))


def test_gps_loss_as_px4_reports_it_and_holds(bench):
    bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    lat, lon = e7(20.0, 0.0)
    assert bench.command(ml.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, lat, lon, 0, as_int=True)[0] == 0
    bench.run(2.0)
    bench.fe.failures.set("gps", "schedule", True)
    assert bench.ap.status().mode is Mode.HOLD  # failsafe
    bench.messages.clear()
    out = bench.run(2.0)
    types = {m.get_type() for m in out}
    assert "GLOBAL_POSITION_INT" not in types and "LOCAL_POSITION_NED" not in types
    gps = bench.last("GPS_RAW_INT")
    assert (gps.fix_type, gps.lat, gps.lon, gps.satellites_visible, gps.eph) == (0, 0, 0, 0, 65535)
    sys_status = bench.last("SYS_STATUS")
    assert not sys_status.onboard_control_sensors_health & ml.MAV_SYS_STATUS_SENSOR_GPS
    assert not sys_status.onboard_control_sensors_health & ml.MAV_SYS_STATUS_PREARM_CHECK
    result, out = bench.command(ml.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, lat, lon, 0, as_int=True)
    assert result == ml.MAV_RESULT_DENIED and any("GPS lost" in t for t in bench.texts(out))
    bench.fe.failures.set("gps", "schedule", False)
    out = bench.run(1.0)
    assert any(m.get_type() == "GLOBAL_POSITION_INT" for m in out) and bench.last("GPS_RAW_INT").fix_type == 3
    assert bench.ap.status().mode is Mode.HOLD  # stays in the failsafe mode until commanded
    assert bench.command(ml.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, lat, lon, 0, as_int=True)[0] == 0


def test_inject_failure_is_gated_by_sys_failure_en(bench):
    result, out = bench.command(ml.MAV_CMD_INJECT_FAILURE, ml.FAILURE_UNIT_SENSOR_GPS, ml.FAILURE_TYPE_OFF, 0)
    assert result == ml.MAV_RESULT_DENIED and any("SYS_FAILURE_EN" in t for t in bench.texts(out))
    assert "gps" not in bench.fe.failures
    enable_failure_injection(bench)
    assert bench.command(ml.MAV_CMD_INJECT_FAILURE, ml.FAILURE_UNIT_SENSOR_GPS, ml.FAILURE_TYPE_OFF, 0)[0] == 0
    assert "gps" in bench.fe.failures
    result, out = bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == ml.MAV_RESULT_DENIED and any("GPS lost" in t for t in bench.texts(out))
    assert bench.command(ml.MAV_CMD_INJECT_FAILURE, ml.FAILURE_UNIT_SENSOR_GPS, ml.FAILURE_TYPE_OK, 0)[0] == 0
    assert bench.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == 0


def test_inject_failure_sensors_and_unsupported_ones(bench):
    enable_failure_injection(bench)
    assert bench.command(ml.MAV_CMD_INJECT_FAILURE, ml.FAILURE_UNIT_SENSOR_MAG, ml.FAILURE_TYPE_OFF, 0)[0] == 0
    bench.run(0.6)
    health = bench.last("SYS_STATUS").onboard_control_sensors_health
    assert not health & ml.MAV_SYS_STATUS_SENSOR_3D_MAG and health & ml.MAV_SYS_STATUS_SENSOR_GPS
    for unit, kind in ((ml.FAILURE_UNIT_SYSTEM_MOTOR, ml.FAILURE_TYPE_OFF),
                       (ml.FAILURE_UNIT_SENSOR_GPS, ml.FAILURE_TYPE_WRONG), (77, ml.FAILURE_TYPE_OFF)):
        result, out = bench.command(ml.MAV_CMD_INJECT_FAILURE, unit, kind, 0)
        assert result == ml.MAV_RESULT_UNSUPPORTED and any("not supported" in t for t in bench.texts(out))
    result, _ = bench.command(ml.MAV_CMD_INJECT_FAILURE, math.nan, 0, 0)
    assert result == ml.MAV_RESULT_DENIED


def test_inject_mavlink_signal_failure_acks_then_goes_quiet_until_ok(bench):
    enable_failure_injection(bench)
    assert bench.command(ml.MAV_CMD_INJECT_FAILURE, ml.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, 1, 0)[0] == 0
    assert bench.run(2.0) == []  # nothing at all
    bench.send(ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_INJECT_FAILURE, 0,
                                               ml.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, 0, 0, 0, 0, 0, 0))
    assert any(m.get_type() == "HEARTBEAT" for m in bench.run(1.5))


# --------------------------------------------------------------------------- where the settings come from


def test_a_scenario_faults_table_and_the_command_line_override(tmp_path):
    import argparse

    from scenarios.catalog import BUILTIN_DIR, ScenarioError, parse_scenario
    from scenarios.sitl_app import add_fault_options, faults_from_args

    text = (BUILTIN_DIR / "mondego.toml").read_text()
    assert parse_scenario(text).faults == Faults()  # the default: none
    scenario = parse_scenario(text + '\n[faults]\nloss_up = 0.2\noutages = "100+5, 300+30"\nprobe = "silent@50+15"\n')
    assert scenario.faults == Faults(loss_up=0.2, outages="100+5, 300+30", probe="silent@50+15")
    with pytest.raises(ScenarioError, match="faults.loss_upp: unknown key"):
        parse_scenario(text + "\n[faults]\nloss_upp = 0.2\n")
    with pytest.raises(ScenarioError, match=re.escape("faults: faults.outages: '100': expected T+D")):
        parse_scenario(text + '\n[faults]\noutages = "100"\n')
    parser = argparse.ArgumentParser()
    add_fault_options(parser)
    args = parser.parse_args(["--loss-down", "0.1", "--outage", "10+2", "--outage", "20+3", "--gps-loss", "5+1"])
    merged = faults_from_args(args, scenario.faults)
    assert merged == Faults(loss_up=0.2, loss_down=0.1, outages="10+2, 20+3", probe="silent@50+15", gps_loss="5+1")


def test_the_faults_seed_child_leaves_the_other_streams_alone():
    from autonomy.seeding import CHILDREN, EpisodeSeed

    gens = EpisodeSeed(7, 1, 2).generators()
    assert CHILDREN[-1] == "faults"
    for i, name in enumerate(CHILDREN[:-1]):  # the stream of child i depends on its index only
        seq = np.random.SeedSequence(EpisodeSeed(7, 1, 2).sequence.entropy, spawn_key=(1, 2, i))
        assert gens[name].random() == np.random.Generator(np.random.PCG64(seq)).random()
