"""Faults the SITL injects, seeded and logged: lossy and slow MAVLink links, MAVLink outages,
probe faults and GPS loss.

``Faults`` is the configuration (the scenario's ``[faults]`` table and the ``osl sitl`` fault
options); ``FaultInjector`` runs it: it draws every random decision from the episode's
"faults" generator (one independent stream per link and direction, so a seed reproduces the
same drop pattern), switches the scheduled faults on and off on the sim clock, and writes
every start and stop to ``events.csv`` (kinds ``fault_start`` / ``fault_stop``).

Which clock each fault is on:

- loss: per datagram (no clock): each UDP datagram in, and each frame out, is dropped with
  probability ``loss_up`` / ``loss_down``. TCP links are streams: loss does not apply to them;
- latency and jitter: wall clock, because they are link delays and MAVSDK's timers are wall
  time. Each datagram is held ``latency_s`` plus a uniform ``[0, jitter_s)``, order kept; the
  SITL's loop turn (at most 20 ms) is the resolution;
- outages, GPS loss and probe faults: sim time ("from sim time T for D seconds"), so they
  happen at the same point of a mission at any ``--speed``.

Windows are written ``T+D`` (sim seconds), several separated by commas: ``"100+5, 300+30"``;
probe faults ``KIND@T+D`` with KIND one of silent, stuck, garbage, disconnect.
"""

from __future__ import annotations

import logging
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sitl.vehicle_types import Event
from vehicle_model.environment import spec

log = logging.getLogger("sitl.faults")

PROBE_KINDS = ("silent", "stuck", "garbage", "disconnect")
LINK_NAMES = ("api", "gcs")


@dataclass(frozen=True)
class Window:
    """A stretch of sim time: from ``start_s`` for ``duration_s``."""

    start_s: float
    duration_s: float
    kind: str = ""

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def __str__(self) -> str:
        return f"{self.kind + '@' if self.kind else ''}{self.start_s:g}+{self.duration_s:g}"


def parse_windows(text: str, what: str, kinds: tuple[str, ...] = ()) -> tuple[Window, ...]:
    """``"T+D, T+D"`` (or ``"KIND@T+D, ..."`` when ``kinds`` are given) as windows; ValueError naming ``what``."""
    windows = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        kind, _, span = part.rpartition("@") if kinds else ("", "", part)
        if kinds and kind not in kinds:
            raise ValueError(f"{what}: {part!r}: expected KIND@T+D with KIND one of {', '.join(kinds)}")
        start, plus, duration = span.partition("+")
        try:
            window = Window(float(start), float(duration), kind)
        except ValueError:
            plus = ""
        if not plus or not (0 <= window.start_s < float("inf") and 0 < window.duration_s < float("inf")):
            raise ValueError(f"{what}: {part!r}: expected {'KIND@' if kinds else ''}T+D with sim seconds "
                             "T >= 0 and D > 0, e.g. 100+5")
        windows.append(window)
    return tuple(sorted(windows, key=lambda w: w.start_s))


@dataclass(frozen=True)
class Faults:
    """What goes wrong, and when. The default is no faults at all."""

    loss_up: float = field(default=0.0, metadata=spec(
        "fraction of MAVLink datagrams from the clients lost before the autopilot sees them", "", min=0, max=1))
    loss_down: float = field(default=0.0, metadata=spec(
        "fraction of the autopilot's MAVLink frames lost on the way to the clients", "", min=0, max=1))
    latency_s: float = field(default=0.0, metadata=spec(
        "one-way delay of every MAVLink datagram, each way (wall clock)", "s", min=0, max=10))
    jitter_s: float = field(default=0.0, metadata=spec(
        "plus a uniform random delay in [0, jitter_s) per datagram, order kept (wall clock)", "s", min=0, max=10))
    links: str = field(default="all", metadata=spec(
        "the MAVLink links loss, delay and outages act on: all, api, gcs (comma separated)"))
    outages: str = field(default="", metadata=spec(
        "MAVLink silent both ways on those links: T+D windows of sim time, comma separated, e.g. '100+5, 300+30'"))
    probe: str = field(default="", metadata=spec(
        "probe faults: KIND@T+D windows of sim time, KIND silent, stuck (value frozen), garbage (bad lines) "
        "or disconnect (TCP clients dropped, new ones refused)"))
    gps_loss: str = field(default="", metadata=spec(
        "GPS lost (no fix, no global position, failsafe hold): T+D windows of sim time"))

    def __post_init__(self) -> None:
        for name in ("loss_up", "loss_down", "latency_s", "jitter_s"):
            value = getattr(self, name)
            high = 1.0 if name.startswith("loss") else 10.0
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= high:
                raise ValueError(f"faults.{name}: expected a number in [0, {high:g}], got {value!r}")
        bad = sorted(set(self.link_names) - set(LINK_NAMES))
        if bad or not self.link_names:
            raise ValueError(f"faults.links: expected all or a comma list of {', '.join(LINK_NAMES)}, "
                             f"got {self.links!r}")
        _ = self.outage_windows, self.probe_windows, self.gps_windows  # parsed now: a bad one is refused at load

    @property
    def link_names(self) -> tuple[str, ...]:
        names = tuple(n.strip() for n in self.links.split(",") if n.strip())
        return LINK_NAMES if names == ("all",) else names

    @property
    def outage_windows(self) -> tuple[Window, ...]:
        return parse_windows(self.outages, "faults.outages")

    @property
    def probe_windows(self) -> tuple[Window, ...]:
        return parse_windows(self.probe, "faults.probe", PROBE_KINDS)

    @property
    def gps_windows(self) -> tuple[Window, ...]:
        return parse_windows(self.gps_loss, "faults.gps_loss")

    @property
    def any(self) -> bool:
        return self != Faults()

    def on_link(self, name: str) -> bool:
        """Do loss, delay and outages act on the link called ``name`` ("api", "api1", "gcs")?"""
        return name.rstrip("0123456789") in self.link_names


