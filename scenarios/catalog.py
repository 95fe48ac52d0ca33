"""The scenario catalog: TOML files validated into frozen dataclasses.

A scenario is a field configuration (``autonomy.field.FieldConfig``: origin, site, probe,
platform, search, strategy, caps: all the boat knows) plus the world a simulation adds: the domain,
the source's truth (position, release rate), the flow, the filament plume, the sensor's noise model
and the start pose. The world is built to match the field's description: the domain's depth is the
site's water depth, the source is released at the site's release depth, the simulated probe reads at
the probe's depth and rate with its calibration. Each section maps onto a dataclass owned by the
package that uses it (``vehicle_model.environment`` for the world, ``sitl.probe`` for the sensor,
``autonomy`` for the field); validation (``autonomy.tomlconfig``) reports the file, the key and what
was expected.

Built-in scenarios live in ``scenarios/catalog/``; users add their own by dropping TOML files into a
folder and naming it (``osl --scenario-dir DIR`` or ``OSL_SCENARIO_PATH``).
"""

from __future__ import annotations

import dataclasses
import math
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path

from autonomy.field import SCENARIO_WORLD_TABLES, FieldConfig, parse_field
from autonomy.tomlconfig import ConfigError, build, find_file, is_path, parse_toml, read_toml, search_path, toml_files
from sitl.faults import Faults
from sitl.probe import SensorSpec
from vehicle_model.environment import Domain, FlowParams, PlumeParams, Source, spec

BUILTIN_DIR = Path(__file__).with_name("catalog")
SCENARIO_PATH_ENV = "OSL_SCENARIO_PATH"
ScenarioError = ConfigError  # the catalog's errors are the configuration loader's


@dataclass(frozen=True)
class StartPose:
    """Where the vehicle starts, in the local ENU frame."""

    x_m: float = field(metadata=spec("start east position", "m"))
    y_m: float = field(metadata=spec("start north position", "m"))
    heading_rad: float = field(
        default=0.0, metadata=spec("start heading, ENU (0: facing east)", "rad", min=-2 * math.pi, max=2 * math.pi)
    )


@dataclass(frozen=True)
class Scenario:
    """One complete, versioned episode description (``id`` is e.g. ``s1-v1``): a field configuration
    and the world around it."""

    field: FieldConfig
    domain: Domain
    source: Source
    flow: FlowParams
    plume: PlumeParams
    sensor: SensorSpec
    start: StartPose
    faults: Faults = field(default_factory=Faults)  # what the SITL injects (sitl.faults); default none

    # the field configuration's parts, by their old names
    name = property(lambda self: self.field.name)
    version = property(lambda self: self.field.version)
    title = property(lambda self: self.field.title)
    id = property(lambda self: self.field.id)
    origin = property(lambda self: self.field.origin)
    search = property(lambda self: self.field.search)
    strategy = property(lambda self: self.field.strategy)
    caps = property(lambda self: self.field.caps)
    platform = property(lambda self: self.field.platform)
    success_radius_m = property(lambda self: self.field.success_radius_m)

    def with_field(self, **changes) -> Scenario:
        """This scenario with parts of its field configuration replaced (e.g. ``caps=...``)."""
        return dataclasses.replace(self, field=dataclasses.replace(self.field, **changes))

    @property
    def exclusion_radius_m(self) -> float:
        """The platform's exclusion radius, 0 without a platform."""
        return 0.0 if self.platform is None else self.platform.radius_m

    def __post_init__(self) -> None:
        if not self.domain.contains(self.source.x_m, self.source.y_m):
            raise ValueError("source.x_m/source.y_m must lie inside the domain")
        if not self.domain.contains(self.start.x_m, self.start.y_m):
            raise ValueError("start.x_m/start.y_m must lie inside the domain")
        p = self.platform
        if p is not None and (p.x_m, p.y_m) != (self.source.x_m, self.source.y_m):
            raise ValueError(f"platform.x_m/platform.y_m ({p.x_m:g}, {p.y_m:g}) must be the source's position "
                             f"({self.source.x_m:g}, {self.source.y_m:g}): the tracer is released from the platform")


