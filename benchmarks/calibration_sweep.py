"""Mini campaign for calibrating the cognitive strategies: kinematic episodes of the catalog scenarios.

    python -m benchmarks.calibration_sweep RUNS SCENARIOS STRATEGIES [OUT.json]
    e.g. python -m benchmarks.calibration_sweep 8 s1,s2,s3 hybrid,fast_cognitive /tmp/base.json

Prints, per (scenario, strategy), the success rate, mean travelled distance, search time, distance
ratio, decisions, switches and how the episodes ended (EpisodeSeed(OSL_SEED, k, run), k the scenario's
place in s1, s2, s3, mondego, whichever are listed; OSL_SEED defaults to 0). Two worker processes (OSL_WORKERS
to change);
OSL_STRATEGY="contact_hold_s=2", OSL_SEARCH="likelihood=censored,sigma_m_gpm3=1" and
OSL_PLUME="sinking_speed_mps=0.04" override strategy, search and plume parameters (a range as low:high, e.g.
OSL_SEARCH="prior_q_gps=1:20"). OSL_MODE=dynamic flies the boat's hull and autopilot logic in-process (the
SITL's physics), and OSL_SITL_SEEDS=1 makes run k the SITL mission of seed OSL_SEED + k (EpisodeSeed(OSL_SEED + k,
0, 0)), as `osl demo --missions` numbers them.

OSL_PROBE=mean (a diagnostic, one scenario only): every probe reads the scenario's time-averaged plume at the
boat (3600 s of a river of seed MEAN_PLUME_SEED, sampled every 0.5 s on a 0.5 m grid at the probe's depth)
instead of the filaments, the probe's noise and lag, the belief and the strategy unchanged: what the search
does without intermittency.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from autonomy.seeding import EpisodeSeed
from scenarios import plume_plot
from scenarios.catalog import load_scenario
from scenarios.episode import simulate
from sitl.world import River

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


MEAN_PLUME_SEED = 300
"""The river seed of OSL_PROBE=mean's time-averaged plume (none of the sweeps' episodes uses it)."""


def mean_plume_concentration(maps: plume_plot.PlumeMaps):
    """A ``River.concentration_gpm3`` that reads ``maps.mean`` (bilinear, 0 outside; the map's depth is the
    probe's) instead of the filaments: every world's probe, truth log included, then sees the mean plume."""
    mean_at = RegularGridInterpolator((maps.y_m, maps.x_m), maps.mean, bounds_error=False, fill_value=0.0)

    def concentration_gpm3(river: River, x_m: float, y_m: float, depth_m: float) -> float:
        return float(mean_at((y_m, x_m)))

    return concentration_gpm3


def outcome_counts(cell: list[dict]) -> str:
    """How a cell's episodes ended, most frequent first; declarations with how many lay within the success
    radius (the runs' own outcomes are in OUT.json)."""
    counts = Counter(r["outcome"] for r in cell)
    right = sum(1 for r in cell if r["outcome"] == "declared" and r["success"])
    return ", ".join(f"{name} {n}" + (f" ({right} within the radius)" if name == "declared" else "")
                     for name, n in counts.most_common())


def main() -> None:
    runs, scenarios, strategies = int(sys.argv[1]), sys.argv[2].split(","), sys.argv[3].split(",")
    probe = os.environ.get("OSL_PROBE", "filaments")
    if probe not in ("filaments", "mean"):
        raise SystemExit(f"OSL_PROBE must be filaments or mean, got {probe!r}")
    if probe == "mean":
        if len(scenarios) != 1:
            raise SystemExit("OSL_PROBE=mean takes one scenario")
        maps = plume_plot.simulate(load_scenario(scenarios[0]), MEAN_PLUME_SEED, 3600.0, sample_s=0.5)
        River.concentration_gpm3 = mean_plume_concentration(maps)  # the workers fork with it
    jobs = [(s, ORDER.index(s), st, r) for s in scenarios for st in strategies for r in range(runs)]
    t0 = time.perf_counter()
    workers = int(os.environ.get("OSL_WORKERS", "2"))
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:  # they inherit OSL_PROBE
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
                  f"outcomes {outcome_counts(cell)}")
    print(f"wall {time.perf_counter() - t0:.0f} s")
    if len(sys.argv) > 4:
        with open(sys.argv[4], "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
