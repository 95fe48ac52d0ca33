"""What the tree sees at each tick, held still for the tick, recorded, and played back for a replay.

A strategy's decisions are a function of what its ports answer: the vehicle's clock and position
(and, through ``goal_reached``, the distance to the goal it was sent) and the probe's readings. On
the boat these change under the tree's feet (MAVSDK's telemetry and the probe's reader are threads),
so the search reads them once at the start of each tick into a :class:`TickView`: the clock, the
position, and every reading the probe port has received since the last tick (its ``drain``, oldest
first, each with the arrival time and position the port stamped on it). The view answers every
question of that tick from them, hands the readings to the tree's Sensing (which updates the belief
with each) and records the tick as a :class:`Tick` in :class:`TickInputs`, in full precision.
:class:`ReplayVehicle` and :class:`ReplaySensor` answer the same questions again from the record, so
that the same belief and tree on the same inputs take the same decisions (``autonomy.replay``).

The file, ``ticks.jsonl``, holds one JSON object a line, one line per tick; line 0 is the state when
the search started (no readings: those before the search are not its own)::

    {"tick": 7, "time_s": 118.25, "position_m": [31.5, -2.0],
     "readings": [{"time_s": 117.8, "concentration_gpm3": 0.0, "position_m": [31.4, -2.0]},
                  {"time_s": 118.2, "concentration_gpm3": 1.25, "position_m": null}]}

``time_s`` is the raw ``Vehicle.time_s`` (the vehicle's clock, not the mission clock), as are the
readings' times; a reading's ``position_m`` is where the boat was when it arrived, null when the port
stamps none (the tree then uses the tick's position). Floats are written as Python's shortest exact
representation, so they read back bit for bit. A line torn by a log cut short is dropped.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from autonomy.ports import ConductivitySensor, Point, Sample, Vehicle, at_goal

TICKS_FILE = "ticks.jsonl"


@dataclass(frozen=True)
class Tick:
    """What the tree saw in one tick."""

    time_s: float  # the vehicle's clock
    position_m: Point
    readings: tuple[Sample, ...] = ()  # taken at the start of the tick, oldest first


class TickInputs:
    """The ticks of a search, in order; ``ticks[0]`` is the state when it started."""

    def __init__(self, ticks: Iterable[Tick] = ()) -> None:
        self.ticks: list[Tick] = list(ticks)

    def append(self, tick: Tick) -> None:
        self.ticks.append(tick)

    def __len__(self) -> int:
        return len(self.ticks)

    def write(self, f: TextIO, start: int = 0) -> int:
        """Write the lines of ``ticks[start:]`` to ``f``; returns how many."""
        for i, tick in enumerate(self.ticks[start:], start=start):
            f.write(json.dumps({"tick": i, "time_s": tick.time_s, "position_m": list(tick.position_m),
                                "readings": [{"time_s": r.time_s, "concentration_gpm3": r.concentration_gpm3,
                                              "position_m": None if r.position_m is None else list(r.position_m)}
                                             for r in tick.readings]}) + "\n")
        return len(self.ticks) - start

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        with path.open("w") as f:
            self.write(f)
        return path

    @classmethod
    def load(cls, path: str | Path) -> TickInputs:
        """Read a ``ticks.jsonl``; a bad line is an error naming it (a torn last line is dropped)."""
        path = Path(path)
        ticks = []
        for number, row in read_jsonl(path, "tick"):
            try:
                if row["tick"] != len(ticks):
                    raise ValueError(f"tick {row['tick']} where tick {len(ticks)} was expected")
                ticks.append(Tick(float(row["time_s"]), _point(row["position_m"]), tuple(
                    Sample(float(r["time_s"]), float(r["concentration_gpm3"]),
                           None if r["position_m"] is None else _point(r["position_m"])) for r in row["readings"])))
            except (ValueError, KeyError, TypeError) as exc:
                raise ValueError(f"{path}:{number}: not a tick ({exc}): {str(row)[:120]}") from None
        if not ticks:
            raise ValueError(f"{path}: no ticks")
        return cls(ticks)


def read_jsonl(path: Path, what: str) -> list[tuple[int, Any]]:
    """(line number, value) of every non-blank line of a JSON-lines log written as it goes: a torn last
    line (the process killed mid-write) is dropped; a line that is not JSON elsewhere is an error naming
    it as ``what``."""
    lines = path.read_text().splitlines()
    rows = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            rows.append((number, json.loads(line)))
        except json.JSONDecodeError:
            if number == len(lines):
                break
            raise ValueError(f"{path}:{number}: not a JSON {what}: {line[:120]!r}") from None
    return rows


def _point(value) -> Point:
    x, y = value
    return (float(x), float(y))


class ReplayVehicle:
    """The ``Vehicle`` port answering from recorded ticks: the clock and position of the current tick;
    goals go nowhere (the path is the recorded one), and "goal reached" is the ports' one definition
    on the recorded position with the recorded vehicle's acceptance radius."""

    def __init__(self, inputs: TickInputs, acceptance_radius_m: float) -> None:
        if not (math.isfinite(acceptance_radius_m) and acceptance_radius_m >= 0):
            raise ValueError(f"acceptance_radius_m must be a finite number >= 0, got {acceptance_radius_m!r}")
        self.ticks = inputs.ticks
        self.acceptance_radius_m = float(acceptance_radius_m)
        self.row = 0
        self.goal: Point | None = None

    @property
    def tick(self) -> Tick:
        return self.ticks[self.row]

    def advance(self) -> bool:
        """Move to the next recorded tick; False when there is none."""
        if self.row + 1 >= len(self.ticks):
            return False
        self.row += 1
        return True

    @property
    def time_s(self) -> float:
        return self.tick.time_s

    def position_m(self) -> Point:
        return self.tick.position_m

    def heading_rad(self) -> float:
        """The heading of the recorded path's last step (0 before it has moved)."""
        (x0, y0), (x1, y1) = self.ticks[max(self.row - 1, 0)].position_m, self.tick.position_m
        return math.atan2(y1 - y0, x1 - x0) if (x1, y1) != (x0, y0) else 0.0

    def goto(self, x_m: float, y_m: float) -> None:
        self.goal = (x_m, y_m)

    def goal_reached(self) -> bool:
        return at_goal(self.position_m(), self.goal, self.acceptance_radius_m)

    def hold(self) -> None:
        self.goal = None