# The world's values that the field configuration sets: (world table, key) -> (field table, key).
FROM_FIELD = {("domain", "depth_m"): ("site", "water_depth_m"), ("source", "depth_m"): ("site", "release_depth_m"),
              ("sensor", "depth_m"): ("probe", "depth_m"), ("sensor", "rate_hz"): ("probe", "rate_hz"),
              ("sensor", "baseline_uScm"): ("probe", "baseline_uScm"),
              ("sensor", "uScm_per_gpm3"): ("probe", "uScm_per_gpm3")}
WORLD = {"domain": Domain, "source": Source, "flow": FlowParams, "plume": PlumeParams, "sensor": SensorSpec,
         "start": StartPose, "faults": Faults}


def _world_table(name: str, table: dict, config: FieldConfig) -> dict:
    """A world table with the values the field sets filled in (and not written twice)."""
    if not isinstance(table, dict):
        raise ConfigError(f"{name}: expected a table [{WORLD[name].__name__}], got {table!r}")
    out = dict(table)
    for (world, key), (section, field_key) in FROM_FIELD.items():
        if world != name:
            continue
        if key in table:
            raise ConfigError(f"{name}.{key}: set by {section}.{field_key} (the field configuration), not here")
        out[key] = getattr(getattr(config, section), field_key)
    return out


def scenario_from_table(table: dict, source: str = "<string>") -> Scenario:
    """Validate a parsed scenario file into a :class:`Scenario`; errors start with ``source``."""
    config = parse_field(table, source, SCENARIO_WORLD_TABLES)
    try:
        world = {}
        for name, cls in WORLD.items():  # a table whose keys all come from the field may be left out
            world[name] = build(cls, _world_table(name, table.get(name, {}), config), name)
        return Scenario(config, **world)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    except ValueError as exc:
        raise ConfigError(f"{source}: scenario: {exc}") from None


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Validate TOML text into a :class:`Scenario`; errors start with ``source``."""
    return scenario_from_table(parse_toml(text, source), source)


def load_scenario_file(path: str | os.PathLike) -> Scenario:
    path = Path(path)
    scenario = scenario_from_table(read_toml(path), str(path))
    if scenario.name != path.stem:
        raise ScenarioError(f"{path}: name: expected {path.stem!r} (the file stem), got {scenario.name!r}")
    return scenario


# --------------------------------------------------------------------------- catalog


def search_dirs(extra: typing.Iterable[str | os.PathLike] = ()) -> list[Path]:
    """The folders searched for scenarios: user folders first, then the built-in catalog."""
    return search_path(extra, SCENARIO_PATH_ENV, BUILTIN_DIR)


def scenario_files(extra: typing.Iterable[str | os.PathLike] = ()) -> dict[str, Path]:
    """Scenario name -> file; a user folder's file shadows a built-in one of the same name."""
    return toml_files(search_dirs(extra))


def scenario_path(ref: str, extra_dirs: typing.Iterable[str | os.PathLike] = ()) -> Path:
    """The file of a scenario given by name (``s3``), versioned id (``s3-v1``) or path."""
    return find_file(ref if is_path(ref) else ref.partition("-v")[0], search_dirs(extra_dirs), "scenario")


def load_scenario(ref: str, extra_dirs: typing.Iterable[str | os.PathLike] = ()) -> Scenario:
    """Load a scenario by name (``s3``), by versioned id (``s3-v1``) or by file path."""
    path = scenario_path(ref, extra_dirs)
    scenario = load_scenario_file(path)
    version = "" if is_path(ref) else ref.partition("-v")[2]
    if version and version != str(scenario.version):
        raise ScenarioError(f"{path}: asked for {ref!r}, but the catalog holds {scenario.id!r}")
    return scenario


def list_scenarios(extra_dirs: typing.Iterable[str | os.PathLike] = ()) -> list[Scenario]:
    return [load_scenario_file(p) for p in scenario_files(extra_dirs).values()]


def describe(obj: object, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """Flatten a scenario into rows of (key, value, unit, description) for display."""
    rows = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            rows += describe(value, f"{key}.")
        else:
            shown = f"[{value[0]:g}, {value[1]:g}]" if isinstance(value, tuple) else (
                f"{value:g}" if isinstance(value, float) else str(value))
            rows.append((key, shown, f.metadata.get("unit", ""), f.metadata.get("doc", "")))
    return rows
