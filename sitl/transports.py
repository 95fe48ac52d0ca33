"""Non-blocking byte transports of the SITL: UDP for MAVLink, one TCP server and client for
MAVLink (``tcpin``/``tcpout``) and for the probe's TCP port; and ``free_port``.

MAVLink URLs are MAVSDK's: ``udpout://host:port`` (we talk first, to a listener such as
MAVSDK's ``udpin://0.0.0.0:14540`` or QGroundControl on 14550), ``udpin://host:port`` (we
listen and answer whoever spoke last), ``tcpin://host:port`` (we listen; a new client
replaces the old) and ``tcpout://host:port`` (we connect, and reconnect when the peer goes
away).

Every transport is non-blocking: ``fds()`` for the event loop's ``select``, ``read(fd)``
returning raw bytes (``b""`` when nothing is there), ``send(data)`` that never blocks,
``maintain(wall_s)`` every loop turn, and ``due_inbound(wall_s)``: what arrived earlier and is
due now (only a delaying transport, ``sitl.faulty_link.FaultyLink``, holds anything back). A TCP
stream queues whole chunks (never a partial MAVLink frame or probe line) up to
``TcpStream.MAX_BACKLOG`` and drops, counted, what does not fit.
"""

from __future__ import annotations

import contextlib
import socket
from dataclasses import dataclass
from urllib.parse import urlparse

SCHEMES = ("udpin", "udpout", "tcpin", "tcpout")


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port on 127.0.0.1 that was free a moment ago (UDP by default; ``socket.SOCK_STREAM`` for TCP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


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

    def due_inbound(self, wall_s: float) -> list[bytes]:
        return []

    def send(self, data: bytes) -> None:
        if self.peer is None:
            return
        try:
            self._sock.sendto(data, self.peer)
        except OSError:  # buffer full or nobody listening (ECONNREFUSED): a radio would lose it too
            self.dropped += 1

    def close(self) -> None:
        self._sock.close()


class TcpStream:
    """One connected, non-blocking TCP socket with a write queue of whole chunks."""

    MAX_BACKLOG = 1 << 16

    def __init__(self, conn: socket.socket) -> None:
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock = conn
        self.fd = conn.fileno()
        self.open = True
        self.dropped = 0  # chunks that did not fit in the backlog
        self._out = bytearray()

    def recv(self) -> bytes:
        """What arrived; ``b""`` if nothing did. A closed peer closes the stream (``open`` False)."""
        try:
            data = self.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:
            data = b""
        if not data:
            self.close()
        return data

    def send(self, data: bytes) -> None:
        if not self.open:
            return
        if len(self._out) + len(data) > self.MAX_BACKLOG:
            self.dropped += 1
        else:
            self._out += data
        self.flush()

    def flush(self) -> None:
        if not self.open or not self._out:
            return
        try:
            sent = self.sock.send(self._out)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self.close()
            return
        del self._out[:sent]

    def close(self) -> None:
        if self.open:
            self.open = False
            self._out.clear()
            self.sock.close()


class TcpServer:
    """A listening socket and its clients; ``max_clients`` 1: a new client replaces the old.

    ``read(fd)`` accepts on the listening socket (returning ``b""``) or reads a client;
    ``send`` goes to every client; ``accepted`` counts the clients taken in."""

    def __init__(self, host: str, port: int, max_clients: int | None = None) -> None:
        self._server = socket.create_server((host, port))
        self._server.setblocking(False)
        self.address = self._server.getsockname()[:2]
        self.max_clients = max_clients
        self.clients: dict[int, TcpStream] = {}
        self.accepted = 0

    def fds(self) -> list[int]:
        return [self._server.fileno(), *self.clients]

    def read(self, fd: int) -> bytes:
        if fd == self._server.fileno():
            with contextlib.suppress(BlockingIOError, InterruptedError):
                conn, _ = self._server.accept()
                if self.max_clients is not None and len(self.clients) >= self.max_clients:
                    self.disconnect(next(iter(self.clients)))
                stream = TcpStream(conn)
                self.clients[stream.fd] = stream
                self.accepted += 1
            return b""
        stream = self.clients.get(fd)
        if stream is None:
            return b""
        data = stream.recv()
        if not stream.open:  # the client went away
            del self.clients[fd]
        return data

    def send(self, data: bytes) -> None:
        for fd, stream in list(self.clients.items()):
            stream.send(data)
            if not stream.open:
                del self.clients[fd]

    def flush(self) -> None:
        for stream in self.clients.values():
            stream.flush()

    def disconnect(self, fd: int | None = None) -> None:
        """Close one client (``fd``) or all of them; the server keeps listening."""
        for key in [fd] if fd is not None else list(self.clients):
            stream = self.clients.pop(key, None)
            if stream is not None:
                stream.close()

    @property
    def dropped(self) -> int:
        return sum(s.dropped for s in self.clients.values())

    def close(self) -> None:
        self.disconnect()
        self._server.close()


class TcpLink:
    """MAVLink over TCP. ``tcpin``: a ``TcpServer`` with one client at a time. ``tcpout``:
    connect, and retry once a second while disconnected. ``reconnected`` is set when a new
    stream starts (the owner resets its parser)."""

    RETRY_S = 1.0
    datagram = False

    def __init__(self, url: LinkUrl, wall_s: float = 0.0) -> None:
        self.url = url
        self._server = TcpServer(url.host, url.port, max_clients=1) if url.scheme == "tcpin" else None
        self._client: TcpStream | None = None
        self._next_try_s = wall_s
        self._accepted = 0
        self.reconnected = False
        self.local_address = self._server.address if self._server is not None else ("", 0)

    def fds(self) -> list[int]:
        if self._server is not None:
            return self._server.fds()
        return [self._client.fd] if self._client is not None and self._client.open else []

    @property
    def dropped(self) -> int:
        if self._server is not None:
            return self._server.dropped
        return self._client.dropped if self._client is not None else 0

    def maintain(self, wall_s: float) -> None:
        """Write any backlog; tcpout: (re)connect when disconnected, at most once a second."""
        if self._server is not None:
            self._server.flush()
            return
        if self._client is not None and self._client.open:
            self._client.flush()
            return
        if wall_s < self._next_try_s:
            return
        self._next_try_s = wall_s + self.RETRY_S
        try:
            conn = socket.create_connection((self.url.host, self.url.port), timeout=0.2)
        except OSError:
            return
        self._client = TcpStream(conn)
        self.reconnected = True

    def read(self, fd: int) -> bytes:
        if self._server is not None:
            data = self._server.read(fd)
            if self._server.accepted != self._accepted:
                self._accepted = self._server.accepted
                self.reconnected = True
            return data
        if self._client is None or not self._client.open:
            return b""
        return self._client.recv()

    def due_inbound(self, wall_s: float) -> list[bytes]:
        return []

    def send(self, data: bytes) -> None:
        """Queue whole frames (never a partial one) and write what the socket takes."""
        if self._server is not None:
            self._server.send(data)
        elif self._client is not None:
            self._client.send(data)

    def close(self) -> None:
        if self._server is not None:
            self._server.close()
        if self._client is not None:
            self._client.close()


def open_link(url: str, wall_s: float = 0.0, bind: str | None = None) -> UdpLink | TcpLink:
    """A transport for a MAVSDK-style URL; ``bind``: the local address of udpout sockets."""
    parsed = LinkUrl.parse(url)
    return UdpLink(parsed, bind) if parsed.scheme.startswith("udp") else TcpLink(parsed, wall_s)
