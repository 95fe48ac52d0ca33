"""The conductivity probe model and the EZO-EC emulator, down to pyserial on a pty and TCP."""

from __future__ import annotations

import math
import select
import threading
import time

import numpy as np
import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st

from sitl.ezo import EzoEc
from sitl.probe import C35_15_uScm, ConductivityProbe, SensorSpec, salinity_psu, specific_gravity
from sitl.serial_ports import PtyPort, SensorBoard, TcpPort, open_sensor_port

SENSOR = SensorSpec(depth_m=0.5, rate_hz=2.0, baseline_uScm=45.0, uScm_per_gpm3=2.0, noise_std_uScm=0.5,
                    response_time_s=0.5, resolution_uScm=0.01)


# --------------------------------------------------------------------------- probe model


def test_step_response_is_the_exact_first_order_lag_whatever_the_steps():
    quiet = SensorSpec(depth_m=0.5, rate_hz=2.0, baseline_uScm=45.0, noise_std_uScm=0.0, response_time_s=0.5)
    one, many = (ConductivityProbe(quiet, np.random.default_rng(0)) for _ in range(2))
    one.expose(0.0, 10.0)
    many.expose(0.0, 10.0)
    for t in np.linspace(0.01, 1.0, 100):
        many.expose(float(t), 10.0)
    one.expose(1.0, 10.0)
    expected = 45.0 + 20.0 * (1.0 - math.exp(-1.0 / 0.5))
    assert one.lagged_uScm == pytest.approx(expected, rel=1e-12)
    assert many.lagged_uScm == pytest.approx(expected, rel=1e-12)


def test_zero_response_time_follows_at_once():
    probe = ConductivityProbe(SensorSpec(0.5, 2.0, 45.0, noise_std_uScm=0.0, response_time_s=0.0),
                              np.random.default_rng(0))
    probe.expose(0.1, 3.0)
    assert probe.read() == pytest.approx(51.0)


def test_noise_statistics_quantisation_and_seeding():
    probe = ConductivityProbe(SENSOR, np.random.default_rng(7), concentration_gpm3=5.0)
    reads = np.array([probe.read() for _ in range(20000)])
    assert reads.mean() == pytest.approx(55.0, abs=0.02)
    assert reads.std() == pytest.approx(0.5, rel=0.03)
    assert np.allclose(np.round(reads / 0.01) * 0.01, reads, atol=1e-9)
    again = ConductivityProbe(SENSOR, np.random.default_rng(7), concentration_gpm3=5.0)
    assert [again.read() for _ in range(5)] == list(reads[:5])


def test_time_must_not_run_backwards():
    probe = ConductivityProbe(SENSOR, np.random.default_rng(0), time_s=5.0)
    with pytest.raises(ValueError, match="backwards"):
        probe.expose(4.0, 0.0)


def test_salinity_pss78():
    rt25 = 0.6766097 + 2.00564e-2 * 25 + 1.104259e-4 * 25**2 - 6.9698e-7 * 25**3 + 1.0031e-9 * 25**4
    assert salinity_psu(C35_15_uScm * rt25) == pytest.approx(35.0, abs=1e-4)
    assert salinity_psu(C35_15_uScm, 15.0) == pytest.approx(35.0, abs=1e-4)
    assert salinity_psu(0.0) == pytest.approx(0.0, abs=1e-9)
    values = [salinity_psu(c) for c in (10.0, 45.0, 150.0, 1000.0, 5000.0, 50000.0)]
    assert values == sorted(values) and 0.01 < values[1] < 0.04
    assert specific_gravity(35.0) == pytest.approx(1.0266, abs=1e-3)


# --------------------------------------------------------------------------- protocol engine


def make_ezo(value=45.0):
    return EzoEc(lambda: value, default_interval_s=0.5)


def lines(data: bytes) -> list[str]:
    return [x for x in data.decode().split("\r") if x]


def test_continuous_readings_at_the_default_rate():
    ezo = make_ezo()
    out = [lines(ezo.poll(t / 10)) for t in range(1, 31)]
    times = [i for i, o in enumerate(out, start=1) if o]
    assert times == [5, 10, 15, 20, 25, 30] and out[4] == ["45.00"]


def test_continuous_control_and_query():
    ezo = make_ezo()
    assert lines(ezo.feed(b"C,?\r", 0.0)) == ["?C,1", "*OK"]
    assert lines(ezo.feed(b"C,0\r", 0.0)) == ["*OK"]
    assert ezo.poll(10.0) == b"" and lines(ezo.feed(b"C,?\r", 10.0)) == ["?C,0", "*OK"]
    assert lines(ezo.feed(b"C,3\r", 10.0)) == ["*OK"]
    assert ezo.poll(12.9) == b"" and lines(ezo.poll(13.0)) == ["45.00"]
    assert lines(ezo.feed(b"C,?\r", 13.0)) == ["?C,3", "*OK"]
    assert lines(ezo.feed(b"C,100\r", 13.0)) == ["*ER"]


