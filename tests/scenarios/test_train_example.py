"""examples/train_switching.py without its optional extra: what the network sees, and the training
episodes' seeds and scenarios (disjoint between environments, never an evaluation campaign's)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from autonomy.strategies.observation import FIELDS, zero_observation

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _load(name: str):
    if str(EXAMPLES) not in sys.path:
        sys.path.insert(0, str(EXAMPLES))  # train_switching imports switching_policy as the script does
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_features_are_the_observation_flattened_in_field_order_and_scaled():
    sp = _load("switching_policy")
    obs = zero_observation()
    obs["estimate_m"][:] = (25.0, -50.0)
    obs["uncertainty_m"][:] = 10.0
    obs["mission_time_s"][:] = 900.0
    x = sp.features(obs)
    assert x.dtype == np.float32 and x.shape == (sum(int(np.prod(shape)) for shape, _, _ in FIELDS.values()),)
    assert list(x[:3]) == [0.5, -1.0, 0.5] and x[-1] == 0.5 and set(sp.SCALE) == set(FIELDS)


@pytest.mark.slow
def test_training_environments_fly_their_own_seeds_on_drawn_scenarios():
    train = _load("train_switching")
    envs = [train.make_env(["s1", "s2"], 100_000 + k, 2)() for k in range(2)]
    try:
        flown = []
        for env in envs:
            for _ in range(2):
                x, _ = env.reset()
                assert x.shape == env.observation_space.shape and np.all(np.isfinite(x))
                flown.append((env.next_seed - 2, env.env.unwrapped.scenario.name))
        assert [seed for seed, _ in flown] == [100_000, 100_002, 100_001, 100_003]
        assert {name for _, name in flown} <= {"s1", "s2"}
        env = envs[0]
        env.reset()
        total, done, steps = 0.0, False, 0
        while not done and steps < 400:  # source-directed at every decision, bounded
            x, reward, terminated, truncated, info = env.step(0)
            total, done, steps = total + reward, terminated or truncated, steps + 1
        assert done and info["measures"]["travelled_distance_m"] > 0 and np.isfinite(total)
    finally:
        for env in envs:
            env.close()


def test_training_refuses_seeds_that_overlap_the_evaluation(monkeypatch, capsys):
    train = _load("train_switching")
    monkeypatch.setattr(sys, "argv", ["train_switching.py", "--train-seed", "5", "--eval-seed", "5"])
    with pytest.raises(SystemExit) as exit_:
        train.main()
    assert exit_.value.code == 2 and "--train-seed must exceed --eval-seed" in capsys.readouterr().err
