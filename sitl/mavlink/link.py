"""One MAVLink endpoint: its transport, its parser and sender, and its stream schedule."""

from __future__ import annotations

from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as ml

from sitl.mavlink.px4 import COMPONENT_ID, SYSTEM_ID
from sitl.mavlink.telemetry import DEFAULT_RATES_HZ
from sitl.transports import TcpLink, UdpLink


@dataclass
class Link:
    """One MAVLink endpoint and its protocol state."""

    name: str
    transport: UdpLink | TcpLink
    default_rates_hz: dict[int, float] = field(default_factory=lambda: dict(DEFAULT_RATES_HZ))
    tx: ml.MAVLink = field(init=False)
    rx: ml.MAVLink = field(init=False)
    intervals_s: dict[int, float] = field(default_factory=dict)  # msg id -> period (0: off)
    next_due: dict[int, float] = field(default_factory=dict)
    received: int = 0
    bad: int = 0

    def __post_init__(self) -> None:
        self.tx = ml.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self.reset_parser()
        for msg_id in self.default_rates_hz:
            self.intervals_s[msg_id] = self.default_period_s(msg_id)

    def default_period_s(self, msg_id: int) -> float:
        hz = self.default_rates_hz[msg_id]
        return 1.0 / hz if hz > 0 else 0.0

    def reset_parser(self) -> None:
        self.rx = ml.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self.rx.robust_parsing = True
