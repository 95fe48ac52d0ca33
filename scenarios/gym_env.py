"""The worlds as Gymnasium environments: learn to switch on the very episodes ``osl run`` flies.

``gymnasium.make("osl/S3-v2")`` (ids registered when this module is imported, one per catalog
scenario and its version; ``...Motion-v2`` for the motion level) or ``OslEnv("s3", level=...)``:

- **decision level** (``osl/S1-v2``): at each decision the Hybrid's tree would hand to its Detection
  Switch, the agent picks a :class:`~autonomy.strategies.observation.Choice` — source-directed v_e,
  crossflow v_x, memory recovery, or declare the estimate — and the step runs the world and that
  behaviour until the next such decision (``Discrete(4)``). The parameters stay belief-derived as in
  the paper; Source Declaration and Memory Recovery keep their own triggers before the agent's choice,
  as in the Hybrid; a recovery with nothing left to revisit flies crossflow.
- **motion level** (``osl/S1Motion-v1``): the agent gives the next leg, (heading_rad ENU, length_m)
  (``Box``), the length clamped to [min_step_m, max_step_m].

Observation: the ``spaces.Dict`` of ``autonomy.strategies.observation`` (belief summary relative to
the boat, U_t, plume width, far-edge distance, time since the last detection, recent detection rate,
newest reading, contact, flow direction, mission time); ``gymnasium.wrappers.FlattenObservation``
flattens it. The episode is ``scenarios.episode.simulate`` with the agent as a ``policy:`` strategy,
so its end is the search's (``autonomy.search.end_of_search``): ``terminated`` when the source is
declared or found or the tree fails, ``truncated`` at the time or distance cap; the last ``info``
holds the paper's measures (``info["measures"]``) and the outcome. An episode that ends before its
first decision (the initial plume search passed over the source, or hit a cap) starts with a zero
observation, and its first step, whatever the action, ends it.

Seeds: ``reset(seed=s)`` is the episode ``osl run --seed s`` flies (``EpisodeSeed(s, 0, 0)``);
``options={"episode_seed": (campaign_seed, scenario_index, run_index)}`` replays a campaign's;
``options={"scenario": "s3"}`` changes the scenario from this episode on. The reward is swappable
(``reward=``, a callable of a :class:`Transition`); the default is :class:`TimeReward`.
"""

from __future__ import annotations

import itertools
import math
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from autonomy.search import Outcome
from autonomy.seeding import EpisodeSeed
from autonomy.strategies.observation import Choice, Observation, observation_space, zero_observation
from scenarios import catalog
from scenarios.episode import Episode, simulate
from scenarios.worlds import check_mode

LEVELS = ("decision", "motion")
AGENT_STRATEGY = "policy:agent"  # the strategy name in the episodes' records
TRUNCATING = frozenset({Outcome.TIME_CAP, Outcome.DISTANCE_CAP})


@dataclass(frozen=True)
class Transition:
    """What one step did, for the reward: mission time since the previous decision (or the start),
    and at the end how the search ended and whether it succeeded."""

    dt_s: float
    outcome: Outcome | None = None
    success: bool | None = None


@dataclass(frozen=True)
class TimeReward:
    """The default reward: ``-per_s`` per second of mission time, ``+found`` when the search succeeds
    (found or correctly declared), ``-wrong_declaration`` for a declaration outside the success radius."""

    per_s: float = 0.01
    found: float = 10.0
    wrong_declaration: float = 10.0

    def __call__(self, t: Transition) -> float:
        reward = -self.per_s * t.dt_s
        if t.success:
            reward += self.found
        elif t.outcome is Outcome.DECLARED:
            reward -= self.wrong_declaration
        return reward


class _Abandoned(Exception):
    """Raised in an episode's thread when the environment drops the episode (reset, close)."""


_ABANDON = object()
_namespaces = itertools.count()


class _EpisodeThread:
    """One episode run to its end in a thread of its own, paused at each decision: the agent's policy
    hands the observation to the environment and waits for its action. Only one side runs at a time."""

    def __init__(self, scenario: catalog.Scenario, seed: EpisodeSeed, mode: str, namespace: str) -> None:
        self._to_env: queue.Queue = queue.Queue(maxsize=1)
        self._to_episode: queue.Queue = queue.Queue(maxsize=1)
        self._thread = threading.Thread(target=self._run, args=(scenario, seed, mode, namespace), daemon=True,
                                        name=f"osl episode {namespace}")
        self._thread.start()

    def _policy(self, observation: Observation) -> Any:
        self._to_env.put(("decision", observation))
        action = self._to_episode.get()
        if action is _ABANDON:
            raise _Abandoned
        return action

    def _run(self, scenario: catalog.Scenario, seed: EpisodeSeed, mode: str, namespace: str) -> None:
        try:
            self._to_env.put(("end", simulate(scenario, AGENT_STRATEGY, seed, mode, policy=self._policy,
                                              namespace=namespace)))
        except _Abandoned:
            pass
        except BaseException as exc:  # handed to the environment, raised there
            self._to_env.put(("error", exc))

    def next(self, action: Any = None) -> tuple[str, Any]:
        """Send ``action`` (none at the start) and wait for the next decision's observation or the end."""
        if action is not None:
            self._to_episode.put(action)
        kind, value = self._to_env.get()
        if kind == "error":
            raise RuntimeError(f"the episode failed: {value}") from value
        return kind, value

    def abandon(self) -> None:
        if self._thread.is_alive():
            self._to_episode.put(_ABANDON)
            self._thread.join()


