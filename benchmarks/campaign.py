"""Episodes per minute per core, for each mode, scenario and strategy (one process, warm caches).

    python -m benchmarks.campaign [--runs 4] [--strategies hybrid,fast_cognitive] [--modes kinematic,dynamic]

Prints one row per (mode, scenario, strategy) and, for kinematic mode, the projected wall time of
the paper's design (200 runs x S1-S3 x the strategies given) on this machine's cores. Then the
campaign's way (``--sharing``): the strategies of each (scenario, run) in one shared river
(``simulate_together``) against the same episodes one at a time, in the same process: episodes per
minute both ways and the ratio. The paper's design measured end to end is ``osl campaign`` (README).
"""

from __future__ import annotations

import argparse
import os
import time

from autonomy.seeding import EpisodeSeed
from scenarios.catalog import load_scenario
from scenarios.episode import simulate, simulate_together


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=4)
    parser.add_argument("--scenarios", default="s1,s2,s3,mondego")
    parser.add_argument("--strategies", default="hybrid,fast_cognitive")
    parser.add_argument("--modes", default="kinematic,dynamic")
    parser.add_argument("--sharing", type=int, default=2, metavar="RUNS",
                        help="runs per S1-S3 scenario for the shared-river comparison (0: skip)")
    args = parser.parse_args()
    scenarios = [load_scenario(s) for s in args.scenarios.split(",")]
    strategies = args.strategies.split(",")
    simulate(scenarios[0], strategies[0], EpisodeSeed(99, 0, 0), "kinematic")  # compile / load numba caches
    print(f"{'mode':10} {'scenario':11} {'strategy':15} {'episodes/min/core':>18} {'s/episode':>10} "
          f"{'sim s/episode':>14} {'success':>8}")
    per_episode: dict[tuple[str, str, str], float] = {}
    for mode in args.modes.split(","):
        for s_index, scenario in enumerate(scenarios):
            for strategy in strategies:
                t0 = time.perf_counter()
                sim_s = ok = 0
                for run in range(args.runs):
                    m = simulate(scenario, strategy, EpisodeSeed(0, s_index, run), mode).measures
                    sim_s += m["movement_time_s"]
                    ok += bool(m["success"])
                wall = (time.perf_counter() - t0) / args.runs
                per_episode[(mode, scenario.name, strategy)] = wall
                print(f"{mode:10} {scenario.id:11} {strategy:15} {60 / wall:18.1f} {wall:10.2f} "
                      f"{sim_s / args.runs:14.0f} {ok:>4}/{args.runs}")
    paper = [per_episode[("kinematic", name, st)] for name in ("s1", "s2", "s3") for st in strategies
             if ("kinematic", name, st) in per_episode]
    if paper:
        cores = os.cpu_count() or 1
        total = 200 * sum(paper)
        print(f"\nprojected paper design, kinematic, {len(paper) * 200} episodes: {total / 60:.1f} core-minutes, "
              f"{total / 60 / cores:.1f} min on {cores} cores")


    if args.sharing:
        sharing(args.sharing, strategies)


def sharing(runs: int, strategies: list[str]) -> None:
    """Episodes per minute, one at a time and sharing one river per (scenario, run)."""
    scenarios = [load_scenario(s) for s in ("s1", "s2", "s3")]
    walls, cpus = {}, {}
    for way in ("alone", "together"):
        t0, c0 = time.perf_counter(), time.process_time()
        for s_index, scenario in enumerate(scenarios):
            for run in range(runs):
                seed = EpisodeSeed(0, s_index, run)
                if way == "alone":
                    for strategy in strategies:
                        simulate(scenario, strategy, seed)
                else:
                    simulate_together(scenario, strategies, seed)
        walls[way], cpus[way] = time.perf_counter() - t0, time.process_time() - c0
    n = runs * len(scenarios) * len(strategies)
    rate = {way: 60 * n / cpu for way, cpu in cpus.items()}
    print(f"\nshared river, kinematic S1-S3, {n} episodes ({', '.join(strategies)}), per processor minute: one at "
          f"a time {rate['alone']:.1f}, together {rate['together']:.1f}: {cpus['alone'] / cpus['together']:.2f}x "
          f"(wall {walls['alone']:.0f} s against {walls['together']:.0f} s, on a shared machine)")


if __name__ == "__main__":
    main()
