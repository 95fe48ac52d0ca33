"""The conductivity probe over a serial link: Atlas Scientific EZO-EC (UART mode).

The EZO-EC speaks CR-terminated ASCII at 9600 8N1. In continuous mode it sends one reading
line per period (``1238.49`` or, with more outputs enabled, ``EC,TDS,SAL,SG``); commands get
``*OK`` or ``*ER``, queries ``?X,...``, and status tokens (``*RE``, ``*SL``, ``*WA`` ...) may
appear at any time, interleaved with readings. This port reads in a background thread,
queues every reading (stamped on the mission clock, and with the boat's position, on arrival)
until the search drains it, and turns it into tracer concentration above the clean-water
baseline; it resynchronises on the next CR after garbage, counts what it drops, and reports
a sensor that has gone silent. Works with any pyserial URL: a device path (``/dev/ttyUSB0``),
``socket://host:port``, ``rfc2217://``, ``loop://``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import serial

from autonomy.field import Probe
from autonomy.ports import Point, Sample

MAX_LINE_BYTES = 96  # longer than any EZO line: a stream without CRs is garbage


@dataclass
class SensorStats:
    readings: int = 0
    bad_lines: int = 0   # not a reading, a reply or a status token: dropped
    errors: int = 0      # *ER replies
    replies: int = 0     # *OK, ?X,... and status tokens


class EzoConductivitySensor:
    """A :class:`autonomy.ports.ConductivitySensor` on an EZO-EC serial link.

    ``clock`` is the mission clock (the vehicle's ``time_s``): samples are stamped with it on
    arrival, and with ``position()`` (the vehicle's ``position_m``) when it is given. The probe's link
    is not the autopilot's: readings keep coming, and keep being queued, through a MAVLink outage.
    Readings are converted with the field's probe calibration
    (:meth:`autonomy.field.Probe.concentration_gpm3`) and clipped at zero: the probe cannot tell
    tracer from noise below the baseline.
    """

    def __init__(self, url: str, *, clock: Callable[[], float], calibration: Probe, baudrate: int = 9600,
                 silent_after_s: float = 3.0, configure: bool = True,
                 position: Callable[[], Point] | None = None) -> None:
        self.url = url
        self._clock = clock
        self._position = position
        self._queue: list[Sample] = []
        self.calibration = calibration
        self._silent_after_s = silent_after_s
        self._configure = configure
        self._baudrate = baudrate
        self._lock = threading.Lock()
        self._latest: Sample | None = None
        self._latest_raw_uScm: float | None = None
        self._started_at: float | None = None
        self._enable_continuous = False
        self.stats = SensorStats()
        self._stop = threading.Event()
        self._port: serial.SerialBase | None = None
        self._thread: threading.Thread | None = None

    # -- lifecycle -------------------------------------------------------------------------------
    def start(self, timeout_s: float = 5.0) -> EzoConductivitySensor:
        try:
            self._port = serial.serial_for_url(self.url, baudrate=self._baudrate, timeout=0.1,
                                               write_timeout=timeout_s)
        except (serial.SerialException, ValueError) as exc:
            raise ConnectionError(f"conductivity sensor at {self.url!r}: cannot open: {exc}") from None
        self._started_at = self._clock()
        self._thread = threading.Thread(target=self._run, name="ezo-reader", daemon=True)
        self._thread.start()
        if self._configure:
            self.send("C,?")  # the reply tells whether continuous mode is on; see _handle_reply
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self._port is not None:
            self._port.close()

    def __enter__(self) -> EzoConductivitySensor:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def send(self, command: str) -> None:
        """Send one command line (CR added)."""
        if self._port is None:
            raise RuntimeError("sensor not started")
        self._port.write(command.encode("ascii") + b"\r")

    # -- the port ----------------------------------------------------------------------------------
    def latest(self) -> Sample | None:
        with self._lock:
            return self._latest

    def drain(self) -> list[Sample]:
        with self._lock:
            taken, self._queue = self._queue, []
        return taken

    @property
    def latest_raw_uScm(self) -> float | None:
        """The newest reading as the probe reported it (absolute conductivity)."""
        with self._lock:
            return self._latest_raw_uScm

    def is_silent(self) -> bool:
        """No reading for ``silent_after_s`` of mission time (since start, or since the last one)."""
        now = self._clock()
        with self._lock:
            last = self._latest.time_s if self._latest is not None else self._started_at
        return last is not None and now - last > self._silent_after_s

    # -- reading -----------------------------------------------------------------------------------
    def _run(self) -> None:
        buffer = b""
        discarding = False  # after an over-long run: drop everything up to the next CR
        while not self._stop.is_set():
            try:
                # what is waiting, or block for one byte: a fixed-size read would wait for the timeout
                # and hand over the lines of a whole 0.1 s of wall time at once, stamped alike
                chunk = self._port.read(max(1, self._port.in_waiting))
            except (serial.SerialException, OSError):
                if self._stop.is_set():
                    return
                self._stop.wait(0.2)  # unplugged or reset: keep trying, is_silent() tells the mission
                continue
            if not chunk:
                continue
            buffer += chunk.replace(b"\n", b"\r")
            *lines, buffer = buffer.split(b"\r")
            for line in lines:
                if discarding:
                    discarding = False
                elif line:
                    self.handle_line(line)
            if len(buffer) > MAX_LINE_BYTES:
                if not discarding:
                    with self._lock:
                        self.stats.bad_lines += 1
                discarding, buffer = True, b""
            if self._enable_continuous:
                self._enable_continuous = False
                self.send("C,1")

    def handle_line(self, raw: bytes) -> None:
        """Classify one CR-terminated line (without the CR) and keep what it says."""
        try:
            line = raw.decode("ascii").strip()
        except UnicodeDecodeError:
            line = ""
        with self._lock:
            if line.startswith("*"):
                self.stats.replies += 1
                if line.startswith("*ER"):
                    self.stats.errors += 1
                return
            if line.startswith("?"):
                self.stats.replies += 1
                self._handle_reply(line)
                return
            try:
                ec = float(line.split(",")[0])
            except ValueError:
                self.stats.bad_lines += 1
                return
            if not 0.0 <= ec < 1e7:  # NaN, negative or beyond the probe's range
                self.stats.bad_lines += 1
                return
            self.stats.readings += 1
            self._latest_raw_uScm = ec
            where = None if self._position is None else self._position()
            self._latest = Sample(self._clock(), max(0.0, self.calibration.concentration_gpm3(ec)), where)
            self._queue.append(self._latest)

    def _handle_reply(self, line: str) -> None:
        # "?C,0": continuous mode is off, so switch it on; any other rate the board runs is left alone
        if self._configure and line.upper().replace(" ", "") == "?C,0":
            self._enable_continuous = True
