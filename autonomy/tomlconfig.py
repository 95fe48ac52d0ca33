"""TOML into frozen dataclasses, validated: the one loader of every configuration file.

A field file (``autonomy.field``) and a simulation scenario (``scenarios.catalog``) are both read by
:func:`build`: it walks the dataclass's fields and checks key names, types and the bounds declared in
each field's metadata (``autonomy.config.spec``: ``min``, ``max``, ``gt``), and names the file, the key
and what was expected in every error.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
import types
import typing
from pathlib import Path


class ConfigError(ValueError):
    """A configuration file is missing, unreadable or invalid; the message names file and key."""


def read_toml(path: str | os.PathLike) -> dict:
    """The parsed TOML of ``path``; a :class:`ConfigError` naming the file if it cannot be read."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    return parse_toml(text, str(path))


def parse_toml(text: str, source: str = "<string>") -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from None


def search_path(extra: typing.Iterable[str | os.PathLike], env_var: str, last: Path) -> list[Path]:
    """Folders to look in, in order: ``extra``, then the ``os.pathsep``-separated ``env_var``, then ``last``."""
    env = os.environ.get(env_var, "")
    return [*(Path(d) for d in extra), *(Path(d) for d in env.split(os.pathsep) if d), last]


def is_path(ref: str) -> bool:
    """A reference to a file by path (rather than by name)."""
    return ref.endswith(".toml") or os.sep in ref


def find_file(ref: str, dirs: typing.Iterable[Path], what: str = "file") -> Path:
    """A TOML file by path (``my/site.toml``) or by stem (``mondego``), looked up in ``dirs`` in order."""
    if is_path(ref):
        return Path(ref)
    files = toml_files(dirs)
    if ref not in files:
        raise ConfigError(f"unknown {what} {ref!r}; known: {', '.join(sorted(files))}")
    return files[ref]


def toml_files(dirs: typing.Iterable[Path]) -> dict[str, Path]:
    """Stem -> file over ``dirs``; an earlier folder's file shadows a later one of the same stem."""
    found: dict[str, Path] = {}
    for d in dirs:
        if not d.is_dir():
            raise ConfigError(f"{d}: folder does not exist")
        for path in sorted(d.glob("*.toml")):
            found.setdefault(path.stem, path)
    return found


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
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp) if a is not type(None))
    return str(tp)


def _convert_scalar(value: object, tp: object, where: str) -> object:
    ok = (
        (tp is float and isinstance(value, int | float) and not isinstance(value, bool))
        or (tp is int and isinstance(value, int) and not isinstance(value, bool))
        or (tp is str and isinstance(value, str))
        or (tp is bool and isinstance(value, bool))
    )
    if not ok:
        raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
    if tp is float:
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    return value


def _check_bounds(value: float, meta: typing.Mapping, where: str) -> None:
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    if "min" in meta and value < meta["min"]:
        raise ConfigError(f"{where}: expected >= {meta['min']}{unit}, got {value}")
    if "max" in meta and value > meta["max"]:
        raise ConfigError(f"{where}: expected <= {meta['max']}{unit}, got {value}")
    if "gt" in meta and value <= meta["gt"]:
        raise ConfigError(f"{where}: expected > {meta['gt']}{unit}, got {value}")


def _convert(value: object, tp: object, meta: typing.Mapping, where: str) -> object:
    if typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in typing.get_args(tp):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]  # an optional table: X | None
        return _convert(value, inner[0], meta, where)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
        return build(tp, value, where)
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list) or len(value) != len(args):
            raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
        items = tuple(_convert_scalar(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
        for i, item in enumerate(items):
            _check_bounds(item, meta, f"{where}[{i}]")
        return items
    converted = _convert_scalar(value, tp, where)
    if isinstance(converted, int | float) and not isinstance(converted, bool):
        _check_bounds(converted, meta, where)
    return converted


def build(cls: type, table: dict, where: str = "") -> object:
    """Validate ``table`` (parsed TOML) into the frozen dataclass ``cls``: key names, types and the
    bounds in each field's ``spec`` metadata; ``where`` is the dotted key path so far, for messages."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    prefix = f"{where}." if where else ""
    unknown = sorted(set(table) - set(fields))
    if unknown:
        known = ", ".join(sorted(fields))
        raise ConfigError(f"{prefix}{unknown[0]}: unknown key (known keys here: {known})")
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}{name}"
        if name not in table:
            has_default = f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
            if not has_default:
                raise ConfigError(f"{key}: missing key (expected {_type_name(hints[name])})")
            continue
        kwargs[name] = _convert(table[name], hints[name], f.metadata, key)
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise ConfigError(f"{where or 'file'}: {exc}") from None
