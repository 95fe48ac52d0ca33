"""Processor time per decision of each strategy, on the scripted world of the strategy tests (a
steady Gaussian plume, a kinematic agent at 0.5 m/s, readings at 2 Hz, N = 5000 particles).

Prints, per strategy: success, search time, travelled distance, decisions, and the processor time
per decision (median and max, over all episodes) and per tick (belief update included).
Run: PYTHONPATH=. python benchmarks/strategies.py [episodes]
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from strategy_support import KinematicAgent, ScriptedSensor, StaticPlume, run_episode  # noqa: E402

from autonomy.belief.particle_filter import ParticleBelief  # noqa: E402
from autonomy.config import SearchParams, StrategyParams  # noqa: E402
from autonomy.strategies import Behaviour, Mission  # noqa: E402

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
GEOMETRY = {"water_depth_m": 20.0, "sensor_depth_m": 0.0, "source_depth_m": 0.0}


def main(episodes: int) -> None:
    print(f"{'strategy':15s} {'found':>6s} {'time s':>8s} {'dist m':>8s} {'decisions':>9s} "
          f"{'ms/decision med':>15s} {'max':>8s} {'ms/tick':>8s} {'wall s':>7s}")
    for strategy in ("hybrid", "fast_cognitive", "infotaxis", "silkworm"):
        found, times, dists, n_dec, per_decision, per_tick = 0, [], [], [], [], []
        wall = time.perf_counter()
        for seed in range(episodes):
            start = (60.0, (seed % 5 - 2) * 3.0)
            agent, sensor = KinematicAgent(*start), ScriptedSensor()
            belief = None if strategy == "silkworm" else ParticleBelief(SEARCH, rng=np.random.default_rng(seed),
                                                                        **GEOMETRY)
            mission = Mission(strategy, agent, sensor, belief, SEARCH, StrategyParams())
            outcome = run_episode(mission, agent, sensor, StaticPlume(), max_time_s=1800.0)
            found += outcome.found()
            times.append(outcome.time_s)
            dists.append(outcome.travelled_m)
            decisions = [d for d in mission.record if d.behaviour is not Behaviour.PLUME_SEARCH]
            n_dec.append(len(decisions))
            per_decision += [d.compute_s * 1e3 for d in decisions]
            per_tick.append(mission.compute_s / mission.ticks * 1e3)
        wall = time.perf_counter() - wall
        print(f"{strategy:15s} {found:3d}/{episodes:<2d} {statistics.mean(times):8.1f} {statistics.mean(dists):8.1f} "
              f"{statistics.mean(n_dec):9.1f} {statistics.median(per_decision):15.3f} {max(per_decision):8.3f} "
              f"{statistics.mean(per_tick):8.3f} {wall:7.1f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10)
