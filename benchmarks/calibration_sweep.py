"""Mini campaign for calibrating the cognitive strategies: kinematic episodes of the catalog scenarios.

    python -m benchmarks.calibration_sweep RUNS SCENARIOS STRATEGIES [OUT.json]
    e.g. python -m benchmarks.calibration_sweep 8 s1,s2,s3 hybrid,fast_cognitive /tmp/base.json

Prints, per (scenario, strategy), the success rate, mean travelled distance, search time, distance
ratio, decisions, switches and the outcomes (EpisodeSeed(OSL_SEED, k, run), k the scenario's place in s1,
s2, s3, mondego, whichever are listed; OSL_SEED defaults to 0). Two worker processes (OSL_WORKERS to change);
OSL_STRATEGY="contact_hold_s=2", OSL_SEARCH="likelihood=censored,sigma_m_gpm3=1" and
OSL_PLUME="sinking_speed_mps=0.04" override strategy, search and plume parameters (a range as low:high, e.g.
OSL_SEARCH="prior_q_gps=1:20"). OSL_MODE=dynamic flies the boat's hull and autopilot logic in-process (the
SITL's physics), and OSL_SITL_SEEDS=1 makes run k the SITL mission of seed OSL_SEED + k (EpisodeSeed(OSL_SEED + k,
0, 0)), as `osl demo --missions` numbers them.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from autonomy.seeding import EpisodeSeed
from scenarios.catalog import load_scenario
from scenarios.episode import simulate

ORDER = ("s1", "s2", "s3", "mondego")
KEYS = ("success", "outcome", "travelled_distance_m", "search_time_s", "distance_ratio", "localisation_error_m",
        "decisions", "behaviour_switches", "first_detection_distance_m")


def overrides(variable: str) -> dict[str, float | str]:
    """Parameters to change, from e.g. OSL_STRATEGY="name=value,name=value" (numbers, or words)."""
    pairs = [p.split("=") for p in os.environ.get(variable, "").split(",") if p]
    return {k.strip(): _value(v.strip()) for k, v in pairs}


def _value(text: str) -> float | str | tuple[float, ...]:
    if ":" in text:  # a range, e.g. prior_q_gps=1:20
        return tuple(float(v) for v in text.split(":"))
    try:
        return float(text)
    except ValueError:
        return text


def one(job: tuple[str, int, str, int]) -> dict:
    name, index, strategy, run = job
    scenario = load_scenario(name)
    scenario = scenario.with_field(strategy=replace(scenario.strategy, **overrides("OSL_STRATEGY")),
                                   search=replace(scenario.search, **overrides("OSL_SEARCH")))
    scenario = replace(scenario, plume=replace(scenario.plume, **overrides("OSL_PLUME")))
    if os.environ.get("OSL_SITL_SEEDS"):  # run k is the SITL mission `--seed k` (EpisodeSeed(k, 0, 0))
        seed = EpisodeSeed(int(os.environ.get("OSL_SEED", "0")) + run, 0, 0)
    else:
        seed = EpisodeSeed(int(os.environ.get("OSL_SEED", "0")), index, run)
    m = simulate(scenario, strategy, seed, os.environ.get("OSL_MODE", "kinematic")).measures
    return {"scenario": name, "strategy": strategy, "run": run, **{k: m[k] for k in KEYS}}


def main() -> None:
    runs, scenarios, strategies = int(sys.argv[1]), sys.argv[2].split(","), sys.argv[3].split(",")
    jobs = [(s, ORDER.index(s), st, r) for s in scenarios for st in strategies for r in range(runs)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(int(os.environ.get("OSL_WORKERS", "2"))) as pool:
        rows = list(pool.map(one, jobs))
    for s in scenarios:
        for st in strategies:
            cell = [r for r in rows if r["scenario"] == s and r["strategy"] == st]
            ratio = [r["distance_ratio"] for r in cell if r["distance_ratio"] is not None
                     and math.isfinite(r["distance_ratio"])]
            print(f"{s} {st:15} success {np.mean([r['success'] for r in cell]):.2f} "
                  f"dist {np.mean([r['travelled_distance_m'] for r in cell]):6.0f} "
                  f"time {np.mean([r['search_time_s'] for r in cell]):6.0f} "
                  f"ratio {np.mean(ratio) if ratio else math.nan:5.2f} "
                  f"decisions {np.mean([r['decisions'] for r in cell]):5.0f} "
                  f"switches {np.mean([r['behaviour_switches'] for r in cell]):5.0f} "
                  f"first detection {np.nanmean([r['first_detection_distance_m'] or math.nan for r in cell]):5.1f} m "
                  f"outcomes {[r['outcome'] for r in cell]}")
    print(f"wall {time.perf_counter() - t0:.0f} s")
    if len(sys.argv) > 4:
        with open(sys.argv[4], "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
