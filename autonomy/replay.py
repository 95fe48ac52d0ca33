"""Replay: the belief and the tree re-run on what a search recorded it saw.

A search records, at each tick, the vehicle's clock and position and every reading the probe port
handed it, with its arrival time and position (:class:`autonomy.tick_inputs.TickInputs`).
:func:`replay` runs a fresh belief and tree on those inputs through the same search loop
(:class:`autonomy.search.Search`), with the ports answering from the record (:class:`ReplayVehicle`,
:class:`ReplaySensor`):

- with the recorded strategy, parameters and filter seed it must take the recorded decisions, bit
  for bit (:func:`compare_decisions` lists every difference);
- with another strategy or other parameters it runs open loop: the path is the recorded one, and
  :func:`what_if` tells, at each recorded decision, what the other tree had decided by then.

A mission folder (``osl mission --log DIR``) holds what a replay needs: ``ticks.jsonl`` (the inputs,
appended as the search goes by ``autonomy.app.records.MissionRecorder``), ``decisions.jsonl`` (what
was decided, likewise), ``field/NAME.toml`` (a copy of the field file flown) and ``replay.json``
(strategy, filter seed, the exclusion zone and truth used, the autopilot's acceptance radius, the tick
period; written by :func:`save_replay_setup` when the search starts). :func:`load_mission` reads them;
a mission cut short (lost link, an error, Ctrl-C) replays up to where its records end.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from autonomy.config import Caps, SearchParams, StrategyParams
from autonomy.exclusion import ExclusionZone
from autonomy.field import load_field
from autonomy.search import Outcome, Search, SearchResult, Truth
from autonomy.strategies.mission import needs_belief
from autonomy.tick_inputs import TICKS_FILE, ReplaySensor, ReplayVehicle, TickInputs, read_jsonl

REPLAY_FILE = "replay.json"
FIELD_DIR = "field"  # the copy of the field file flown, under its own name (its stem is its name)
DECISIONS_FILE = "decisions.jsonl"
COMPARED = ("time_s", "position_m", "behaviour", "trigger", "waypoints_m")


@dataclass(frozen=True)
class ReplaySetup:
    """Everything besides the tick inputs that a search's decisions depend on."""

    strategy: str
    search: SearchParams
    strategy_params: StrategyParams
    caps: Caps
    tick_period_s: float
    acceptance_radius_m: float
    filter_seed: tuple[int, int, int] | None  # EpisodeSeed(...) of the belief's generator; None without belief
    zone: ExclusionZone | None = None
    truth: Truth | None = None
    make_belief: Callable[[Any], Any] | None = None  # rng -> belief (FieldConfig.make_belief)


def replay(inputs: TickInputs, setup: ReplaySetup, *,
           on_tick: Callable[[Search, ReplayVehicle], None] | None = None) -> SearchResult:
    """Run ``setup``'s strategy on ``inputs`` until the tree ends the search or the record ends."""
    vehicle = ReplayVehicle(inputs, setup.acceptance_radius_m)
    sensor = ReplaySensor(vehicle)
    belief = None
    if needs_belief(setup.strategy):
        if setup.make_belief is None or setup.filter_seed is None:
            raise ValueError(f"replaying {setup.strategy!r} needs a belief: make_belief and filter_seed")
        from autonomy.seeding import EpisodeSeed

        belief = setup.make_belief(EpisodeSeed(*setup.filter_seed).generator("filter"))
    search = Search(vehicle, sensor, setup.strategy, setup.search, setup.strategy_params, belief, zone=setup.zone,
                    tick_period_s=setup.tick_period_s, caps=setup.caps, truth=setup.truth, namespace="/osl/replay")
    outcome = None
    try:
        while outcome is None and vehicle.advance():
            outcome = search.tick()
            if on_tick is not None:
                on_tick(search, vehicle)
    except BaseException:
        search.mission.stop()
        raise
    result = search.finish(outcome or Outcome.STOPPED)
    result.extra["record_ended"] = outcome is None
    return result


def compare_decisions(recorded: Sequence[dict[str, Any]], replayed: Sequence[dict[str, Any]]) -> list[str]:
    """Every difference between two decision lists (rows as :meth:`Decision.row` gives them), on the
    fields both hold of :data:`COMPARED`; empty when they agree exactly."""
    out = []
    for i, (a, b) in enumerate(zip(recorded, replayed, strict=False)):
        for key in COMPARED:
            if key in a and key in b and _norm(a[key]) != _norm(b[key]):
                out.append(f"decision {i}: {key} recorded {_norm(a[key])!r}, replayed {_norm(b[key])!r}")
    if len(recorded) != len(replayed):
        out.append(f"{len(recorded)} decisions recorded, {len(replayed)} replayed")
    return out


