"""The ``osl`` command: one entry point for scenarios, simulation, missions and reports.

``osl mission`` is the boat's program: for it the dispatcher loads the boat app
(``autonomy.app.mission``) and nothing of the simulator; every other command is the simulator's.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from autonomy.app import mission as mission_app
from autonomy.tomlconfig import ConfigError, find_file, is_path, search_path

Handler = Callable[[argparse.Namespace], int]
BUILTIN_CATALOG = Path(__file__).with_name("catalog")  # scenarios.catalog.BUILTIN_DIR, without loading it
SCENARIO_PATH_ENV = "OSL_SCENARIO_PATH"
BOAT_COMMANDS = frozenset({"mission"})



def _scenarios_list(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from scenarios import catalog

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
    from rich.console import Console
    from rich.table import Table

    from scenarios import catalog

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


def build_parser(boat_only: bool = False) -> argparse.ArgumentParser:
    """The whole ``osl`` parser; ``boat_only``: just ``osl mission`` (what the boat loads)."""
    parser = argparse.ArgumentParser(
        prog="osl", description="Odour source localisation with an autonomous surface vehicle: "
        "scenarios, simulation, SITL missions and the paper's campaigns.")
    parser.add_argument("--scenario-dir", action="append", default=[], metavar="DIR",
                        help="a folder of extra scenario TOML files (repeatable; also "
                        f"${SCENARIO_PATH_ENV})")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    mission_app.add_parser(sub, " (a name is looked up in the scenario folders)")
    if boat_only:
        return parser
    from scenarios import compare, demo_app, plume_plot, replay, run_app, sitl_app, tree_picture

    scen = sub.add_parser("scenarios", help="list and show the scenario catalog")
    scen_sub = scen.add_subparsers(dest="action", required=True, metavar="ACTION")
    scen_sub.add_parser("list", help="list the known scenarios").set_defaults(handler=_scenarios_list)
    show = scen_sub.add_parser("show", help="print every parameter of a scenario, with units")
    show.add_argument("scenario", help="name (s3), versioned id (s3-v1) or path to a TOML file")
    show.set_defaults(handler=_scenarios_show)

    plume_plot.add_parser(sub)
    sitl_app.add_parser(sub)
    run_app.add_parsers(sub)
    demo_app.add_parsers(sub)
    compare.add_parser(sub)
    tree_picture.add_parser(sub)
    replay.add_parser(sub)
    return parser


def _command(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv`` (the first word that is not a global option or its value)."""
    words = iter(argv)
    for word in words:
        if word == "--scenario-dir":
            next(words, None)
        elif not word.startswith("-"):
            return word
    return None


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    boat = _command(argv) in BOAT_COMMANDS
    args = build_parser(boat_only=boat).parse_args(argv)
    handler: Handler = args.handler
    try:
        if args.command == "mission":
            ref = args.field if is_path(args.field) else args.field.partition("-v")[0]
            folders = search_path(args.scenario_dir, SCENARIO_PATH_ENV, BUILTIN_CATALOG)
            args.field_path = find_file(ref, folders, "field file or scenario")
        return handler(args)
    except ConfigError as exc:
        print(f"osl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
