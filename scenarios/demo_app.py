"""``osl demo``: the default SITL mission, no set-up: ``osl sitl`` + ``osl mission`` on a scenario.

It starts the simulated boat (``osl sitl``) on a free loopback port, runs the boat app
(``autonomy.app.mission``) against it with the scenario's field part, stops the SITL; with
``--missions N``, N such missions and the paper's Table 3 over them; with ``--compare``, each
mission's in-process dynamic twin (``scenarios.compare``).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path

from rich.console import Console

from autonomy.app.records import table3
from scenarios import catalog
from scenarios.sitl_app import SitlProcess
from sitl.transports import free_port


def demo_main(args: argparse.Namespace) -> int:
    """Start ``osl sitl`` on a scenario, run ``osl mission`` against it, stop the SITL; with
    ``--missions N``, N such missions (seeds seed..seed+N-1) and the paper's Table 3 over them;
    with ``--compare``, each mission's in-process dynamic episode and ``compare.md``."""
    from scenarios import compare

    out = Path(args.log)
    codes, measures = [], []
    for k in range(args.missions):
        seed = args.seed + k
        folder = out if args.missions == 1 else out / f"mission-{k + 1}"
        codes.append(_demo_one(args, seed, folder))
        path = folder / "mission" / "measures.json"
        if path.exists():
            measures.append(json.loads(path.read_text()))
        if args.compare:
            try:
                start_s = compare.sitl_arm_time_s(folder / "sitl")
            except (FileNotFoundError, ValueError):  # the SITL never armed: nothing to line up with
                start_s = 0.0
            Console(stderr=True).print(f"the same seed {seed} in-process (dynamic mode), armed at the SITL's "
                                       f"arm time {start_s:.2f} s ...")
            compare.run_dynamic(catalog.load_scenario(args.scenario, args.scenario_dir), args.strategy, seed,
                                folder / "dynamic", start_s=start_s)
    if args.missions > 1:
        table = table3(measures)
        (out / "table3.md").write_text(table + "\n")
        print(table)
    if args.compare:
        try:
            print(compare.write_comparison(out))
        except FileNotFoundError as exc:  # no mission left measures to compare
            print(f"osl demo: error: {exc}", file=sys.stderr)
    return max(codes)


def _demo_one(args: argparse.Namespace, seed: int, out: Path) -> int:
    from autonomy.app import mission

    port = free_port()
    sitl_args = ["--scenario", args.scenario, "--speed", str(args.speed), "--seed", str(seed), "--mavlink", f"udpout://127.0.0.1:{port}",
                 "--gcs", "none", "--sensor-out", "tcp://127.0.0.1:0", "--log", str(out / "sitl")]
    console = Console(stderr=True)
    console.print(f"starting the SITL: osl sitl {' '.join(sitl_args)}")
    scenario = catalog.load_scenario(args.scenario, args.scenario_dir)
    folders = os.pathsep.join([*args.scenario_dir, os.environ.get(catalog.SCENARIO_PATH_ENV, "")]).strip(os.pathsep)
    with SitlProcess(sitl_args, env={"PYTHONUNBUFFERED": "1", catalog.SCENARIO_PATH_ENV: folders}) as sitl:
        margs = mission_arguments(["--connect", f"udpin://127.0.0.1:{port}",
                                   "--sensor", sitl.ready["sensor"].replace("tcp://", "socket://"),
                                   "--strategy", args.strategy, "--seed", str(seed), "--log", str(out / "mission"),
                                   "--truth", f"{scenario.source.x_m},{scenario.source.y_m}"])
        margs.field_path = catalog.scenario_path(args.scenario, args.scenario_dir)
        code = mission.main(margs)
        sitl.stop(signal.SIGINT, timeout_s=20.0)
    if sitl.done is not None:
        console.print("osl sitl done " + json.dumps(sitl.done))
    return code


def mission_arguments(argv: list[str]) -> argparse.Namespace:
    """``osl mission`` arguments parsed by its own parser (its defaults for everything not given)."""
    from autonomy.app import mission

    parser = argparse.ArgumentParser(prog="osl")
    mission.add_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["mission", *argv])


def add_parsers(sub: argparse._SubParsersAction) -> None:
    from autonomy.strategies.mission import strategy_argument

    demo = sub.add_parser("demo", help="the default SITL mission: osl sitl + osl mission on mondego, no set-up")
    demo.add_argument("--scenario", default="mondego")
    demo.add_argument("--strategy", type=strategy_argument, default="hybrid", metavar="NAME|policy:MODULE:CALLABLE",
                      help="a built-in strategy or policy:package.module:callable (default hybrid)")
    demo.add_argument("--speed", type=float, default=10.0,
                      help="SITL speed factor (default 10: the highest at which a MAVSDK mission stays faithful)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the first mission (plume, sensor, belief)")
    demo.add_argument("--missions", type=int, default=1,
                      help="run this many missions (seeds seed, seed+1, ...) and print Table 3 over them")
    demo.add_argument("--compare", action="store_true",
                      help="also run each seed in-process (dynamic mode) and write compare.md (see osl compare)")
    demo.add_argument("--log", default="runs/demo")
    demo.set_defaults(handler=demo_main)
