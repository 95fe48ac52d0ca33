"""Campaign machinery: same records wherever episodes run, resumable, report matches records."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from scenarios import report
from scenarios.campaign import CampaignSpec, run_campaign
from scenarios.records import RECORDS_FILE, append_record, load_records, record_key

ROOT = str(Path(__file__).resolve().parents[2])
DOUBLE = "tests.support.campaign_double:run"
SPEC = CampaignSpec(scenarios=("s1", "s3"), strategies=("fast_cognitive", "hybrid"), runs=3, campaign_seed=11)


@pytest.fixture(autouse=True)
def importable_double(monkeypatch):
    monkeypatch.syspath_prepend(ROOT)
    monkeypatch.setenv("PYTHONPATH", ROOT)  # for spawned workers: the double is tests.support.campaign_double


def _strip(records):
    return sorted(json.dumps({k: v for k, v in r.items() if k != "revision"}, sort_keys=True) for r in records)


def test_serial_campaign_covers_the_design(tmp_path):
    records = run_campaign(SPEC, tmp_path, episode_fn=DOUBLE, progress=False)
    assert len(records) == 12
    assert {record_key(r) for r in records} == {
        (f"{s}-v2", st, "kinematic", i) for s in ("s1", "s3") for st in SPEC.strategies for i in range(3)}
    assert load_records(tmp_path / RECORDS_FILE) == records
    # the strategy is not part of the seed: F and H meet the same world in run i
    by_key = {record_key(r): r for r in records}
    hybrid, fast = by_key[("s3-v2", "hybrid", "kinematic", 1)], by_key[("s3-v2", "fast_cognitive", "kinematic", 1)]
    assert hybrid["seed"] == fast["seed"]


@pytest.mark.slow
def test_process_pool_and_dask_give_identical_records(tmp_path):
    from dask.distributed import Client, LocalCluster

    serial = run_campaign(SPEC, tmp_path / "serial", episode_fn=DOUBLE, progress=False)
    pool = run_campaign(SPEC, tmp_path / "pool", workers=2, episode_fn=DOUBLE, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask = run_campaign(SPEC, tmp_path / "dask", dask_client=client, episode_fn=DOUBLE, progress=False)
    assert _strip(serial) == _strip(pool) == _strip(dask)


def test_resume_after_a_kill_loses_nothing_and_duplicates_nothing(tmp_path):
    with pytest.raises(RuntimeError, match="episode 2 blew up"):
        run_campaign(SPEC, tmp_path, episode_fn="tests.support.campaign_double:explode", progress=False)
    before = load_records(tmp_path / RECORDS_FILE)
    assert len(before) == 8  # runs 0 and 1 finished before run 2 failed
    with (tmp_path / RECORDS_FILE).open("ab") as f:
        f.write(b'{"scenario_id": "s1-v1", "strat')  # a record torn by the kill
    after = run_campaign(SPEC, tmp_path, episode_fn=DOUBLE, progress=False)
    keys = [record_key(r) for r in load_records(tmp_path / RECORDS_FILE)]
    assert len(keys) == len(set(keys)) == 12
    assert after[:8] == before


def test_folder_refuses_another_campaign(tmp_path):
    run_campaign(SPEC, tmp_path, episode_fn=DOUBLE, progress=False)
    other = CampaignSpec(scenarios=("s2",), strategies=("hybrid",), runs=1, campaign_seed=11)
    with pytest.raises(ValueError, match="scenarios"):
        run_campaign(other, tmp_path, episode_fn=DOUBLE, progress=False)


def test_load_records_names_a_corrupt_line(tmp_path):
    path = tmp_path / RECORDS_FILE
    append_record(path, {"a": 1})
    with path.open("a") as f:
        f.write("garbage\n")
    append_record(path, {"a": 2})
    with pytest.raises(ValueError, match=r"records.jsonl:2: not a JSON record"):
        load_records(path)


def test_nan_is_stored_as_null(tmp_path):
    append_record(tmp_path / "r.jsonl", {"ratio": float("nan")})
    assert load_records(tmp_path / "r.jsonl") == [{"ratio": None}]


def test_report_table_matches_the_records(tmp_path):
    records = run_campaign(SPEC, tmp_path, episode_fn=DOUBLE, progress=False)
    t2 = report.table2(records)
    hybrid = [r for r in records if r["strategy"] == "hybrid"]
    dist = report.stat([r["travelled_distance_m"] for r in hybrid])
    assert t2["hybrid"]["Total travel distance (m)"] == dist
    import numpy as np

    assert dist.mean == pytest.approx(np.mean([r["travelled_distance_m"] for r in hybrid]))
    rates = [report.success_rate([r for r in hybrid if r["scenario_id"] == s]) for s in ("s1-v2", "s3-v2")]
    assert t2["hybrid"]["Success Rate (%)"].mean == pytest.approx(np.mean(rates))
    path = report.write_report(tmp_path)
    text = path.read_text()
    assert str(t2["hybrid"]["Total travel distance (m)"]) in text
    assert (tmp_path / "statistics.png").stat().st_size > 10_000
    assert (tmp_path / "trajectories.png").stat().st_size > 10_000


@pytest.mark.slow
def test_real_episodes_are_the_same_on_the_pool_and_on_dask(tmp_path):
    """The real episode function: a 3-run campaign gives the same records (but for processor times)
    through the process pool and through a Dask LocalCluster; a policy strategy flies on both, the
    paper's switch as a policy as the built-in Hybrid."""
    from dask.distributed import Client, LocalCluster

    policy = "policy:autonomy.strategies.policy:hybrid_switch"
    spec = CampaignSpec(scenarios=("mondego",), strategies=("silkworm", "hybrid", policy), runs=3, campaign_seed=5)
    timing = ("revision", "computation_time_s", "search_time_s", "compute_per_decision_ms")

    def untimed(records):
        return sorted(json.dumps({k: v for k, v in r.items() if k not in timing}, sort_keys=True) for r in records)

    pool = run_campaign(spec, tmp_path / "pool", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask = run_campaign(spec, tmp_path / "dask", dask_client=client, progress=False)
    assert len(pool) == len(dask) == 9
    assert untimed(pool) == untimed(dask)
    by_strategy = {name: untimed({**r, "strategy": "-"} for r in dask if r["strategy"] == name)
                   for name in ("hybrid", policy)}
    assert by_strategy["hybrid"] == by_strategy[policy] and len(by_strategy[policy]) == 3


def test_jobs_group_the_strategies_of_a_run_and_skip_what_is_done():
    spec = CampaignSpec(scenarios=("s1", "s3"), strategies=("fast_cognitive", "hybrid", "silkworm"), runs=2)
    jobs = list(spec.jobs(done=lambda sc, st, run: (sc, st, run) == ("s3", "hybrid", 1)))
    assert len(jobs) == 4 and {j.strategies for j in jobs[:3]} == {("fast_cognitive", "hybrid", "silkworm")}
    assert (jobs[3].scenario, jobs[3].run_index, jobs[3].strategies) == ("s3", 1, ("fast_cognitive", "silkworm"))
    assert all(j.seed == type(j.seed)(0, j.scenario_index, j.run_index) for j in jobs)


def test_adding_a_strategy_runs_only_its_episodes(tmp_path):
    first = CampaignSpec(scenarios=("s1", "s3"), strategies=("hybrid",), runs=3, campaign_seed=11)
    before = run_campaign(first, tmp_path, episode_fn=DOUBLE, progress=False)
    after = run_campaign(SPEC, tmp_path, episode_fn=DOUBLE, progress=False)
    assert after[:6] == before and len(after) == 12
    assert [r["strategy"] for r in after[6:]] == ["fast_cognitive"] * 6
    fresh = run_campaign(SPEC, tmp_path / "fresh", episode_fn=DOUBLE, progress=False)
    assert _strip(after) == _strip(fresh)
