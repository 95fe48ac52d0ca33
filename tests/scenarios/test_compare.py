"""The SITL / in-process comparison (scenarios.compare) on hand-made measures."""

from __future__ import annotations

import json

import pytest

from scenarios import compare
from scenarios.cli import main
from scenarios.compare import COMPARED, comparison, sitl_arm_time_s, write_comparison

SITL = {"success": True, "outcome": "reached_exclusion", "search_time_s": 160.5, "travelled_distance_m": 80.0,
        "distance_ratio": 16.0, "localisation_error_m": 1.5, "first_detection_distance_m": 5.0,
        "first_detection_time_s": 150.0, "decisions": 4, "behaviour_switches": 1, "crossflow_decisions": 0,
        "source_directed_decisions": 2, "detections_n": 3, "samples_n": 160}
DYNAMIC = {**SITL, "search_time_s": 150.25, "travelled_distance_m": 74.0, "distance_ratio": 14.8, "decisions": 2,
           "detections_n": 7, "samples_n": 300}
FAILED = {**SITL, "success": False, "outcome": "time_cap", "first_detection_distance_m": None,
          "first_detection_time_s": None, "distance_ratio": None, "localisation_error_m": 20.0, "decisions": 10}


def _row(text: str, label: str, section: int = 0) -> list[str]:
    """The cells of the row ``label`` in the ``section``-th table."""
    table = text.split("### ")[1 + section]
    line = next(ln for ln in table.splitlines() if ln.startswith(f"| {label} |"))
    return [c.strip() for c in line.strip("|").split("|")][1:]


def test_one_mission_side_by_side_with_differences():
    text = comparison([("seed 1", SITL, DYNAMIC)])
    assert text.startswith("### seed 1\n")
    assert _row(text, "Success") == ["yes", "yes", ""]
    assert _row(text, "Outcome") == ["reached_exclusion", "reached_exclusion", ""]
    assert _row(text, "Total search time (s)") == ["160.50", "150.25", "+10.25"]
    assert _row(text, "Total travel distance (m)") == ["80.00", "74.00", "+6.00"]
    assert _row(text, "Total decisions (n)") == ["4", "2", "+2"]
    assert _row(text, "Detections (n)") == ["3", "7", "-4"]
    for _key, label in COMPARED[2:]:  # every numeric measure has a row in both tables
        assert _row(text, label, 0) and _row(text, label, 1)


def test_means_over_missions_count_what_each_side_has():
    text = comparison([("a", SITL, DYNAMIC), ("b", FAILED, DYNAMIC)])
    assert _row(text, "Outcome", 1) == ["time_cap", "reached_exclusion", ""]
    assert _row(text, "Distance ratio", 1) == ["n/a", "14.80", ""]
    assert "### Means over 2 missions" in text
    assert _row(text, "Success rate", 2) == ["50 %", "100 %", ""]
    assert _row(text, "Outcomes", 2) == ["reached_exclusion ×1, time_cap ×1", "reached_exclusion ×2", ""]
    assert _row(text, "Total decisions (n)", 2) == ["7.00", "2.00", "+5.00"]
    assert _row(text, "Localisation error (m)", 2) == ["10.75", "1.50", "+9.25"]
    # the failed SITL mission never detected: its mean is over one mission, Δ over one pair
    assert _row(text, "Distance ratio", 2) == ["16.00 (1 of 2)", "14.80", "+1.20 (1 of 2 pairs)"]


def test_no_missions_is_an_error():
    with pytest.raises(ValueError, match="no missions"):
        comparison([])


def _write(path, measures):
    path.mkdir(parents=True)
    (path / "measures.json").write_text(json.dumps(measures))


def test_a_demo_folder_of_missions_is_compared_and_written(tmp_path, capsys):
    for k, sitl in ((1, SITL), (2, FAILED), (10, SITL)):
        _write(tmp_path / f"mission-{k}" / "mission", sitl)
        if k != 10:  # the last mission's in-process side is missing: reported, not compared
            _write(tmp_path / f"mission-{k}" / "dynamic", {**DYNAMIC, "seed": k - 1, "strategy": "hybrid",
                                                           "scenario_id": "mondego-v1"})
    text = write_comparison(tmp_path)
    assert (tmp_path / "compare.md").read_text() == text + "\n"
    assert text.index("### mission-1: mondego-v1 · hybrid · seed 0") < text.index("### mission-2:")
    assert "### Means over 2 missions" in text
    assert f"Not compared (a measures.json missing): {tmp_path / 'mission-10'}" in text
    assert main(["compare", str(tmp_path)]) == 0
    assert "### mission-2: mondego-v1 · hybrid · seed 1" in capsys.readouterr().out


