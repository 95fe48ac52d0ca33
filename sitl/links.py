"""MAVLink byte transports (UDP and TCP) and the .tlog recorder.

URLs are MAVSDK's: ``udpout://host:port`` (we talk first, to a listener such as MAVSDK's
``udpin://0.0.0.0:14540`` or QGroundControl on 14550), ``udpin://host:port`` (we listen and
answer whoever spoke last), ``tcpin://host:port`` (we listen; a new client replaces the old)
and ``tcpout://host:port`` (we connect, and reconnect when the peer goes away).

Every transport is non-blocking: ``fds()`` for the event loop's ``select``, ``read(fd)``
returning raw bytes, ``send(data)`` that drops what the socket cannot take.
"""

from __future__ import annotations

import contextlib
import socket
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO
from urllib.parse import urlparse

SCHEMES = ("udpin", "udpout", "tcpin", "tcpout")


@dataclass(frozen=True)
class LinkUrl:
    scheme: str
    host: str
    port: int

    @classmethod
    def parse(cls, url: str) -> LinkUrl:
        parsed = urlparse(url)
        try:
            port = parsed.port
        except ValueError:
            port = None
        if parsed.scheme not in SCHEMES or port is None or (parsed.scheme.endswith("out") and not parsed.hostname):
            raise ValueError(f"MAVLink URL must be one of {', '.join(s + '://host:port' for s in SCHEMES)}; "
                             f"got {url!r}")
        return cls(parsed.scheme, parsed.hostname or "0.0.0.0", port)

    def __str__(self) -> str:
        return f"{self.scheme}://{self.host}:{self.port}"


class UdpLink:
    """``udpout``: send to a fixed peer, accept from anyone. ``udpin``: bind, answer the last sender.

    A udpout peer given by name (a container's service name) is resolved when the link opens
    and, while that fails, again once a second. ``bind`` is the local address of a udpout
    link's own socket (default: 127.0.0.1 for a loopback peer, else all interfaces)."""

    datagram = True  # each read is whole frames: the parser restarts at every datagram
    RESOLVE_RETRY_S = 1.0

    def __init__(self, url: LinkUrl, bind: str | None = None) -> None:
        self.url = url
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self.peer: tuple[str, int] | None = None
        self._next_resolve_s = 0.0
        if url.scheme == "udpin":
            self._sock.bind((url.host, url.port))
        else:
            if bind is None:
                bind = "127.0.0.1" if url.host in ("127.0.0.1", "localhost") else "0.0.0.0"
            self._sock.bind((bind, 0))
            self._resolve()
        self.local_address = self._sock.getsockname()[:2]
        self.dropped = 0
        self.reconnected = False  # streams only

    def _resolve(self) -> None:
        try:
            host = socket.gethostbyname(self.url.host)
        except OSError:  # not resolvable (yet): try again later
            return
        self.peer = (host, self.url.port)

    def fds(self) -> list[int]:
        return [self._sock.fileno()]

    def read(self, fd: int) -> bytes:
        try:
            data, addr = self._sock.recvfrom(65535)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:  # ICMP port unreachable from an earlier send: nobody listens yet
            return b""
        if self.url.scheme == "udpin":
            self.peer = addr[:2]
        return data

    def maintain(self, wall_s: float) -> None:
        """udpout: retry resolving a peer name that did not resolve."""
        if self.url.scheme == "udpout" and self.peer is None and wall_s >= self._next_resolve_s:
            self._next_resolve_s = wall_s + self.RESOLVE_RETRY_S
            self._resolve()

    def send(self, data: bytes) -> None:
        if self.peer is None:
            return
        try:
            self._sock.sendto(data, self.peer)
        except OSError:  # buffer full or nobody listening (ECONNREFUSED): a radio would lose it too
            self.dropped += 1

    def close(self) -> None:
        self._sock.close()


class TcpLink:
    """``tcpin``: one client at a time (a new one replaces the old). ``tcpout``: connect, retry."""

    RETRY_S = 1.0
    MAX_BACKLOG = 1 << 16
    datagram = False

    def __init__(self, url: LinkUrl, wall_s: float = 0.0) -> None:
        self.url = url
        self._server: socket.socket | None = None
        self._conn: socket.socket | None = None
        self._next_try_s = wall_s
        self._out = bytearray()
        self.dropped = 0
        self.reconnected = False  # set when a new stream starts; the owner resets its parser
        if url.scheme == "tcpin":
            self._server = socket.create_server((url.host, url.port))
            self._server.setblocking(False)
            self.local_address = self._server.getsockname()[:2]
        else:
            self.local_address = ("", 0)

    def fds(self) -> list[int]:
        fds = [self._server.fileno()] if self._server is not None else []
        if self._conn is not None:
            fds.append(self._conn.fileno())
        return fds

    def maintain(self, wall_s: float) -> None:
        """Write any backlog; tcpout: (re)connect when disconnected, at most once a second."""
        self.flush()
        if self.url.scheme != "tcpout" or self._conn is not None or wall_s < self._next_try_s:
            return
        self._next_try_s = wall_s + self.RETRY_S
        try:
            conn = socket.create_connection((self.url.host, self.url.port), timeout=0.2)
        except OSError:
            return
        self._adopt(conn)

    def _adopt(self, conn: socket.socket) -> None:
        if self._conn is not None:
            self._conn.close()
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._conn = conn
        self._out.clear()
        self.reconnected = True

    def read(self, fd: int) -> bytes:
        if self._server is not None and fd == self._server.fileno():
            with contextlib.suppress(BlockingIOError, InterruptedError):
                conn, _ = self._server.accept()
                self._adopt(conn)
            return b""
        if self._conn is None:
            return b""
        try:
            data = self._conn.recv(65536)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:
            data = b""
        if not data:
            self._conn.close()
            self._conn = None
            self._out.clear()
        return data

    def send(self, data: bytes) -> None:
        """Queue whole frames (never a partial one) and write what the socket takes."""
        if self._conn is None:
            return
        if len(self._out) + len(data) > self.MAX_BACKLOG:
            self.dropped += 1
        else:
            self._out += data
        self.flush()

    def flush(self) -> None:
        if self._conn is None or not self._out:
            return
        try:
            sent = self._conn.send(self._out)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._conn.close()
            self._conn = None
            return
        del self._out[:sent]

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
        if self._server is not None:
            self._server.close()


def open_link(url: str, wall_s: float = 0.0, bind: str | None = None) -> UdpLink | TcpLink:
    """A transport for a MAVSDK-style URL; ``bind``: the local address of udpout sockets."""
    parsed = LinkUrl.parse(url)
    return UdpLink(parsed, bind) if parsed.scheme.startswith("udp") else TcpLink(parsed, wall_s)


class TlogWriter:
    """A MAVLink telemetry log: each record is a big-endian uint64 of UNIX microseconds
    followed by one raw MAVLink frame (the format of MAVProxy/QGroundControl ``.tlog``,
    read by ``mavlogdump.py``)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: BinaryIO | None = self.path.open("wb")
        self.records = 0

    def write(self, frame: bytes, unix_s: float) -> None:
        if self._file is None:
            return
        self._file.write(struct.pack(">Q", int(unix_s * 1e6)) + frame)
        self.records += 1

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
