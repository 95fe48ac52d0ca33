"""The PX4 MAVLink front-end in process, for tests: the real autopilot behind it, a memory link
in front of it and pymavlink as the client, on a fake wall clock (no sockets, no sleeping)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as ml

from sitl.autopilot import Autopilot
from sitl.geo import LocalFrame
from sitl.mavlink import Px4Frontend

FRAME = LocalFrame(40.2010, -8.4235, 20.0)
HOLD = (4 << 16) | (3 << 24)
MISSION = (4 << 16) | (4 << 24)
OFFBOARD = 6 << 16


class MemoryTransport:
    """A datagram link in memory: ``inbound`` is what the client sent, ``outbound`` what we sent."""

    url = "memory://"
    local_address = ("memory", 0)

    def __init__(self, datagram=True):
        self.datagram = datagram
        self.inbound: list[bytes] = []
        self.outbound: list[bytes] = []
        self.reconnected = False

    def fds(self):
        return []

    def read(self, fd):
        return self.inbound.pop(0) if self.inbound else b""

    def send(self, data):
        self.outbound.append(data)

    def maintain(self, wall_s):
        pass

    def due_inbound(self, wall_s):
        return []

    def close(self):
        pass


class Bench:
    """The autopilot and front-end stepped together; the client is system 245, component 190."""

    def __init__(self, start=(0.0, 0.0, 0.0), datagram=True):
        self.wall_s = 100.0
        self.ap = Autopilot(start=start)
        self.fe = Px4Frontend(self.ap, FRAME, boot_unix_s=1.8e9, wall=lambda: self.wall_s,
                              unix=lambda: 1.8e9 + self.wall_s)
        self.transport = MemoryTransport(datagram)
        self.link = self.fe.add_link("api", self.transport)
        self.client = ml.MAVLink(None, srcSystem=245, srcComponent=190)
        self.parser = ml.MAVLink(None, srcSystem=255, srcComponent=0)
        self.messages: list = []
        self.fe.service()

    def send(self, msg) -> list:
        self.send_raw(bytes(msg.pack(self.client)))
        return self.drain()

    def send_raw(self, frame: bytes) -> None:
        self.transport.inbound.append(frame)
        self.fe.on_readable(self.link, 0)
        self.fe.on_events(self.ap.pop_events())

    def drain(self) -> list:
        out = []
        for frame in self.transport.outbound:
            out += self.parser.parse_buffer(frame) or []
        self.transport.outbound.clear()
        self.messages += out
        return out

    def run(self, seconds: float, dt: float = 0.05) -> list:
        """Advance sim and wall time together (speed 1)."""
        for _ in range(int(round(seconds / dt))):
            self.ap.step(dt)
            self.wall_s += dt
            self.fe.on_events(self.ap.pop_events())
            self.fe.service()
        return self.drain()

    def command(self, command, *params, as_int=False, frame=0):
        p = list(params) + [0.0] * (7 - len(params))
        if as_int:
            msg = ml.MAVLink_command_int_message(1, 1, frame, command, 0, 0, *p[:4], int(p[4]), int(p[5]), p[6])
        else:
            msg = ml.MAVLink_command_long_message(1, 1, command, 0, *p)
        replies = self.send(msg)
        acks = [m for m in replies if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1 and acks[0].command == command, replies
        assert (acks[0].target_system, acks[0].target_component) == (245, 190)
        return acks[0].result, replies

    def last(self, mtype):
        found = [m for m in self.messages if m.get_type() == mtype]
        return found[-1] if found else None

    def texts(self, replies=None):
        return [m.text for m in (replies if replies is not None else self.messages) if m.get_type() == "STATUSTEXT"]


def e7(x, y):
    lat, lon, _ = FRAME.to_e7(x, y)
    return lat, lon


def upload(bench, items, mission_type=0, use_float=False):
    """Run the upload handshake as MAVSDK does; returns the MISSION_ACK type."""
    out = bench.send(ml.MAVLink_mission_count_message(1, 1, len(items), mission_type))
    for _ in range(len(items) + 1):
        requests = [m for m in out if m.get_type() == "MISSION_REQUEST_INT"]
        acks = [m for m in out if m.get_type() == "MISSION_ACK"]
        if acks:
            return acks[0].type
        assert len(requests) == 1 and requests[0].mission_type == mission_type
        item = items[requests[0].seq]
        if use_float:
            msg = ml.MAVLink_mission_item_message(1, 1, *item[:9], item[9] / 1e7, item[10] / 1e7, item[11],
                                                  mission_type)
        else:
            msg = ml.MAVLink_mission_item_int_message(1, 1, *item, mission_type)
        out = bench.send(msg)
    raise AssertionError("no MISSION_ACK")


def download(bench, mission_type=0, use_float=False):
    out = bench.send(ml.MAVLink_mission_request_list_message(1, 1, mission_type))
    count = [m for m in out if m.get_type() == "MISSION_COUNT"][0].count
    items = []
    for seq in range(count):
        req = (ml.MAVLink_mission_request_message if use_float else ml.MAVLink_mission_request_int_message)
        out = bench.send(req(1, 1, seq, mission_type))
        items += [m for m in out if m.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM")]
    bench.send(ml.MAVLink_mission_ack_message(1, 1, 0, mission_type))
    return items


def waypoint(seq, x, y, frame=6, hold=0.0, radius=1.0):
    lat, lon = e7(x, y)
    return (seq, frame, ml.MAV_CMD_NAV_WAYPOINT, int(seq == 0), 1, hold, radius, 0.0, math.nan, lat, lon, 0.0)


def speed_item(seq, speed):
    return (seq, 2, ml.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, speed, -1.0, 0.0, 0, 0, math.nan)
