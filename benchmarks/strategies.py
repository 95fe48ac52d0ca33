"""Processor time per decision of each strategy, on the scripted worlds of the strategy tests: a
steady Gaussian plume (Q = 200 g/s, the agent 80 m downflow and 10 m aside, 0.5 m/s, readings at
2 Hz, N = 5000 particles) and the same plume with 40 % of the readings lost (censored likelihood).

Prints per world and strategy: episodes that reached or declared the source, mean search time and
travelled distance, decisions after the plume search, processor time per decision (median, 95th
percentile, max) and per tick (belief update included), and the wall time of the batch. Then
Infotaxis' expected-entropy kernel alone (one candidate: N = 5000 particles over Table 1's prior, 8 reading
bins, 1 m cells), beside the libm-``erf`` loop it replaced and the numpy/scipy reference, in the same run;
and one decision's candidate search (9 candidates on a cloud that has seen readings) beside the
per-candidate path it replaced (``tests/support/infotaxis_reference.py``), checked to give the same values.
Run: python -m benchmarks.strategies [episodes]
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np

from autonomy.belief.particle_filter import ParticleBelief  # noqa: E402
from autonomy.config import SearchParams, StrategyParams  # noqa: E402
from autonomy.strategies import Behaviour, Mission, infotaxis  # noqa: E402
from benchmarks.belief import thread_us
from tests.support.infotaxis_reference import (
    candidate_entropies_per_candidate,
    expected_entropy_libm,
    expected_entropy_reference,
)
from tests.support.strategy import (
    IntermittentPlume,
    KinematicAgent,
    ScriptedSensor,
    StaticPlume,
    run_episode,
)

SEARCH = SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))
GEOMETRY = {"water_depth_m": 20.0, "sensor_depth_m": 0.0, "source_depth_m": 0.0}
PLUME = StaticPlume(source_m=(140.0, 0.0), q_gps=200.0)


def run(strategy: str, episodes: int, gaps: float) -> None:
    found, times, dists, n_dec, per_decision, per_tick = 0, [], [], [], [], []
    wall = time.perf_counter()
    for seed in range(episodes):
        agent, sensor = KinematicAgent(60.0, -10.0), ScriptedSensor()
        belief = None if strategy == "silkworm" else ParticleBelief(
            SEARCH, rng=np.random.default_rng(seed), likelihood="censored" if gaps else "gaussian", **GEOMETRY)
        mission = Mission(strategy, agent, sensor, belief, SEARCH, StrategyParams())
        world = IntermittentPlume(PLUME, gaps, np.random.default_rng(100 + seed)) if gaps else PLUME
        outcome = run_episode(mission, agent, sensor, world, max_time_s=1800.0)
        found += outcome.found()
        times.append(outcome.time_s)
        dists.append(outcome.travelled_m)
        decisions = [d for d in mission.record if d.behaviour is not Behaviour.PLUME_SEARCH]
        n_dec.append(len(decisions))
        per_decision += [d.compute_s * 1e3 for d in decisions]
        per_tick.append(mission.compute_s / mission.ticks * 1e3)
    wall = time.perf_counter() - wall
    p95 = float(np.percentile(per_decision, 95)) if per_decision else float("nan")
    print(f"{strategy:15s} {found:3d}/{episodes:<3d} {statistics.mean(times):7.1f} {statistics.mean(dists):7.1f} "
          f"{statistics.mean(n_dec):8.1f} {statistics.median(per_decision):9.3f} {p95:8.3f} {max(per_decision):8.3f} "
          f"{statistics.mean(per_tick):8.3f} {wall:7.1f}")


def expected_entropy_kernel() -> None:
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(0), **GEOMETRY)
    particles, weights = belief.particles, belief.weights
    params = StrategyParams()
    cells, n_cells = infotaxis.source_cells(particles[:, :2], params.infotaxis_cell_m)
    edges = infotaxis.outcome_edges(SEARCH, params.infotaxis_outcomes)
    x, y = 100.0, 2.0  # a candidate inside the prior: some particles upflow of it, most downflow
    conc = belief.predict(x, y, particles)
    found = np.hypot(particles[:, 0] - x, particles[:, 1] - y) < SEARCH.theta2_m
    args = (conc, weights, found, cells, n_cells, edges, SEARCH.sigma_m_gpm3)
    ours_fn, libm_fn = (lambda: infotaxis.expected_entropy(*args)), (lambda: expected_entropy_libm(*args))
    ours_fn(), libm_fn()  # compiled or loaded from the cache before timing
    ours, libm = (min(thread_us(f, 20) for _ in range(5)) for f in (ours_fn, libm_fn))
    ref = min(thread_us(lambda: expected_entropy_reference(*args), 3) for _ in range(5))
    print(f"\nInfotaxis expected entropy, one candidate (N = {conc.size}, {edges.size + 1} bins, {n_cells} cells): "
          f"{ours:6.0f} us; the libm-erf loop it replaced {libm:6.0f} us ({libm / ours:.1f}x), the numpy/scipy "
          f"reference {ref:6.0f} us ({ref / ours:.1f}x); values agree to "
          f"{abs(infotaxis.expected_entropy(*args) / expected_entropy_libm(*args) - 1):.0e}")


def candidate_search() -> None:
    """One Infotaxis decision's search (9 candidates: the 8 steps and the estimate) on a cloud that has
    seen readings, against the per-candidate path it replaced, in the same run."""
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(0), **GEOMETRY)
    for x in np.linspace(60.0, 180.0, 60):
        belief.update(x, 2.0, PLUME.concentration(x, 2.0))
    belief.force_resample()
    params = StrategyParams()
    points = [(100.0 + 5.0 * math.cos(a), 2.0 + 5.0 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 9)[:-1]]
    points.append((102.0, 3.0))
    ours_fn = lambda: infotaxis.candidate_entropies(belief, points, SEARCH, params)  # noqa: E731
    old_fn = lambda: candidate_entropies_per_candidate(belief, points, SEARCH, params)  # noqa: E731
    same = ours_fn() == old_fn()
    ours, old = (min(thread_us(f, 5) for _ in range(5)) for f in (ours_fn, old_fn))
    print(f"Infotaxis candidate search, {len(points)} candidates: {ours:6.0f} us; per candidate (cells by np.unique, "
          f"predict and hypot each time) {old:6.0f} us ({old / ours:.2f}x); same values: {'yes' if same else 'NO'}")


def main(episodes: int) -> None:
    for name, gaps in (("steady", 0.0), ("patchy (40 % of readings lost)", 0.4)):
        print(f"\n{name} plume, {episodes} episodes each")
        print(f"{'strategy':15s} {'found':>7s} {'time s':>7s} {'dist m':>7s} {'decisions':>8s} {'ms/dec med':>9s} "
              f"{'p95':>8s} {'max':>8s} {'ms/tick':>8s} {'wall s':>7s}")
        for strategy in ("hybrid", "fast_cognitive", "infotaxis", "silkworm"):
            run(strategy, episodes, gaps)
    expected_entropy_kernel()
    candidate_search()


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10)
