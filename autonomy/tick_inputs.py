"""What the tree sees at each tick, held still for the tick, recorded, and played back for a replay.

A strategy's decisions are a function of what its ports answer: the vehicle's clock and position
(and, through ``goal_reached``, the distance to the goal it was sent) and the probe's newest sample.
On the boat these change under the tree's feet (MAVSDK's telemetry and the probe's reader are
threads), so the search reads them once at the start of each tick into a :class:`TickView`, which
answers every question of that tick, and records them in :class:`TickInputs`, in full precision.
:class:`ReplayVehicle` and :class:`ReplaySensor` answer them again from the record, so that the same
belief and tree on the same inputs take the same decisions (``autonomy.replay``).

The vehicle's clock is the raw ``Vehicle.time_s`` (not the mission clock); a tick with no sample yet
has NaN in the sample columns. Row 0 is the state when the search started (no tick yet).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from autonomy.ports import ConductivitySensor, Point, Sample, Vehicle, at_goal

COLUMNS = ("time_s", "x_m", "y_m", "sample_time_s", "concentration_gpm3")
TICKS_FILE = "ticks.csv"


class TickInputs:
    """The rows (time_s, x_m, y_m, sample_time_s, concentration_gpm3), one per tick after row 0."""

    def __init__(self) -> None:
        self._rows: list[tuple[float, float, float, float, float]] = []

    def append(self, time_s: float, position_m: Point, sample: Sample | None) -> None:
        t_sample, c = (math.nan, math.nan) if sample is None else (sample.time_s, sample.concentration_gpm3)
        self._rows.append((float(time_s), float(position_m[0]), float(position_m[1]), float(t_sample), float(c)))

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def rows(self) -> np.ndarray:
        return np.array(self._rows, dtype=float).reshape(-1, len(COLUMNS))

    def save(self, path: str | Path) -> Path:
        """Write the rows as CSV with every float's shortest exact representation."""
        path = Path(path)
        with path.open("w") as f:
            f.write(",".join(COLUMNS) + "\n")
            for row in self._rows:
                f.write(",".join(repr(v) for v in row) + "\n")
        return path

    @classmethod
    def from_rows(cls, rows: np.ndarray) -> TickInputs:
        rows = np.asarray(rows, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != len(COLUMNS) or len(rows) < 1:
            raise ValueError(f"tick inputs need rows of {', '.join(COLUMNS)}, got shape {rows.shape}")
        inputs = cls()
        inputs._rows = [tuple(float(v) for v in row) for row in rows]  # type: ignore[misc]
        return inputs

    @classmethod
    def load(cls, path: str | Path) -> TickInputs:
        """Read a ``ticks.csv``; columns are found by name (extra columns are ignored)."""
        path = Path(path)
        lines = path.read_text().splitlines()
        if not lines:
            raise ValueError(f"{path}: empty file, expected a header {','.join(COLUMNS)}")
        header = [h.strip() for h in lines[0].split(",")]
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{path}: missing columns {', '.join(missing)} (header: {lines[0]!r})")
        index = [header.index(c) for c in COLUMNS]
        rows = []
        for number, line in enumerate(lines[1:], start=2):
            if not line.strip():
                continue
            cells = line.split(",")
            try:
                rows.append([float(cells[i]) for i in index])
            except (ValueError, IndexError):
                if number == len(lines):  # a torn last line of a log written as it goes
                    break
                raise ValueError(f"{path}:{number}: not a row of numbers: {line!r}") from None
        if not rows:
            raise ValueError(f"{path}: no rows")
        return cls.from_rows(np.array(rows))


class ReplayVehicle:
    """The ``Vehicle`` port answering from recorded ticks: the clock and position of the current row;
    goals go nowhere (the path is the recorded one), and "goal reached" is the ports' one definition
    on the recorded position with the recorded vehicle's acceptance radius."""

    def __init__(self, inputs: TickInputs, acceptance_radius_m: float) -> None:
        if not (math.isfinite(acceptance_radius_m) and acceptance_radius_m >= 0):
            raise ValueError(f"acceptance_radius_m must be a finite number >= 0, got {acceptance_radius_m!r}")
        self.rows = inputs.rows
        self.acceptance_radius_m = float(acceptance_radius_m)
        self.row = 0
        self.goal: Point | None = None
        self.gotos = 0

    def advance(self) -> bool:
        """Move to the next recorded tick; False when there is none."""
        if self.row + 1 >= len(self.rows):
            return False
        self.row += 1
        return True

    @property
    def time_s(self) -> float:
        return float(self.rows[self.row, 0])

    def position_m(self) -> Point:
        return (float(self.rows[self.row, 1]), float(self.rows[self.row, 2]))

    def heading_rad(self) -> float:
        """The heading of the recorded path's last step (0 before it has moved)."""
        r = self.rows[max(self.row - 1, 0):self.row + 1, 1:3]
        d = r[-1] - r[0]
        return float(math.atan2(d[1], d[0])) if np.any(d) else 0.0

    def goto(self, x_m: float, y_m: float) -> None:
        self.goal = (x_m, y_m)
        self.gotos += 1

    def goal_reached(self) -> bool:
        return at_goal(self.position_m(), self.goal, self.acceptance_radius_m)

    def hold(self) -> None:
        self.goal = None


class ReplaySensor:
    """The ``ConductivitySensor`` port answering the sample recorded at the vehicle's current row."""

    def __init__(self, vehicle: ReplayVehicle) -> None:
        self.vehicle = vehicle

    def latest(self) -> Sample | None:
        t, c = self.vehicle.rows[self.vehicle.row, 3:5]
        return None if math.isnan(t) else Sample(float(t), float(c))


class TickView:
    """The vehicle and the probe as the tree sees them during one tick: :meth:`refresh` (at the start
    of each tick) reads the clock, the position and the newest sample once and records them; every
    question until the next refresh gets those answers. Goals and holds go to the vehicle at once.

    "Goal reached" is :func:`autonomy.ports.at_goal` on the tick's position with the vehicle's
    ``acceptance_radius_m`` (the episode's and the MAVSDK vehicle's own definition); a vehicle
    without that attribute answers itself (live, so not replayable exactly).
    """

    def __init__(self, vehicle: Vehicle, sensor: ConductivitySensor, inputs: TickInputs) -> None:
        self.vehicle, self.sensor, self.inputs = vehicle, sensor, inputs
        self.acceptance_radius_m = getattr(vehicle, "acceptance_radius_m", None)
        self.goal: Point | None = None
        self.refresh()

    def refresh(self) -> None:
        self._time_s = float(self.vehicle.time_s)
        x, y = self.vehicle.position_m()
        self._position = (float(x), float(y))
        self._sample = self.sensor.latest()
        self.inputs.append(self._time_s, self._position, self._sample)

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

    def latest(self) -> Sample | None:
        return self._sample
