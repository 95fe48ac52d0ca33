"""Fuzz inputs shared by the e2e fuzz test and ``benchmarks.fuzz``: MAVLink frames and sensor lines."""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as ml

BAD_COMMANDS = (b"C,abc", b"C,-5", b"K,-1", b"K,1e999", b"T,nan", b"O,XX,1", b"O,EC,7", b"Cal,foo", b"Cal,dry,3",
                b"R,R,R", b"Name,\xff\xfe", b"Sleep,1", b",,,,", b"*OK", b"i,i", b"Status,1", b"Plock,2")
HUGE_LINE_EVERY = 1000  # one 1 MB line without an end in every this many inputs


def mavlink_frames(n: int, rng: np.random.Generator) -> list[bytes]:
    """Random bytes, truncated and bit-flipped valid frames, unknown messages and commands."""
    tx = ml.MAVLink(None, srcSystem=251, srcComponent=190)
    valid = [
        ml.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0),
        ml.MAVLink_param_request_read_message(1, 1, b"NAV_ACC_RAD", -1),
        ml.MAVLink_mission_request_list_message(1, 1, 0),
        ml.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3),
        ml.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0x9F8, 1e30, -1e30, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        ml.MAVLink_mission_item_int_message(1, 1, 5, 0, 16, 0, 1, 0, 0, 0, 0, 2**31 - 1, -(2**31), 0, 0),
        # well-formed, with arguments the vehicle must refuse without a traceback
        ml.MAVLink_set_position_target_global_int_message(0, 1, 1, 6, 0xDF8, int(95e7), int(-200e7), 0, 0, 0, 0,
                                                          0, 0, 0, 0, 0),
        ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_DO_CHANGE_SPEED, 0, 1, math.nan, -1, 0, 0, 0, 0),
        ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_SET_MESSAGE_INTERVAL, 0, math.nan, math.inf, 0, 0, 0, 0, 0),
        ml.MAVLink_command_int_message(1, 1, 0, ml.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, 0, int(95e7), 0, 0),
        ml.MAVLink_param_set_message(1, 1, b"NAV_ACC_RAD", 1e30, ml.MAV_PARAM_TYPE_REAL32),
        ml.MAVLink_file_transfer_protocol_message(0, 1, 1, list(range(251))),
    ]
    frames = []
    for i in range(n):
        kind = i % 6
        if kind == 0:
            frames.append(rng.bytes(int(rng.integers(1, 300))))
        elif kind == 5:  # an unknown command, valid frame: must be acked UNSUPPORTED
            frames.append(bytes(ml.MAVLink_command_long_message(1, 1, int(rng.integers(30000, 40000)), 0,
                                                                *rng.normal(size=7)).pack(tx)))
        else:
            frame = bytearray(valid[int(rng.integers(0, len(valid)))].pack(tx))
            if kind == 1:
                frame = frame[: int(rng.integers(1, len(frame)))]
            elif kind == 2:
                frame[int(rng.integers(1, len(frame)))] ^= 1 << int(rng.integers(0, 8))
            elif kind == 3:  # an unknown message id with a fresh header
                frame[7:10] = int(rng.integers(20000, 2**24)).to_bytes(3, "little")
            frames.append(bytes(frame))
    return frames


def sensor_inputs(n: int, rng: np.random.Generator) -> list[bytes]:
    """Bad input for the EZO-EC: binary noise, commands with bad arguments, empty and unterminated
    lines, NULs, and now and then a 1 MB line with no end."""
    out = []
    for i in range(n):
        kind = i % 5
        if i % HUGE_LINE_EVERY == HUGE_LINE_EVERY - 1:
            out.append(b"R" * (1 << 20))
        elif kind == 0:
            out.append(rng.bytes(int(rng.integers(1, 200))))
        elif kind == 1:
            out.append(BAD_COMMANDS[int(rng.integers(0, len(BAD_COMMANDS)))] + b"\r")
        elif kind == 2:
            out.append(b"\r" * int(rng.integers(1, 5)) + b"\0" * int(rng.integers(0, 5)))
        elif kind == 3:
            out.append(bytes(rng.integers(32, 127, size=int(rng.integers(1, 80)), dtype=np.uint8)))  # no end
        else:
            out.append(rng.choice([b"C,1\r", b"R\r", b"i\r"]) + rng.bytes(int(rng.integers(0, 20))))
    return out
