"""Train a switching policy on the S1-S3 worlds with PPO, save it, and evaluate it beside H and F.

    pip install -e '.[rl]'                       # stable-baselines3 (and torch)
    nice python examples/train_switching.py --timesteps 20000 --runs 200

1. **Train** (``--timesteps`` decisions): the decision-level environment (``scenarios.gym_env``), each
   episode on a scenario drawn from ``--scenarios`` with seed ``--train-seed`` + k (``EpisodeSeed(seed,
   0, 0)``: disjoint from the evaluation campaign's ``EpisodeSeed(--eval-seed, i, j)`` as long as
   ``--train-seed`` > ``--eval-seed``), the default reward (minus time, a bonus for finding the source, a
   penalty for a wrong declaration). The network sees ``switching_policy.features`` (the observation
   flattened and scaled).
2. **Save** it to ``OUT/switching_ppo.zip``.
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
from pathlib import Path

import gymnasium as gym
import numpy as np
from switching_policy import MODEL_ENV, features

from scenarios.gym_env import OslEnv

POLICY = f"policy:{os.path.relpath(Path(__file__).with_name('switching_policy.py'))}:policy"


class Training(gym.Wrapper):
    """Each episode on a scenario drawn from ``scenarios``, with the next training seed; the network's
    features as the observation."""

    def __init__(self, scenarios: list[str], first_seed: int) -> None:
        super().__init__(OslEnv(scenarios[0]))
        self.scenarios, self.next_seed = scenarios, first_seed
        size = features(self.env.observation_space.sample()).shape
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, size, dtype=np.float32)
        self.rng = np.random.default_rng(first_seed)

    def reset(self, *, seed=None, options=None):
        scenario = self.scenarios[int(self.rng.integers(len(self.scenarios)))]
        obs, info = self.env.reset(seed=self.next_seed, options={"scenario": scenario})
        self.next_seed += 1
        return features(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(int(action))
        if terminated or truncated:
            m = info["measures"]
            print(f"  episode {self.next_seed - 1} {self.env.unwrapped.scenario.id}: {info['outcome']}, "
                  f"success {m['success']}, {m['travelled_distance_m']:.0f} m", flush=True)
        return features(obs), reward, terminated, truncated, info


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=20_000, help="decisions to train on (default 20000)")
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

    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = Training(args.scenarios.split(","), args.train_seed)
    model = PPO("MlpPolicy", env, n_steps=args.n_steps, batch_size=min(64, args.n_steps), n_epochs=5, gamma=0.995,
                learning_rate=3e-4, seed=args.train_seed, device="cpu", verbose=1)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    env.close()
    path = out / "switching_ppo.zip"
    model.save(path)
    print(f"trained on {args.timesteps} decisions in {time.perf_counter() - t0:.0f} s; saved {path}")
    if args.runs <= 0:
        return 0
    command = [sys.executable, "-m", "scenarios.cli", "campaign", "--scenarios", args.scenarios,
               "--strategies", f"hybrid,fast_cognitive,{POLICY}", "--runs", str(args.runs), "--seed",
               str(args.eval_seed), "--workers", str(args.workers), "--out", str(out / "eval")]
    print("evaluating: " + " ".join(command), flush=True)
    return subprocess.call(command, env={**os.environ, MODEL_ENV: str(path.resolve())})


if __name__ == "__main__":
    sys.exit(main())
