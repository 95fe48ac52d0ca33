"""The report's outcome split: every episode counted once, by how it ended."""

from __future__ import annotations

import pytest

from scenarios import report


def record(outcome: str, success: bool, error_m: float = 0.0, scenario: str = "s1-v1") -> dict:
    return {"scenario_id": scenario, "strategy": "hybrid", "outcome": outcome, "success": success,
            "localisation_error_m": error_m, "run_index": 0}


def test_outcome_split_counts_every_way_an_episode_ends():
    records = [record("declared", True, 1.0), record("declared", False, 7.0), record("declared", False, 9.0),
               record("passed_over", True), record("reached_exclusion", True), record("time_cap", False),
               record("distance_cap", False), record("passed_over", True, scenario="s2-v1")]
    split = report.outcome_split(records)
    assert split[("s1-v1", "hybrid")] == {"declared_right": "1", "declared_wrong": "2 (8.0)", "passed_over": "1",
                                          "reached_exclusion": "1", "time_cap": "1", "distance_cap": "1",
                                          "tree_failed": "0"}
    assert split[("s2-v1", "hybrid")]["passed_over"] == "1"
    text = report.render_markdown(records)
    assert "How the episodes ended" in text and "| s1-v1 | hybrid | 1 | 2 (8.0) | 1 | 1 | 1 | 1 | 0 |" in text


def test_an_unknown_outcome_is_named():
    with pytest.raises(ValueError, match="'sunk'"):
        report.outcome_split([record("sunk", False)])


def episode(strategy: str, scenario: str, run: int, success: bool, distance_m: float, campaign_seed: int = 0) -> dict:
    return {"scenario_id": scenario, "strategy": strategy, "outcome": "passed_over" if success else "time_cap",
            "success": success, "localisation_error_m": 0.0, "run_index": run, "travelled_distance_m": distance_m,
            "seed": {"campaign_seed": campaign_seed, "scenario_index": 0, "run_index": run}}


def test_paired_comparison_counts_the_runs_only_one_strategy_succeeded_in():
    # s1: F fails runs 0-8 where H succeeds, H fails run 9 where F succeeds, both succeed in 10-11
    records = []
    for run in range(12):
        records.append(episode("fast_cognitive", "s1-v2", run, success=run >= 9, distance_m=100.0 + run))
        records.append(episode("hybrid", "s1-v2", run, success=run != 9, distance_m=80.0 + 2 * run))
    records.append(episode("hybrid", "s1-v2", 12, success=True, distance_m=1.0))  # no F partner: left out
    records.append(episode("hybrid", "s1-v2", 0, success=True, distance_m=1.0, campaign_seed=5))  # another seed's
    c = report.paired_comparison(records)
    assert set(c) == {("fast_cognitive", "hybrid", "s1-v2"), ("fast_cognitive", "hybrid", "all")}
    s1 = c[("fast_cognitive", "hybrid", "s1-v2")]
    assert (s1.runs, s1.a_successes, s1.b_successes, s1.only_a, s1.only_b) == (12, 3, 11, 1, 9)
    assert s1.sign_test_p == pytest.approx(2 * 11 / 1024)  # P(at most 1 of 10 fair coin flips), both tails
    diffs = [(80.0 + 2 * run) - (100.0 + run) for run in range(12)]  # run - 20
    assert s1.distance_diff.mean == pytest.approx(sum(diffs) / 12)
    se = report.stat(diffs).std / 12 ** 0.5
    assert s1.distance_diff_text() == f"{sum(diffs) / 12:+.1f} ± {se:.1f} ({100 * sum(diffs) / 12 / 105.5:+.1f} ± " \
                                      f"{100 * se / 105.5:.1f} %)"
    text = report.render_markdown(records)
    assert "## Paired by run" in text and "| F | H | s1-v2 | 12 | 3 | 11 | 1 | 9 | 0.0215 |" in text


def test_paired_comparison_without_discordant_runs_gives_p_1_and_none_without_shared_runs():
    same = [episode(s, "s2-v2", run, True, 50.0) for s in ("hybrid", "weighted") for run in range(3)]
    assert report.paired_comparison(same)[("hybrid", "weighted", "all")].sign_test_p == 1.0
    elsewhere = [episode("hybrid", "s2-v2", 0, True, 1.0)], [episode("weighted", "s3-v2", 0, True, 1.0)]
    assert report.paired(*elsewhere) is None
    assert "Paired by run" not in report.render_markdown([episode("hybrid", "s2-v2", 0, True, 1.0)])
