"""Train a switching policy on the S1-S3 worlds with PPO, save it, and evaluate it beside H and F.

    pip install -e '.[rl]'                       # stable-baselines3 (torch's CPU build first: README, Train your own)
    nice python examples/train_switching.py --minutes 45 --runs 200

1. **Train** (``--timesteps`` decisions, or until ``--minutes`` of wall time have passed, whichever comes
   first): the decision-level environment (``scenarios.gym_env``) in ``--envs`` worker processes (one per
   core), each episode on a scenario drawn from ``--scenarios`` with the next training seed: environment
   k of n flies seeds ``--train-seed`` + k, + k + n, ... (``EpisodeSeed(seed, 0, 0)``: disjoint from the
   evaluation campaign's ``EpisodeSeed(--eval-seed, i, j)`` as long as ``--train-seed`` > ``--eval-seed``),
   with the default reward (minus time, a bonus for finding the source, a penalty for a wrong
   declaration). The network sees ``switching_policy.features`` (the observation flattened and scaled).
   Every finished training episode is a row of ``OUT/monitor.csv`` (reward, decisions, wall time) and a
   line on the output (seed, scenario, outcome, success, distance), written as it ends.
2. **Save** it to ``OUT/switching_ppo.zip`` (also when the training is interrupted with Ctrl-C).
3. **Evaluate**: ``osl campaign --strategies hybrid,fast_cognitive,policy:examples/switching_policy.py:policy
   --runs RUNS --seed EVAL_SEED --out OUT/eval`` and its report (``OUT/eval/report.md``).
   ``--runs 0`` skips it.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
from switching_policy import MODEL_ENV, features

from scenarios.gym_env import OslEnv

POLICY = f"policy:{os.path.relpath(Path(__file__).with_name('switching_policy.py'))}:policy"


class Training(gym.Wrapper):
    """Each episode on a scenario drawn from ``scenarios``, with the next training seed; the network's
    features as the observation."""

    def __init__(self, scenarios: list[str], first_seed: int, stride: int = 1) -> None:
        super().__init__(OslEnv(scenarios[0]))
        self.scenarios, self.next_seed, self.stride = scenarios, first_seed, stride
        size = features(self.env.observation_space.sample()).shape
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, size, dtype=np.float32)
        self.rng = np.random.default_rng(first_seed)

    def reset(self, *, seed=None, options=None):
        scenario = self.scenarios[int(self.rng.integers(len(self.scenarios)))]
        obs, info = self.env.reset(seed=self.next_seed, options={"scenario": scenario})
        self.next_seed += self.stride
        return features(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(int(action))
        if terminated or truncated:
            m = info["measures"]
            print(f"  episode {self.next_seed - self.stride} {self.env.unwrapped.scenario.id}: {info['outcome']}, "
                  f"success {m['success']}, {m['travelled_distance_m']:.0f} m", flush=True)
        return features(obs), reward, terminated, truncated, info


def make_env(scenarios: list[str], first_seed: int, stride: int) -> Callable[[], Training]:
    return lambda: Training(scenarios, first_seed, stride)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=1_000_000, help="decisions to train on at most")
    parser.add_argument("--minutes", type=float, default=45.0, help="wall-time budget of the training (default 45)")
    parser.add_argument("--envs", type=int, default=2, help="environment worker processes (default 2: one per core)")
    parser.add_argument("--scenarios", default="s1,s2,s3")
    parser.add_argument("--train-seed", type=int, default=100_000, help="seed of the first training episode")
    parser.add_argument("--eval-seed", type=int, default=0, help="campaign seed of the evaluation")
    parser.add_argument("--runs", type=int, default=200, help="evaluation runs per scenario and strategy (0: none)")
    parser.add_argument("--workers", type=int, default=2, help="evaluation worker processes")
    parser.add_argument("--n-steps", type=int, default=256, help="PPO rollout length (decisions per update)")
    parser.add_argument("--out", default="runs/train")
    args = parser.parse_args()
    if args.train_seed <= args.eval_seed:
        parser.error("--train-seed must exceed --eval-seed (the training episodes would include evaluation ones)")
    if args.envs < 1 or args.timesteps < 1 or not args.minutes > 0:
        parser.error("--envs and --timesteps must be at least 1 and --minutes positive")

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    class WallBudget(BaseCallback):
        """Stops the training once ``seconds`` of wall time have passed since it started."""

        def __init__(self, seconds: float) -> None:
            super().__init__()
            self.deadline = time.monotonic() + seconds

        def _on_step(self) -> bool:
            return time.monotonic() < self.deadline

    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = args.scenarios.split(",")
    factories = [make_env(scenarios, args.train_seed + k, args.envs) for k in range(args.envs)]
    venv = SubprocVecEnv(factories) if args.envs > 1 else DummyVecEnv(factories)
    env = VecMonitor(venv, filename=str(out / "monitor.csv"))
    model = PPO("MlpPolicy", env, n_steps=args.n_steps, batch_size=min(64, args.n_steps), n_epochs=5, gamma=0.995,
                learning_rate=3e-4, seed=args.train_seed, device="cpu", verbose=1)
    path = out / "switching_ppo.zip"
    t0 = time.perf_counter()
    try:
        model.learn(total_timesteps=args.timesteps, callback=WallBudget(60.0 * args.minutes))
    finally:
        env.close()
        model.save(path)
        print(f"trained on {model.num_timesteps} decisions in {time.perf_counter() - t0:.0f} s; saved {path}",
              flush=True)
    if args.runs <= 0:
        return 0
    command = [sys.executable, "-m", "scenarios.cli", "campaign", "--scenarios", args.scenarios,
               "--strategies", f"hybrid,fast_cognitive,{POLICY}", "--runs", str(args.runs), "--seed",
               str(args.eval_seed), "--workers", str(args.workers), "--out", str(out / "eval")]
    print("evaluating: " + " ".join(command), flush=True)
    return subprocess.call(command, env={**os.environ, MODEL_ENV: str(path.resolve())})


if __name__ == "__main__":
    sys.exit(main())
