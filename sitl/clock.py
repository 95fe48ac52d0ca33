"""Simulated time in whole physics ticks, and pacing of sim time against a wall clock.

Nothing here reads the wall clock: front-ends read it themselves and pass the reading in, so
the same code runs lock-stepped in tests and paced in a live SITL. Sim time is an integer tick
count, so it never drifts; durations that are not whole ticks keep their remainder for the next
call.
"""

from __future__ import annotations

import math

_EPS_TICKS = 1e-9


def _positive(name: str, value: float) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


class SimClock:
    """Counts physics ticks at ``rate_hz``; ``speed`` is sim seconds per wall second when paced."""

    def __init__(self, rate_hz: float = 100.0, speed: float = 1.0):
        self.rate_hz = _positive("rate_hz", rate_hz)
        self._speed = _positive("speed", speed)
        self.ticks = 0
        self._remainder = 0.0
        self._anchor: tuple[float, float] | None = None  # (wall_s, ticks) where pacing started

    @property
    def tick_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def time_s(self) -> float:
        return self.ticks / self.rate_hz

    @property
    def speed(self) -> float:
        return self._speed

    def advance(self, dt_s: float) -> int:
        """Count ``dt_s`` of sim time; returns the whole ticks it completes (the rest is kept)."""
        if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and dt_s >= 0):
            raise ValueError(f"dt_s must be a non-negative finite number, got {dt_s!r}")
        total = dt_s * self.rate_hz + self._remainder
        n = math.floor(total + _EPS_TICKS)
        self._remainder = max(0.0, total - n)
        self.ticks += n
        return n

    def start(self, wall_s: float) -> None:
        """Anchor pacing: from now on sim time should advance ``speed`` times as fast as ``wall_s``."""
        self._anchor = (float(wall_s), float(self.ticks))

    def set_speed(self, speed: float, wall_s: float) -> None:
        """Change the speed factor from ``wall_s`` on; the sim time due until then is kept."""
        if self._anchor is not None:
            self._anchor = (float(wall_s), self._paced_ticks(wall_s))
        self._speed = _positive("speed", speed)

    def _paced_ticks(self, wall_s: float) -> float:
        wall0, ticks0 = self._anchor
        return ticks0 + (wall_s - wall0) * self._speed * self.rate_hz

    def due_ticks(self, wall_s: float, max_ticks: int | None = None) -> int:
        """Ticks to step now so that sim time keeps pace with the wall clock; counts them.

        With ``max_ticks``, a front-end that fell behind steps at most that many and drops the
        rest of the backlog (the clock re-anchors), rather than running a long burst.
        """
        if self._anchor is None:
            raise RuntimeError("SimClock.due_ticks: call start(wall_s) first")
        n = max(0, math.floor(self._paced_ticks(wall_s) + _EPS_TICKS) - self.ticks)
        if max_ticks is not None and n > max_ticks:
            n = max_ticks
            self._anchor = (float(wall_s), float(self.ticks + n))
        self.ticks += n
        return n
