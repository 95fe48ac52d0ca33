"""The worlds as Gymnasium environments: the checker, seeds, vector envs, the observation and action
contracts, and the paper's measures at the end."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import FlattenObservation

from autonomy.seeding import EpisodeSeed
from autonomy.strategies.observation import FIELDS, Choice
from autonomy.strategies.policy import hybrid_switch
from scenarios import catalog
from scenarios.episode import simulate
from scenarios.gym_env import ENV_IDS, OslEnv, TimeReward, Transition, env_id
from tests.support.policies import untimed


def test_every_catalog_scenario_is_registered_at_both_levels_following_its_version():
    for s in catalog.list_scenarios():
        assert env_id(s) in ENV_IDS and env_id(s, "motion") in ENV_IDS
    v3 = catalog.load_scenario("s3").version
    assert f"osl/S3-v{v3}" in ENV_IDS and f"osl/S3Motion-v{v3}" in ENV_IDS
    assert f"osl/Mondego-v{catalog.load_scenario('mondego').version}" in ENV_IDS


@pytest.mark.slow
@pytest.mark.parametrize("env_name", ENV_IDS)
def test_check_env_passes(env_name):
    env = gym.make(env_name)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def _fly(env: OslEnv, seed: int, act, steps: int = 10_000, options=None):
    obs, info = env.reset(seed=seed, options=options)
    trace = [obs]
    rewards = []
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(act(obs))
        trace.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return trace, rewards, terminated, truncated, info


def test_seeded_resets_give_identical_trajectories():
    env, other = OslEnv("s3"), OslEnv("s3")
    actions = [int(a) for a in np.random.default_rng(5).integers(0, 3, size=20)]

    def scripted():
        queue = iter(actions)
        return lambda obs: next(queue, Choice.CROSSFLOW)

    a = _fly(env, 7, scripted(), steps=12)
    b = _fly(other, 7, scripted(), steps=12)
    c = _fly(env, 8, scripted(), steps=12)
    for x, y in zip(a[0], b[0], strict=True):
        assert all(np.array_equal(x[k], y[k]) for k in FIELDS)
    assert a[1] == b[1]
    assert not all(np.array_equal(x["estimate_m"], y["estimate_m"]) for x, y in zip(a[0], c[0], strict=False))
    env.close()
    other.close()


def test_the_observation_is_in_its_space_and_flattens():
    env = OslEnv("s2")
    obs, info = env.reset(seed=3)
    assert info["decision"] and info["episode_seed"] == {"campaign_seed": 3, "scenario_index": 0, "run_index": 0}
    assert env.observation_space.contains(obs) and set(obs) == set(FIELDS)
    assert obs["contact"][0] in (0.0, 1.0) and obs["mission_time_s"][0] > 0
    flat = FlattenObservation(env)
    vector, _ = flat.reset(seed=3)
    assert vector.shape == (sum(int(np.prod(shape)) for shape, _, _ in FIELDS.values()),)
    assert flat.observation_space.contains(vector)
    flat.close()


def test_the_decision_level_episode_is_the_one_osl_run_flies():
    env = OslEnv("s1")
    trace, rewards, terminated, truncated, info = _fly(env, 4, hybrid_switch)
    built_in = simulate(catalog.load_scenario("s1"), "hybrid", EpisodeSeed(4, 0, 0))
    assert untimed(info["measures"]) == untimed(built_in.measures)
    assert untimed(env.last_episode.record()) == untimed(built_in.record())
    assert terminated != truncated and info["outcome"] == built_in.measures["outcome"]
    # the default reward: minus time, plus the bonus when it succeeded
    total = -0.01 * built_in.measures["movement_time_s"] + (10.0 if built_in.measures["success"] else 0.0)
    assert sum(rewards) == pytest.approx(total, abs=0.01)
    assert all(env.observation_space.contains(o) for o in trace)
    env.close()


def test_a_campaign_episode_replays_from_its_seed_key_on_another_scenario():
    env = OslEnv("s1")
    _, _, _, _, info = _fly(env, 0, hybrid_switch, options={"scenario": "s2", "episode_seed": (3, 1, 2)})
    built_in = simulate(catalog.load_scenario("s2"), "hybrid", EpisodeSeed(3, 1, 2))
    assert untimed(info["measures"]) == untimed(built_in.measures)
    assert env.scenario.name == "s2"
    env.close()


def test_the_motion_level_takes_a_heading_and_a_length():
    env = OslEnv("s1", level="motion")
    assert env.action_space.shape == (2,)
    obs, _ = env.reset(seed=1)
    here = env.action_space.sample()
    obs, reward, *_ = env.step(np.array([np.pi, 5.0], dtype=np.float32))
    assert reward < 0 and env.observation_space.contains(obs)
    assert env.action_space.contains(here)
    env.close()


@pytest.mark.parametrize(("level", "action"), [("decision", 4), ("decision", -1), ("decision", 1.7),
                                               ("motion", np.array([0.0, -1.0])),
                                               ("motion", np.array([9.0, 1.0]))])
def test_an_action_outside_the_space_is_refused(level, action):
    env = OslEnv("s1", level=level)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in the action space"):
        env.step(action)
    env.close()


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="level must be one of"):
        OslEnv("s1", level="strategic")
    env = OslEnv("s1")
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(seed=0, options={"scenaro": "s2"})
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)
    env.close()


def test_the_reward_is_swappable():
    def per_decision(t: Transition) -> float:
        return 1.0

    env = OslEnv("s1", reward=per_decision)
    _, rewards, *_ = _fly(env, 2, hybrid_switch)
    assert set(rewards) == {1.0}
    r = TimeReward(per_s=0.1, found=5.0, wrong_declaration=7.0)
    from autonomy.search import Outcome

    assert r(Transition(10.0)) == pytest.approx(-1.0)
    assert r(Transition(10.0, Outcome.PASSED_OVER, True)) == pytest.approx(4.0)
    assert r(Transition(10.0, Outcome.DECLARED, False)) == pytest.approx(-8.0)
    assert r(Transition(10.0, Outcome.TIME_CAP, False)) == pytest.approx(-1.0)
    env.close()


def test_an_episode_that_ends_before_its_first_decision(tmp_path):
    text = catalog.scenario_path("s1").read_text()
    s = catalog.load_scenario("s1")
    assert s.field.pass_radius_m > 1.5 and abs(s.flow.direction_rad - np.pi) < 1e-9  # the flow runs towards -x
    # start 1.5 m upflow of the source, inside its 2 m pass radius, where no filament reaches the probe:
    # the plume search passes over the source before any reading can trigger a decision, whatever the seed
    start = text.index("[start]")
    end = text.index("\n[", start + 1) if "\n[" in text[start + 1:] else len(text)
    text = text[:start] + f"[start]\nx_m = {s.source.x_m + 1.5}\ny_m = {s.source.y_m}\n" + text[end:]
    (tmp_path / "s1.toml").write_text(text)
    env = OslEnv(str(tmp_path / "s1.toml"))
    obs, info = env.reset(seed=0)
    assert not info["decision"] and all(not v.any() for v in obs.values())
    _, _, terminated, truncated, info = env.step(0)
    assert terminated and not truncated and info["measures"]["success"]
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs_run(mode):
    envs = gym.make_vec(f"osl/S1-v{catalog.load_scenario('s1').version}", num_envs=2, vectorization_mode=mode)
    try:
        obs, infos = envs.reset(seed=[0, 1])
        assert obs["estimate_m"].shape == (2, 2)
        assert not np.array_equal(obs["estimate_m"][0], obs["estimate_m"][1])
        for _ in range(5):
            obs, rewards, terminated, truncated, infos = envs.step(np.array([Choice.CROSSFLOW, Choice.SOURCE_DIRECTED]))
            assert rewards.shape == (2,) and np.all(np.isfinite(rewards))
    finally:
        envs.close()
