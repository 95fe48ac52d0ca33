"""The parameter server: the autopilot's parameters and the link layer's own, PX4-style.

PX4 encodes integer parameters bytewise: the integer's bits travel in the float field
(``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE``). ``PARAM_SET`` answers with the value now
in force (unchanged after a refusal, with a STATUSTEXT giving the reason).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as ml

if TYPE_CHECKING:
    from sitl.mavlink.frontend import Px4Frontend
    from sitl.mavlink.link import Link

# Parameters of the link layer itself (PX4 names), and which of all parameters are integers.
LINK_PARAMS: dict[str, float] = {
    "NAV_DLL_ACT": 1.0,  # data-link loss (COM_DL_LOSS_T) action: 0 only warn, anything else holds
    "MIS_TAKEOFF_ALT": 0.0,  # read by MAVSDK's Action plugin; meaningless on the water
    "SYS_FAILURE_EN": 0.0,  # 1: MAV_CMD_INJECT_FAILURE is accepted (as PX4, off by default)
}
LINK_PARAM_RANGES: dict[str, tuple[float, float]] = {  # PX4's documented min/max
    "NAV_DLL_ACT": (0.0, 6.0), "MIS_TAKEOFF_ALT": (-1000.0, 80.0), "SYS_FAILURE_EN": (0.0, 1.0),
}
INT_PARAMS = frozenset({"NAV_DLL_ACT", "GF_ACTION", "SYS_FAILURE_EN"})


def encode_param(value: float, param_type: int) -> float:
    """PX4 bytewise encoding: integer bits carried in the float field."""
    if param_type == ml.MAV_PARAM_TYPE_REAL32:
        return float(value)
    return struct.unpack("<f", struct.pack("<i", int(round(value))))[0]


def decode_param(raw: float, param_type: int) -> float:
    if param_type in (ml.MAV_PARAM_TYPE_REAL32, ml.MAV_PARAM_TYPE_REAL64):
        return float(raw)
    (bits,) = struct.unpack("<i", struct.pack("<f", raw))
    if param_type in (ml.MAV_PARAM_TYPE_UINT8, ml.MAV_PARAM_TYPE_UINT16):
        bits &= 0xFF if param_type == ml.MAV_PARAM_TYPE_UINT8 else 0xFFFF
    return float(bits)


def param_name(raw: bytes | str) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0].strip()


class ParameterServer:
    def __init__(self, fe: Px4Frontend) -> None:
        self.fe = fe
        self.link_params = dict(LINK_PARAMS)

    def handlers(self) -> dict[str, Callable]:
        return {"PARAM_REQUEST_LIST": self._on_request_list, "PARAM_REQUEST_READ": self._on_request_read,
                "PARAM_SET": self._on_set}

    def names(self) -> list[str]:
        names = list(self.fe.ap.param_names())
        return names + sorted(n for n in self.link_params if n not in names)

    def get(self, name: str, default: float | None = None) -> float:
        """A parameter's value; ``default`` (if given) for an unknown name, else KeyError."""
        if name in self.link_params:
            return self.link_params[name]
        try:
            return float(self.fe.ap.get_param(name))
        except (KeyError, ValueError):
            if default is None:
                raise
            return default

    def _send_value(self, link: Link, name: str, names: list[str]) -> None:
        ptype = ml.MAV_PARAM_TYPE_INT32 if name in INT_PARAMS else ml.MAV_PARAM_TYPE_REAL32
        value = encode_param(self.get(name), ptype)
        self.fe.send(link, ml.MAVLink_param_value_message(name.encode(), value, ptype, len(names), names.index(name)))

    def _on_request_list(self, link: Link, msg, source) -> None:
        names = self.names()
        for name in names:
            self._send_value(link, name, names)

    def _on_request_read(self, link: Link, msg, source) -> None:
        names = self.names()
        name = param_name(msg.param_id)
        if msg.param_index >= 0:
            if msg.param_index >= len(names):
                return
            name = names[msg.param_index]
        if name in names:
            self._send_value(link, name, names)
        else:
            self.fe.warn_once(f"param-{name}", f"unknown parameter {name}")

    def _on_set(self, link: Link, msg, source) -> None:
        names = self.names()
        name = param_name(msg.param_id)
        if name not in names:
            self.fe.statustext(f"unknown parameter {name}", ml.MAV_SEVERITY_WARNING)
            return
        value = decode_param(msg.param_value, msg.param_type)
        if not math.isfinite(value):
            self.fe.statustext(f"{name}: value must be finite", ml.MAV_SEVERITY_WARNING)
        elif name in self.link_params:
            low, high = LINK_PARAM_RANGES[name]
            if not low <= value <= high or (name in INT_PARAMS and value != int(value)):
                self.fe.statustext(f"{name}: {value:g} is out of range ({low:g} to {high:g})", ml.MAV_SEVERITY_WARNING)
            else:
                self.link_params[name] = value
        else:
            ack = self.fe.ap.set_param(name, value)
            if not ack.ok:
                self.fe.statustext(f"{name}: {ack.reason}", ml.MAV_SEVERITY_WARNING)
        self._send_value(link, name, names)  # the value now in force
