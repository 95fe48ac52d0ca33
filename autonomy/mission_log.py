"""What a search records as it runs: the trajectory, every logged sample, the travelled distance
and the first detection, on the mission clock. The paper's measures are derived from it by
:func:`autonomy.measures.measures`; the search runner (:mod:`autonomy.search`) feeds it once per tick.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from autonomy.ports import Sample


class MissionLog:
    """Fed once per tick with the time, the position and every sample that arrived since the last
    tick (each logged at the position where it arrived, or at this tick's position if it says none)."""

    def __init__(self, tau_d_gpm3: float, trajectory_period_s: float = 1.0) -> None:
        self.tau_d_gpm3 = tau_d_gpm3
        self.period_s = trajectory_period_s
        self.travelled_m = 0.0
        self._trajectory: list[tuple[float, float, float]] = []
        self._samples: list[tuple[float, float, float, float]] = []
        self._next_t = -math.inf
        self.first_detection: tuple[float, float, float] | None = None  # time_s, x_m, y_m
        self.first_detection_travelled_m: float | None = None
        self._here: tuple[float, float, float] | None = None

    def observe(self, time_s: float, x_m: float, y_m: float, samples: Sequence[Sample] = ()) -> None:
        if self._here is not None:
            self.travelled_m += math.hypot(x_m - self._here[1], y_m - self._here[2])
        self._here = (time_s, x_m, y_m)
        if time_s >= self._next_t:
            self._trajectory.append(self._here)
            self._next_t = time_s + self.period_s
        self.record(samples)

    def record(self, samples: Sequence[Sample]) -> None:
        """Log samples without a new position (each at the position where it arrived, or at the last
        observed one); ``observe`` does this with the samples it is given."""
        x_m, y_m = self._here[1:]
        for sample in samples:
            sx, sy = (x_m, y_m) if sample.position_m is None else sample.position_m
            c = sample.concentration_gpm3
            self._samples.append((sample.time_s, sx, sy, c))
            if c >= self.tau_d_gpm3 and self.first_detection is None:
                self.first_detection = (sample.time_s, sx, sy)
                self.first_detection_travelled_m = self.travelled_m

    @property
    def sample_count(self) -> int:
        return len(self._samples)

    def samples_since(self, n: int) -> list[tuple[float, float, float, float]]:
        """The sample rows after the first ``n`` (for a writer that appends as the search goes)."""
        return self._samples[n:]

    def trajectory_since(self, n: int) -> list[tuple[float, float, float]]:
        """The trajectory rows (every ``trajectory_period_s``) after the first ``n``."""
        return self._trajectory[n:]

    @property
    def position_m(self) -> tuple[float, float] | None:
        return None if self._here is None else self._here[1:]

    @property
    def time_s(self) -> float:
        return 0.0 if self._here is None else self._here[0]

    @property
    def trajectory(self) -> np.ndarray:
        """(n, 3): time_s, x_m, y_m every ``trajectory_period_s``, and the last position."""
        rows = list(self._trajectory)
        if self._here is not None and (not rows or rows[-1] != self._here):
            rows.append(self._here)
        return np.array(rows, dtype=float).reshape(-1, 3)

    @property
    def samples(self) -> np.ndarray:
        """(n, 4): time_s, x_m, y_m, concentration_gpm3 of every sample."""
        return np.array(self._samples, dtype=float).reshape(-1, 4)

    @property
    def detections(self) -> np.ndarray:
        s = self.samples
        return s[s[:, 3] >= self.tau_d_gpm3]
