"""Byte transports for the sensor board: a pseudo-terminal and a TCP port.

Both are non-blocking and polled by the SITL's event loop through ``fds()`` and
``read(fd)``; ``write`` never blocks (bytes nobody can take are dropped, as on a UART with
nobody listening).

- ``PtyPort``: ``path`` is the slave device (``/dev/pts/N``); open it with pyserial at 9600 8N1
  as you would ``/dev/ttyUSB0``. The slave is kept open here so the port survives clients
  coming and going; when nobody reads, what piles up beyond ``STALE_BYTES`` is flushed, so a
  new client sees at most a few seconds of old lines.
- ``TcpPort``: the project's one TCP server (``sitl.transports.TcpServer``) on ``host:port``
  (port 0 picks a free one; see ``address``); each client gets every byte written (queued whole,
  never a partial line) and may send commands (pyserial: ``socket://host:port``).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import fcntl
import os
import struct
import termios
import time
import tty
from collections.abc import Callable
from pathlib import Path
from typing import TextIO
from urllib.parse import urlparse

from sitl.ezo import EzoEc
from sitl.faults import FaultInjector, garbage_line
from sitl.transports import TcpServer

STALE_BYTES = 256


class PtyPort:
    def __init__(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave, termios.TCSANOW)
        attrs = termios.tcgetattr(self._slave)
        attrs[4] = attrs[5] = termios.B9600  # ispeed, ospeed: 9600 8N1 as the EZO's UART
        termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self.dropped_bytes = 0

    @property
    def url(self) -> str:
        return self.path

    def fds(self) -> list[int]:
        return [self._master]

    def read(self, fd: int) -> bytes:
        try:
            return os.read(self._master, 4096)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError as exc:  # EIO when no client has the slave open: nothing to read
            if exc.errno == errno.EIO:
                return b""
            raise

    def pending_bytes(self) -> int:
        """Bytes written but not yet read by the client."""
        raw = fcntl.ioctl(self._slave, termios.FIONREAD, b"\0\0\0\0")
        return struct.unpack("i", raw)[0]

    def write(self, data: bytes) -> None:
        if self.pending_bytes() > STALE_BYTES:
            termios.tcflush(self._slave, termios.TCIFLUSH)
        try:
            sent = os.write(self._master, data)
        except (BlockingIOError, InterruptedError):
            sent = 0
        self.dropped_bytes += len(data) - sent

    def close(self) -> None:
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class TcpPort(TcpServer):
    """The probe on TCP: every client gets every byte written and may send commands."""

    def __init__(self, host: str = "127.0.0.1", port: int = 5760) -> None:
        super().__init__(host, port)

    @property
    def url(self) -> str:
        return f"tcp://{self.address[0]}:{self.address[1]}"

    def write(self, data: bytes) -> None:
        self.send(data)


def open_sensor_port(spec: str) -> PtyPort | TcpPort:
    """``pty`` or ``tcp://host:port`` (port 0: any free port)."""
    if spec == "pty":
        return PtyPort()
    url = urlparse(spec)
    if url.scheme == "tcp" and url.hostname and url.port is not None:
        return TcpPort(url.hostname, url.port)
    raise ValueError(f"sensor output must be 'pty' or 'tcp://host:port', got {spec!r}")


PROBE_COLUMNS = ("time_s", "wall_unix_s", "value_uScm", "sent", "fault")


class ProbeLog:
    """Every reading the sensor board emits, as CSV (``probe.csv``), one row per reading, flushed as it
    is written: the sim time, the wall clock (Unix s), the value as the line carried it, whether it
    went out as a reading (1) or a fault dropped it (0: silent, disconnect) or garbled it (0: garbage),
    and the probe fault in force ("" for none; "stuck": sent, with the frozen value)."""

    def __init__(self, path: str | Path, wall: Callable[[], float] = time.time) -> None:
        self._file: TextIO = Path(path).open("w", newline="")
        self._rows = csv.writer(self._file)
        self._wall = wall
        self._rows.writerow(PROBE_COLUMNS)
        self._file.flush()

    def row(self, time_s: float, value: str, sent: bool, fault: str | None) -> None:
        self._rows.writerow((f"{time_s:.3f}", f"{self._wall():.3f}", value, int(sent), fault or ""))
        self._file.flush()

    def close(self) -> None:
        self._file.close()


class SensorBoard:
    """The boat's sensor board: an EZO-EC protocol engine behind a byte transport.

    The event loop calls ``on_readable(fd, time_s)`` when one of ``fds()`` is readable and
    ``poll(time_s)`` on every turn; both take the sim time. With a ``FaultInjector``, its probe
    faults act here: "silent" (the board says nothing and ignores commands), "garbage" (every
    line it sends is replaced by random bytes of the same length), "disconnect" (TCP clients
    are dropped and new ones closed at once; on a pty: silent); "stuck" freezes the value in
    the reading function (``FaultInjector.stuck_reading``). ``readings_sent`` counts the
    readings that went out as readings (what a client could have received); ``log`` (a
    :class:`ProbeLog`) records every reading the device emitted and what became of it."""

    def __init__(self, port: PtyPort | TcpPort, device: EzoEc, faults: FaultInjector | None = None,
                 log: ProbeLog | None = None) -> None:
        self.port = port
        self.device = device
        self.faults = faults
        self.log = log
        self._garbage_rng = faults.generator("probe/garbage") if faults is not None else None
        self.readings_sent = 0

    def _mode(self) -> str | None:
        return self.faults.probe_mode if self.faults is not None else None

    def fds(self) -> list[int]:
        return self.port.fds()

    def on_readable(self, fd: int, time_s: float) -> None:
        data = self.port.read(fd)
        mode = self._mode()
        if mode == "disconnect" and isinstance(self.port, TcpPort):
            self.port.disconnect()  # also a client that connected just now
            return
        if data and mode not in ("silent", "disconnect"):
            self._send(self.device.feed(data, time_s), time_s, mode)

    def poll(self, time_s: float) -> None:
        out = self.device.poll(time_s)  # the device keeps its schedule whatever happens to the line
        mode = self._mode()
        if mode == "disconnect" and isinstance(self.port, TcpPort) and self.port.clients:
            self.port.disconnect()
        if out:
            self._send(out, time_s, mode)
        elif isinstance(self.port, TcpPort) and mode not in ("silent", "disconnect"):
            self.port.flush()  # what a slow client could not take yet

    def _send(self, data: bytes, time_s: float, mode: str | None) -> None:
        """What the device says, through the probe fault in force (``mode``), to the port and the log."""
        if not data:
            return
        lines = data.split(b"\r")[:-1]
        values = [v for v in map(_reading_value, lines) if v is not None]
        sent = mode in (None, "stuck")
        if self.log is not None:
            for value in values:
                self.log.row(time_s, value, sent, mode)
        if mode in ("silent", "disconnect"):
            return
        if mode == "garbage":
            data = b"".join(garbage_line(self._garbage_rng, len(line) + 1) for line in lines)
        else:
            self.readings_sent += len(values)
        self.port.write(data)

    def close(self) -> None:
        self.port.close()
        if self.log is not None:
            self.log.close()


def _reading_value(line: bytes) -> str | None:
    """The EC field of a reading line, as sent; None for any other line."""
    first = line.split(b",")[0]
    try:
        float(first)
    except ValueError:
        return None
    return first.decode("ascii")
