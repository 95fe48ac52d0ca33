"""Blue Robotics T200 thruster: bollard thrust and electrical power from the published curve.

The command is normalised, ``c`` in [-1, 1], mapped linearly onto the Basic ESC's pulse width
(1100-1900 us, neutral 1500 us). Thrust and electrical power are read from Blue Robotics'
published T200 performance data at the pack voltage (bilinear interpolation in pulse width and
voltage); forward and reverse differ (forward is about 30 % stronger) and the ESC has a deadband
of about +-30 us around neutral, both as in the data. The motor follows the command through a
first-order lag (the motor-speed response), applied to the command, so that thrust and power
stay consistent; the command saturates at +-1.

Source of the table: Blue Robotics, "T200 Public Performance Data 10-20 V, September 2019"
(the curves on the T200 technical-details page), at 12, 14, 16 and 18 V, every 20 us. Outside
12-18 V the nearest row is used. The data are bollard figures (no inflow); the hull's surge
damping is calibrated against them, so inflow losses are folded into that damping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from vehicle_model.environment import spec

GRAVITY_MPS2 = 9.80665
PWM_NEUTRAL_US = 1500.0
PWM_HALF_RANGE_US = 400.0
PWM_MIN_US = 1100.0
PWM_STEP_US = 20.0

T200_VOLTS = np.array([12.0, 14.0, 16.0, 18.0])
T200_PWM_US = np.arange(1100.0, 1900.0 + 1.0, PWM_STEP_US)

# Thrust in kgf (negative: reverse) at 1100, 1120, ..., 1900 us; one row per voltage.
T200_THRUST_KGF = np.array([
    [-2.90, -2.76, -2.56, -2.34, -2.14, -1.95, -1.73, -1.53, -1.37, -1.19, -1.02, -0.87, -0.72, -0.57,
     -0.44, -0.32, -0.20, -0.11, -0.04, 0.00, 0.00, 0.00, 0.04, 0.13, 0.25, 0.39, 0.55, 0.71, 0.89,
     1.08, 1.28, 1.48, 1.71, 1.92, 2.18, 2.46, 2.71, 3.01, 3.26, 3.50, 3.71],
    [-3.52, -3.36, -3.10, -2.85, -2.59, -2.35, -2.12, -1.89, -1.63, -1.44, -1.24, -1.05, -0.88, -0.70,
     -0.55, -0.40, -0.26, -0.15, -0.05, 0.00, 0.00, 0.00, 0.06, 0.18, 0.33, 0.50, 0.69, 0.89, 1.09,
     1.32, 1.55, 1.81, 2.09, 2.34, 2.66, 2.99, 3.32, 3.62, 3.98, 4.30, 4.52],
    [-4.07, -3.87, -3.66, -3.31, -2.99, -2.71, -2.45, -2.20, -1.94, -1.67, -1.44, -1.20, -1.02, -0.82,
     -0.65, -0.48, -0.32, -0.18, -0.07, 0.00, 0.00, 0.00, 0.08, 0.22, 0.40, 0.60, 0.82, 1.03, 1.28,
     1.54, 1.82, 2.12, 2.43, 2.76, 3.11, 3.42, 3.82, 4.25, 4.65, 5.01, 5.25],
    [-4.59, -4.35, -4.04, -3.71, -3.36, -2.96, -2.66, -2.36, -2.11, -1.81, -1.56, -1.33, -1.08, -0.89,
     -0.70, -0.53, -0.37, -0.21, -0.08, 0.00, 0.00, 0.00, 0.09, 0.25, 0.43, 0.63, 0.84, 1.08, 1.32,
     1.60, 1.92, 2.22, 2.59, 2.93, 3.27, 3.72, 4.21, 4.69, 5.21, 5.67, 6.02],
])

# Electrical power in W at the same points.
T200_POWER_W = np.array([
    [204.4, 188.3, 165.8, 144.0, 126.0, 106.8, 88.8, 74.4, 62.0, 49.2, 39.6, 28.9, 21.6, 15.6, 9.6,
     6.0, 3.5, 1.2, 0.6, 0.0, 0.0, 0.0, 0.6, 1.2, 3.6, 6.0, 9.6, 15.6, 21.6, 30.0, 39.6, 50.4, 62.4,
     75.6, 90.0, 106.8, 125.4, 144.1, 164.4, 186.2, 202.9],
    [289.9, 265.4, 231.6, 200.6, 173.6, 148.4, 126.0, 103.6, 84.0, 68.6, 54.6, 42.0, 30.8, 21.0, 14.0,
     8.4, 4.2, 1.5, 0.7, 0.0, 0.0, 0.0, 0.7, 1.8, 5.6, 9.8, 14.0, 22.4, 30.8, 43.4, 54.6, 70.0, 85.4,
     103.6, 125.3, 148.4, 172.2, 198.0, 227.4, 260.8, 285.0],
    [388.8, 353.1, 309.1, 263.2, 224.6, 190.9, 164.3, 137.6, 110.2, 88.0, 70.4, 54.2, 38.4, 27.2, 19.2,
     11.2, 6.4, 3.2, 0.8, 0.0, 0.0, 0.0, 0.8, 3.2, 6.4, 12.8, 19.2, 28.8, 41.6, 56.0, 73.3, 91.0, 112.0,
     139.2, 166.4, 190.9, 223.8, 262.6, 306.1, 348.8, 381.3],
    [507.9, 456.8, 399.8, 339.3, 284.4, 238.9, 203.8, 171.9, 139.9, 108.0, 86.2, 66.2, 49.1, 34.2, 23.4,
     14.4, 7.2, 3.6, 0.9, 0.0, 0.0, 0.0, 0.9, 3.6, 7.2, 14.4, 23.4, 32.9, 48.6, 64.8, 85.0, 107.5, 137.5,
     170.6, 201.2, 236.2, 279.9, 332.1, 388.8, 445.9, 496.3],
])

T200_THRUST_N = T200_THRUST_KGF * GRAVITY_MPS2


@dataclass(frozen=True)
class ThrusterParams:
    """One T200 with its ESC: the response lag of the motor and the command limit."""

    time_constant_s: float = field(
        default=0.1,
        metadata=spec("first-order lag of the motor response (Fossen's Otter uses 0.1 s)", "s", gt=0),
    )
    max_command: float = field(
        default=1.0, metadata=spec("saturation of the normalised command (1: full 1100-1900 us)", "", gt=0, max=1)
    )

    def lag_factor(self, dt_s: float) -> float:
        """Exact zero-order-hold discretisation of the lag over ``dt_s``: c += (c_cmd - c) * factor."""
        return 1.0 - math.exp(-dt_s / self.time_constant_s)

    def coefficients(self, dt_s: float) -> np.ndarray:
        """The packed form the kernels take: [lag factor over dt_s, max command]."""
        return np.array([self.lag_factor(dt_s), self.max_command])


@njit(cache=True)
def _lookup(table: np.ndarray, command: float, volts: float) -> float:
    pwm = PWM_NEUTRAL_US + PWM_HALF_RANGE_US * min(1.0, max(-1.0, command))
    fp = (pwm - PWM_MIN_US) / PWM_STEP_US
    ip = min(int(fp), table.shape[1] - 2)
    wp = fp - ip
    fv = (min(18.0, max(12.0, volts)) - 12.0) / 2.0
    iv = min(int(fv), table.shape[0] - 2)
    wv = fv - iv
    lo = table[iv, ip] + wp * (table[iv, ip + 1] - table[iv, ip])
    hi = table[iv + 1, ip] + wp * (table[iv + 1, ip + 1] - table[iv + 1, ip])
    return lo + wv * (hi - lo)


@njit(cache=True)
def thrust_n(command: float, volts: float) -> float:
    """Bollard thrust in N (negative: reverse) for a normalised command at the pack voltage."""
    return _lookup(T200_THRUST_N, command, volts)


@njit(cache=True)
def power_w(command: float, volts: float) -> float:
    """Electrical power drawn in W for a normalised command at the pack voltage."""
    return _lookup(T200_POWER_W, command, volts)


def command_to_pwm_us(command: float) -> float:
    """The ESC pulse width for a normalised command (saturated at +-1)."""
    return PWM_NEUTRAL_US + PWM_HALF_RANGE_US * min(1.0, max(-1.0, command))


def pwm_us_to_command(pwm_us: float) -> float:
    """The normalised command for an ESC pulse width; outside 1100-1900 us is an error."""
    if not PWM_MIN_US <= pwm_us <= PWM_MIN_US + 2 * PWM_HALF_RANGE_US:
        raise ValueError(f"pwm_us must lie in 1100..1900 us, got {pwm_us}")
    return (pwm_us - PWM_NEUTRAL_US) / PWM_HALF_RANGE_US
