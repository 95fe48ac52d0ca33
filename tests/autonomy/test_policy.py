"""Any policy as a strategy: loading ``policy:...``, the actions it may answer, the tree it flies in,
and the paper's Detection Switch as a policy giving the Hybrid's records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autonomy.seeding import EpisodeSeed
from autonomy.strategies.mission import check_strategy, create_tree, needs_belief
from autonomy.strategies.observation import FIELDS, Choice, observe, parse_action
from autonomy.strategies.policy import hybrid_switch, load_policy
from autonomy.strategies.records import Behaviour
from autonomy.strategies.state import BeliefParameters, Contact
from scenarios import catalog
from scenarios.episode import simulate
from tests.support.policies import always_declare, untimed

HYBRID_POLICY = "policy:autonomy.strategies.policy:hybrid_switch"


def test_a_policy_loads_from_a_module_or_a_file(tmp_path):
    assert load_policy(HYBRID_POLICY) is hybrid_switch
    assert load_policy("policy:tests.support.policies:always_declare") is always_declare
    path = tmp_path / "mine.py"
    path.write_text("def act(observation):\n    return 1\n")
    assert load_policy(f"policy:{path}:act")({}) == 1
    assert check_strategy(HYBRID_POLICY) == HYBRID_POLICY and needs_belief(HYBRID_POLICY)


@pytest.mark.parametrize(("spec", "message"), [
    ("policy:nowhere_at_all:act", "cannot import nowhere_at_all"),
    ("policy:tests.support.policies:missing", "has no callable 'missing'"),
    ("policy:tests.support.policies:NOT_CALLABLE", "has no callable 'NOT_CALLABLE'"),
    ("policy:just_a_name", "expected policy:package.module:callable"),
    ("policy:/no/such/file.py:act", "no file /no/such/file.py"),
    ("hybridd", "unknown strategy 'hybridd'"),
])
def test_a_bad_policy_is_refused_with_what_was_wrong(spec, message):
    with pytest.raises(ValueError, match=message):
        check_strategy(spec)


@pytest.mark.parametrize(("action", "parsed"), [
    (0, Choice.SOURCE_DIRECTED), (np.int64(1), Choice.CROSSFLOW), (Choice.RECOVERY, Choice.RECOVERY),
    (np.array(3), Choice.DECLARE), ((0.5, 10.0), (0.5, 10.0)), (np.array([-1.0, 2.0], dtype=np.float32), (-1.0, 2.0)),
])
def test_the_actions_a_policy_may_answer(action, parsed):
    assert parse_action(action) == parsed


@pytest.mark.parametrize("action", [4, -1, 1.0, "crossflow", None, (1.0, -2.0), (math.nan, 1.0), (1.0, 2.0, 3.0)])
def test_anything_else_is_refused(action):
    with pytest.raises(ValueError, match="action|policy must return"):
        parse_action(action)


def test_the_observation_is_relative_to_the_boat_and_counts_recent_detections():
    p = BeliefParameters(estimate_m=(30.0, 4.0), uncertainty_m=7.5, source_std_m=(3.0, 2.0), plume_width_m=2.5,
                         far_edge_m=(12.0, 9.0), far_edge_distance_m=6.0)
    memory = [Contact(t, (0.0, 0.0), 2.0) for t in (10.0, 85.0, 95.0, 99.0)]
    obs = observe(p, (10.0, 1.0), contact=True, concentration_gpm3=1.5, newest_reading_s=100.0, last_detection_s=99.0,
                  memory=memory, flow_direction_rad=math.pi, mission_time_s=100.0)
    assert list(obs) == list(FIELDS)
    assert all(obs[k].dtype == np.float32 and obs[k].shape == shape for k, (shape, _, _) in FIELDS.items())
    np.testing.assert_allclose(obs["estimate_m"], [20.0, 3.0])
    assert obs["since_detection_s"][0] == 1.0 and obs["contact"][0] == 1.0
    assert obs["detection_rate_hz"][0] == pytest.approx(3 / 30.0)  # three of four within the last 30 s
    assert obs["flow_direction_rad"][0] == pytest.approx(math.pi)
    assert hybrid_switch(obs) is Choice.SOURCE_DIRECTED
    assert hybrid_switch({**obs, "contact": np.zeros(1, np.float32)}) is Choice.CROSSFLOW


def test_the_policy_sits_where_the_detection_switch_is():
    s = catalog.load_scenario("s1")
    names = [n.name for n in create_tree(HYBRID_POLICY, s.search, s.strategy).root.iterate()]
    hybrid = [n.name for n in create_tree("hybrid", s.search, s.strategy).root.iterate()]
    for name in ("Source Declaration", "Memory Recovery", "Initial Plume Search", "Policy Switch", "Ask Policy"):
        assert name in names
    assert "Detection Switch" in hybrid and "Detection Switch" not in names


@pytest.mark.parametrize(("name", "mode", "run"), [("s1", "kinematic", 0), ("s3", "kinematic", 4),
                                                   ("mondego", "kinematic", 2)])
def test_the_papers_switch_as_a_policy_gives_the_hybrids_records(name, mode, run):
    s = catalog.load_scenario(name)
    seed = EpisodeSeed(11, 0, run)
    built_in = simulate(s, "hybrid", seed, mode)
    as_policy = simulate(s, HYBRID_POLICY, seed, mode)
    assert untimed(as_policy.record()) == untimed(built_in.record())
    strip = [(d.time_s, d.behaviour, d.trigger, d.waypoints_m, d.detail) for d in built_in.mission.record]
    assert [(d.time_s, d.behaviour, d.trigger, d.waypoints_m, d.detail) for d in as_policy.mission.record] == strip
    assert built_in.measures["decisions"] > 3


def test_a_policy_that_declares_ends_the_search_at_its_first_decision():
    s = catalog.load_scenario("s1")
    episode = simulate(s, "policy:tests.support.policies:always_declare", EpisodeSeed(0, 0, 0))
    assert episode.measures["outcome"] == "declared"
    assert [d.behaviour for d in episode.mission.record] == [Behaviour.PLUME_SEARCH] * len(episode.mission.record)
    assert episode.measures["estimate_xy"] == pytest.approx(list(episode.mission.record.declaration.source_m))


def test_a_recovery_with_nothing_to_revisit_flies_crossflow():
    s = catalog.load_scenario("s1")
    episode = simulate(s, "policy:tests.support.policies:always_recovery", EpisodeSeed(0, 0, 0))
    behaviours = {d.behaviour for d in episode.mission.record}
    assert Behaviour.CROSSFLOW in behaviours and Behaviour.RECOVERY in behaviours


def test_a_motion_level_policy_flies_its_legs_clamped():
    s = catalog.load_scenario("s1")
    episode = simulate(s, "policy:tests.support.policies:toward_estimate", EpisodeSeed(0, 0, 0))
    legs = [d for d in episode.mission.record if d.behaviour is Behaviour.POLICY_LEG]
    assert legs
    for d in legs:
        assert s.strategy.min_step_m <= d.detail["length_m"] <= s.strategy.max_step_m
        assert math.dist(d.position_m, d.goal_m) == pytest.approx(d.detail["length_m"], abs=1e-9)


def test_a_policy_answering_nonsense_stops_the_episode_with_a_clear_error():
    s = catalog.load_scenario("s1")
    with pytest.raises(ValueError, match="decision action must be one of"):
        simulate(s, "policy:tests.support.policies:says_nine", EpisodeSeed(0, 0, 0))
    # its mission released the blackboard: the next episode runs
    assert simulate(s, "silkworm", EpisodeSeed(0, 0, 0)).measures["outcome"]
