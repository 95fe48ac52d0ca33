"""The field configuration: all the boat needs to fly a search at a site.

A field file is TOML with these tables, validated into :class:`FieldConfig` (every key, unit and
bound is the dataclass field's ``spec``; ``osl scenarios show`` lists them for a scenario):

- top level: ``name`` (the file stem), ``version``, ``title``, ``success_radius_m``, ``pass_radius_m``;
- ``[origin]``: the site's WGS84 origin of the local ENU frame (MAVLink boundary only);
- ``[site]``: the water depth and the release depth (the belief's plume geometry);
- ``[probe]``: the conductivity probe's depth, sample rate and calibration (µS/cm ↔ g/m³);
- ``[platform]`` (optional): the release platform's exclusion circle, in local metres;
- ``[search]``: the paper's Table 1 (:class:`autonomy.config.SearchParams`);
- ``[strategy]`` (optional): behaviour parameters (:class:`autonomy.config.StrategyParams`);
- ``[caps]``: the time and distance that end a search as a failure.

A simulation scenario (``scenarios/catalog/*.toml``) *contains* a field configuration: the same
tables, plus the world's (domain, source truth, flow, plume, sensor noise, start). A scenario file
is therefore also a field file: :func:`load_field` skips the world tables of a file that has them
(``world_tables``) and refuses any other unknown table.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from autonomy.config import Caps, SearchParams, StrategyParams, spec
from autonomy.tomlconfig import ConfigError, build, read_toml


@dataclass(frozen=True)
class Origin:
    """Geodetic position of the local ENU origin (home), used only at the MAVLink boundary."""

    lat_deg: float = field(metadata=spec("latitude of the local origin", "deg", min=-90, max=90))
    lon_deg: float = field(metadata=spec("longitude of the local origin", "deg", min=-180, max=180))
    alt_m: float = field(default=0.0, metadata=spec("altitude of the water surface (AMSL)", "m"))


@dataclass(frozen=True)
class Site:
    """What the belief's plume model assumes of the water (the reflecting surface and bed)."""

    water_depth_m: float = field(metadata=spec("water depth (river bed below the surface)", "m", gt=0))
    release_depth_m: float = field(metadata=spec("depth of the tracer release below the surface", "m", min=0))

    def __post_init__(self) -> None:
        if self.release_depth_m > self.water_depth_m:
            raise ValueError("release_depth_m must not exceed water_depth_m")


@dataclass(frozen=True)
class Probe:
    """The conductivity probe as the boat uses it: where it reads, how often, and its calibration."""

    depth_m: float = field(metadata=spec("probe depth below the surface", "m", min=0))
    rate_hz: float = field(metadata=spec("sample rate (the search ticks once per sample)", "Hz", gt=0, max=100))
    baseline_uScm: float = field(metadata=spec("conductivity of clean water", "uS/cm", min=0))
    uScm_per_gpm3: float = field(
        default=2.0, metadata=spec("conductivity rise per g/m^3 of salt", "uS/cm per g/m^3", gt=0)
    )

    def concentration_gpm3(self, conductivity_uScm: float) -> float:
        """Tracer concentration above the clean-water baseline for a reading (not clipped)."""
        return (conductivity_uScm - self.baseline_uScm) / self.uScm_per_gpm3

    def conductivity_uScm(self, concentration_gpm3: float) -> float:
        """The reading a tracer concentration gives (the inverse of :meth:`concentration_gpm3`)."""
        return self.baseline_uScm + self.uScm_per_gpm3 * concentration_gpm3


@dataclass(frozen=True)
class Platform:
    """The release platform's no-go circle: uploaded as the autopilot's exclusion fence, routed
    around, and reaching it with a goal inside means the source is found (the paper's field trials)."""

    x_m: float = field(metadata=spec("platform east position", "m"))
    y_m: float = field(metadata=spec("platform north position", "m"))
    radius_m: float = field(metadata=spec("radius of the exclusion circle", "m", gt=0))


@dataclass(frozen=True)
class FieldConfig:
    """One site's configuration for the boat (``id`` is e.g. ``mondego-v3``)."""

    name: str = field(metadata=spec("short name, also the file stem (mondego, ...)"))
    version: int = field(metadata=spec("version of this configuration; bump it when numbers change", "", min=1))
    title: str = field(metadata=spec("one-line description"))
    origin: Origin
    site: Site
    probe: Probe
    search: SearchParams
    caps: Caps
    platform: Platform | None = None
    strategy: StrategyParams = field(default_factory=StrategyParams)
    success_radius_m: float = field(
        default=5.0, metadata=spec("a declaration within this distance of the known source succeeds", "m", gt=0)
    )
    pass_radius_m: float = field(
        default=1.0, metadata=spec("passing within this distance of the known source finds it", "m", gt=0)
    )

    @property
    def id(self) -> str:
        return f"{self.name}-v{self.version}"

    def __post_init__(self) -> None:
        if self.probe.depth_m > self.site.water_depth_m:
            raise ValueError("probe.depth_m must not exceed site.water_depth_m")

    def make_belief(self, rng):
        """The particle belief of this site: Table 1's prior and likelihood on the site's geometry."""
        from autonomy.belief.particle_filter import ParticleBelief

        return ParticleBelief(self.search, water_depth_m=self.site.water_depth_m, sensor_depth_m=self.probe.depth_m,
                              source_depth_m=self.site.release_depth_m, rng=rng)


FIELD_TABLES = frozenset(f.name for f in dataclasses.fields(FieldConfig))


def field_part(table: dict, world_tables: Iterable[str] = ()) -> dict:
    """The field keys of a parsed file; a key that is neither a field key nor one of ``world_tables``
    is an error naming the known keys."""
    world = frozenset(world_tables)
    unknown = sorted(set(table) - FIELD_TABLES - world)
    if unknown:
        known = ", ".join(sorted(FIELD_TABLES | world))
        raise ConfigError(f"{unknown[0]}: unknown key (known keys here: {known})")
    return {k: v for k, v in table.items() if k in FIELD_TABLES}


def parse_field(table: dict, source: str = "<string>", world_tables: Iterable[str] = ()) -> FieldConfig:
    try:
        return build(FieldConfig, field_part(table, world_tables))
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


SCENARIO_WORLD_TABLES = ("domain", "source", "flow", "plume", "sensor", "start", "faults")
"""The tables a simulation scenario adds to its field configuration (``scenarios.catalog``)."""


def load_field(path: str | os.PathLike) -> FieldConfig:
    """A field file, or the field part of a simulation scenario file."""
    path = Path(path)
    config = parse_field(read_toml(path), str(path), SCENARIO_WORLD_TABLES)
    if config.name != path.stem:
        raise ConfigError(f"{path}: name: expected {path.stem!r} (the file stem), got {config.name!r}")
    return config
