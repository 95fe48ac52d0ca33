"""The ``osl`` command: one entry point for scenarios, simulation, missions and reports."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from rich.console import Console
from rich.table import Table

from scenarios import catalog, compare, mission_app, plume_plot, run_app, sitl_app, tree_picture

Handler = Callable[[argparse.Namespace], int]


def _scenarios_list(args: argparse.Namespace) -> int:
    table = Table(title="Scenarios")
    for column in ("id", "title", "source", "flow", "start"):
        table.add_column(column)
    for s in catalog.list_scenarios(args.scenario_dir):
        table.add_row(
            s.id, s.title,
            f"({s.source.x_m:g}, {s.source.y_m:g}) m, Q {s.source.release_rate_gps:g} g/s",
            f"{s.flow.speed_mps:g} m/s",
            f"({s.start.x_m:g}, {s.start.y_m:g}) m",
        )
    Console().print(table)
    return 0


def _scenarios_show(args: argparse.Namespace) -> int:
    s = catalog.load_scenario(args.scenario, args.scenario_dir)
    table = Table(title=f"{s.id}: {s.title}")
    table.add_column("key", no_wrap=True)
    table.add_column("value")
    table.add_column("unit", no_wrap=True)
    table.add_column("meaning")
    table.add_row("id", s.id, "", "versioned scenario id")
    for row in catalog.describe(s):
        table.add_row(*row)
    console = Console()
    if not console.is_terminal:  # piped or captured: do not wrap at 80 columns
        console = Console(width=160)
    console.print(table)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="osl", description="Odour source localisation with an autonomous surface vehicle: "
        "scenarios, simulation, SITL missions and the paper's campaigns.")
    parser.add_argument("--scenario-dir", action="append", default=[], metavar="DIR",
                        help="a folder of extra scenario TOML files (repeatable; also "
                        f"${catalog.SCENARIO_PATH_ENV})")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    scen = sub.add_parser("scenarios", help="list and show the scenario catalog")
    scen_sub = scen.add_subparsers(dest="action", required=True, metavar="ACTION")
    scen_sub.add_parser("list", help="list the known scenarios").set_defaults(handler=_scenarios_list)
    show = scen_sub.add_parser("show", help="print every parameter of a scenario, with units")
    show.add_argument("scenario", help="name (s3), versioned id (s3-v1) or path to a TOML file")
    show.set_defaults(handler=_scenarios_show)

    plume_plot.add_parser(sub)
    sitl_app.add_parser(sub)
    run_app.add_parsers(sub)
    mission_app.add_parsers(sub)
    compare.add_parser(sub)
    tree_picture.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler: Handler = args.handler
    try:
        return handler(args)
    except catalog.ScenarioError as exc:
        print(f"osl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
