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
