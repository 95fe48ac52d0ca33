"""The world on the sim clock, the byte transports and the .tlog, and the paced server loop."""

from __future__ import annotations

import csv
import math
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as ml

from scenarios.catalog import load_scenario
from scenarios.sitl_app import build_sitl
from sitl.autopilot import Autopilot
from sitl.mavlink import TlogWriter
from sitl.probe import ConductivityProbe
from sitl.transports import LinkUrl, TcpLink, UdpLink, open_link
from sitl.world import Mooring, River, TruthLog, World
from vehicle_model import plume as plume_model

MONDEGO = load_scenario("mondego")


def make_world(tmp_path=None, warm=True):
    rng = np.random.default_rng(5)
    state = plume_model.init_plume(MONDEGO.domain, MONDEGO.source, MONDEGO.flow, MONDEGO.plume, rng)
    if warm:
        state = plume_model.spin_up(state, rng)
    mooring = Mooring(River(state, rng, MONDEGO.plume.dt_s))
    ap = Autopilot(start=(MONDEGO.start.x_m, MONDEGO.start.y_m, 0.0), current_fn=mooring)
    probe = ConductivityProbe(MONDEGO.sensor, np.random.default_rng(6))
    truth = TruthLog(tmp_path) if tmp_path is not None else None
    return World(ap, mooring, probe, MONDEGO.sensor.depth_m, 100.0, truth)


