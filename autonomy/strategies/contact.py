"""The contact filter and the map of readings of the Weighted strategy (``weighted.py``).

:class:`ContactFilter` is a two-state hidden Markov model over "in the plume" and "out of it": the
agent enters the plume at the rate 1 / ``mean_out_s`` and leaves it at the rate 1 / ``mean_in_s``
(exponential dwell times, so the transition probabilities over a gap dt are 1 - exp(-dt / mean)); in
the plume a reading reaches tau_d with probability ``p_detect_in`` (the plume's intermittency: a
patchy plume is often below tau_d at a point inside it), outside with ``p_detect_out`` (false
alarms). Before the first reading P(in) is the chain's long-run fraction of time in the plume
(unless given); after each reading, the forward algorithm gives P(in the plume | every reading so far):
the contact probability. A single miss inside a patchy plume lowers it a little, a run of misses
a lot: no fixed hold time.

:class:`ReadingMap` keeps the readings on a grid: per cell, the detections and the non-detections,
each weighted by exp(-age / ``decay_s``), so old evidence fades (the plume meanders).
"""

from __future__ import annotations

import math

import numpy as np

from autonomy.strategies.moves import Point


class ContactFilter:
    """P(in the plume) from the detection history; :meth:`update` once per reading."""

    def __init__(self, *, mean_in_s: float, mean_out_s: float, p_detect_in: float, p_detect_out: float,
                 p_in: float | None = None) -> None:
        for name, value in (("mean_in_s", mean_in_s), ("mean_out_s", mean_out_s)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0 s, got {value!r}")
        self.mean_in_s, self.mean_out_s = float(mean_in_s), float(mean_out_s)
        p_in = self.stationary if p_in is None else p_in
        for name, value in (("p_detect_in", p_detect_in), ("p_detect_out", p_detect_out), ("p_in", p_in)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
        if not p_detect_out < p_detect_in:
            raise ValueError(f"p_detect_out ({p_detect_out}) must be below p_detect_in ({p_detect_in}): "
                             "a detection must be evidence of the plume")
        self.p_detect_in, self.p_detect_out = float(p_detect_in), float(p_detect_out)
        self.p_in = float(p_in)
        self.time_s: float | None = None

    @property
    def stationary(self) -> float:
        """The long-run fraction of time in the plume, mean_in / (mean_in + mean_out)."""
        return self.mean_in_s / (self.mean_in_s + self.mean_out_s)

    def predict(self, dt_s: float) -> float:
        """P(in) after ``dt_s`` with no reading: the continuous-time chain relaxes to
        :attr:`stationary` at the rate 1 / mean_in + 1 / mean_out."""
        rate = 1.0 / self.mean_in_s + 1.0 / self.mean_out_s
        return self.stationary + (self.p_in - self.stationary) * math.exp(-rate * dt_s)

    def update(self, time_s: float, detected: bool) -> float:
        """Take the reading at ``time_s`` (detected: c >= tau_d) and return the contact probability."""
        if self.time_s is not None and time_s < self.time_s:
            raise ValueError(f"readings must come in time order: {time_s} after {self.time_s}")
        prior = self.p_in if self.time_s is None else self.predict(time_s - self.time_s)
        like_in = self.p_detect_in if detected else 1.0 - self.p_detect_in
        like_out = self.p_detect_out if detected else 1.0 - self.p_detect_out
        evidence = prior * like_in + (1.0 - prior) * like_out
        self.p_in = prior * like_in / evidence if evidence > 0 else prior
        self.time_s = time_s
        return self.p_in


class ReadingMap:
    """Detections and non-detections on a grid of ``cell_m`` cells over ``extent`` = (x0, x1, y0, y1),
    decaying with age; readings outside the extent are dropped (counted in :attr:`outside`)."""

    def __init__(self, extent: tuple[float, float, float, float], cell_m: float, decay_s: float) -> None:
        x0, x1, y0, y1 = extent
        if not (cell_m > 0 and decay_s > 0 and x1 > x0 and y1 > y0):
            raise ValueError(f"a reading map needs cell_m > 0, decay_s > 0 and a non-empty extent, got "
                             f"cell_m={cell_m!r}, decay_s={decay_s!r}, extent={extent!r}")
        self.x0, self.y0, self.cell_m, self.decay_s = float(x0), float(y0), float(cell_m), float(decay_s)
        self.shape = (math.ceil((y1 - y0) / cell_m), math.ceil((x1 - x0) / cell_m))
        self._hits = np.zeros(self.shape)
        self._misses = np.zeros(self.shape)
        self.time_s = -math.inf  # the time the weights are referred to
        self.outside = 0

    def cell(self, point: Point) -> tuple[int, int] | None:
        """(row, column) of the cell holding ``point``, or None outside the grid."""
        j = math.floor((point[0] - self.x0) / self.cell_m)
        i = math.floor((point[1] - self.y0) / self.cell_m)
        return (i, j) if 0 <= i < self.shape[0] and 0 <= j < self.shape[1] else None

    def centre(self, cell: tuple[int, int]) -> Point:
        return (self.x0 + (cell[1] + 0.5) * self.cell_m, self.y0 + (cell[0] + 0.5) * self.cell_m)

    def _age_to(self, time_s: float) -> None:
        if time_s > self.time_s:
            if math.isfinite(self.time_s):
                factor = math.exp(-(time_s - self.time_s) / self.decay_s)
                self._hits *= factor
                self._misses *= factor
            self.time_s = time_s

    def add(self, time_s: float, point: Point, detected: bool) -> None:
        self._age_to(time_s)
        cell = self.cell(point)
        if cell is None:
            self.outside += 1
            return
        weight = math.exp(-(self.time_s - time_s) / self.decay_s)  # a reading older than the map's time
        (self._hits if detected else self._misses)[cell] += weight

    def weights(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(detections, non-detections) per cell, decayed to ``time_s`` (copies)."""
        self._age_to(time_s)
        return self._hits.copy(), self._misses.copy()

    def strongest(self, time_s: float, *, exclude: set[tuple[int, int]], farther_than_m: float,
                  here: Point) -> tuple[int, int] | None:
        """The cell with the most (decayed) detections, not in ``exclude`` and farther than
        ``farther_than_m`` from ``here``; None when no such cell holds a detection."""
        hits, _ = self.weights(time_s)
        best, best_w = None, 0.0
        for i, j in zip(*np.nonzero(hits), strict=True):
            cell = (int(i), int(j))
            if cell in exclude or math.dist(self.centre(cell), here) <= farther_than_m:
                continue
            if hits[cell] > best_w:
                best, best_w = cell, float(hits[cell])
        return best

    def promise(self, time_s: float, point: Point, radius_m: float) -> float:
        """Detections minus non-detections (decayed) in the cells within ``radius_m`` of ``point``:
        above 0 where the plume was seen lately, below 0 where it was looked for in vain."""
        hits, misses = self.weights(time_s)
        rows = (np.arange(self.shape[0]) + 0.5) * self.cell_m + self.y0
        cols = (np.arange(self.shape[1]) + 0.5) * self.cell_m + self.x0
        near = (cols[None, :] - point[0]) ** 2 + (rows[:, None] - point[1]) ** 2 <= radius_m ** 2
        return float(hits[near].sum() - misses[near].sum())
