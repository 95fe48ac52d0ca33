"""The same seed through the SITL and in-process: ``osl demo --compare`` and ``osl compare DIR``.

A SITL mission (``osl sitl`` + ``osl mission``, MAVSDK and the EZO-EC probe) and the in-process
``dynamic`` episode of the same scenario, strategy and seed share the plume, current, sensor-noise
and belief seeds (``EpisodeSeed(seed, 0, 0)``) and the same autonomy code; their measures come from
the same ``autonomy.mission_log``. ``comparison`` puts them side by side (pure: measure dicts in,
Markdown out); ``run_dynamic`` runs and saves the in-process episode next to a mission's folder;
``write_comparison`` reads a demo folder and writes ``compare.md``.

The in-process episode starts when the SITL mission did: the SITL's world runs 15-18 s of sim time
(10x) before the mission arms the boat, and on mondego the first leg's side depends on the plume
and current of that moment. ``sitl_arm_time_s`` reads the arm time from the SITL's
``events.csv``; ``run_dynamic(..., start_s=)`` runs the world that long before arming
(``scenarios.episode.simulate``) and records ``start_s`` in its measures.

A demo folder holds ``mission/measures.json`` (one mission) or ``mission-K/mission/measures.json``
(``--missions N``), each with ``sitl/`` (the SITL's logs) and, once compared,
``dynamic/measures.json`` beside ``mission/``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from autonomy import measures
from autonomy.measures import MEASURES

COMPARED = tuple((key, MEASURES[key].heading) for key in measures.COMPARED)
ALIGN_TOLERANCE_S = 0.005  # half a physics tick: the in-process start is the arm time rounded to the tick
HEADER = "| Measure | SITL | in-process dynamic | Δ (SITL − dynamic) |\n|---|---|---|---|"


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return None
    return float(v)


def _delta(a: float | None, b: float | None, integer: bool) -> str:
    if a is None or b is None:
        return ""
    d = a - b
    return f"{d:+.0f}" if integer else f"{d:+.2f}"


def _mission_rows(sitl: dict, dynamic: dict) -> list[str]:
    rows = []
    for key, label in COMPARED:
        a, b = sitl.get(key), dynamic.get(key)
        integer = isinstance(a, int) and isinstance(b, int)
        delta = "" if key == "success" else _delta(_number(a), _number(b), integer)
        cell = MEASURES[key].format
        rows.append(f"| {label} | {cell(a)} | {cell(b)} | {delta} |")
    return rows


def _mean_rows(pairs: Sequence[tuple[dict, dict]]) -> list[str]:
    n = len(pairs)
    rows = []
    for key, label in COMPARED:
        if key == "success":
            cells = [f"{100.0 * sum(bool(p[i].get(key)) for p in pairs) / n:.0f} %" for i in (0, 1)]
            rows.append(f"| Success rate | {cells[0]} | {cells[1]} | |")
            continue
        if key == "outcome":
            cells = [", ".join(f"{o} ×{c}" for o, c in sorted(Counter(str(p[i].get(key)) for p in pairs).items()))
                     for i in (0, 1)]
            rows.append(f"| Outcomes | {cells[0]} | {cells[1]} | |")
            continue
        cells = []
        for i in (0, 1):
            values = [v for p in pairs if (v := _number(p[i].get(key))) is not None]
            cell = f"{sum(values) / len(values):.2f}" if values else "n/a"
            cells.append(cell if len(values) in (0, n) else f"{cell} ({len(values)} of {n})")
        diffs = [a - b for p in pairs if (a := _number(p[0].get(key))) is not None
                 and (b := _number(p[1].get(key))) is not None]
        delta = f"{sum(diffs) / len(diffs):+.2f}" if diffs else ""
        if diffs and len(diffs) < n:
            delta += f" ({len(diffs)} of {n} pairs)"
        rows.append(f"| {label} | {cells[0]} | {cells[1]} | {delta} |")
    return rows


def comparison(missions: Sequence[tuple[str, dict, dict] | tuple[str, dict, dict, str]]) -> str:
    """Markdown: for each (title, SITL measures, in-process dynamic measures[, a note printed under
    the title]) a side-by-side table with the difference SITL − dynamic, then the means over the
    missions (success as a rate, outcomes counted; a mean over fewer missions than all says so; Δ is
    the mean of the paired differences). Missing or None measures read n/a."""
    if not missions:
        raise ValueError("comparison: no missions to compare")
    parts = []
    for title, sitl, dynamic, *note in missions:
        parts += [f"### {title}", "", *(f"{n}\n" for n in note), HEADER, *_mission_rows(sitl, dynamic), ""]
    parts += [f"### Means over {len(missions)} mission{'s' if len(missions) > 1 else ''}", "", HEADER,
              *_mean_rows([(m[1], m[2]) for m in missions])]
    return "\n".join(parts)


def sitl_arm_time_s(sitl_folder: str | Path) -> float:
    """The sim time at which the SITL's boat was first armed (the mission's start): the first
    ``armed`` row of the ``events.csv`` that ``osl sitl --log`` writes."""
    path = Path(sitl_folder) / "events.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no SITL events log (osl sitl --log writes it)")
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            if row.get("kind") == "armed":
                return float(row["time_s"])
    raise ValueError(f"{path}: no 'armed' event (the SITL's boat was never armed)")


def run_dynamic(scenario, strategy: str, seed: int, out: Path, start_s: float = 0.0):
    """The in-process ``dynamic`` episode of the SITL mission with this seed (``EpisodeSeed(seed, 0,
    0)``, as ``osl sitl --seed`` and ``osl mission --seed`` use), armed after ``start_s`` of sim
    time (the SITL's arm time); saves ``out/measures.json`` (with ``start_s``) and
    ``out/trajectory.csv``; returns the episode."""
    import numpy as np

    from autonomy.seeding import EpisodeSeed
    from scenarios.episode import simulate

    episode = simulate(scenario, strategy, EpisodeSeed(seed, 0, 0), mode="dynamic", start_s=start_s)
    episode.measures.update(strategy=strategy, scenario_id=scenario.id, seed=seed, mode="dynamic",
                            start_s=episode.start_s)
    out.mkdir(parents=True, exist_ok=True)
    (out / "measures.json").write_text(json.dumps(episode.measures, indent=2, default=str) + "\n")
    np.savetxt(out / "trajectory.csv", episode.trajectory, delimiter=",", header="time_s,x_m,y_m", comments="",
               fmt="%.3f")
    return episode


def _mission_folders(folder: Path) -> list[Path]:
    if (folder / "mission").is_dir():
        return [folder]
    numbered = [p for p in folder.glob("mission-*") if p.is_dir() and p.name[len("mission-"):].isdigit()]
    return sorted(numbered, key=lambda p: int(p.name[len("mission-"):]))


def _arm_time_or_none(mission_folder: Path) -> float | None:
    try:
        return sitl_arm_time_s(mission_folder / "sitl")
    except (FileNotFoundError, ValueError):
        return None


def _aligned(dynamic: dict, arm_s: float | None) -> bool:
    start = dynamic.get("start_s")
    return arm_s is not None and isinstance(start, int | float) and abs(start - arm_s) <= ALIGN_TOLERANCE_S


def _start_note(sitl: dict, dynamic: dict, arm_s: float | None) -> str:
    start = dynamic.get("start_s", 0.0)
    if arm_s is None:
        note = f"In-process start: {start:.2f} s of sim time; the SITL's arm time is unknown (no sitl/events.csv)."
    elif _aligned(dynamic, arm_s):
        note = f"In-process start: {start:.2f} s of sim time, the SITL's arm time ({arm_s:.2f} s)."
    else:
        note = f"In-process start: {start:.2f} s of sim time; **not aligned**: the SITL armed at {arm_s:.2f} s."
    if sitl.get("scenario_id") and sitl.get("scenario_id") != dynamic.get("scenario_id"):
        note += f" **Different scenarios**: SITL {sitl['scenario_id']}, in-process {dynamic.get('scenario_id')}."
    return note


def load_missions(folder: str | Path) -> tuple[list[tuple[str, dict, dict, str]], list[str]]:
    """The compared missions of a demo folder (title, SITL measures, dynamic measures, a note on
    when the in-process episode started against the SITL's arm time) and the mission folders
    skipped because one side's ``measures.json`` is missing."""
    folder = Path(folder)
    missions, skipped = [], []
    for m in _mission_folders(folder):
        paths = m / "mission" / "measures.json", m / "dynamic" / "measures.json"
        if not all(p.exists() for p in paths):
            skipped.append(str(m))
            continue
        sitl, dynamic = (json.loads(p.read_text()) for p in paths)
        name = "mission" if m == folder else m.name
        title = f"{name}: {dynamic.get('scenario_id')} · {dynamic.get('strategy')} · seed {dynamic.get('seed')}"
        missions.append((title, sitl, dynamic, _start_note(sitl, dynamic, _arm_time_or_none(m))))
    return missions, skipped


def align_dynamic(folder: str | Path, scenario=None, scenario_dirs: Sequence[str] = ()) -> list[Path]:
    """(Re)run the in-process episode of every mission of a demo folder whose ``dynamic/`` side is
    missing or did not start at the SITL's arm time; returns the mission folders re-run. The
    strategy is the SITL mission's, the seed the SITL's (``sitl/meta.json``), the scenario the one
    given or else the SITL's recorded id from the catalog."""
    from scenarios.catalog import ScenarioError, load_scenario

    redone = []
    for m in _mission_folders(Path(folder)):
        sitl_path, dynamic_path = m / "mission" / "measures.json", m / "dynamic" / "measures.json"
        arm_s = _arm_time_or_none(m)
        if not sitl_path.exists() or arm_s is None:
            continue
        if dynamic_path.exists() and _aligned(json.loads(dynamic_path.read_text()), arm_s):
            continue
        meta = json.loads((m / "sitl" / "meta.json").read_text())
        sitl = json.loads(sitl_path.read_text())
        try:
            chosen = scenario if scenario is not None else load_scenario(meta["scenario"], scenario_dirs)
        except ScenarioError as exc:
            raise ScenarioError(f"{m}: the SITL ran {meta['scenario']}: {exc} (pass --scenario with that "
                                "version's TOML file, or --no-run)") from exc
        run_dynamic(chosen, sitl["strategy"], int(meta["seed"]), m / "dynamic", start_s=arm_s)
        redone.append(m)
    return redone


def write_comparison(folder: str | Path) -> str:
    """``comparison`` of a demo folder's missions, written to ``folder/compare.md``; the text."""
    folder = Path(folder)
    missions, skipped = load_missions(folder)
    if not missions:
        raise FileNotFoundError(f"{folder}: no mission folder with both mission/measures.json and "
                                "dynamic/measures.json (run osl demo --compare)")
    text = comparison(missions)
    if skipped:
        text += "\n\nNot compared (a measures.json missing): " + ", ".join(skipped)
    (folder / "compare.md").write_text(text + "\n")
    return text


def _compare_main(args: argparse.Namespace) -> int:
    from scenarios.catalog import load_scenario

    try:
        if not args.no_run:
            scenario = load_scenario(args.scenario, args.scenario_dir) if args.scenario else None
            for m in align_dynamic(args.folder, scenario, args.scenario_dir):
                print(f"ran the in-process episode of {m} from the SITL's arm time", file=sys.stderr)
        text = write_comparison(args.folder)
    except FileNotFoundError as exc:
        print(f"osl compare: error: {exc}", file=sys.stderr)
        return 2
    print(text)
    print(f"wrote {Path(args.folder) / 'compare.md'}", file=sys.stderr)
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="SITL missions beside their in-process dynamic episodes (osl demo --compare)")
    p.add_argument("folder", help="an osl demo --compare log folder (rewrites its compare.md)")
    p.add_argument("--scenario", help="run the in-process side on this scenario (name, id or TOML file) "
                   "instead of the SITL's recorded one")
    p.add_argument("--no-run", action="store_true",
                   help="only tabulate: do not (re)run in-process episodes that are missing or not aligned")
    p.set_defaults(handler=_compare_main)
