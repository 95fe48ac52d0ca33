"""The whole plant: two T200s on the hull, fed by the pack, stepped at a fixed physics rate.

Each physics step: the motors' lagged commands move towards the commands, thrust is read at
the pack's loaded voltage from the previous step, the hull takes one RK4 step with thrust and
current held, and the pack supplies the thrusters' power plus the hotel load. The state is one
float array (indices below) so that the stepping kernel runs in numba without allocation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vehicle_model import battery as bat
from vehicle_model.battery import BatteryParams
from vehicle_model.hull import HullParams, rk4_kernel
from vehicle_model.thrusters import ThrusterParams, power_w, thrust_n

# Plant state layout: pose and body velocity, lagged motor commands, pack, outputs.
X, Y, PSI, U, V, R, CMD_LEFT, CMD_RIGHT, SOC, CHARGE_AH, ENERGY_WH, VOLTS, AMPS, THRUST_LEFT, THRUST_RIGHT = range(15)
STATE_SIZE = 15


@njit(cache=True)
def plant_kernel(s, hull_c, thruster_c, battery_c, command_left, command_right,
                 current_east_mps, current_north_mps, dt_s, n_steps):
    """Advance the plant state ``s`` in place by ``n_steps`` steps of ``dt_s`` with fixed commands."""
    lag, max_cmd = thruster_c[0], thruster_c[1]
    cells, capacity_ah, resistance, hotel = battery_c[0], battery_c[1], battery_c[2], battery_c[3]
    cl = min(max_cmd, max(-max_cmd, command_left))
    cr = min(max_cmd, max(-max_cmd, command_right))
    for _ in range(n_steps):
        alive = s[SOC] > 0.0
        if not alive:  # empty pack: the ESCs cut out
            cl = 0.0
            cr = 0.0
        s[CMD_LEFT] += (cl - s[CMD_LEFT]) * lag
        s[CMD_RIGHT] += (cr - s[CMD_RIGHT]) * lag
        volts = s[VOLTS]
        tl = thrust_n(s[CMD_LEFT], volts) if alive else 0.0
        tr = thrust_n(s[CMD_RIGHT], volts) if alive else 0.0
        rk4_kernel(hull_c, s, tl, tr, current_east_mps, current_north_mps, dt_s)
        if alive:
            watts = power_w(s[CMD_LEFT], volts) + power_w(s[CMD_RIGHT], volts) + hotel
            volts = bat.terminal_voltage(bat.open_circuit_voltage(cells, s[SOC]), watts, resistance)
            amps = watts / volts
        else:
            volts = bat.open_circuit_voltage(cells, 0.0)
            amps = 0.0
        ah = amps * dt_s / 3600.0
        s[SOC] = max(0.0, s[SOC] - ah / capacity_ah)
        s[CHARGE_AH] += ah
        s[ENERGY_WH] += volts * ah
        s[VOLTS] = volts
        s[AMPS] = amps
        s[THRUST_LEFT] = tl
        s[THRUST_RIGHT] = tr


def initial_state(battery: BatteryParams, x_m: float = 0.0, y_m: float = 0.0, heading_rad: float = 0.0) -> np.ndarray:
    """A boat at rest at a pose, motors stopped, pack at its initial charge with the hotel load on."""
    s = np.zeros(STATE_SIZE)
    s[X], s[Y], s[PSI] = x_m, y_m, heading_rad
    s[SOC] = battery.initial_soc
    ocv = bat.open_circuit_voltage(float(battery.cells), battery.initial_soc)
    s[VOLTS] = bat.terminal_voltage(ocv, battery.hotel_power_w, battery.internal_resistance_ohm)
    s[AMPS] = battery.hotel_power_w / s[VOLTS] if battery.initial_soc > 0 else 0.0
    return s


class Boat:
    """The plant on its own, driven by normalised thruster commands (no autopilot)."""

    def __init__(self, hull: HullParams | None = None, thruster: ThrusterParams | None = None,
                 battery: BatteryParams | None = None, x_m: float = 0.0, y_m: float = 0.0,
                 heading_rad: float = 0.0, dt_s: float = 0.01):
        """Defaults (None): HullParams(), ThrusterParams(), BatteryParams()."""
        if not dt_s > 0:
            raise ValueError(f"dt_s must be positive, got {dt_s}")
        hull = HullParams() if hull is None else hull
        thruster = ThrusterParams() if thruster is None else thruster
        battery = BatteryParams() if battery is None else battery
        self.hull, self.thruster, self.battery, self.dt_s = hull, thruster, battery, dt_s
        self.state = initial_state(battery, x_m, y_m, heading_rad)
        self.time_s = 0.0
        self._hull_c = hull.coefficients()
        self._thruster_c = thruster.coefficients(dt_s)
        self._battery_c = battery.coefficients()

    def step(self, command_left: float, command_right: float, current_mps=(0.0, 0.0), n_steps: int = 1) -> None:
        """Hold the commands (normalised, -1..1) and the current (east, north) for ``n_steps`` steps."""
        for name, value in (("command_left", command_left), ("command_right", command_right)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        plant_kernel(self.state, self._hull_c, self._thruster_c, self._battery_c, float(command_left),
                     float(command_right), float(current_mps[0]), float(current_mps[1]), self.dt_s, int(n_steps))
        self.time_s += n_steps * self.dt_s

    @property
    def position_m(self) -> tuple[float, float]:
        return float(self.state[X]), float(self.state[Y])

    @property
    def ground_velocity_mps(self) -> tuple[float, float]:
        """(east, north) velocity over ground."""
        c, s = math.cos(self.state[PSI]), math.sin(self.state[PSI])
        u, v = self.state[U], self.state[V]
        return float(c * u - s * v), float(s * u + c * v)