def test_single_reading_comes_after_600_ms_then_ok():
    ezo = make_ezo(123.456)
    ezo.feed(b"C,0\r", 0.0)
    assert ezo.feed(b"R\r", 1.0) == b""
    assert ezo.poll(1.5) == b""
    assert lines(ezo.poll(1.6)) == ["123.46", "*OK"]


def test_output_fields():
    ezo = make_ezo(1238.49)
    ezo.feed(b"C,0\r", 0.0)
    for f in ("TDS", "S", "SG"):
        assert lines(ezo.feed(f"O,{f},1\r".encode(), 0.0)) == ["*OK"]
    assert lines(ezo.feed(b"O,?\r", 0.0)) == ["?O,EC,TDS,S,SG", "*OK"]
    ezo.feed(b"R\r", 0.0)
    ec, tds, sal, sg = lines(ezo.poll(1.0))[0].split(",")
    assert ec == "1238.49" and tds == "669" and 0.55 < float(sal) < 0.70 and sg == "1.000"
    assert lines(ezo.feed(b"O,EC,0\r", 1.0)) == ["*OK"]
    assert lines(ezo.feed(b"O,?\r", 1.0)) == ["?O,TDS,S,SG", "*OK"]
    assert lines(ezo.feed(b"O,XX,1\r", 1.0)) == ["*ER"]


@pytest.mark.parametrize(("cmd", "query", "answer"), [
    ("T,18.5", "T,?", "?T,18.5"), ("K,10", "K,?", "?K,10.0"), ("TDS,0.5", "TDS,?", "?TDS,0.50"),
    ("Name,probe_1", "Name,?", "?Name,probe_1"), ("L,0", "L,?", "?L,0"), ("Plock,1", "Plock,?", "?Plock,1"),
    ("Cal,dry", "Cal,?", "?Cal,0"), ("Cal,1413", "Cal,?", "?Cal,1"),
])
def test_settings_round_trip(cmd, query, answer):
    ezo = make_ezo()
    assert lines(ezo.feed(f"{cmd}\r".encode(), 0.0)) == ["*OK"]
    assert lines(ezo.feed(f"{query}\r".encode(), 0.0)) == [answer, "*OK"]


def test_two_point_calibration_info_status_and_errors():
    ezo = make_ezo()
    for cmd in (b"Cal,dry\r", b"Cal,low,12880\r", b"Cal,high,80000\r"):
        assert lines(ezo.feed(cmd, 0.0)) == ["*OK"]
    assert lines(ezo.feed(b"cal,?\r", 0.0)) == ["?Cal,2", "*OK"]
    assert lines(ezo.feed(b"Cal,clear\r", 0.0)) == ["*OK"]
    assert lines(ezo.feed(b"Cal,?\r", 0.0)) == ["?Cal,0", "*OK"]
    assert lines(ezo.feed(b"i\r", 0.0)) == ["?i,EC,2.16", "*OK"]
    assert lines(ezo.feed(b"Status\r", 0.0)) == ["?Status,P,5.04", "*OK"]
    for bad in (b"XYZ\r", b"K,20\r", b"T,abc\r", b"R,1\r", b"Baud,1234\r", b"Name,bad name!\r"):
        assert lines(ezo.feed(bad, 0.0)) == ["*ER"], bad


def test_response_codes_off_and_line_handling():
    ezo = make_ezo()
    assert lines(ezo.feed(b"*OK,0\r", 0.0)) == []
    assert lines(ezo.feed(b"*OK,?\r", 0.0)) == ["?*OK,0"]
    assert ezo.feed(b"XYZ\r", 0.0) == b"" and ezo.feed(b"C,0\r", 0.0) == b""
    assert lines(ezo.feed(b"*OK,1\r\n", 0.0)) == ["*OK"]  # CRLF hosts work
    assert lines(ezo.feed(b"C", 0.0) + ezo.feed(b",?", 0.0) + ezo.feed(b"\r", 0.0)) == ["?C,0", "*OK"]
    assert lines(ezo.feed(b"x" * 100 + b"\r", 0.0)) == ["*ER"]