def _norm(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return tuple(_norm(v) for v in value)
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else value


@dataclass(frozen=True)
class WhatIf:
    """At a recorded decision: what the other tree had decided by then (None: nothing yet)."""

    recorded: dict[str, Any]
    other: dict[str, Any] | None

    @property
    def same_behaviour(self) -> bool:
        return self.other is not None and self.other["behaviour"] == self.recorded["behaviour"]


def what_if(recorded: Sequence[dict[str, Any]], other: Sequence[dict[str, Any]]) -> list[WhatIf]:
    """Pair each recorded decision with the other tree's newest decision at or before its time."""
    pairs, j = [], -1
    for d in recorded:
        while j + 1 < len(other) and other[j + 1]["time_s"] <= d["time_s"]:
            j += 1
        pairs.append(WhatIf(d, other[j] if j >= 0 else None))
    return pairs


# -- mission folders ---------------------------------------------------------------------------------


def save_replay_setup(log_dir: str | Path, *, field_path: str | Path, strategy: str,
                      filter_seed: tuple[int, int, int] | None, acceptance_radius_m: float, tick_period_s: float,
                      zone: ExclusionZone | None, truth: Truth | None) -> None:
    """What a replay of this mission needs beside its records (``ticks.jsonl``, ``decisions.jsonl``): a
    copy of the field file and ``replay.json``."""
    log_dir = Path(log_dir)
    copy = log_dir / FIELD_DIR / Path(field_path).name
    copy.parent.mkdir(parents=True, exist_ok=True)
    if Path(field_path).resolve() != copy.resolve():
        shutil.copyfile(field_path, copy)
    meta = {
        "strategy": strategy,
        "field_file": str(field_path),
        "field_copy": str(copy.relative_to(log_dir)),
        "filter_seed": None if filter_seed is None else list(filter_seed),
        "acceptance_radius_m": acceptance_radius_m,
        "tick_period_s": tick_period_s,
        "zone": None if zone is None else {"x_m": zone.x_m, "y_m": zone.y_m, "radius_m": zone.radius_m,
                                           "margin_m": zone.margin_m},
        "truth": None if truth is None else asdict(truth),
    }
    (log_dir / REPLAY_FILE).write_text(json.dumps(meta, indent=2) + "\n")


@dataclass(frozen=True)
class Recorded:
    """What a replay starts from: the inputs, the recorded decisions and the setup they were taken with."""

    title: str
    inputs: TickInputs
    decisions: list[dict[str, Any]]
    setup: ReplaySetup
    notes: tuple[str, ...] = ()


def load_mission(folder: str | Path) -> Recorded:
    """Read a mission folder; a missing or bad file is an error naming it."""
    folder = Path(folder)
    for name in (REPLAY_FILE, TICKS_FILE):
        if not (folder / name).is_file():
            raise FileNotFoundError(f"{folder}: no {name}; a replay needs a mission folder written by osl mission "
                                    f"({TICKS_FILE}, {REPLAY_FILE}, {FIELD_DIR}/NAME.toml, {DECISIONS_FILE})")
    try:
        meta = json.loads((folder / REPLAY_FILE).read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{folder / REPLAY_FILE}: not JSON: {exc}") from None
    config = load_field(folder / meta["field_copy"])
    z, t = meta.get("zone"), meta.get("truth")
    setup = ReplaySetup(
        strategy=meta["strategy"], search=config.search, strategy_params=config.strategy, caps=config.caps,
        tick_period_s=float(meta["tick_period_s"]), acceptance_radius_m=float(meta["acceptance_radius_m"]),
        filter_seed=None if meta.get("filter_seed") is None else tuple(meta["filter_seed"]),
        zone=None if z is None else ExclusionZone(z["x_m"], z["y_m"], z["radius_m"], margin_m=z["margin_m"]),
        truth=None if t is None else Truth(tuple(t["source_xy"]), t["pass_radius_m"], t["success_radius_m"]),
        make_belief=config.make_belief)
    return Recorded(f"{config.id} {setup.strategy} ({folder})", TickInputs.load(folder / TICKS_FILE),
                    read_decisions(folder / DECISIONS_FILE), setup)


def read_decisions(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``decisions.jsonl`` (a torn last line, from a log written as it goes, is dropped)."""
    path = Path(path)
    return [row for _, row in read_jsonl(path, "decision")] if path.exists() else []
