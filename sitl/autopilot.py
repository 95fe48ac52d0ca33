"""The simulated Pixhawk: a PX4-like autopilot flying the hull model, stepped in sim time.

:class:`Autopilot` is the in-process API that front-ends (MAVLink, campaigns) drive: commands
return an :class:`Ack`, ``step(dt_s)`` advances the world in integer physics ticks with the
guidance at its own, lower rate, ``status()`` is a snapshot and ``pop_events()`` the log since
the last call. The river current comes in through ``current_fn(t_s, x_m, y_m) -> (u, v)`` (ENU,
m/s), sampled at the hull's position once per guidance tick and held over the physics steps in
between. All positions are local ENU metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from sitl import guidance as gd
from sitl.autopilot_logic import AutopilotLogic
from sitl.autopilot_params import AutopilotParams
from sitl.vehicle_types import Ack, Event, FenceCircle, Mode, Status, Waypoint
from vehicle_model import boat
from vehicle_model.battery import BatteryParams
from vehicle_model.hull import HullParams
from vehicle_model.thrusters import ThrusterParams

__all__ = ["Ack", "Autopilot", "AutopilotParams", "Event", "FenceCircle", "Mode", "Status", "Waypoint",
           "still_water"]

CurrentFn = Callable[[float, float, float], tuple[float, float]]


def still_water(t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
    """No current anywhere."""
    return 0.0, 0.0


class Autopilot(AutopilotLogic):
    """PX4-like arming, modes, mission, reposition, offboard, geofence and failsafe on the ASV."""

    def __init__(self, params: AutopilotParams | None = None, hull: HullParams | None = None,
                 thruster: ThrusterParams | None = None, battery: BatteryParams | None = None,
                 start: tuple[float, float, float] = (0.0, 0.0, 0.0), current_fn: CurrentFn = still_water,
                 physics_rate_hz: float = 100.0, guidance_rate_hz: float = 20.0):
        """Defaults (None): AutopilotParams(), HullParams(), ThrusterParams(), BatteryParams()."""
        params = AutopilotParams() if params is None else params
        hull = HullParams() if hull is None else hull
        thruster = ThrusterParams() if thruster is None else thruster
        battery = BatteryParams() if battery is None else battery
        super().__init__(params, start, physics_rate_hz, guidance_rate_hz)
        if not callable(current_fn):
            raise TypeError("current_fn must be callable as current_fn(t_s, x_m, y_m) -> (u_mps, v_mps)")
        self.hull, self.thruster, self.battery = hull, thruster, battery
        self._current_fn = current_fn
        self._physics_dt_s = 1.0 / physics_rate_hz
        self._s = boat.initial_state(battery, *start)
        self._cmd = np.zeros(2)
        self._nav = np.zeros(gd.NAV_SIZE)
        self._ctl = np.zeros(gd.CTL_SIZE)
        self._gains = params.gains(hull.thruster_offset_m)
        self._fence_array = np.zeros((0, 3))
        self._hull_c = hull.coefficients()
        self._thruster_c = thruster.coefficients(self._physics_dt_s)
        self._battery_c = battery.coefficients()
        self._phase = 0  # physics ticks since the last guidance tick
        self._current = (0.0, 0.0)  # sampled at the last guidance tick
        self._initial_remaining = battery.initial_soc

    # ------------------------------------------------------------------ motion

    def _navigate(self, kind, a, b):
        nav = self._nav
        nav[gd.NAV_KIND] = kind
        if a is not None:
            nav[gd.NAV_AX], nav[gd.NAV_AY] = a
        if b is not None:
            nav[gd.NAV_BX], nav[gd.NAV_BY] = b
        nav[gd.NAV_SPEED] = self._speed_mps

    def _advance(self, n_ticks: int) -> None:
        s, k = self._s, self._ticks_per_guidance
        while n_ticks > 0:
            run_guidance = self._phase == 0
            m = min(k - self._phase, n_ticks)
            if run_guidance:
                ce, cn = self._current_fn(self.time_s, s[boat.X], s[boat.Y])
                self._current = (ce, cn)
            else:
                ce, cn = self._current
            hit = gd.autopilot_kernel(s, self._cmd, self._nav, self._ctl, self._gains, self._fence_array,
                                      self._hull_c, self._thruster_c, self._battery_c, float(ce), float(cn),
                                      self.guidance_dt_s, self._physics_dt_s, m, run_guidance)
            self._phase = (self._phase + m) % k
            self._ticks += m
            n_ticks -= m
            if run_guidance:
                self._supervise(hit)

    def _pose(self) -> tuple[float, float, float]:
        s = self._s
        return float(s[boat.X]), float(s[boat.Y]), float(s[boat.PSI])

    def _battery_remaining(self) -> float:
        used = self._s[boat.CHARGE_AH] * 1000.0 / self._params.battery_capacity_mah
        return float(min(1.0, max(0.0, self._initial_remaining - used)))

    def _params_changed(self) -> None:
        self._gains = self._params.gains(self.hull.thruster_offset_m)

    def _fence_changed(self) -> None:
        self._fence_array = np.array([[c.x_m, c.y_m, c.radius_m] for c in self._fence], dtype=float).reshape(-1, 3)

    # ------------------------------------------------------------------ telemetry

    def status(self) -> Status:
        s = self._s
        c, sn = math.cos(s[boat.PSI]), math.sin(s[boat.PSI])
        return self._status(
            heading_rad=float(gd.wrap_angle(s[boat.PSI])),
            vx=float(c * s[boat.U] - sn * s[boat.V]), vy=float(sn * s[boat.U] + c * s[boat.V]),
            yaw_rate=float(s[boat.R]), volts=float(s[boat.VOLTS]), amps=float(s[boat.AMPS]),
            energy_wh=float(s[boat.ENERGY_WH]), thrust_left=float(s[boat.THRUST_LEFT]),
            thrust_right=float(s[boat.THRUST_RIGHT]),
        )

    @property
    def state_of_charge(self) -> float:
        """The pack's true state of charge (the plant's, not the autopilot's estimate)."""
        return float(self._s[boat.SOC])