def test_sleep_wake_baud_and_factory():
    ezo = make_ezo()
    assert lines(ezo.feed(b"Sleep\r", 0.0)) == ["*SL"]
    assert ezo.poll(5.0) == b""
    assert lines(ezo.feed(b"i\r", 5.0)) == ["*WA", "?i,EC,2.16", "*OK"]
    assert lines(ezo.feed(b"Baud,38400\r", 5.0)) == ["*OK", "*RS", "*RE"]
    ezo.feed(b"C,0\r", 5.0)
    ezo.feed(b"O,TDS,1\r", 5.0)
    assert lines(ezo.feed(b"Factory\r", 5.0)) == ["*OK", "*RS", "*RE"]
    assert lines(ezo.feed(b"C,?\r", 5.0)) == ["?C,1", "*OK"]
    assert lines(ezo.feed(b"O,?\r", 5.0)) == ["?O,EC", "*OK"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=40), max_size=10))
def test_garbage_never_breaks_the_engine(chunks):
    ezo = make_ezo()
    for i, chunk in enumerate(chunks):
        ezo.feed(chunk, i * 0.1)
        ezo.poll(i * 0.1)
    ezo.feed(b"\r", 10.0)  # end whatever half line is pending
    assert lines(ezo.feed(b"*OK,1\r", 10.0)) in (["*OK"], ["*WA", "*OK"])
    assert lines(ezo.feed(b"i\r", 10.0)) == ["?i,EC,2.16", "*OK"]


# --------------------------------------------------------------------------- transports + pyserial


class Pump:
    """Runs a SensorBoard in a thread, with sim time = wall time since start."""

    def __init__(self, board: SensorBoard):
        self.board, self._stop = board, threading.Event()
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            fds = self.board.fds()
            readable, _, _ = select.select(fds, [], [], 0.01)
            now = time.monotonic() - self._t0
            for fd in readable:
                self.board.on_readable(fd, now)
            self.board.poll(now)

    def close(self):
        self._stop.set()
        self._thread.join(2.0)
        self.board.close()


def ezo_session(ser: serial.SerialBase):
    """Exercise the emulator as a host would; returns what was observed."""
    ser.reset_input_buffer()
    readings = [ser.read_until(b"\r") for _ in range(3)]  # continuous at 2 Hz
    ser.write(b"C,0\r")
    deadline = time.monotonic() + 3.0
    seen = b""
    while b"*OK\r" not in seen and time.monotonic() < deadline:  # lines may interleave with the answer
        seen += ser.read_until(b"\r")
    ser.write(b"i\r")
    info = [ser.read_until(b"\r"), ser.read_until(b"\r")]
    ser.write(b"R\r")
    single = [ser.read_until(b"\r"), ser.read_until(b"\r")]
    ser.write(b"XYZ\r")
    error = ser.read_until(b"\r")
    return readings, info, single, error


def check_session(readings, info, single, error):
    assert all(r.endswith(b"\r") and float(r) == pytest.approx(47.5) for r in readings), readings
    assert info == [b"?i,EC,2.16\r", b"*OK\r"]
    assert float(single[0]) == pytest.approx(47.5) and single[1] == b"*OK\r"
    assert error == b"*ER\r"


def test_pyserial_on_a_pty_like_dev_ttyusb0():
    board = SensorBoard(PtyPort(), make_ezo(47.5))
    assert board.port.path.startswith("/dev/")
    pump = Pump(board)
    try:
        with serial.Serial(board.port.path, 9600, bytesize=8, parity="N", stopbits=1, timeout=2.0) as ser:
            check_session(*ezo_session(ser))
    finally:
        pump.close()


def test_pyserial_over_tcp():
    board = SensorBoard(open_sensor_port("tcp://127.0.0.1:0"), make_ezo(47.5))
    host, port = board.port.address
    pump = Pump(board)
    try:
        with serial.serial_for_url(f"socket://{host}:{port}", timeout=2.0) as ser:
            check_session(*ezo_session(ser))
        # a second client after the first left
        with serial.serial_for_url(f"socket://{host}:{port}", timeout=2.0) as ser:
            ser.write(b"i\r")
            assert ser.read_until(b"\r") == b"?i,EC,2.16\r"
    finally:
        pump.close()


def test_pty_flushes_what_nobody_reads():
    port = PtyPort()
    try:
        for _ in range(200):
            port.write(b"45.00\r")
        assert port.pending_bytes() <= 256 + 6 and port.dropped_bytes == 0
    finally:
        port.close()


def test_bad_sensor_spec():
    with pytest.raises(ValueError, match="'pty' or 'tcp://host:port'"):
        open_sensor_port("udp://1.2.3.4:5")
    assert isinstance(open_sensor_port("tcp://127.0.0.1:0"), TcpPort)