@dataclass
class _Scheduled:
    window: Window
    what: str  # "outage", "gps_loss", "probe_silent", ...
    active: bool = False
    done: bool = False


class FaultInjector:
    """Runs a ``Faults`` configuration on one SITL: random streams, the schedule, the event log.

    ``update(time_s)`` (every loop turn, sim time) switches scheduled faults on and off;
    ``outage``, ``probe_mode`` and ``gps_lost`` say what is in force now; ``on_gps`` is called
    with True/False when GPS loss starts/stops (the front-end wires its failure state to it)."""

    def __init__(self, faults: Faults, rng: np.random.Generator,
                 log_event: Callable[[Event], None] | None = None) -> None:
        if not isinstance(faults, Faults):
            raise TypeError(f"faults must be Faults, got {type(faults).__name__}")
        self.faults = faults
        self._entropy = int(rng.integers(2**63))
        self._log_event = log_event
        self.on_gps: Callable[[bool], None] | None = None
        self._schedule = ([_Scheduled(w, "outage") for w in faults.outage_windows]
                          + [_Scheduled(w, "gps_loss") for w in faults.gps_windows]
                          + [_Scheduled(w, f"probe_{w.kind}") for w in faults.probe_windows])
        self.outage = False
        self.gps_lost = False
        self.probe_mode: str | None = None  # one of PROBE_KINDS while a probe fault is in force
        self.events: list[Event] = []

    def generator(self, key: str) -> np.random.Generator:
        """An independent stream for ``key`` (e.g. "api/loss_up"): the same for the same seed and key,
        whatever else draws and in whatever order."""
        seq = np.random.SeedSequence(self._entropy, spawn_key=(zlib.crc32(key.encode()),))
        return np.random.Generator(np.random.PCG64(seq))

    def next_switch_s(self) -> float:
        """The sim time of the next scheduled start or stop (inf: none left)."""
        times = [i.window.end_s if i.active else i.window.start_s for i in self._schedule if not i.done]
        return min(times, default=float("inf"))

    def update(self, time_s: float) -> None:
        for item in self._schedule:
            if item.done:
                continue
            if not item.active and time_s >= item.window.start_s:
                item.active = True
                self._switch(item, True, time_s)
            if item.active and time_s >= item.window.end_s:
                item.active, item.done = False, True
                self._switch(item, False, time_s)

    def _switch(self, item: _Scheduled, on: bool, time_s: float) -> None:
        what = item.what
        active = {i.what for i in self._schedule if i.active}
        if what == "outage":
            self.outage = "outage" in active
            links = ",".join(self.faults.link_names)
            text = f"MAVLink outage on {links} {'starts' if on else 'ends'} ({item.window} s)"
        elif what == "gps_loss":
            self.gps_lost = "gps_loss" in active
            text = f"GPS loss {'starts' if on else 'ends'} ({item.window} s)"
            if self.on_gps is not None:
                self.on_gps(self.gps_lost)
        else:
            probes = [i.what[len("probe_"):] for i in self._schedule if i.active and i.what.startswith("probe_")]
            self.probe_mode = probes[-1] if probes else None
            text = f"probe fault {item.window.kind} {'starts' if on else 'ends'} ({item.window} s)"
        self.emit("fault_start" if on else "fault_stop", text, time_s)

    def emit(self, kind: str, text: str, time_s: float) -> None:
        """One fault event: kept, logged and written to events.csv."""
        ev = Event(time_s, kind, text, "warning" if kind == "fault_start" else "info")
        self.events.append(ev)
        log.info("%.2f s: %s", time_s, text)
        if self._log_event is not None:
            self._log_event(ev)

    def stuck_reading(self, read: Callable[[], float]) -> Callable[[], float]:
        """``read`` that returns the value it had when a "stuck" probe fault began, while it lasts."""
        frozen: list[float] = []

        def reading() -> float:
            if self.probe_mode != "stuck":
                frozen.clear()
                return read()
            if not frozen:
                frozen.append(read())
            return frozen[0]

        return reading


def garbage_line(rng: np.random.Generator, n: int) -> bytes:
    """A bad probe line of ``n`` bytes (at least 2): random bytes behind a "?", never a valid reading."""
    body = bytes(rng.integers(0, 256, size=max(0, n - 2), dtype=np.uint8)).replace(b"\r", b"#")
    return b"?" + body + b"\r"
