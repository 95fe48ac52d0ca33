"""A bare pymavlink ground station on a SITL's UDP endpoint, for tests and benchmarks (127.0.0.1)."""

from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import common as ml


class Gcs:
    """Listens on 127.0.0.1:``port`` (0: any; see ``port``) for the SITL's udpout link, answers its sender."""

    def __init__(self, port: int = 0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.mav = ml.MAVLink(None, srcSystem=250, srcComponent=190)
        self.parser = ml.MAVLink(None, srcSystem=250, srcComponent=190)
        self.parser.robust_parsing = True
        self.peer: tuple[str, int] | None = None

    def receive(self, timeout_s: float) -> list:
        out, deadline = [], time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                data, self.peer = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            out += [m for m in (self.parser.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]
        return out

    def wait(self, mtype: str, timeout_s: float, where=lambda m: True):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                data, self.peer = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == mtype and where(m):
                    return m
        return None

    def send(self, msg) -> None:
        self.send_raw(bytes(msg.pack(self.mav)))

    def send_raw(self, data: bytes) -> None:
        assert self.peer is not None, "no datagram from the SITL yet"
        self.sock.sendto(data, self.peer)

    def drain(self) -> None:
        """Drop what is waiting (answers to earlier traffic)."""
        self.sock.setblocking(False)
        try:
            while True:
                self.sock.recvfrom(65535)
        except BlockingIOError:
            pass
        finally:
            self.sock.settimeout(0.05)

    def command(self, command: int, *params: float, timeout_s: float = 2.0, tries: int = 1):
        """COMMAND_LONG, sent again every ``timeout_s`` up to ``tries`` times (as MAVSDK does):
        (wall seconds to the COMMAND_ACK or None, its result or None, the tries it took)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.drain()
        t0 = time.monotonic()
        for attempt in range(1, tries + 1):
            self.send(ml.MAVLink_command_long_message(1, 1, command, 0, *p))
            ack = self.wait("COMMAND_ACK", timeout_s, lambda m: m.command == command)
            if ack is not None:
                return time.monotonic() - t0, ack.result, attempt
        return None, None, tries

    def command_latency_s(self, command: int, *params: float) -> tuple[float, int]:
        latency, result, _ = self.command(command, *params)
        assert latency is not None, f"no COMMAND_ACK for {command}"
        return latency, result