def test_plume_steps_on_schedule_and_the_probe_sees_the_hull_position(tmp_path):
    world = make_world(tmp_path)
    t0 = world.river.state.time_s
    world.advance(7)
    assert world.river.state.time_s == pytest.approx(t0)  # 0.07 s: no plume step yet
    world.advance(253)
    assert world.time_s == pytest.approx(2.6) and world.autopilot.status().time_s == pytest.approx(2.6)
    assert world.river.state.time_s == pytest.approx(t0 + 2.6)
    st = world.autopilot.status()
    expected = plume_model.concentration_at(world.river.state, st.x_m, st.y_m, MONDEGO.sensor.depth_m)
    assert world.concentration_gpm3 == pytest.approx(expected)
    world.truth.close()
    with (tmp_path / "truth.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 + 26 and float(rows[-1]["time_s"]) == pytest.approx(2.6)
    assert float(rows[-1]["current_u_mps"]) < -0.5  # the river runs towards -x


def test_moored_until_first_armed_then_the_river_carries_the_boat():
    world = make_world()
    world.advance(500)
    st = world.autopilot.status()
    assert (st.x_m, st.y_m) == pytest.approx((MONDEGO.start.x_m, MONDEGO.start.y_m), abs=1e-9)
    assert world.autopilot.arm().ok
    world.advance(1)  # cast off
    assert world.autopilot.disarm().ok  # and drift
    world.advance(500)
    assert not world.mooring.moored
    assert world.autopilot.status().x_m < MONDEGO.start.x_m - 2.0


def test_events_reach_the_truth_log(tmp_path):
    world = make_world(tmp_path)
    world.autopilot.arm()
    events = world.pop_events()
    assert [e.kind for e in events][:1] == ["armed"]
    world.truth.close()
    assert "armed" in (tmp_path / "events.csv").read_text()


def test_plume_step_must_be_whole_ticks():
    world = make_world(warm=False)
    with pytest.raises(ValueError, match="whole number of physics ticks"):
        World(world.autopilot, world.mooring, world.probe, 0.5, 33.0)


# --------------------------------------------------------------------------- transports


def test_link_urls():
    assert LinkUrl.parse("udpout://127.0.0.1:14540") == LinkUrl("udpout", "127.0.0.1", 14540)
    assert str(LinkUrl.parse("udpin://:14550")) == "udpin://0.0.0.0:14550"
    for bad in ("udp://:14540", "udpout://:14540", "tcpout://host", "serial:///dev/ttyACM0:57600", "udpin://x:abc"):
        with pytest.raises(ValueError, match="MAVLink URL must be"):
            LinkUrl.parse(bad)


def test_udpout_talks_first_and_hears_the_answer():
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(1.0)
    link = open_link(f"udpout://127.0.0.1:{peer.getsockname()[1]}")
    try:
        link.send(b"hello")
        data, addr = peer.recvfrom(100)
        assert data == b"hello" and addr[1] == link.local_address[1]
        peer.sendto(b"back", addr)
        time.sleep(0.05)
        assert link.read(link.fds()[0]) == b"back"
    finally:
        link.close()
        peer.close()


def test_udpin_answers_the_last_sender():
    link = UdpLink(LinkUrl("udpin", "127.0.0.1", 0))
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.settimeout(1.0)
    try:
        link.send(b"nobody yet")  # no peer: dropped silently
        client.sendto(b"hi", tuple(link.local_address))
        time.sleep(0.05)
        assert link.read(link.fds()[0]) == b"hi"
        link.send(b"answer")
        assert client.recvfrom(100)[0] == b"answer"
    finally:
        link.close()
        client.close()


def test_tcpin_one_client_at_a_time():
    link = TcpLink(LinkUrl("tcpin", "127.0.0.1", 0))
    first = socket.create_connection(tuple(link.local_address))
    try:
        time.sleep(0.05)
        link.read(link.fds()[0])  # accept
        assert link.reconnected
        first.sendall(b"abc")
        time.sleep(0.05)
        assert link.read(link.fds()[1]) == b"abc"
        link.send(b"xyz")
        assert first.recv(10) == b"xyz"
        second = socket.create_connection(tuple(link.local_address))
        time.sleep(0.05)
        link.read(link.fds()[0])
        link.send(b"new")
        assert second.recv(10) == b"new"
        second.close()
    finally:
        first.close()
        link.close()


def test_tcpout_connects_and_reconnects():
    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(1.0)
    link = open_link(f"tcpout://127.0.0.1:{server.getsockname()[1]}")
    try:
        link.maintain(0.0)
        conn, _ = server.accept()
        link.send(b"one")
        assert conn.recv(10) == b"one"
        conn.close()
        time.sleep(0.05)
        assert link.read(link.fds()[0]) == b""  # the peer went away
        link.maintain(0.5)
        assert link.fds() == []  # retries at most once a second
        link.maintain(1.5)
        conn, _ = server.accept()
        link.send(b"two")
        assert conn.recv(10) == b"two"
        conn.close()
    finally:
        link.close()
        server.close()


def test_tlog_is_readable_by_pymavlink(tmp_path):
    path = tmp_path / "x.tlog"
    tlog = TlogWriter(path)
    mav = ml.MAVLink(None, srcSystem=1, srcComponent=1)
    for i in range(5):
        frame = bytes(ml.MAVLink_heartbeat_message(11, 12, 129, 50593792, 4, 3).pack(mav))
        tlog.write(frame, 1.8e9 + i * 0.5)
    tlog.write(bytes(ml.MAVLink_statustext_message(4, b"hello", 0, 0).pack(mav)), 1.8e9 + 3)
    tlog.close()
    log = mavutil.mavlink_connection(str(path), dialect="common")
    got = []
    while (m := log.recv_match()) is not None:
        got.append((m.get_type(), round(m._timestamp, 3)))
    assert got == [("HEARTBEAT", 1.8e9 + 0.5 * i) for i in range(5)] + [("STATUSTEXT", 1.8e9 + 3)]


# --------------------------------------------------------------------------- the paced loop


def test_server_keeps_the_requested_pace_with_nobody_connected(tmp_path):
    server = build_sitl(MONDEGO, speed=20.0, mavlink=["udpout://127.0.0.1:9"], log_dir=tmp_path)
    try:
        stats = server.run(duration_s=10.0)
    finally:
        server.close()
    assert stats.sim_s == pytest.approx(10.0, abs=1e-6)
    assert stats.real_time_factor == pytest.approx(20.0, rel=0.15)
    assert (tmp_path / "sitl.tlog").stat().st_size > 0 and (tmp_path / "meta.json").exists()
    assert not math.isnan(stats.real_time_factor)


def test_bad_speed_is_refused():
    with pytest.raises(ValueError, match="--speed must be > 0"):
        build_sitl(MONDEGO, speed=0.0)


def test_udpout_to_a_name_resolves_it_and_retries_when_it_does_not_resolve():
    link = open_link("udpout://localhost:14599", bind="127.0.0.1")
    try:
        assert link.peer == ("127.0.0.1", 14599)
    finally:
        link.close()
    link = open_link("udpout://no-such-host.invalid:14599")
    try:
        assert link.peer is None
        link.send(b"lost")  # dropped, no error
        link.maintain(5.0)
        assert link.peer is None
    finally:
        link.close()


def test_a_probe_port_that_cannot_be_opened_closes_every_log_already_open(tmp_path, monkeypatch):
    import io

    import scenarios.sitl_app as sitl_app

    opened = []
    real_open = io.open

    def tracking_open(*args, **kwargs):
        f = real_open(*args, **kwargs)
        opened.append(f)
        return f

    def refuse(spec):
        raise OSError(f"cannot open {spec}")

    monkeypatch.setattr(io, "open", tracking_open)  # pathlib opens through io.open
    monkeypatch.setattr("builtins.open", tracking_open)
    monkeypatch.setattr(sitl_app, "open_sensor_port", refuse)
    with pytest.raises(OSError, match="cannot open tcp://127.0.0.1:0"):
        build_sitl(MONDEGO, mavlink=["udpout://127.0.0.1:9"], sensor_out="tcp://127.0.0.1:0", log_dir=tmp_path)
    logs = {"sitl.tlog", "truth.csv", "events.csv", "probe.csv"}
    assert logs <= {p.name for p in tmp_path.iterdir()}
    ours = [f for f in opened if isinstance(f.name, str) and Path(f.name).parent == tmp_path]
    assert {Path(f.name).name for f in ours} == logs and all(f.closed for f in ours)
