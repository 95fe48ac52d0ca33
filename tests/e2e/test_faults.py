"""The fault matrix (issue 14): ``osl mission`` against ``osl sitl`` on mondego at 10x with the SITL's
fault injection, separate processes on 127.0.0.1. Each case checks the outcome it should have, that
the hull never entered the exclusion circle (the SITL's ``truth.csv``), that every file is there,
that every reading the mission's probe port received is in its records, that ``samples.csv`` holds
every reading the SITL's probe sent during the search (its ``probe.csv``), value for value, and that
``osl replay`` re-derives the mission's decisions from them exactly (several readings a tick on a
lossy link).

Short: the time cap is 100 s of mission time and the fault starts 60 s into the SITL's sim time
(the search starts ~7 s in: the mission is started first, the SITL once it connects). About 1.5 min
of wall time each on the loaded 2-core machine."""

from __future__ import annotations

import json

import pytest

from autonomy.tick_inputs import TICKS_FILE, TickInputs
from scenarios import catalog
from scenarios.cli import main
from tests.support.fault_mission import MISSION_FILES, run_fault_mission

pytestmark = pytest.mark.e2e
CAP_S = 100.0
RATE_HZ = catalog.load_scenario("mondego").field.probe.rate_hz


def _fly(tmp_path, fault: str, **options):
    run = run_fault_mission(tmp_path, fault, seed=0, time_cap_s=CAP_S, timeout_s=240.0, **options)
    assert not run.missing_files, (run.missing_files, run.stderr[-2000:])
    assert run.measures.get("outcome"), run.stderr[-2000:]
    assert run.measures.get("reason"), run.measures
    received, kept = run.readings_accounted()
    assert received == kept and received > 0, (received, kept)
    check = run.readings_check()  # and samples.csv holds what the SITL's probe sent during the search
    assert check.ok and check.kept > 0, check
    assert run.closest_to_exclusion_m(catalog.load_scenario("mondego")) > 0.0
    for name in MISSION_FILES[1:]:  # every line readable (appended whole, flushed)
        text = (run.log_dir / name).read_text()
        assert text.endswith("\n")
        if name.endswith(".jsonl"):
            assert all(json.loads(line) for line in text.splitlines())
    ticks = TickInputs.load(run.log_dir / TICKS_FILE)  # every reading the tree saw, tick by tick
    # samples.csv also holds the readings that arrived after the last tick (logged at the search's end)
    assert sum(len(t.readings) for t in ticks.ticks) <= len(run.samples())
    assert main(["replay", str(run.log_dir)]) == 0  # and the decisions re-derived from them, bit for bit
    return run


def _searched_s(run) -> float:
    """The search's span on the autopilot's clock, from the drain at its start to the drain at its end:
    what samples.csv covers. The movement time can be seconds shorter on a lossy link: it is the last
    tick's time, and that tick's command may have been retried for seconds before the search ended."""
    m = run.measures
    return float(m["search_end_autopilot_s"] - m["search_start_autopilot_s"])


def _readings_match_the_search(run, silent_s: float = 0.0) -> None:
    """No more readings than the SITL sent, and about one per probe period of the search (less the
    probe's silence): the SITL's EZO board emits on its loop turns, so its period runs ~10 % long at
    10x; a dropped reading in every few would show as a larger gap."""
    received, _ = run.readings_accounted()
    assert received <= run.sitl_done["probe_readings_sent"]
    expected = (_searched_s(run) - silent_s) * RATE_HZ
    assert 0.8 * expected <= len(run.samples()) <= expected + 2, (len(run.samples()), expected)


def test_20_percent_loss_both_ways_rides_through(tmp_path):
    run = _fly(tmp_path, "loss20")
    assert run.measures["outcome"] in ("time_cap", "reached_exclusion", "passed_over", "declared"), run.measures
    assert run.exit_code in (0, 1)
    links = run.sitl_done["faults"]["links"]
    assert links["api"]["lost_up"] > 0 and links["api"]["lost_down"] > 0, links
    _readings_match_the_search(run)


def test_a_5_s_outage_mid_search_pauses_and_resumes(tmp_path):
    run = _fly(tmp_path, "outage5")
    m = run.measures
    assert m["outcome"] in ("time_cap", "reached_exclusion", "passed_over", "declared"), m
    # a loaded machine can stall a process for ~0.4 wall s (4 s at 10x): a short pause of its own
    assert m["link_outages"] == m["link_outages_resumed"] >= 1, m
    assert any(4.5 <= d <= 9.0 for d in m["link_outage_s"]), m
    assert "link quiet" in run.stderr and "link back after" in run.stderr
    _readings_match_the_search(run)


def test_a_30_s_outage_ends_as_lost_link_with_every_file(tmp_path):
    run = _fly(tmp_path, "outage30", link_loss_s=15.0)
    m = run.measures
    assert m["outcome"] == "lost_link" and run.exit_code == 3, (m, run.stderr[-2000:])
    assert m["link_outages"] == 1 and m["link_outages_resumed"] == 0
    assert "not heard" in m["reason"]


def test_a_silent_probe_is_a_sensor_fault_not_a_lost_link(tmp_path):
    run = _fly(tmp_path, "probe_silent15")
    m = run.measures
    assert m["outcome"] == "tree_failed" and "no new conductivity sample" in m["reason"], m
    assert m["link_outages"] == m["link_outages_resumed"]  # never a lost link


def test_probe_garbage_is_dropped_and_the_search_goes_on(tmp_path):
    run = _fly(tmp_path, "probe_garbage")
    m = run.measures
    assert m["outcome"] in ("time_cap", "reached_exclusion", "passed_over", "declared"), m
    assert m["sensor_stats"]["bad_lines"] > 0, m["sensor_stats"]
    _readings_match_the_search(run, silent_s=5.0)


def test_gps_lost_for_10_s_pauses_the_search(tmp_path):
    run = _fly(tmp_path, "gps_loss10")
    m = run.measures
    assert m["outcome"] in ("time_cap", "reached_exclusion", "passed_over", "declared"), (m, run.stderr[-2000:])
    assert m["position_losses"] >= 1 and m["link_outages"] == m["link_outages_resumed"], m
    _readings_match_the_search(run)
