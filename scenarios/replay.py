"""``osl replay``: re-run the belief and the tree of a mission or a campaign episode on what it saw.

``osl replay runs/demo`` reads a mission folder (``osl mission --log``, SITL or the real boat);
``osl replay results/ --episode s3/hybrid/7`` takes a campaign episode: its record names the
scenario, strategy, mode and seed, the episode is simulated again (bit for bit the same, or the
replay says the world has changed) to regain the tick inputs, and the replay is checked against the
decisions in the record. The core is the boat's (``autonomy.replay``); this module is the command.

With the recorded setup the replay must reproduce every decision exactly (exit 0; else the
differences are listed and the exit is 1). ``--strategy`` and ``--set KEY=VALUE`` (a strategy
parameter) replay open loop on the recorded path and print, at each recorded decision, what the
other setup had decided by then. ``--animate out.gif|out.mp4`` writes the replay's animation.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from autonomy.replay import Recorded, ReplaySetup, compare_decisions, load_mission, replay, what_if
from autonomy.search import SearchResult, Truth
from autonomy.seeding import EpisodeSeed
from autonomy.strategies.mission import check_strategy, needs_belief

EXIT_DIFFERENT = 1


def episode_setup(scenario, strategy: str, seed: EpisodeSeed, result: SearchResult) -> ReplaySetup:
    """The replay setup of an in-process episode (``scenarios.episode``) that gave ``result``."""
    return ReplaySetup(
        strategy=strategy, search=scenario.search, strategy_params=scenario.strategy, caps=scenario.caps,
        tick_period_s=1.0 / scenario.field.probe.rate_hz, acceptance_radius_m=result.routed.inner.acceptance_radius_m,
        filter_seed=(seed.campaign_seed, seed.scenario_index, seed.run_index) if needs_belief(strategy) else None,
        zone=result.zone, make_belief=scenario.field.make_belief,
        truth=Truth((scenario.source.x_m, scenario.source.y_m), scenario.field.pass_radius_m,
                    scenario.success_radius_m))


def select_record(records: list[dict[str, Any]], selector: str) -> dict[str, Any]:
    """The record named ``SCENARIO/STRATEGY/RUN`` (scenario by name or versioned id), plus
    ``/MODE`` when the file holds several modes."""
    parts = selector.split("/")
    if len(parts) not in (3, 4) or not parts[2].isdigit():
        raise ValueError(f"--episode: expected SCENARIO/STRATEGY/RUN[/MODE] (e.g. s3/hybrid/7), got {selector!r}")
    name, strategy, run = parts[0], parts[1], int(parts[2])
    found = [r for r in records if name in (r["scenario_id"], r["scenario_id"].partition("-v")[0])
             and r["strategy"] == strategy and int(r["run_index"]) == run
             and (len(parts) == 3 or r["mode"] == parts[3])]
    if not found:
        raise ValueError(f"--episode {selector}: no such record (the file has {len(records)} records)")
    if len(found) > 1:
        raise ValueError(f"--episode {selector}: {len(found)} records match (modes "
                         f"{', '.join(sorted({r['mode'] for r in found}))}); add /MODE")
    return found[0]


def from_campaign(path: str | Path, selector: str, scenario_dirs=()) -> Recorded:
    """A campaign episode: re-simulated for its inputs, checked against its record."""
    import numpy as np

    from scenarios import catalog
    from scenarios.episode import simulate
    from scenarios.records import RECORDS_FILE, load_records

    path = Path(path)
    file = path / RECORDS_FILE if path.is_dir() else path
    if not file.is_file():
        raise FileNotFoundError(f"{path}: no {RECORDS_FILE} here")
    rec = select_record(load_records(file), selector)
    scenario = catalog.load_scenario(rec["scenario_id"].partition("-v")[0], scenario_dirs)
    notes = []
    if scenario.id != rec["scenario_id"]:
        notes.append(f"the record is of {rec['scenario_id']}, the catalog now has {scenario.id}")
    seed = EpisodeSeed(**rec["seed"])
    episode = simulate(scenario, rec["strategy"], seed, rec["mode"])
    if not np.array_equal(np.round(episode.trajectory, 2), np.array(rec["trajectory"], dtype=float)):
        notes.append(f"the episode simulated again does not follow the recorded trajectory (recorded with "
                     f"revision {rec.get('revision', '?')}): the world or the code has changed")
    decisions = rec.get("decision_log")
    if decisions is None:
        notes.append("the record holds no decisions (written before they were recorded): compared with the "
                     "episode simulated again")
        decisions = [d.row() for d in episode.mission.record]
    setup = episode_setup(scenario, rec["strategy"], seed, episode.result)
    title = f"{scenario.id} {rec['strategy']} {rec['mode']} run {rec['run_index']}"
    return Recorded(title, episode.result.inputs, decisions, setup, tuple(notes))


def with_changes(setup: ReplaySetup, strategy: str | None, sets: list[str]) -> ReplaySetup:
    """``setup`` with another strategy and/or strategy parameters ``KEY=VALUE``."""
    changes: dict[str, Any] = {}
    fields = {f.name: f for f in dataclasses.fields(setup.strategy_params)}
    for item in sets:
        key, sep, text = item.partition("=")
        if not sep or key not in fields:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE with KEY a strategy parameter "
                             f"({', '.join(fields)})")
        kind = type(getattr(setup.strategy_params, key))
        try:
            changes[key] = kind(text)
        except ValueError:
            raise ValueError(f"--set {item!r}: {key} takes a {kind.__name__}") from None
    params = dataclasses.replace(setup.strategy_params, **changes)
    if strategy is not None:
        try:
            check_strategy(strategy)
        except ValueError as exc:
            raise ValueError(f"--strategy: {exc}") from None
    new = strategy or setup.strategy
    seed = setup.filter_seed
    if seed is None and needs_belief(new):
        seed = (0, 0, 0)
    return dataclasses.replace(setup, strategy=new, strategy_params=params, filter_seed=seed)


def _goal(row: dict[str, Any] | None) -> str:
    if row is None:
        return "-"
    x, y = row["waypoints_m"][-1]
    return f"{row['behaviour']} → ({x:.1f}, {y:.1f})"


def main(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    try:
        recorded = from_campaign(args.path, args.episode, args.scenario_dir) if args.episode \
            else load_mission(args.path)
        other = with_changes(recorded.setup, args.strategy, args.set) if args.strategy or args.set else None
    except (ValueError, FileNotFoundError, KeyError) as exc:
        print(f"osl replay: error: {exc}", file=sys.stderr)
        return 2
    for note in recorded.notes:
        console.print(f"[yellow]note:[/] {note}")
    result = replay(recorded.inputs, recorded.setup)
    replayed = [d.row() for d in result.mission.record]
    differences = compare_decisions(recorded.decisions, replayed)
    console.print(f"{recorded.title}: {len(recorded.inputs) - 1} ticks replayed, {len(recorded.decisions)} "
                  f"decisions recorded, {len(replayed)} replayed")
    if differences:
        console.print(f"[red]the replay differs from the record in {len(differences)} places:[/]")
        for line in differences[:args.max_differences]:
            console.print(f"  {line}")
    else:
        console.print("[green]every recorded decision reproduced exactly[/]")
    animated = recorded.setup
    if other is not None:
        changed = replay(recorded.inputs, other)
        pairs = what_if(recorded.decisions, [d.row() for d in changed.mission.record])
        table = Table(title=f"what if: {other.strategy} {' '.join(args.set)} (open loop on the recorded path)")
        for column in ("#", "t (s)", "recorded", "what-if, by then", "decided at (s)"):
            table.add_column(column)
        for i, p in enumerate(pairs):
            table.add_row(str(i), f"{p.recorded['time_s']:.1f}", _goal(p.recorded), _goal(p.other),
                          "-" if p.other is None else f"{p.other['time_s']:.1f}")
        console.print(table)
        same = sum(p.same_behaviour for p in pairs)
        console.print(f"same behaviour at {same} of {len(pairs)} recorded decisions; the what-if took "
                      f"{len(changed.mission.record)} decisions")
        animated = other
    if args.animate:
        from autonomy.animation import animate

        title = recorded.title if other is None else f"{recorded.title}, what if {other.strategy}"
        console.print(f"wrote {animate(recorded.inputs, animated, args.animate, title=title, frames=args.frames)}")
    return EXIT_DIFFERENT if differences else 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="re-run a mission's or campaign episode's belief and tree on what it saw")
    p.add_argument("path", help="a mission folder (osl mission --log), or a campaign folder / records.jsonl "
                   "with --episode")
    p.add_argument("--episode", metavar="SCENARIO/STRATEGY/RUN[/MODE]", help="the campaign episode to replay")
    p.add_argument("--strategy", help="what if: this strategy instead, open loop on the recorded path")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="what if: this strategy parameter instead (repeatable)")
    p.add_argument("--animate", metavar="GIF|MP4", help="write an animation of the replay (MP4 needs ffmpeg)")
    p.add_argument("--frames", type=int, default=120, help="frames of the animation (default 120)")
    p.add_argument("--max-differences", type=int, default=20, help="differences listed at most (default 20)")
    p.set_defaults(handler=main)
