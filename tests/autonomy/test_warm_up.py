"""``osl mission``'s warm-up loads every numba kernel a search calls: after ``warm_up``, searches with each
belief-based strategy compile nothing (the paper's computation time holds no compile time).

Honest only on an empty numba cache (a kernel already on disk loads fast and unseen, and a dispatcher
records the signatures it loaded as well as those it compiled), so it runs in a subprocess with a
``NUMBA_CACHE_DIR`` of its own: the field is s1, whose two warm-up readings do not bring the ESS below
the resampling threshold (the warm-up resampled only by chance on mondego's prior until it forced it).
The searches run through the real runner (``autonomy.search.run_search``) against the scripted steady
plume of the strategy tests, each to a declaration or past the source."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = r"""
import json, sys
from numba.core.registry import CPUDispatcher

def signatures():
    out = {}
    for name, module in list(sys.modules.items()):
        if name.split(".")[0] == "autonomy":
            for obj in list(vars(module).values()):
                if isinstance(obj, CPUDispatcher):
                    out[f"{obj.py_func.__module__}.{obj.py_func.__qualname__}"] = sorted(map(str, obj.signatures))
    return out

from autonomy.app.mission import warm_up
from autonomy.field import load_field
from scenarios import catalog

warm_up(load_field(catalog.scenario_path("s1")))
before = signatures()

import numpy as np
from autonomy.belief.particle_filter import ParticleBelief
from autonomy.config import Caps
from autonomy.search import Truth, run_search
from tests.autonomy.test_strategy_end_to_end import GEOMETRY, PARAMS, PLUME, SEARCH, START
from tests.support.strategy import KinematicAgent, ScriptedSensor

runs = []
for strategy in ("hybrid", "fast_cognitive", "infotaxis", "policy:autonomy.strategies.policy:hybrid_switch"):
    agent, sensor = KinematicAgent(*START), ScriptedSensor()
    belief = ParticleBelief(SEARCH, rng=np.random.default_rng(2), **GEOMETRY)

    def wait(until_s):
        while agent.time_s < until_s - 1e-9:
            agent.step(0.1)
        sensor.push(agent.time_s, PLUME.concentration(*agent.position_m()))

    result = run_search(agent, sensor, strategy, SEARCH, PARAMS, belief, wait=wait, zone=None, tick_period_s=0.5,
                        caps=Caps(time_s=1200.0, distance_m=5000.0), truth=Truth(PLUME.source_m, 2.0, 5.0))
    runs.append({"strategy": strategy, "outcome": result.measures["outcome"], "resamples": belief.n_resamples,
                 "decisions": dict(result.measures["decisions_by_behaviour"])})
after = signatures()
new = {k: sorted(set(v) - set(before.get(k, []))) for k, v in after.items() if set(v) - set(before.get(k, []))}
print(json.dumps({"new": new, "runs": runs, "kernels": len(before)}))
"""


@pytest.mark.timeout(900)  # a cold compile of every kernel on a loaded 2-core machine, then four searches
def test_after_the_warm_up_a_search_compiles_nothing(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=850, env=env,
                          cwd=Path(__file__).parents[2])
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.splitlines()[-1])
    runs = report["runs"]
    # the searches went where the kernels are: detections, resampling, the strategies' own decisions
    assert all(r["outcome"] in ("passed_over", "declared") and r["resamples"] > 0 for r in runs), runs
    assert report["kernels"] >= 10 and runs[2]["decisions"].get("infotaxis", 0) > 0, report
    assert report["new"] == {}, report["new"]