def test_one_mission_folder_and_an_empty_one(tmp_path, capsys):
    _write(tmp_path / "mission", SITL)
    assert main(["compare", str(tmp_path)]) == 2
    assert "no mission folder with both mission/measures.json and dynamic/measures.json" in capsys.readouterr().err
    _write(tmp_path / "dynamic", {**DYNAMIC, "seed": 4, "strategy": "silkworm", "scenario_id": "s1-v2"})
    assert write_comparison(tmp_path).startswith("### mission: s1-v2 · silkworm · seed 4\n")


def _sitl_log(folder, events, seed=0, scenario="mondego-v1"):
    folder.mkdir(parents=True)
    (folder / "events.csv").write_text("time_s,kind,severity,text\n" + "".join(f"{t:.3f},{k},info,{k}\n"
                                                                             for t, k in events))
    (folder / "meta.json").write_text(json.dumps({"scenario": scenario, "seed": seed}))


def test_the_arm_time_is_the_first_armed_event_of_the_sitl_log(tmp_path):
    _sitl_log(tmp_path / "a", [(0.5, "fence_changed"), (15.17, "armed"), (15.63, "mode_changed"), (90.0, "armed")])
    assert sitl_arm_time_s(tmp_path / "a") == 15.17
    _sitl_log(tmp_path / "b", [(0.5, "fence_changed")])
    with pytest.raises(ValueError, match="no 'armed' event"):
        sitl_arm_time_s(tmp_path / "b")
    with pytest.raises(FileNotFoundError, match="no SITL events log"):
        sitl_arm_time_s(tmp_path / "c")


def test_osl_compare_reruns_the_in_process_side_that_did_not_start_at_the_arm_time(tmp_path, monkeypatch):
    runs = []

    def fake_run_dynamic(scenario, strategy, seed, out, start_s=0.0):
        runs.append((scenario.id, strategy, seed, out, start_s))
        dynamic = {**DYNAMIC, "seed": seed, "strategy": strategy, "scenario_id": scenario.id, "start_s": start_s}
        (out / "measures.json").write_text(json.dumps(dynamic))

    monkeypatch.setattr(compare, "run_dynamic", fake_run_dynamic)
    for k, arm_s in ((1, 15.17), (2, 18.19)):
        m = tmp_path / f"mission-{k}"
        _sitl_log(m / "sitl", [(arm_s, "armed")], seed=k - 1, scenario="s1-v2")
        _write(m / "mission", {**SITL, "strategy": "hybrid", "scenario_id": "s1-v2"})
    # mission-1's in-process side is already aligned; mission-2's is an old one, armed at 0
    _write(tmp_path / "mission-1" / "dynamic", {**DYNAMIC, "seed": 0, "strategy": "hybrid", "scenario_id": "s1-v2",
                                                "start_s": 15.17})
    _write(tmp_path / "mission-2" / "dynamic", {**DYNAMIC, "seed": 1, "strategy": "hybrid", "scenario_id": "s1-v2"})
    assert main(["compare", "--no-run", str(tmp_path)]) == 0
    text = (tmp_path / "compare.md").read_text()
    assert "In-process start: 15.17 s of sim time, the SITL's arm time (15.17 s)." in text
    assert "In-process start: 0.00 s of sim time; **not aligned**: the SITL armed at 18.19 s." in text
    assert not runs
    assert main(["compare", str(tmp_path)]) == 0
    assert runs == [("s1-v2", "hybrid", 1, tmp_path / "mission-2" / "dynamic", 18.19)]
    text = (tmp_path / "compare.md").read_text()
    assert "In-process start: 18.19 s of sim time, the SITL's arm time (18.19 s)." in text


def test_a_scenario_version_the_catalog_no_longer_holds_is_named(tmp_path, capsys):
    _sitl_log(tmp_path / "sitl", [(15.0, "armed")], scenario="s1-v99")
    _write(tmp_path / "mission", {**SITL, "strategy": "hybrid", "scenario_id": "s1-v99"})
    assert main(["compare", str(tmp_path)]) == 2
    assert "the SITL ran s1-v99" in capsys.readouterr().err
