"""The 4S LiPo pack: open-circuit voltage against state of charge, internal resistance, drain.

The pack supplies the thrusters' electrical power plus a constant hotel load (autopilot,
companion computer, GNSS, radio, sensors). Given the power drawn, the terminal voltage follows
from V = OCV(soc) - I R with I = P / V, i.e. V = (OCV + sqrt(OCV^2 - 4 P R)) / 2; charge is
counted in ampere-hours. An empty pack (state of charge 0) supplies nothing: the ESCs cut out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from vehicle_model.environment import spec

# Open-circuit voltage of one LiPo cell at state of charge 0, 0.1, ..., 1 (a typical published
# resting-voltage chart for LiPo cells: 4.20 V full, about 3.85 V at half, 3.27 V empty).
LIPO_OCV_PER_CELL_V = np.array([3.27, 3.69, 3.73, 3.77, 3.80, 3.84, 3.87, 3.95, 4.02, 4.11, 4.20])


@dataclass(frozen=True)
class BatteryParams:
    """The pack and the constant load besides the thrusters."""

    cells: int = field(default=4, metadata=spec("cells in series (the boat's 4S pack)", "", min=1, max=12))
    capacity_ah: float = field(default=18.0, metadata=spec("rated capacity (the paper: 18 Ah)", "Ah", gt=0))
    internal_resistance_ohm: float = field(
        default=0.02,
        metadata=spec("pack resistance incl. wiring (estimate: 4 cells of ~3 mOhm plus leads)", "ohm", min=0),
    )
    hotel_power_w: float = field(
        default=20.0,
        metadata=spec("constant load besides the thrusters (estimate: Pixhawk 4 + GNSS ~3 W, Orange Pi 3 "
                      "~7 W, Wi-Fi client ~4 W, sonar, probes and ESC idle ~3 W, DC-DC losses ~3 W)", "W", min=0),
    )
    initial_soc: float = field(default=1.0, metadata=spec("state of charge at the start", "", min=0, max=1))

    @property
    def nominal_voltage_v(self) -> float:
        """3.7 V per cell, the figure the pack's watt-hours are quoted at."""
        return 3.7 * self.cells

    def coefficients(self) -> np.ndarray:
        """The packed form the kernels take: [cells, capacity Ah, resistance ohm, hotel W]."""
        return np.array([float(self.cells), self.capacity_ah, self.internal_resistance_ohm, self.hotel_power_w])


@njit(cache=True)
def open_circuit_voltage(cells: float, soc: float) -> float:
    """Resting pack voltage at a state of charge (clamped to 0..1)."""
    f = min(1.0, max(0.0, soc)) * 10.0
    i = min(int(f), 9)
    w = f - i
    return cells * (LIPO_OCV_PER_CELL_V[i] + w * (LIPO_OCV_PER_CELL_V[i + 1] - LIPO_OCV_PER_CELL_V[i]))


@njit(cache=True)
def terminal_voltage(ocv: float, power_w: float, resistance_ohm: float) -> float:
    """Loaded voltage for a power draw; past the pack's maximum power the voltage sits at OCV/2."""
    disc = ocv * ocv - 4.0 * power_w * resistance_ohm
    if disc <= 0.0:
        return 0.5 * ocv
    return 0.5 * (ocv + math.sqrt(disc))
