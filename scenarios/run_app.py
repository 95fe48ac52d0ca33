"""``osl run``, ``osl campaign`` and ``osl report``: episodes and the paper's statistics."""

from __future__ import annotations

import argparse
import json
import sys

from rich.console import Console
from rich.table import Table

from autonomy.measures import MEASURES, SHOWN
from autonomy.strategies.mission import check_strategy, strategy_argument
from scenarios import catalog


def _run(args: argparse.Namespace) -> int:
    from autonomy.seeding import EpisodeSeed
    from scenarios.episode import simulate

    scenario = catalog.load_scenario(args.scenario, args.scenario_dir)
    seed = EpisodeSeed(args.seed, args.scenario_index, args.run_index)
    episode = simulate(scenario, args.strategy, seed, args.mode)
    if args.json:
        print(json.dumps(episode.record() if args.json == "full" else episode.measures))
    else:
        table = Table(title=f"{scenario.id} · {args.strategy} · {args.mode} · seed {args.seed}")
        table.add_column("measure", no_wrap=True)
        table.add_column("value")
        for key in SHOWN:
            table.add_row(MEASURES[key].heading, MEASURES[key].format(episode.measures[key]))
        Console().print(table)
    if args.plot:
        from scenarios.episode_plot import plot_episode

        print(f"wrote {plot_episode(episode, args.plot)}", file=sys.stderr)
    if args.animate:
        from autonomy.animation import animate
        from scenarios.replay import episode_setup

        setup = episode_setup(scenario, args.strategy, seed, episode.result)
        title = f"{scenario.id} {args.strategy} seed {args.seed}"
        out = animate(episode.result.inputs, setup, args.animate, title=title)
        print(f"wrote {out}", file=sys.stderr)
    return 0


def _campaign(args: argparse.Namespace) -> int:
    from scenarios.campaign import CampaignSpec, run_campaign

    spec = CampaignSpec(tuple(_split(args.scenarios)), tuple(_split(args.strategies)), args.runs, args.seed, args.mode)
    for name in spec.strategies:
        try:
            check_strategy(name)
        except ValueError as exc:
            raise catalog.ScenarioError(f"--strategies: {exc}") from None
    records = run_campaign(spec, args.out, workers=args.workers, dask_address=args.dask,
                           scenario_dirs=args.scenario_dir, progress=not args.quiet)
    print(f"{len(records)} records in {args.out}")
    if not args.no_report:
        from scenarios.report import write_report

        print(f"wrote {write_report(args.out)}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from scenarios.report import write_report

    path = write_report(args.results, plots=not args.no_plots)
    print(path.read_text())
    print(f"wrote {path}", file=sys.stderr)
    return 0


def _split(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def add_parsers(sub: argparse._SubParsersAction) -> None:
    from scenarios.episode import MODES

    run = sub.add_parser("run", help="run one episode and print the paper's measures (optionally a picture)")
    run.add_argument("--scenario", default="s1")
    run.add_argument("--strategy", type=strategy_argument, default="hybrid", metavar="NAME|policy:MODULE:CALLABLE",
                     help="a built-in strategy or policy:package.module:callable (default hybrid)")
    run.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    run.add_argument("--scenario-index", type=int, default=0, help="replay a campaign episode: its scenario index")
    run.add_argument("--run-index", type=int, default=0, help="replay a campaign episode: its run index")
    run.add_argument("--mode", choices=MODES, default="kinematic")
    run.add_argument("--plot", metavar="PNG", help="write the trajectory over the plume here")
    run.add_argument("--animate", metavar="GIF|MP4", help="write an animation of the episode (its replay) here")
    run.add_argument("--json", nargs="?", const="measures", choices=("measures", "full"),
                     help="print the measures (or the full record) as JSON instead of a table")
    run.set_defaults(handler=_run)

    camp = sub.add_parser("campaign", help="run many episodes (scenarios x strategies x runs), resumable")
    camp.add_argument("--scenarios", default="s1,s2,s3")
    camp.add_argument("--strategies", default="fast_cognitive,hybrid")
    camp.add_argument("--runs", type=int, default=200)
    camp.add_argument("--seed", type=int, default=0, help="campaign seed")
    camp.add_argument("--mode", choices=MODES, default="kinematic")
    camp.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    camp.add_argument("--dask", metavar="ADDRESS", help="run on a Dask cluster instead (tcp://scheduler:8786)")
    camp.add_argument("--out", required=True, help="results folder (records.jsonl; rerun to resume)")
    camp.add_argument("--no-report", action="store_true", help="skip writing report.md at the end")
    camp.add_argument("--quiet", action="store_true", help="no progress bar")
    camp.set_defaults(handler=_campaign)

    rep = sub.add_parser("report", help="the paper's Table 2 and figures from a results folder")
    rep.add_argument("results")
    rep.add_argument("--no-plots", action="store_true")
    rep.set_defaults(handler=_report)