class OslEnv(gym.Env):
    """One catalog scenario as a Gymnasium environment (see the module's documentation)."""

    metadata = {"render_modes": []}

    def __init__(self, scenario: str = "s1", *, level: str = "decision", mode: str = "kinematic",
                 reward: Callable[[Transition], float] | None = None, scenario_dirs: tuple[str, ...] = ()) -> None:
        if level not in LEVELS:
            raise ValueError(f"level must be one of {LEVELS}, got {level!r}")
        check_mode(mode)
        self.scenario_dirs = tuple(scenario_dirs)
        self.scenario = catalog.load_scenario(scenario, self.scenario_dirs)
        self.level, self.mode = level, mode
        self.reward_fn = reward if reward is not None else TimeReward()
        self.observation_space = observation_space()
        if level == "decision":
            self.action_space = spaces.Discrete(len(Choice))
        else:
            self.action_space = spaces.Box(np.array([-math.pi, 0.0], dtype=np.float32),
                                           np.array([math.pi, self.scenario.strategy.max_step_m], dtype=np.float32))
        self._namespace = f"/osl/gym/{next(_namespaces)}"
        self._episode: _EpisodeThread | None = None
        self._pending_end: Episode | None = None
        self._observation = zero_observation()
        self._time_s = 0.0
        self.last_episode: Episode | None = None  # the finished episode (record, mission, world)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"scenario", "episode_seed"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; known: scenario, episode_seed")
        if "scenario" in options:
            self.scenario = catalog.load_scenario(options["scenario"], self.scenario_dirs)
        if "episode_seed" in options:
            episode_seed = EpisodeSeed(*(int(v) for v in options["episode_seed"]))
        else:
            drawn = seed if seed is not None else int(self.np_random.integers(2**31))
            episode_seed = EpisodeSeed(drawn, 0, 0)
        self._close_episode()
        self._episode = _EpisodeThread(self.scenario, episode_seed, self.mode, self._namespace)
        self._time_s = 0.0
        kind, value = self._episode.next()
        if kind == "end":
            self._pending_end, self._observation = value, zero_observation()
        else:
            self._observation = value
        return self._observation, {"scenario": self.scenario.id, "episode_seed": episode_seed.as_dict(),
                                   "decision": kind == "decision"}

    def step(self, action: Any) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        candidate = action if self.level == "decision" else np.asarray(action, dtype=np.float32)
        if not self.action_space.contains(candidate):
            raise ValueError(f"action {action!r} is not in the action space {self.action_space}")
        if self._pending_end is not None:
            kind, value = "end", self._pending_end
            self._pending_end = None
        else:
            kind, value = self._episode.next(_as_policy_action(action, self.level))
        if kind == "decision":
            now = float(value["mission_time_s"][0])
            reward = self.reward_fn(Transition(now - self._time_s))
            self._observation, self._time_s = value, now
            return value, float(reward), False, False, {"mission_time_s": now}
        episode: Episode = value
        self._episode, self.last_episode = None, episode
        m = episode.measures
        outcome = episode.outcome
        end_s = float(episode.result.log.time_s)
        reward = self.reward_fn(Transition(end_s - self._time_s, outcome, m["success"]))
        info = {"mission_time_s": end_s, "outcome": str(outcome), "measures": m}
        return self._observation, float(reward), outcome not in TRUNCATING, outcome in TRUNCATING, info

    def close(self) -> None:
        self._close_episode()
        super().close()

    def _close_episode(self) -> None:
        if self._episode is not None:
            self._episode.abandon()
        self._episode, self._pending_end = None, None


def _as_policy_action(action: Any, level: str) -> Any:
    if level == "decision":
        return Choice(int(np.asarray(action)))
    return np.asarray(action, dtype=np.float64).reshape(2)


def env_id(scenario: catalog.Scenario, level: str = "decision") -> str:
    """The registered id of ``scenario`` at ``level``, versioned as the scenario: ``osl/S3-v2``, ``osl/S3Motion-v2``."""
    name = scenario.name[:1].upper() + scenario.name[1:]
    return f"osl/{name}{'Motion' if level == 'motion' else ''}-v{scenario.version}"


def register_all() -> list[str]:
    """Register every built-in catalog scenario at both levels; the ids."""
    ids = []
    for scenario in catalog.list_scenarios():
        for level in LEVELS:
            ids.append(env_id(scenario, level))
            if ids[-1] not in gym.registry:
                gym.register(ids[-1], entry_point="scenarios.gym_env:OslEnv",
                             kwargs={"scenario": scenario.name, "level": level})
    return ids


ENV_IDS = register_all()
