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
import errno
import fcntl
import os
import struct
import termios
import tty
from urllib.parse import urlparse

from sitl.ezo import EzoEc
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


class SensorBoard:
    """The boat's sensor board: an EZO-EC protocol engine behind a byte transport.

    The event loop calls ``on_readable(fd, time_s)`` when one of ``fds()`` is readable and
    ``poll(time_s)`` on every turn; both take the sim time."""

    def __init__(self, port: PtyPort | TcpPort, device: EzoEc) -> None:
        self.port = port
        self.device = device

    def fds(self) -> list[int]:
        return self.port.fds()

    def on_readable(self, fd: int, time_s: float) -> None:
        data = self.port.read(fd)
        if data:
            reply = self.device.feed(data, time_s)
            if reply:
                self.port.write(reply)

    def poll(self, time_s: float) -> None:
        out = self.device.poll(time_s)
        if out:
            self.port.write(out)
        elif isinstance(self.port, TcpPort):
            self.port.flush()  # what a slow client could not take yet

    def close(self) -> None:
        self.port.close()
