"""MAVLink FTP, refused: every ``FILE_TRANSFER_PROTOCOL`` request gets a NAK at once.

PX4 serves parameters over FTP (``@PARAM/param.pck``) and MAVProxy tries that first; a NAK
tells it to fall back to ``PARAM_REQUEST_LIST`` at once instead of waiting for a timeout.
The payload layout is the FTP header of the MAVLink FTP protocol: seq (uint16), session,
opcode, size, req_opcode, burst_complete, padding (uint8 each), offset (uint32), data.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as ml

if TYPE_CHECKING:
    from sitl.mavlink.frontend import Px4Frontend
    from sitl.mavlink.link import Link

HEADER = struct.Struct("<HBBBBBBI")
PAYLOAD_LEN = 251
OP_ACK, OP_NAK = 128, 129
OPENING = frozenset({3, 4})  # ListDirectory, OpenFileRO: answered "file not found"
ERR_UNKNOWN_COMMAND = 7
ERR_FILE_NOT_FOUND = 10


def nak_payload(request: bytes) -> list[int] | None:
    """The NAK answering one request payload, or None if it is too short to be one."""
    if len(request) < HEADER.size:
        return None
    seq, session, opcode, _size, _req, _burst, _pad, _offset = HEADER.unpack_from(bytes(request))
    if opcode in (OP_ACK, OP_NAK):
        return None  # never answer an answer
    error = ERR_FILE_NOT_FOUND if opcode in OPENING else ERR_UNKNOWN_COMMAND
    header = HEADER.pack((seq + 1) & 0xFFFF, session, OP_NAK, 1, opcode, 0, 0, 0)
    return list(header + bytes([error]) + bytes(PAYLOAD_LEN - HEADER.size - 1))


class FtpRefusal:
    def __init__(self, fe: Px4Frontend) -> None:
        self.fe = fe
        self.refused = 0

    def handlers(self) -> dict[str, Callable]:
        return {"FILE_TRANSFER_PROTOCOL": self._on_request}

    def _on_request(self, link: Link, msg, source) -> None:
        payload = nak_payload(bytes(msg.payload))
        if payload is None:
            return
        self.refused += 1
        self.fe.send(link, ml.MAVLink_file_transfer_protocol_message(0, source[0], source[1], payload))
