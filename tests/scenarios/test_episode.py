"""The episode runner: reproducible, measures consistent with their definitions, caps, modes."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from autonomy.seeding import EpisodeSeed
from scenarios import catalog
from scenarios.cli import main
from scenarios.episode import ROUTING_MARGIN_M, build_world, run_episode, simulate
from sitl.probe import ConductivityProbe

TIMING = ("computation_time_s", "search_time_s", "compute_per_decision_ms")


def _untimed(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMING}


def test_same_seed_same_episode_bit_for_bit():
    s = catalog.load_scenario("mondego")
    a = run_episode(s, "silkworm", EpisodeSeed(3, 0, 1), "kinematic")
    b = run_episode(s, "silkworm", EpisodeSeed(3, 0, 1), "kinematic")
    c = run_episode(s, "silkworm", EpisodeSeed(3, 0, 2), "kinematic")
    assert json.dumps(_untimed(a)) == json.dumps(_untimed(b))
    assert a["trajectory"] != c["trajectory"]


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_measures_follow_their_definitions(mode):
    s = catalog.load_scenario("mondego")
    ep = simulate(s, "silkworm", EpisodeSeed(1, 0, 0), mode)
    m = ep.measures
    assert m["success"] and m["outcome"] == "reached_exclusion"
    assert m["search_time_s"] == pytest.approx(m["movement_time_s"] + m["computation_time_s"])
    assert m["movement_time_s"] == pytest.approx(ep.world.time_s)
    steps = np.hypot(*np.diff(ep.trajectory[:, 1:], axis=0).T).sum()
    assert steps <= m["travelled_distance_m"] + 1e-6  # the 1 Hz trajectory cuts corners of the 2 Hz path
    assert steps > 0.9 * m["travelled_distance_m"]
    assert m["distance_ratio"] == pytest.approx(m["travelled_distance_m"] / m["first_detection_distance_m"])
    first = ep.detections[0]
    assert first[3] >= s.search.tau_d_gpm3
    assert m["first_detection_distance_m"] == pytest.approx(math.dist(first[1:3], m["source_xy"]))
    assert m["localisation_error_m"] == pytest.approx(math.dist(m["estimate_xy"], m["source_xy"]))
    assert m["localisation_error_m"] < s.exclusion_radius_m + 1.0 + 0.5  # the goal was inside the circle
    # the hull never enters the exclusion circle
    clearance = np.hypot(ep.trajectory[:, 1] - s.source.x_m, ep.trajectory[:, 2] - s.source.y_m).min()
    assert clearance > s.exclusion_radius_m


def test_dynamic_boat_feels_the_river():
    s = catalog.load_scenario("mondego")
    kin = simulate(s, "silkworm", EpisodeSeed(0, 0, 0), "kinematic")
    dyn = simulate(s, "silkworm", EpisodeSeed(0, 0, 0), "dynamic")
    assert not np.allclose(kin.trajectory[:20, 1:], dyn.trajectory[:20, 1:], atol=0.05)


def test_time_cap_ends_the_episode_as_a_failure():
    s = catalog.load_scenario("s3")
    s = s.with_field(caps=dataclasses.replace(s.caps, time_s=30.0))
    m = simulate(s, "silkworm", EpisodeSeed(0, 0, 0), "kinematic").measures
    assert m["outcome"] == "time_cap" and not m["success"]
    assert 30.0 <= m["movement_time_s"] < 31.0


def test_distance_cap_ends_the_episode_as_a_failure():
    s = catalog.load_scenario("s3")
    s = s.with_field(caps=dataclasses.replace(s.caps, distance_m=10.0))
    m = simulate(s, "silkworm", EpisodeSeed(0, 0, 0), "kinematic").measures
    assert m["outcome"] == "distance_cap" and not m["success"]
    assert 10.0 <= m["travelled_distance_m"] < 10.5


def test_unknown_mode_is_refused():
    with pytest.raises(ValueError, match="unknown mode 'fast'"):
        simulate(catalog.load_scenario("s1"), "silkworm", EpisodeSeed(0, 0, 0), "fast")


def test_osl_run_prints_measures_and_draws(tmp_path, capsys):
    png = tmp_path / "ep.png"
    assert main(["run", "--scenario", "mondego", "--strategy", "silkworm", "--seed", "1", "--json",
                 "--plot", str(png)]) == 0
    measures = json.loads(capsys.readouterr().out)
    assert measures["outcome"] in ("reached_exclusion", "time_cap", "distance_cap", "tree_failed")
    assert png.stat().st_size > 20_000


@pytest.mark.parametrize("run", [3, 5])
def test_reaching_the_exclusion_circle_reports_the_goal_that_was_inside_it(run):
    # The tree decides again in the tick the boat reaches the circle; the estimate is the goal that
    # was inside the circle (within its radius plus the routing margin), not that next decision.
    # Silkworm-Moth never declares, so it always ends this way there (Hybrid now often declares on mondego).
    s = catalog.load_scenario("mondego")
    m = simulate(s, "silkworm", EpisodeSeed(0, 3, run), "kinematic").measures
    assert m["outcome"] == "reached_exclusion"
    assert m["localisation_error_m"] <= s.exclusion_radius_m + ROUTING_MARGIN_M


def test_start_zero_is_the_default_episode_bit_for_bit():
    s = catalog.load_scenario("mondego")
    default = run_episode(s, "silkworm", EpisodeSeed(3, 0, 1), "kinematic")
    ep = simulate(s, "silkworm", EpisodeSeed(3, 0, 1), "kinematic", start_s=0.0)
    assert ep.start_s == 0.0
    assert json.dumps(_untimed(ep.record())) == json.dumps(_untimed(default))


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_the_world_runs_before_the_mission_and_the_measures_count_from_its_start(mode, monkeypatch):
    s = catalog.load_scenario("mondego")
    s = s.with_field(caps=dataclasses.replace(s.caps, time_s=5.0))
    spun_up_s = build_world(s, EpisodeSeed(2, 0, 0), mode).river.state.time_s
    reads = []
    original_read = ConductivityProbe.read
    monkeypatch.setattr(ConductivityProbe, "read", lambda self: reads.append(1) or original_read(self))
    ep = simulate(s, "silkworm", EpisodeSeed(2, 0, 0), mode, start_s=7.3)
    m = ep.measures
    assert ep.start_s == pytest.approx(7.3)
    # the measures' clock starts at the mission: the cap is 5 s of mission, not of world time
    assert m["outcome"] == "time_cap" and 5.0 <= m["movement_time_s"] < 5.6
    assert ep.trajectory[0, 0] == 0.0 and ep.mission.record[0].time_s < 1.0
    # the river, the plume and the probe ran 7.3 s more than the mission
    assert ep.world.time_s == pytest.approx(7.3 + m["movement_time_s"])
    assert ep.world.river.state.time_s == pytest.approx(spun_up_s + 7.3 + m["movement_time_s"], abs=0.06)
    assert len(reads) == 14 + m["samples_n"]  # the EZO streams at 2 Hz from boot: 14 readings before arming
    # the disarmed boat lay moored at its start pose
    assert tuple(ep.trajectory[0, 1:]) == (s.start.x_m, s.start.y_m)


@pytest.mark.parametrize("bad", [-0.5, math.nan, math.inf, True, "15"])
def test_a_bad_start_time_is_refused(bad):
    with pytest.raises(ValueError, match="start_s must be a finite number of seconds >= 0"):
        simulate(catalog.load_scenario("s1"), "silkworm", EpisodeSeed(0, 0, 0), "kinematic", start_s=bad)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "mode", "run"), [("s2", "kinematic", 3), ("mondego", "dynamic", 0)])
def test_strategies_sharing_one_river_give_the_episodes_they_give_alone(name, mode, run):
    from scenarios.episode import simulate_together

    s = catalog.load_scenario(name)
    if mode == "dynamic":
        s = s.with_field(caps=dataclasses.replace(s.caps, time_s=120.0))
    seed = EpisodeSeed(5, 1, run)
    strategies = ("fast_cognitive", "hybrid", "silkworm", "infotaxis")
    together = simulate_together(s, strategies, seed, mode)
    drop = ("computation_time_s", "search_time_s", "compute_per_decision_ms")
    for strategy, episode in zip(strategies, together, strict=True):
        alone = simulate(s, strategy, seed, mode).record()
        shared = episode.record()
        assert {k: v for k, v in shared.items() if k not in drop} == {k: v for k, v in alone.items() if k not in drop}
    assert len({e.measures["travelled_distance_m"] for e in together}) > 1  # they did fly differently
