"""``osl replay``: a mission folder and a campaign episode replayed reproduce their decisions; a
what-if replay and an animation are produced; a changed record is reported, not hidden."""

from __future__ import annotations

import json

import pytest

from autonomy.app.records import save_mission
from autonomy.replay import DECISIONS_FILE, load_mission, read_decisions, replay, save_replay_setup
from autonomy.seeding import EpisodeSeed
from autonomy.tick_inputs import TICKS_FILE, TickInputs
from scenarios import catalog
from scenarios.cli import main
from scenarios.episode import simulate
from scenarios.records import append_record
from scenarios.replay import episode_setup

SEED = EpisodeSeed(0, 0, 0)


@pytest.fixture(scope="module")
def mission():
    """A demo-like mission (Hybrid; s1, whose seed 0 ends in 220 s, where the demo's mondego takes
    1300 s in kinematic mode), written in-process with the mission's writers."""
    scenario = catalog.load_scenario("s1")
    return scenario, simulate(scenario, "hybrid", SEED, "kinematic")


@pytest.fixture()
def mission_dir(tmp_path, mission):
    scenario, episode = mission
    result = episode.result
    setup = episode_setup(scenario, "hybrid", SEED, result)
    save_replay_setup(tmp_path, field_path=catalog.scenario_path("s1"), strategy="hybrid", filter_seed=(0, 0, 0),
                      acceptance_radius_m=setup.acceptance_radius_m, tick_period_s=setup.tick_period_s,
                      zone=result.zone, truth=setup.truth)
    save_mission(result, tmp_path, scenario.field, title="test")  # ticks.jsonl among the logs
    return tmp_path


def test_tick_inputs_round_trip_exactly(tmp_path, mission):
    inputs = mission[1].result.inputs
    again = TickInputs.load(inputs.save(tmp_path / TICKS_FILE))
    assert again.ticks == inputs.ticks  # floats compared exactly
    assert len(inputs) == mission[1].result.mission.ticks + 1
    assert sum(len(t.readings) for t in inputs.ticks) == len(mission[1].result.log.samples)


def test_a_mission_folder_replays_to_the_recorded_decisions(mission_dir, mission, capsys):
    m = load_mission(mission_dir)
    assert len(m.decisions) == len(mission[1].mission.record) > 5
    result = replay(m.inputs, m.setup)
    assert [d.waypoints_m for d in result.mission.record] == [d.waypoints_m for d in mission[1].mission.record]
    assert result.measures["outcome"] == mission[1].measures["outcome"]
    assert main(["replay", str(mission_dir)]) == 0
    assert "every recorded decision reproduced exactly" in capsys.readouterr().out


def test_a_changed_record_is_reported(mission_dir, capsys):
    rows = read_decisions(mission_dir / DECISIONS_FILE)
    rows[3]["waypoints_m"][-1][0] += 0.001
    (mission_dir / DECISIONS_FILE).write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert main(["replay", str(mission_dir)]) == 1
    out = capsys.readouterr().out
    assert "differs from the record in 1 places" in out and "decision 3: waypoints_m" in out


def test_what_if_and_animation(mission_dir, capsys):
    gif = mission_dir / "whatif.gif"
    code = main(["replay", str(mission_dir), "--strategy", "fast_cognitive", "--set", "max_step_m=10",
                 "--animate", str(gif), "--frames", "4"])
    assert code == 0
    out = capsys.readouterr().out
    assert "what if: fast_cognitive max_step_m=10" in out and "same behaviour at" in out
    assert gif.read_bytes()[:6] == b"GIF89a"


def test_bad_what_if_arguments_are_refused(mission_dir, capsys):
    assert main(["replay", str(mission_dir), "--set", "max_stepm=3"]) == 2
    assert "KEY a strategy parameter" in capsys.readouterr().err
    assert main(["replay", str(mission_dir / "absent")]) == 2
    assert "no replay.json" in capsys.readouterr().err


def test_a_campaign_episode_replays_to_its_record(tmp_path, capsys):
    scenario = catalog.load_scenario("s1")
    seed = EpisodeSeed(5, 0, 2)  # not the mission's
    record = simulate(scenario, "hybrid", seed, "kinematic").record()
    append_record(tmp_path / "records.jsonl", {"scenario_id": scenario.id, "scenario_version": scenario.version,
                                               "strategy": "hybrid", "mode": "kinematic", "run_index": 2,
                                               "seed": seed.as_dict(), **record})
    assert main(["replay", str(tmp_path), "--episode", "s1/hybrid/2"]) == 0
    assert "every recorded decision reproduced exactly" in capsys.readouterr().out
    assert main(["replay", str(tmp_path), "--episode", "s1/hybrid/3"]) == 2
    assert "no such record" in capsys.readouterr().err


def test_osl_campaign_and_run_fly_weighted_and_its_episode_replays(tmp_path, capsys):
    out = tmp_path / "campaign"
    assert main(["campaign", "--scenarios", "s1", "--strategies", "weighted", "--runs", "1", "--workers", "1",
                 "--seed", "4", "--out", str(out), "--quiet", "--no-report"]) == 0
    assert main(["replay", str(out), "--episode", "s1/weighted/0"]) == 0
    assert "every recorded decision reproduced exactly" in capsys.readouterr().out
    assert main(["run", "--scenario", "s1", "--strategy", "weighted", "--seed", "4", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    campaign = json.loads((out / "records.jsonl").read_text().splitlines()[0])
    assert run["decisions"] == campaign["decisions"] > 0 and run["outcome"] == campaign["outcome"]