class ReplaySensor:
    """The ``ConductivitySensor`` port answering the readings recorded at the vehicle's current tick
    (each tick's once)."""

    def __init__(self, vehicle: ReplayVehicle) -> None:
        self.vehicle = vehicle
        self._drained = 0  # the ticks whose readings have been taken

    def drain(self) -> list[Sample]:
        row = self.vehicle.row
        taken = [r for t in self.vehicle.ticks[self._drained:row + 1] for r in t.readings]
        self._drained = row + 1
        return taken

    def latest(self) -> Sample | None:
        for tick in reversed(self.vehicle.ticks[:self.vehicle.row + 1]):
            if tick.readings:
                return tick.readings[-1]
        return None


class TickView:
    """The vehicle and the probe as the tree sees them during one tick: :meth:`refresh` (at the start
    of each tick) takes every reading the probe port has and reads the clock and the position, and
    records them; every question until the next refresh gets those answers. Goals and holds go to
    the vehicle at once.

    As the tree's sensor port, ``drain`` hands out the readings taken (each once) and ``latest`` is the
    newest taken so far. "Goal reached" is :func:`autonomy.ports.at_goal` on the tick's position with
    the vehicle's ``acceptance_radius_m`` (the episode's and the MAVSDK vehicle's own definition); a
    vehicle without that attribute answers itself (live, so not replayable exactly).

    Because the clock stands still for the tick, a tick that runs long (a first-time compile, a
    loaded processor) cannot make the probe look silent: the readings that arrive meanwhile are taken,
    with the clock, at the next refresh.
    """

    def __init__(self, vehicle: Vehicle, sensor: ConductivitySensor, inputs: TickInputs) -> None:
        self.vehicle, self.sensor, self.inputs = vehicle, sensor, inputs
        self.acceptance_radius_m = getattr(vehicle, "acceptance_radius_m", None)
        self.goal: Point | None = None
        self._queue: list[Sample] = []
        self._latest: Sample | None = None
        self._read(())  # the start: the readings before the search are not its own

    def refresh(self) -> tuple[Sample, ...]:
        """Start a tick: take the port's readings, then read the clock and the position (so that no
        reading is newer than the tick's clock); returns the readings."""
        return self._read(tuple(self.sensor.drain()))

    def _read(self, readings: tuple[Sample, ...]) -> tuple[Sample, ...]:
        self._time_s = float(self.vehicle.time_s)
        x, y = self.vehicle.position_m()
        self._position = (float(x), float(y))
        self.inputs.append(Tick(self._time_s, self._position, readings))
        self._queue.extend(readings)
        if readings:
            self._latest = readings[-1]
        return readings

    @property
    def time_s(self) -> float:
        return self._time_s

    def position_m(self) -> Point:
        return self._position

    def heading_rad(self) -> float:
        return self.vehicle.heading_rad()

    def goto(self, x_m: float, y_m: float) -> None:
        self.vehicle.goto(x_m, y_m)
        self.goal = (x_m, y_m)

    def goal_reached(self) -> bool:
        if self.acceptance_radius_m is None:
            return self.vehicle.goal_reached()
        return at_goal(self._position, self.goal, self.acceptance_radius_m)

    def hold(self) -> None:
        self.vehicle.hold()
        self.goal = None

    def drain(self) -> list[Sample]:
        taken, self._queue = self._queue, []
        return taken

    def latest(self) -> Sample | None:
        return self._latest
