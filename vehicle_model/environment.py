"""Parameter types describing the water body, the source, the flow and the plume.

Each field carries its unit in its name and, in its metadata, the unit, the admissible
range and a one-line description. The scenario loader (``scenarios.catalog``) reads that
metadata to validate TOML files; nothing here reads files.

Metadata keys understood by the loader: ``unit`` (str), ``min``/``max`` (inclusive),
``gt`` (exclusive lower bound), ``doc`` (str).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


def spec(doc: str, unit: str = "", **bounds: float) -> dict:
    """Field metadata: a description, a unit and optional ``min``/``max``/``gt`` bounds."""
    return {"doc": doc, "unit": unit, **bounds}


@dataclass(frozen=True)
class Domain:
    """The rectangular search area in the local ENU frame, and the water depth."""

    x_min_m: float = field(metadata=spec("west edge", "m"))
    x_max_m: float = field(metadata=spec("east edge", "m"))
    y_min_m: float = field(metadata=spec("south edge", "m"))
    y_max_m: float = field(metadata=spec("north edge", "m"))
    depth_m: float = field(metadata=spec("water depth (river bed below the surface)", "m", gt=0))

    def __post_init__(self) -> None:
        if not self.x_min_m < self.x_max_m:
            raise ValueError("x_min_m must be less than x_max_m")
        if not self.y_min_m < self.y_max_m:
            raise ValueError("y_min_m must be less than y_max_m")

    def contains(self, x_m: float, y_m: float) -> bool:
        return self.x_min_m <= x_m <= self.x_max_m and self.y_min_m <= y_m <= self.y_max_m


@dataclass(frozen=True)
class Source:
    """A continuous point release of tracer."""

    x_m: float = field(metadata=spec("source east position", "m"))
    y_m: float = field(metadata=spec("source north position", "m"))
    depth_m: float = field(metadata=spec("release depth below the surface", "m", min=0))
    release_rate_gps: float = field(metadata=spec("release rate Q", "g/s", gt=0))


@dataclass(frozen=True)
class FlowParams:
    """The river current and the Farrell flow field that carries the plume.

    The mean flow (``speed_mps`` towards ``direction_rad``) drives the boundary of a
    2-D flow grid together with second-order coloured noise, one channel per corner and
    component, ``x'' + 2 zeta omega x' + omega^2 x = G omega^2 xi(t)`` (unit white noise
    xi; stationary standard deviation ``G sqrt(omega / (4 zeta))`` m/s); inside, the field
    relaxes by advection and diffusion (``kx_m2ps``, ``ky_m2ps``). ``speed_min_mps``/
    ``speed_max_mps`` and ``swing_period_s`` model the slow swings of an upstream dam (off
    when the period is 0): the mean speed then swings sinusoidally between the two, with a
    random phase, and ``speed_mps`` is only the nominal value. ``bank_slowdown_fraction``
    slows the water near the banks (the y edges of the domain), parabolically across the river.
    See ``vehicle_model.flow``.
    """

    speed_mps: float = field(metadata=spec("mean flow speed", "m/s", min=0))
    direction_rad: float = field(
        metadata=spec("direction the water moves towards, ENU (pi: towards west)", "rad",
                      min=-2 * math.pi, max=2 * math.pi)
    )
    kx_m2ps: float = field(metadata=spec("flow-field diffusivity along x (Farrell K_x)", "m^2/s", min=0))
    ky_m2ps: float = field(metadata=spec("flow-field diffusivity along y (Farrell K_y)", "m^2/s", min=0))
    noise_gain: float = field(metadata=spec("coloured-noise gain G (SDE form)", "", min=0))
    noise_damping: float = field(metadata=spec("coloured-noise damping ratio zeta", "", gt=0))
    noise_freq_radps: float = field(metadata=spec("coloured-noise natural frequency omega", "rad/s", gt=0))
    grid_nx: int = field(default=21, metadata=spec("flow grid points along x", "", min=3))
    grid_ny: int = field(default=11, metadata=spec("flow grid points along y", "", min=3))
    speed_min_mps: float = field(default=0.0, metadata=spec("slowest flow of the dam swing", "m/s", min=0))
    speed_max_mps: float = field(default=0.0, metadata=spec("fastest flow of the dam swing", "m/s", min=0))
    swing_period_s: float = field(default=0.0, metadata=spec("period of the dam swing (0: none)", "s", min=0))
    bank_slowdown_fraction: float = field(
        default=0.0, metadata=spec("fraction of speed lost at the banks", "", min=0, max=1)
    )

    def __post_init__(self) -> None:
        if self.swing_period_s > 0 and not 0 < self.speed_min_mps <= self.speed_max_mps:
            raise ValueError(
                "with swing_period_s > 0, need 0 < speed_min_mps <= speed_max_mps"
            )


@dataclass(frozen=True)
class PlumeParams:
    """The filament (puff) model of Farrell et al. (2002).

    Filaments are released at the source at a Poisson rate, advected by the local flow plus
    a centre-relative random velocity whose spread is ``centre_spread_m_per_sqrt_s`` (the
    random walk is scaled by sqrt(dt), so statistics do not depend on the step), and grow as
    R^2 += gamma * dt. Each carries Q / rate grams. Their depth random-walks with
    ``vertical_spread_m_per_sqrt_s`` and sinks at ``sinking_speed_mps`` (dense salt water),
    reflected at the surface and the river bed. See ``vehicle_model.plume``.
    """

    filament_rate_hz: float = field(metadata=spec("mean filament release rate", "1/s", gt=0))
    centre_spread_m_per_sqrt_s: float = field(
        metadata=spec("centre-relative random-walk intensity sigma_c", "m/sqrt(s)", min=0)
    )
    initial_radius_sq_m2: float = field(metadata=spec("filament R^2 at release", "m^2", gt=0))
    growth_m2ps: float = field(metadata=spec("filament growth gamma (dR^2/dt)", "m^2/s", min=0))
    vertical_spread_m_per_sqrt_s: float = field(
        default=0.0, metadata=spec("random-walk intensity of the filament depth", "m/sqrt(s)", min=0)
    )
    sinking_speed_mps: float = field(
        default=0.0, metadata=spec("downward drift of the filaments (dense tracer)", "m/s", min=0)
    )
    dt_s: float = field(default=0.1, metadata=spec("plume time step", "s", gt=0, max=1.0))
    warmup_s: float = field(default=300.0, metadata=spec("spin-up before the episode starts", "s", min=0))
    max_filaments: int = field(default=20000, metadata=spec("capacity of the filament arrays", "", min=1))
