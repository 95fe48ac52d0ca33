"""A point agent behind the autopilot's interface, for paper-style campaigns.

It moves straight to its goal at the commanded speed (GND_SPEED_TRIM, 0.5 m/s as in the paper's
simulations), unaffected by the current, with no hull, thrusters or battery drain, and goes all
the way to each goal (acceptance radii do not apply). Everything else (arming, modes, mission,
reposition, offboard, fence, parameters, events) is the autopilot's, from
:class:`sitl.autopilot_logic.AutopilotLogic`. With GF_ACTION 2 it stops exactly where its path meets an
exclusion circle grown by ASV_GF_MARGIN, reports the breach and holds there.
"""

from __future__ import annotations

import math

from sitl import guidance as gd
from sitl.autopilot_logic import AutopilotLogic
from sitl.autopilot_params import AutopilotParams
from sitl.vehicle_types import Status

_FULL_PACK_V = 16.8  # a full 4S pack at rest, reported as the battery voltage


class KinematicAgent(AutopilotLogic):
    """Straight-line motion at the commanded speed, one move per tick of ``rate_hz``."""

    def __init__(self, params: AutopilotParams | None = None, start: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 rate_hz: float = 20.0):
        super().__init__(AutopilotParams() if params is None else params, start, rate_hz, rate_hz)
        self._x, self._y, self._heading = (float(v) for v in start)
        self._vx = self._vy = 0.0
        self._kind = gd.NAV_IDLE
        self._target = (self._x, self._y)
        self._nav_speed = self._speed_mps

    def _navigate(self, kind, a, b):
        self._kind = kind
        if b is not None:
            self._target = b
        self._nav_speed = self._speed_mps

    def _reach_radius(self, radius_m: float) -> float:
        return 1e-9

    def _pose(self) -> tuple[float, float, float]:
        return self._x, self._y, self._heading

    def _battery_remaining(self) -> float:
        return 1.0

    def _advance(self, n_ticks: int) -> None:
        dt = self.guidance_dt_s
        for _ in range(n_ticks):
            hit = self._move(dt)
            self._ticks += 1
            self._supervise(hit)

    def _move(self, dt: float) -> int:
        """One tick of straight-line motion; returns the index of the circle that stopped it, or -1."""
        self._vx = self._vy = 0.0
        if self._kind == gd.NAV_IDLE:
            return -1
        dx, dy = self._target[0] - self._x, self._target[1] - self._y
        dist = math.hypot(dx, dy)
        if dist <= 1e-12:
            return -1
        ux, uy = dx / dist, dy / dist
        step = min(self._nav_speed * dt, dist)
        hit = -1
        if self._kind == gd.NAV_TRACK and self._params.gf_action > 0:
            for i, c in enumerate(self._fence):
                t_in = _entry_distance(self._x - c.x_m, self._y - c.y_m, ux, uy, c.radius_m + self._params.gf_margin_m)
                if t_in is not None and t_in <= step:
                    hit = i
                    if self._params.gf_action == 2:
                        step = t_in
        self._x += step * ux
        self._y += step * uy
        if step > 0:
            self._heading = math.atan2(uy, ux)
            self._vx, self._vy = step * ux / dt, step * uy / dt
        return hit

    def status(self) -> Status:
        return self._status(heading_rad=self._heading, vx=self._vx, vy=self._vy, yaw_rate=0.0, volts=_FULL_PACK_V,
                            amps=0.0, energy_wh=0.0, thrust_left=0.0, thrust_right=0.0)


def _entry_distance(fx: float, fy: float, ux: float, uy: float, radius: float) -> float | None:
    """Distance along the unit direction (ux, uy) from offset (fx, fy) to a circle's centre at
    which the path enters it (0 if already inside and heading further in), or None."""
    b = fx * ux + fy * uy
    c = fx * fx + fy * fy - radius * radius
    if c <= 0.0:
        return 0.0 if b < 0.0 else None
    disc = b * b - c
    if disc <= 0.0 or b >= 0.0:
        return None
    return -b - math.sqrt(disc)
