"""The Atlas Scientific EZO-EC conductivity circuit's UART protocol, on the sim clock.

``EzoEc`` is the device's protocol engine, free of I/O: ``feed(data, time_s)`` takes the
bytes the host sent and returns the bytes the device answers at once; ``poll(time_s)``
returns what falls due by then (continuous readings, the answer to ``R`` about 0.6 s after
it was asked). Readings come from a callable returning the probe's conductivity in uS/cm.

The protocol (UART mode, ASCII, every line ends in a carriage return; the transports in
``sitl.serial_ports`` carry it on a pseudo-terminal or a TCP port):

=================  ==========================================================================
``R``              one reading, then ``*OK`` (after ~600 ms)
``C,0|1|n|?``      continuous readings off / on at the board's default rate / every n s /
                   ``?C,n`` (n = 1 at the default rate, which is the scenario's ``rate_hz``)
``O,EC|TDS|S|SG,0|1``  choose the output fields; ``O,?`` gives ``?O,EC,...``
``T,t|?``          temperature compensation (degC); ``?T,25.0``
``K,k|?``          probe cell constant 0.1-10; ``?K,1.0``
``TDS,f|?``        TDS conversion factor 0.01-1.00; ``?TDS,0.54``
``Cal,...``        ``dry``, ``n``, ``low,n``, ``high,n``, ``clear``, ``?`` -> ``?Cal,0|1|2``
``i``              ``?i,EC,2.16``
``Status``         ``?Status,P,5.04`` (restart reason, supply voltage)
``*OK,0|1|?``      response codes off / on / ``?*OK,1``
``Name,x|?``       device name; ``L,0|1|?`` LED; ``Plock,0|1|?`` protocol lock; ``Find``
``Baud,n``         accepted (``*OK``, ``*RS``, ``*RE``); the pty/TCP link has no line rate
``Sleep``          ``*SL``; the next byte wakes it (``*WA``)
``Factory``        ``*OK``, ``*RS``, ``*RE``: settings back to defaults
anything else      ``*ER``
=================  ==========================================================================

The emulated probe is perfectly calibrated and compensated: ``T``, ``K`` and calibration are
stored and reported but do not change the readings. TDS = EC x factor (ppm), salinity is
PSS-78 at 25 degC, specific gravity is linear in salinity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from sitl.probe import salinity_psu, specific_gravity

FIRMWARE = "2.16"
R_DELAY_S = 0.6
MAX_LINE = 64
BAUDS = (300, 1200, 2400, 9600, 19200, 38400, 57600, 115200)
FIELDS = ("EC", "TDS", "S", "SG")


@dataclass
class EzoSettings:
    """Everything ``Factory`` resets."""

    continuous_s: float | None  # None: continuous off
    outputs: dict[str, bool] = field(default_factory=lambda: {"EC": True, "TDS": False, "S": False, "SG": False})
    temperature_c: float = 25.0
    k: float = 1.0
    tds_factor: float = 0.54
    response_codes: bool = True
    name: str = ""
    led: bool = True
    plock: bool = False
    cal_points: set[str] = field(default_factory=set)
    baud: int = 9600


class EzoEc:
    """One EZO-EC circuit. ``read_uScm()`` returns a fresh probe reading when asked."""

    def __init__(self, read_uScm: Callable[[], float], default_interval_s: float = 0.5, time_s: float = 0.0,
                 decimals: int = 2) -> None:
        if not default_interval_s > 0:
            raise ValueError(f"default_interval_s must be > 0, got {default_interval_s}")
        self._read = read_uScm
        self.default_interval_s = default_interval_s
        self.decimals = decimals
        self.settings = EzoSettings(continuous_s=default_interval_s)
        self._buffer = bytearray()
        self._overlong = False
        self._asleep = False
        self._next_reading_s = time_s + default_interval_s
        self._pending_r: list[float] = []  # due times of answers to R
        self.commands_seen = 0

    # ----------------------------------------------------------------- I/O side

    def feed(self, data: bytes, time_s: float) -> bytes:
        """Bytes from the host; returns the immediate answers."""
        out = bytearray()
        for byte in data:
            if self._asleep:
                self._asleep = False
                out += b"*WA\r"
                self._next_reading_s = time_s + (self.settings.continuous_s or 0.0)
            if byte == 0x0D:  # CR ends a command
                line = bytes(self._buffer)
                self._buffer.clear()
                if self._overlong:
                    self._overlong = False
                    out += self._code(b"*ER")
                elif line.strip():
                    out += self._command(line.decode("ascii", "replace").strip(), time_s)
            elif byte == 0x0A:  # a stray LF (CRLF hosts) is ignored
                continue
            elif len(self._buffer) >= MAX_LINE:  # discard up to the next CR, then answer *ER
                self._buffer.clear()
                self._overlong = True
            elif not self._overlong:
                self._buffer.append(byte)
        return bytes(out)

    def poll(self, time_s: float) -> bytes:
        """Whatever falls due by ``time_s``: answers to ``R`` and continuous readings."""
        out = bytearray()
        while self._pending_r and self._pending_r[0] <= time_s:
            self._pending_r.pop(0)
            out += self._reading_line() + self._code(b"*OK")
        interval = self.settings.continuous_s
        if interval is not None and not self._asleep and time_s >= self._next_reading_s:
            out += self._reading_line()
            # keep the cadence; after a long gap, restart it instead of bursting
            self._next_reading_s += interval
            if self._next_reading_s <= time_s:
                self._next_reading_s = time_s + interval
        return bytes(out)

    def next_due_s(self) -> float:
        """The sim time of the next scheduled output (inf when none)."""
        due = [*self._pending_r[:1]]
        if self.settings.continuous_s is not None and not self._asleep:
            due.append(self._next_reading_s)
        return min(due, default=math.inf)

    # ----------------------------------------------------------------- protocol

    def _code(self, token: bytes) -> bytes:
        return token + b"\r" if self.settings.response_codes else b""

    def _ok(self, reply: str | None = None) -> bytes:
        return (f"{reply}\r".encode() if reply is not None else b"") + self._code(b"*OK")

    def _reading_line(self) -> bytes:
        s = self.settings
        ec = self._read()
        parts = []
        if s.outputs["EC"]:
            parts.append(f"{ec:.{self.decimals}f}")
        if s.outputs["TDS"]:
            tds = ec * s.tds_factor
            parts.append(f"{tds:.0f}" if tds >= 100 else f"{tds:.1f}")
        sal = salinity_psu(ec)
        if s.outputs["S"]:
            parts.append(f"{sal:.2f}")
        if s.outputs["SG"]:
            parts.append(f"{specific_gravity(sal):.3f}")
        return (",".join(parts) + "\r").encode()

    def _command(self, line: str, time_s: float) -> bytes:
        self.commands_seen += 1
        name, _, arg = line.partition(",")
        key = name.lower()
        handler = self._HANDLERS.get(key)
        if handler is None:
            return self._code(b"*ER")
        try:
            return handler(self, arg.strip(), time_s)
        except ValueError:
            return self._code(b"*ER")

    def _cmd_r(self, arg: str, time_s: float) -> bytes:
        if arg:
            raise ValueError(arg)
        self._pending_r.append(time_s + R_DELAY_S)
        return b""

    def _cmd_c(self, arg: str, time_s: float) -> bytes:
        s = self.settings
        if arg == "?":
            if s.continuous_s is None:
                n = 0
            elif s.continuous_s == self.default_interval_s:
                n = 1
            else:
                n = int(s.continuous_s)
            return self._ok(f"?C,{n}")
        n = int(arg)
        if not 0 <= n <= 99:
            raise ValueError(arg)
        s.continuous_s = None if n == 0 else (self.default_interval_s if n == 1 else float(n))
        if s.continuous_s is not None:
            self._next_reading_s = time_s + s.continuous_s
        return self._ok()

    def _cmd_o(self, arg: str, time_s: float) -> bytes:
        s = self.settings
        if arg == "?":
            return self._ok(",".join(["?O", *(f for f in FIELDS if s.outputs[f])]))
        what, _, flag = arg.partition(",")
        what = what.upper()
        if what not in FIELDS or flag not in ("0", "1"):
            raise ValueError(arg)
        s.outputs[what] = flag == "1"
        return self._ok()

    def _number(self, arg: str, low: float, high: float) -> float:
        value = float(arg)
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(arg)
        return value

    def _cmd_t(self, arg: str, time_s: float) -> bytes:
        if arg == "?":
            return self._ok(f"?T,{self.settings.temperature_c:.1f}")
        self.settings.temperature_c = self._number(arg, -5.0, 100.0)
        return self._ok()

    def _cmd_k(self, arg: str, time_s: float) -> bytes:
        if arg == "?":
            return self._ok(f"?K,{self.settings.k:.1f}")
        self.settings.k = self._number(arg, 0.1, 10.0)
        return self._ok()

    def _cmd_tds(self, arg: str, time_s: float) -> bytes:
        if arg == "?":
            return self._ok(f"?TDS,{self.settings.tds_factor:.2f}")
        self.settings.tds_factor = self._number(arg, 0.01, 1.0)
        return self._ok()

    def _cmd_cal(self, arg: str, time_s: float) -> bytes:
        points = self.settings.cal_points
        low = arg.lower()
        if low == "?":
            n = 2 if {"low", "high"} <= points else (1 if points - {"dry"} else 0)
            return self._ok(f"?Cal,{n}")
        if low == "clear":
            points.clear()
        elif low == "dry":
            points.add("dry")
        elif low.startswith(("low,", "high,")):
            which, _, value = low.partition(",")
            self._number(value, 0.0, 500000.0)
            points.add(which)
        else:
            self._number(low, 0.0, 500000.0)
            points.discard("low")
            points.discard("high")
            points.add("one")
        return self._ok()

    def _cmd_i(self, arg: str, time_s: float) -> bytes:
        return self._ok(f"?i,EC,{FIRMWARE}")

    def _cmd_status(self, arg: str, time_s: float) -> bytes:
        return self._ok("?Status,P,5.04")

    def _cmd_response_codes(self, arg: str, time_s: float) -> bytes:
        if arg == "?":
            return f"?*OK,{int(self.settings.response_codes)}\r".encode() + self._code(b"*OK")
        if arg not in ("0", "1"):
            raise ValueError(arg)
        self.settings.response_codes = arg == "1"
        return self._code(b"*OK")

    def _flag(self, attr: str, label: str, arg: str) -> bytes:
        if arg == "?":
            return self._ok(f"?{label},{int(getattr(self.settings, attr))}")
        if arg not in ("0", "1"):
            raise ValueError(arg)
        setattr(self.settings, attr, arg == "1")
        return self._ok()

    def _cmd_l(self, arg: str, time_s: float) -> bytes:
        return self._flag("led", "L", arg)

    def _cmd_plock(self, arg: str, time_s: float) -> bytes:
        return self._flag("plock", "Plock", arg)

    def _cmd_name(self, arg: str, time_s: float) -> bytes:
        if arg == "?":
            return self._ok(f"?Name,{self.settings.name}")
        if len(arg) > 16 or not all(c.isalnum() or c in "_-" for c in arg):
            raise ValueError(arg)
        self.settings.name = arg
        return self._ok()

    def _cmd_find(self, arg: str, time_s: float) -> bytes:
        return self._ok()

    def _restart(self, time_s: float) -> bytes:
        self._pending_r.clear()
        self._next_reading_s = time_s + (self.settings.continuous_s or 0.0)
        return self._code(b"*OK") + b"*RS\r*RE\r"

    def _cmd_baud(self, arg: str, time_s: float) -> bytes:
        if int(arg) not in BAUDS:
            raise ValueError(arg)
        self.settings.baud = int(arg)
        return self._restart(time_s)

    def _cmd_factory(self, arg: str, time_s: float) -> bytes:
        self.settings = EzoSettings(continuous_s=self.default_interval_s)
        return self._restart(time_s)

    def _cmd_sleep(self, arg: str, time_s: float) -> bytes:
        self._asleep = True
        self._pending_r.clear()
        return b"*SL\r"

    _HANDLERS: dict[str, Callable[[EzoEc, str, float], bytes]] = {
        "r": _cmd_r, "c": _cmd_c, "o": _cmd_o, "t": _cmd_t, "k": _cmd_k, "tds": _cmd_tds, "cal": _cmd_cal,
        "i": _cmd_i, "status": _cmd_status, "*ok": _cmd_response_codes, "l": _cmd_l, "plock": _cmd_plock,
        "name": _cmd_name, "find": _cmd_find, "baud": _cmd_baud, "factory": _cmd_factory, "sleep": _cmd_sleep,
    }
