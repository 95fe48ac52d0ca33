"""Episodes per minute per core, for each mode, scenario and strategy (one process, warm caches).

    python -m benchmarks.campaign [--runs 4] [--strategies hybrid,fast_cognitive] [--modes kinematic,dynamic]

Prints one row per (mode, scenario, strategy) and, for kinematic mode, the projected wall time of
the paper's design (200 runs x S1-S3 x the strategies given) on this machine's cores. Then the
campaign's way (``--sharing``): the strategies of each (scenario, run) in one shared river
(``simulate_together``) against the same episodes one at a time, in the same process: episodes per
minute both ways and the ratio. Then where a campaign's time goes (``--breakdown RUNS``): for
RUNS (scenario, run) groups of the strategies per scenario, the group's time split into its river's steps,
the probes' samples, the boats' moves, the strategies' own computation and the rest; the river's cost per
step in the group beside the same river stepped alone; and the paper's design projected from it, e.g.

    python -m benchmarks.campaign --modes kinematic --scenarios s1 --runs 1 --sharing 0 --breakdown 4 \\
        --strategies fast_cognitive,hybrid,infotaxis,silkworm

The paper's design measured end to end is ``osl campaign`` (README).
"""

from __future__ import annotations

import argparse
import os
import time

from autonomy.seeding import EpisodeSeed
from scenarios.catalog import load_scenario
from scenarios.episode import simulate, simulate_together
from scenarios.worlds import build_river


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=4)
    parser.add_argument("--scenarios", default="s1,s2,s3,mondego")
    parser.add_argument("--strategies", default="hybrid,fast_cognitive")
    parser.add_argument("--modes", default="kinematic,dynamic")
    parser.add_argument("--sharing", type=int, default=2, metavar="RUNS",
                        help="runs per S1-S3 scenario for the shared-river comparison (0: skip)")
    parser.add_argument("--breakdown", type=int, default=0, metavar="RUNS",
                        help="runs per S1-S3 scenario for the time breakdown (0: skip)")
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
    if args.breakdown:
        breakdown(args.breakdown, strategies)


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


def breakdown(runs: int, strategies: list[str]) -> None:
    """Time per (scenario, run) group of ``strategies``, split by timing the river's steps, the probes' samples
    and the boats' moves where they run (``River.step``, ``World._sample`` and ``World.move`` wrapped for the
    measurement), the strategies' own computation (the records' ``computation_time_s``) and the rest (the loop,
    the search's logging and routing); then the same river stepped alone for as many steps, and the paper's
    design (200 runs) projected. Wall-clock times (``perf_counter``, cheap enough to take around every step):
    run it on an idle core; the records' computation times are processor times."""
    from sitl import world

    timed_methods = {"river": (world.River, "step"), "probes": (world.World, "_sample"), "boats": (world.World, "move")}
    originals = {part: getattr(cls, name) for part, (cls, name) in timed_methods.items()}
    spent = dict.fromkeys(timed_methods, 0.0)

    def timed(part: str):
        method = originals[part]

        def wrapper(*args):
            t0 = time.perf_counter()
            method(*args)
            spent[part] += time.perf_counter() - t0
        return wrapper

    print(f"\nwhere a group's time goes ({', '.join(strategies)}; seed 2026, runs 1-{runs}; seconds per group; "
          "the river per step in the group and alone)")
    print(f"{'scenario':9} {'group':>6} {'river':>11} {'probes':>11} {'boats':>11} {'strategies':>11} {'the rest':>11}"
          f" {'steps':>6} {'us/step':>8} {'alone':>6}")
    total = river_total = 0.0
    for s_index, name in enumerate(("s1", "s2", "s3")):
        scenario = load_scenario(name)
        sums = dict.fromkeys(("group", *timed_methods, "own", "steps", "alone"), 0.0)
        for run in range(1, runs + 1):
            seed = EpisodeSeed(2026, s_index, run)
            spent.update(dict.fromkeys(spent, 0.0))
            for part, (cls, attr) in timed_methods.items():
                setattr(cls, attr, timed(part))
            try:
                t0 = time.perf_counter()
                episodes = simulate_together(scenario, strategies, seed)
                sums["group"] += time.perf_counter() - t0
            finally:
                for part, (cls, attr) in timed_methods.items():
                    setattr(cls, attr, originals[part])
            for part, seconds in spent.items():
                sums[part] += seconds
            sums["own"] += sum(e.measures["computation_time_s"] for e in episodes)
            n = episodes[0].world.river.steps
            sums["steps"] += n
            river = build_river(scenario, seed)  # the same river again, spun up, then stepped as often alone
            t0 = time.perf_counter()
            for _ in range(n):
                river.step()
            sums["alone"] += time.perf_counter() - t0
        m = {k: v / runs for k, v in sums.items()}
        rest = m["group"] - m["river"] - m["probes"] - m["boats"] - m["own"]
        total, river_total = total + m["group"], river_total + m["river"]
        cells = " ".join(f"{m[k]:5.2f} ({100 * m[k] / m['group']:2.0f}%)" for k in ("river", "probes", "boats", "own"))
        print(f"{scenario.id:9} {m['group']:6.2f} {cells} {rest:5.2f} ({100 * rest / m['group']:2.0f}%) "
              f"{m['steps']:6.0f} {1e6 * m['river'] / m['steps']:8.1f} {1e6 * m['alone'] / m['steps']:6.1f}")
    cores = os.cpu_count() or 1
    print(f"paper design projected: {200 * total / 60:.1f} core-minutes ({200 * river_total / 60:.1f} of them "
          f"rivers), {200 * total / 60 / cores:.1f} min on {cores} cores if every core is busy")


if __name__ == "__main__":
    main()
