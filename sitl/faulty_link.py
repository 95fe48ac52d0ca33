"""A MAVLink transport with faults: loss, latency and jitter, and outages, in each direction.

``FaultyLink`` wraps a ``UdpLink``/``TcpLink`` and has its interface, so the front-end does
not know it is there. Its random decisions come from the injector's streams for this link
("<name>/loss_up", "<name>/loss_down", "<name>/delay_up", "<name>/delay_down"); see
``sitl.faults`` for which clock each fault is on.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from sitl.faults import FaultInjector
from sitl.transports import TcpLink, UdpLink


@dataclass
class LinkFaultStats:
    lost_up: int = 0  # inbound datagrams dropped by loss
    lost_down: int = 0  # outbound frames dropped by loss
    outage_up: int = 0  # inbound datagrams dropped in an outage
    outage_down: int = 0  # outbound frames dropped in an outage
    delayed: int = 0  # datagrams held back (either way)


class _Delay:
    """Datagrams held for ``latency + U[0, jitter)`` of wall time, released in order."""

    def __init__(self, latency_s: float, jitter_s: float, rng) -> None:
        self.latency_s, self.jitter_s, self.rng = latency_s, jitter_s, rng
        self.queue: deque[tuple[float, bytes]] = deque()

    @property
    def active(self) -> bool:
        return self.latency_s > 0 or self.jitter_s > 0

    def hold(self, data: bytes, wall_s: float) -> None:
        due = wall_s + self.latency_s + (self.rng.uniform(0.0, self.jitter_s) if self.jitter_s > 0 else 0.0)
        if self.queue and due < self.queue[-1][0]:
            due = self.queue[-1][0]  # order kept
        self.queue.append((due, data))

    def release(self, wall_s: float) -> list[bytes]:
        out = []
        while self.queue and self.queue[0][0] <= wall_s:
            out.append(self.queue.popleft()[1])
        return out


class FaultyLink:
    def __init__(self, inner: UdpLink | TcpLink, name: str, injector: FaultInjector, wall) -> None:
        f = injector.faults
        self.inner = inner
        self.name = name
        self.injector = injector
        self.wall = wall
        self.datagram = inner.datagram
        self.stats = LinkFaultStats()
        self._loss_up = injector.generator(f"{name}/loss_up")
        self._loss_down = injector.generator(f"{name}/loss_down")
        self._up = _Delay(f.latency_s, f.jitter_s, injector.generator(f"{name}/delay_up"))
        self._down = _Delay(f.latency_s, f.jitter_s, injector.generator(f"{name}/delay_down"))

    # the wrapped transport's identity
    @property
    def url(self):
        return self.inner.url

    @property
    def local_address(self):
        return self.inner.local_address

    @property
    def dropped(self) -> int:
        return self.inner.dropped

    @property
    def reconnected(self) -> bool:
        return self.inner.reconnected

    @reconnected.setter
    def reconnected(self, value: bool) -> None:
        self.inner.reconnected = value

    def fds(self) -> list[int]:
        return self.inner.fds()

    def _lost(self, rng, p: float) -> bool:
        return self.datagram and p > 0 and rng.random() < p

    def read(self, fd: int) -> bytes:
        """The next datagram that survives the faults (delayed ones come out of ``due_inbound``)."""
        while True:
            data = self.inner.read(fd)
            if not data:
                return b""
            if self.injector.outage:
                self.stats.outage_up += 1
            elif self._lost(self._loss_up, self.injector.faults.loss_up):
                self.stats.lost_up += 1
            elif self._up.active:
                self.stats.delayed += 1
                self._up.hold(data, self.wall())
            else:
                return data

    def due_inbound(self, wall_s: float) -> list[bytes]:
        out = self._up.release(wall_s)
        if self.injector.outage and out:  # the outage began while they were on their way
            self.stats.outage_up += len(out)
            return []
        return out

    def send(self, data: bytes) -> None:
        if self.injector.outage:
            self.stats.outage_down += 1
        elif self._lost(self._loss_down, self.injector.faults.loss_down):
            self.stats.lost_down += 1
        elif self._down.active:
            self.stats.delayed += 1
            self._down.hold(data, self.wall())
        else:
            self.inner.send(data)

    def maintain(self, wall_s: float) -> None:
        for data in self._down.release(wall_s):
            if self.injector.outage:
                self.stats.outage_down += 1
            else:
                self.inner.send(data)
        self.inner.maintain(wall_s)

    def close(self) -> None:
        self.inner.close()
