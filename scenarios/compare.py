"""The same seed through the SITL and in-process: ``osl demo --compare`` and ``osl compare DIR``.

A SITL mission (``osl sitl`` + ``osl mission``, MAVSDK and the EZO-EC probe) and the in-process
``dynamic`` episode of the same scenario, strategy and seed share the plume, current, sensor-noise
and belief seeds (``EpisodeSeed(seed, 0, 0)``) and the same autonomy code; their measures come from
the same ``autonomy.mission_log``. ``comparison`` puts them side by side (pure: measure dicts in,
Markdown out); ``run_dynamic`` runs and saves the in-process episode next to a mission's folder;
``write_comparison`` reads a demo folder and writes ``compare.md``.

A demo folder holds ``mission/measures.json`` (one mission) or ``mission-K/mission/measures.json``
(``--missions N``), each with ``dynamic/measures.json`` beside ``mission/`` once compared.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

COMPARED = (("success", "Success"), ("outcome", "Outcome"), ("search_time_s", "Search time (s)"),
            ("travelled_distance_m", "Travelled distance (m)"), ("distance_ratio", "Distance ratio"),
            ("localisation_error_m", "Localisation error (m)"),
            ("first_detection_distance_m", "Dist. to source, first detection (m)"),
            ("first_detection_time_s", "Time of first detection (s)"), ("decisions", "Decisions (n)"),
            ("behaviour_switches", "Behaviour switches (n)"), ("crossflow_decisions", "Crossflow decisions (n)"),
            ("source_directed_decisions", "Source directed decisions (n)"), ("detections_n", "Detections (n)"),
            ("samples_n", "Samples (n)"))
HEADER = "| Measure | SITL | in-process dynamic | Δ (SITL − dynamic) |\n|---|---|---|---|"


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return None
    return float(v)


def _cell(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.2f}"
    return str(v)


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
        rows.append(f"| {label} | {_cell(a)} | {_cell(b)} | {delta} |")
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


def comparison(missions: Sequence[tuple[str, dict, dict]]) -> str:
    """Markdown: for each (title, SITL measures, in-process dynamic measures) a side-by-side
    table with the difference SITL − dynamic, then the means over the missions (success as a rate,
    outcomes counted; a mean over fewer missions than all says so; Δ is the mean of the paired
    differences). Missing or None measures read n/a."""
    if not missions:
        raise ValueError("comparison: no missions to compare")
    parts = []
    for title, sitl, dynamic in missions:
        parts += [f"### {title}", "", HEADER, *_mission_rows(sitl, dynamic), ""]
    parts += [f"### Means over {len(missions)} mission{'s' if len(missions) > 1 else ''}", "", HEADER,
              *_mean_rows([(s, d) for _, s, d in missions])]
    return "\n".join(parts)


def run_dynamic(scenario, strategy: str, seed: int, out: Path):
    """The in-process ``dynamic`` episode of the SITL mission with this seed (``EpisodeSeed(seed, 0,
    0)``, as ``osl sitl --seed`` and ``osl mission --seed`` use); saves ``out/measures.json`` and
    ``out/trajectory.csv``; returns the episode."""
    import numpy as np

    from scenarios.episode import simulate
    from scenarios.seeding import EpisodeSeed

    episode = simulate(scenario, strategy, EpisodeSeed(seed, 0, 0), mode="dynamic")
    episode.measures.update(strategy=strategy, scenario_id=scenario.id, seed=seed, mode="dynamic")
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


def load_missions(folder: str | Path) -> tuple[list[tuple[str, dict, dict]], list[str]]:
    """The compared missions of a demo folder (title, SITL measures, dynamic measures) and the
    mission folders skipped because one side's ``measures.json`` is missing."""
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
        missions.append((title, sitl, dynamic))
    return missions, skipped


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
    try:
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
    p.set_defaults(handler=_compare_main)
