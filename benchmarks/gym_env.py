"""Steps per second of the Gymnasium environment, against the plain episode in the same process.

    python -m benchmarks.gym_env [--scenario s3] [--episodes 4] [--level decision]

Flies the same episodes twice: ``simulate(scenario, "hybrid", ...)`` (the baseline: decisions per
second of the plain episode) and ``OslEnv`` driven by the paper's Detection Switch as a policy
(``hybrid_switch``; at the motion level a leg at the estimate), which at the decision level is the
very same episode. Prints env steps per second, the baseline's decisions per second, and the ratio
of wall time per episode (env / plain; target: <= 1.10, the environment adds only its hand-over).
"""

from __future__ import annotations

import argparse
import math
import time

from autonomy.seeding import EpisodeSeed
from autonomy.strategies.policy import hybrid_switch
from scenarios.catalog import load_scenario
from scenarios.episode import simulate
from scenarios.gym_env import OslEnv

TARGET_RATIO = 1.10


def toward_estimate(obs):
    dx, dy = (float(v) for v in obs["estimate_m"])
    return [math.atan2(dy, dx), math.hypot(dx, dy)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="s3")
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--level", choices=("decision", "motion"), default="decision")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    simulate(scenario, "hybrid", EpisodeSeed(99, 0, 0))  # compile / load the numba caches

    t0 = time.perf_counter()
    decisions = 0
    for seed in range(args.episodes):
        decisions += len(simulate(scenario, "hybrid", EpisodeSeed(seed, 0, 0)).mission.record)
    plain_s = time.perf_counter() - t0

    env = OslEnv(args.scenario, level=args.level)
    policy = hybrid_switch if args.level == "decision" else toward_estimate
    t0 = time.perf_counter()
    steps = 0
    for seed in range(args.episodes):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(policy(obs))
            steps += 1
            done = terminated or truncated
    env_s = time.perf_counter() - t0
    env.close()

    ratio = env_s / plain_s
    print(f"{scenario.id}, {args.episodes} episodes, {args.level} level")
    print(f"plain episode: {decisions / plain_s:8.1f} decisions/s  ({plain_s / args.episodes:.2f} s per episode)")
    print(f"environment:   {steps / env_s:8.1f} steps/s      ({env_s / args.episodes:.2f} s per episode, "
          f"{steps} steps)")
    verdict = "met" if ratio <= TARGET_RATIO else "not met"
    print(f"wall time per episode, env / plain: {ratio:.2f}  (target <= {TARGET_RATIO:.2f}: {verdict}"
          f"{'' if args.level == 'decision' else '; the motion level flies other episodes'})")


if __name__ == "__main__":
    main()
