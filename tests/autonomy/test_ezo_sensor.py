"""The EZO-EC serial port client against a scripted device on a pty and on TCP."""

from __future__ import annotations

import os
import socket
import threading
import tty

import pytest

from autonomy.ezo_sensor import EzoConductivitySensor
from autonomy.field import Probe
from autonomy.ports import ConductivitySensor


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _wait(predicate, timeout_s=5.0):
    event = threading.Event()
    for _ in range(int(timeout_s / 0.02)):
        if predicate():
            return True
        event.wait(0.02)
    return predicate()


@pytest.fixture
def pty_device():
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    yield master, path
    os.close(master)
    os.close(slave)


def test_readings_become_concentration_above_baseline(pty_device):
    master, path = pty_device
    clock = Clock()
    sensor = EzoConductivitySensor(path, clock=clock, calibration=Probe(0.5, 2.0, 45.0, 2.0), configure=False)
    assert isinstance(sensor, ConductivitySensor)
    with sensor:
        assert sensor.latest() is None
        os.write(master, b"65.00\r")
        assert _wait(lambda: sensor.latest() is not None)
        assert sensor.latest().concentration_gpm3 == pytest.approx(10.0)
        assert sensor.latest().time_s == 100.0
        clock.t = 100.5
        os.write(master, b"44.10,24,0.02,1.000\r")  # below baseline, all outputs on
        assert _wait(lambda: sensor.stats.readings == 2)
        assert sensor.latest().concentration_gpm3 == 0.0 and sensor.latest().time_s == 100.5
        assert sensor.latest_raw_uScm == pytest.approx(44.10)


def test_garbage_errors_and_replies_are_dropped_and_counted(pty_device):
    master, path = pty_device
    with EzoConductivitySensor(path, clock=Clock(), calibration=Probe(0.5, 2.0, 45.0, 2.0), configure=False) as s:
        os.write(master, b"\xff\xfe\x00junk\r*ER\r*OK\r?i,EC,2.16\rnan\r-5\r" + b"x" * 300 + b"12.5\r50.0\r")
        assert _wait(lambda: s.stats.readings == 1)
        assert s.latest().concentration_gpm3 == pytest.approx(2.5)
        assert s.stats.errors == 1 and s.stats.replies == 3
        assert s.stats.bad_lines == 4  # junk, nan, -5, and the 300-byte run (with the line it ran into)


def test_turns_continuous_mode_on_when_it_is_off(pty_device):
    master, path = pty_device
    with EzoConductivitySensor(path, clock=Clock(), calibration=Probe(0.5, 2.0, 45.0, 2.0)):
        assert _wait(lambda: b"C,?\r" in os.read(master, 64))
        os.write(master, b"?C,0\r*OK\r")
        got = b""

        def sent_c1():
            nonlocal got
            got += os.read(master, 64)
            return b"C,1\r" in got

        assert _wait(sent_c1)


def test_silent_sensor_is_detected(pty_device):
    master, path = pty_device
    clock = Clock()
    with EzoConductivitySensor(path, clock=clock, calibration=Probe(0.5, 2.0, 45.0, 2.0), silent_after_s=3.0,
                               configure=False) as s:
        assert not s.is_silent()
        clock.t += 3.5
        assert s.is_silent()
        os.write(master, b"46.0\r")
        assert _wait(lambda: s.stats.readings == 1)
        assert not s.is_silent()


def test_socket_url():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = server.getsockname()[1]
    with EzoConductivitySensor(f"socket://127.0.0.1:{port}", clock=Clock(),
                               calibration=Probe(0.5, 2.0, 0.0, 2.0), configure=False) as s:
        conn, _ = server.accept()
        conn.settimeout(5)
        conn.sendall(b"12.0\r")
        assert _wait(lambda: s.latest() is not None)
        assert s.latest().concentration_gpm3 == pytest.approx(6.0)
        conn.close()
    server.close()


def test_bad_url_names_it():
    with pytest.raises(ConnectionError, match="/dev/does-not-exist"):
        EzoConductivitySensor("/dev/does-not-exist", clock=Clock(), calibration=Probe(0.5, 2.0, 0.0, 1.0)).start()


class _ScriptedPort:
    """A pyserial-like port that hands out scripted bytes and records the sizes asked for."""

    def __init__(self, chunks: list[bytes]) -> None:
        self.pending = b"".join(chunks)
        self.asked: list[int] = []
        self.idle = threading.Event()

    @property
    def in_waiting(self) -> int:
        return len(self.pending)

    def read(self, size: int) -> bytes:
        self.asked.append(size)
        if not self.pending:
            self.idle.set()
            self.idle.wait(0.01)  # what a serial timeout would do, shortened
            return b""
        chunk, self.pending = self.pending[:size], self.pending[size:]
        return chunk

    def write(self, data: bytes) -> int:
        return len(data)

    def close(self) -> None:
        pass


def test_the_reader_takes_what_is_waiting_instead_of_waiting_for_a_full_buffer(monkeypatch):
    # A fixed-size read blocks until its timeout whenever fewer bytes are waiting, so at 2 Hz and a
    # 10x SITL two readings arrived together and were stamped alike (the mission saw one of them).
    port = _ScriptedPort([b"46.0\r", b"47.0\r"])
    monkeypatch.setattr("serial.serial_for_url", lambda *a, **k: port)
    with EzoConductivitySensor("loop://", clock=Clock(), calibration=Probe(0.5, 2.0, 45.0, 1.0),
                               configure=False) as s:
        assert _wait(lambda: s.stats.readings == 2)
        assert port.idle.wait(5.0)
    assert port.asked[0] == len(b"46.0\r47.0\r")  # everything waiting, in one read
    assert set(port.asked[1:]) == {1}  # then one byte at a time while nothing waits (returns on arrival)


def test_every_reading_is_queued_with_its_time_and_position_until_drained(pty_device):
    master, path = pty_device
    clock, where = Clock(), [(1.0, 2.0)]
    with EzoConductivitySensor(path, clock=clock, calibration=Probe(0.5, 2.0, 45.0, 2.0), configure=False,
                               position=lambda: where[0]) as sensor:
        for i in range(5):
            clock.t, where[0] = 100.0 + i, (float(i), -float(i))
            os.write(master, f"{45 + 2 * i:.2f}\r".encode())
            assert _wait(lambda i=i: sensor.stats.readings == i + 1)
        os.write(master, b"*OK\rjunk\r")
        assert _wait(lambda: sensor.stats.bad_lines == 1)
        taken = sensor.drain()
        assert [s.time_s for s in taken] == [100.0 + i for i in range(5)]
        assert [s.position_m for s in taken] == [(float(i), -float(i)) for i in range(5)]
        assert [s.concentration_gpm3 for s in taken] == pytest.approx([float(i) for i in range(5)])
        assert sensor.drain() == [] and sensor.latest() == taken[-1]
