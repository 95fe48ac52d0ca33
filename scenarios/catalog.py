"""The scenario catalog: TOML files validated into frozen dataclasses.

A scenario holds everything an episode needs. Each section maps onto a dataclass owned by
the package that uses it (``vehicle_model.environment`` for the world, ``autonomy.config``
for the search); the sections that only the composition root needs live here. Validation
is generic: it walks the dataclass fields and checks key names, types and the bounds
declared in each field's metadata, and reports the file, the key and what was expected.

Built-in scenarios live in ``scenarios/catalog/``; users add their own by dropping TOML
files into a folder and naming it (``osl --scenario-dir DIR`` or ``OSL_SCENARIO_PATH``).
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path

from autonomy.config import SearchParams, StrategyParams
from sitl.faults import Faults
from sitl.probe import SensorSpec
from vehicle_model.environment import Domain, FlowParams, PlumeParams, Source, spec

BUILTIN_DIR = Path(__file__).with_name("catalog")
SCENARIO_PATH_ENV = "OSL_SCENARIO_PATH"


class ScenarioError(ValueError):
    """A scenario file is missing, unreadable or invalid; the message names file and key."""


@dataclass(frozen=True)
class Origin:
    """Geodetic position of the local ENU origin (home), used only at the MAVLink boundary."""

    lat_deg: float = field(metadata=spec("latitude of the local origin", "deg", min=-90, max=90))
    lon_deg: float = field(metadata=spec("longitude of the local origin", "deg", min=-180, max=180))
    alt_m: float = field(default=0.0, metadata=spec("altitude of the water surface (AMSL)", "m"))


@dataclass(frozen=True)
class StartPose:
    """Where the vehicle starts, in the local ENU frame."""

    x_m: float = field(metadata=spec("start east position", "m"))
    y_m: float = field(metadata=spec("start north position", "m"))
    heading_rad: float = field(
        default=0.0, metadata=spec("start heading, ENU (0: facing east)", "rad", min=-2 * math.pi, max=2 * math.pi)
    )


@dataclass(frozen=True)
class Caps:
    """Limits that end an episode as a failure."""

    time_s: float = field(metadata=spec("longest search time", "s", gt=0))
    distance_m: float = field(metadata=spec("longest travelled distance", "m", gt=0))


@dataclass(frozen=True)
class Scenario:
    """One complete, versioned episode description (``id`` is e.g. ``s1-v1``)."""

    name: str = field(metadata=spec("short name, also the file stem (s1, mondego, ...)"))
    version: int = field(metadata=spec("version of this scenario; bump it when numbers change", "", min=1))
    title: str = field(metadata=spec("one-line description"))
    domain: Domain
    origin: Origin
    source: Source
    flow: FlowParams
    plume: PlumeParams
    sensor: SensorSpec
    start: StartPose
    search: SearchParams
    caps: Caps
    success_radius_m: float = field(
        default=5.0, metadata=spec("declared or passed within this distance of the source: success", "m", gt=0)
    )
    strategy: StrategyParams = field(default_factory=StrategyParams)
    faults: Faults = field(default_factory=Faults)  # what the SITL injects (sitl.faults); default none

    @property
    def id(self) -> str:
        return f"{self.name}-v{self.version}"

    def __post_init__(self) -> None:
        if not self.domain.contains(self.source.x_m, self.source.y_m):
            raise ValueError("source.x_m/source.y_m must lie inside the domain")
        if not self.domain.contains(self.start.x_m, self.start.y_m):
            raise ValueError("start.x_m/start.y_m must lie inside the domain")
        if self.sensor.depth_m > self.domain.depth_m or self.source.depth_m > self.domain.depth_m:
            raise ValueError("sensor.depth_m and source.depth_m must not exceed domain.depth_m")


# --------------------------------------------------------------------------- validation


def _type_name(tp: object) -> str:
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if typing.get_origin(tp) is tuple:
        return "a [low, high] pair of numbers"
    if dataclasses.is_dataclass(tp):
        return f"a table [{tp.__name__}]"
    return str(tp)


def _convert_scalar(value: object, tp: object, where: str) -> object:
    ok = (
        (tp is float and isinstance(value, int | float) and not isinstance(value, bool))
        or (tp is int and isinstance(value, int) and not isinstance(value, bool))
        or (tp is str and isinstance(value, str))
        or (tp is bool and isinstance(value, bool))
    )
    if not ok:
        raise ScenarioError(f"{where}: expected {_type_name(tp)}, got {value!r}")
    if tp is float:
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    return value


def _check_bounds(value: float, meta: typing.Mapping, where: str) -> None:
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    if "min" in meta and value < meta["min"]:
        raise ScenarioError(f"{where}: expected >= {meta['min']}{unit}, got {value}")
    if "max" in meta and value > meta["max"]:
        raise ScenarioError(f"{where}: expected <= {meta['max']}{unit}, got {value}")
    if "gt" in meta and value <= meta["gt"]:
        raise ScenarioError(f"{where}: expected > {meta['gt']}{unit}, got {value}")


def _convert(value: object, tp: object, meta: typing.Mapping, where: str) -> object:
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: expected {_type_name(tp)}, got {value!r}")
        return _build(tp, value, where)
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list) or len(value) != len(args):
            raise ScenarioError(f"{where}: expected {_type_name(tp)}, got {value!r}")
        items = tuple(_convert_scalar(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
        for i, item in enumerate(items):
            _check_bounds(item, meta, f"{where}[{i}]")
        return items
    converted = _convert_scalar(value, tp, where)
    if isinstance(converted, int | float) and not isinstance(converted, bool):
        _check_bounds(converted, meta, where)
    return converted


def _build(cls: type, table: dict, where: str) -> object:
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    prefix = f"{where}." if where else ""
    unknown = sorted(set(table) - set(fields))
    if unknown:
        known = ", ".join(sorted(fields))
        raise ScenarioError(f"{prefix}{unknown[0]}: unknown key (known keys here: {known})")
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}{name}"
        if name not in table:
            has_default = f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
            if not has_default:
                raise ScenarioError(f"{key}: missing key (expected {_type_name(hints[name])})")
            continue
        kwargs[name] = _convert(table[name], hints[name], f.metadata, key)
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise ScenarioError(f"{where or 'scenario'}: {exc}") from None


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Validate TOML text into a :class:`Scenario`; errors start with ``source``."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    try:
        return _build(Scenario, table, "")
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def load_scenario_file(path: str | os.PathLike) -> Scenario:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    scenario = parse_scenario(text, str(path))
    if scenario.name != path.stem:
        raise ScenarioError(f"{path}: name: expected {path.stem!r} (the file stem), got {scenario.name!r}")
    return scenario


# --------------------------------------------------------------------------- catalog


def search_dirs(extra: typing.Iterable[str | os.PathLike] = ()) -> list[Path]:
    """The folders searched for scenarios: user folders first, then the built-in catalog."""
    dirs = [Path(d) for d in extra]
    env = os.environ.get(SCENARIO_PATH_ENV, "")
    dirs += [Path(d) for d in env.split(os.pathsep) if d]
    dirs.append(BUILTIN_DIR)
    return dirs


def scenario_files(extra: typing.Iterable[str | os.PathLike] = ()) -> dict[str, Path]:
    """Scenario name -> file; a user folder's file shadows a built-in one of the same name."""
    found: dict[str, Path] = {}
    for d in search_dirs(extra):
        if not d.is_dir():
            raise ScenarioError(f"{d}: scenario folder does not exist")
        for path in sorted(d.glob("*.toml")):
            found.setdefault(path.stem, path)
    return found


def load_scenario(ref: str, extra_dirs: typing.Iterable[str | os.PathLike] = ()) -> Scenario:
    """Load a scenario by name (``s3``), by versioned id (``s3-v1``) or by file path."""
    if ref.endswith(".toml") or os.sep in ref:
        return load_scenario_file(ref)
    files = scenario_files(extra_dirs)
    name, _, version = ref.partition("-v")
    if name not in files:
        raise ScenarioError(f"unknown scenario {ref!r}; known: {', '.join(sorted(files))}")
    scenario = load_scenario_file(files[name])
    if version and version != str(scenario.version):
        raise ScenarioError(f"{files[name]}: asked for {ref!r}, but the catalog holds {scenario.id!r}")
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
