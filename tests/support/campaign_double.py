"""A deterministic, fast episode function for testing the campaign machinery alone.

It draws its measures from the episode's generators exactly as a real episode would, so
identical seeds give identical records wherever the episode runs.
"""

from __future__ import annotations


def run(scenario, strategies, seed, mode):
    """The campaign's contract: the records of ``strategies`` on one seed."""
    return [_one(scenario, strategy, seed) for strategy in strategies]


def _one(scenario, strategy, seed):
    rng = seed.generator("plume")
    distance = float(rng.uniform(50, 300)) * (1.0 if strategy == "hybrid" else 1.3)
    success = bool(rng.random() < 0.8)
    return {
        "success": success,
        "outcome": "declared" if success else "time_cap",
        "localisation_error_m": 1.0,
        "search_time_s": distance / 0.5,
        "travelled_distance_m": distance,
        "distance_ratio": distance / 80.0,
        "trajectory": [[0.0, scenario.start.x_m, scenario.start.y_m], [10.0, scenario.source.x_m, 0.0]],
        "start_xy": [scenario.start.x_m, scenario.start.y_m],
        "source_xy": [scenario.source.x_m, scenario.source.y_m],
        "estimate_xy": None,
    }


def explode(scenario, strategies, seed, mode):
    if seed.run_index == 2:
        raise RuntimeError("episode 2 blew up")
    return run(scenario, strategies, seed, mode)
