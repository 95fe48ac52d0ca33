"""The conductivity probe: tracer concentration at the probe to a reading in uS/cm.

The water's conductivity is the clean-water baseline plus a linear rise with dissolved salt
(``uScm_per_gpm3``). The probe follows it with a first-order lag (time constant
``response_time_s``), and each reading adds Gaussian noise and is quantised to the
instrument's resolution. The emulated probe is perfectly calibrated and temperature
compensated: readings are the conductivity at 25 degC.

``SensorSpec`` is the scenario's ``[sensor]`` section (the loader validates it from the
field metadata).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vehicle_model.environment import spec


@dataclass(frozen=True)
class SensorSpec:
    """The conductivity probe and how tracer concentration shows in its readings."""

    depth_m: float = field(metadata=spec("probe depth below the surface", "m", min=0))
    rate_hz: float = field(metadata=spec("sample rate", "Hz", gt=0, max=100))
    baseline_uScm: float = field(metadata=spec("conductivity of clean water", "uS/cm", min=0))
    uScm_per_gpm3: float = field(
        default=2.0, metadata=spec("conductivity rise per g/m^3 of salt", "uS/cm per g/m^3", gt=0)
    )
    noise_std_uScm: float = field(default=0.1, metadata=spec("reading noise (1 sigma)", "uS/cm", min=0))
    response_time_s: float = field(default=0.5, metadata=spec("first-order response time of the probe", "s", min=0))
    resolution_uScm: float = field(default=0.01, metadata=spec("reading quantisation step", "uS/cm", min=0))

    def conductivity_uScm(self, concentration_gpm3: float) -> float:
        """The water's conductivity for a tracer concentration (noise- and lag-free)."""
        return self.baseline_uScm + self.uScm_per_gpm3 * concentration_gpm3


class ConductivityProbe:
    """The probe's state: the lagged conductivity, advanced on the sim clock.

    ``expose(time_s, concentration_gpm3)`` feeds the concentration at the probe (held
    constant since the previous call, the exact discretisation of the lag); ``read(time_s)``
    returns one reading with noise and quantisation, drawing from ``rng``.
    """

    def __init__(self, sensor: SensorSpec, rng: np.random.Generator, time_s: float = 0.0,
                 concentration_gpm3: float = 0.0) -> None:
        self.sensor = sensor
        self._rng = rng
        self._time_s = time_s
        self._input_uScm = sensor.conductivity_uScm(concentration_gpm3)
        self._lagged_uScm = self._input_uScm

    @property
    def lagged_uScm(self) -> float:
        """The probe's noise-free response at the last exposure time."""
        return self._lagged_uScm

    def expose(self, time_s: float, concentration_gpm3: float) -> None:
        if time_s < self._time_s:
            raise ValueError(f"probe time went backwards: {time_s} s < {self._time_s} s")
        dt = time_s - self._time_s
        tau = self.sensor.response_time_s
        # the previous input held over [t_prev, t): y <- u + (y - u) exp(-dt / tau)
        decay = math.exp(-dt / tau) if tau > 0 else 0.0
        self._lagged_uScm = self._input_uScm + (self._lagged_uScm - self._input_uScm) * decay
        self._input_uScm = self.sensor.conductivity_uScm(concentration_gpm3)
        if tau == 0:
            self._lagged_uScm = self._input_uScm
        self._time_s = time_s

    def read(self) -> float:
        """One reading in uS/cm: lagged value + noise, quantised, never negative."""
        value = self._lagged_uScm
        if self.sensor.noise_std_uScm > 0:
            value += self.sensor.noise_std_uScm * float(self._rng.standard_normal())
        res = self.sensor.resolution_uScm
        if res > 0:
            value = round(value / res) * res
        return max(value, 0.0)


# --------------------------------------------------------------------------- derived outputs

# PSS-78 (UNESCO 1981) coefficients; Hill et al. (1986) extension below S = 2.
_A = (0.0080, -0.1692, 25.3851, 14.0941, -7.0261, 2.7081)
_B = (0.0005, -0.0056, -0.0066, -0.0375, 0.0636, -0.0144)
_C = (0.6766097, 2.00564e-2, 1.104259e-4, -6.9698e-7, 1.0031e-9)
_K = 0.0162
C35_15_uScm = 42914.0  # conductivity of standard seawater (S = 35, 15 degC, 0 dbar)


def salinity_psu(conductivity_uScm: float, temperature_c: float = 25.0) -> float:
    """Practical salinity (PSS-78 with the Hill low-salinity extension) at surface pressure."""
    t = temperature_c
    rt_t = sum(c * t**i for i, c in enumerate(_C))
    rt = max(conductivity_uScm, 0.0) / C35_15_uScm / rt_t
    sq = math.sqrt(rt)
    f = (t - 15.0) / (1.0 + _K * (t - 15.0))
    s = sum((a + f * b) * sq**i for i, (a, b) in enumerate(zip(_A, _B, strict=True)))
    x, y = 400.0 * rt, 100.0 * rt
    s -= _A[0] / (1.0 + 1.5 * x + x * x) + _B[0] * f / (1.0 + math.sqrt(y) + y * math.sqrt(y))
    return max(s, 0.0)


def specific_gravity(salinity: float) -> float:
    """Specific gravity of the water relative to pure water at 25 degC (linear in salinity,
    haline contraction 0.00076 per PSU, good to 1e-3 over 0-40 PSU)."""
    return 1.0 + 0.00076 * salinity
