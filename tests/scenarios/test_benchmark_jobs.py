"""The benchmarks' own campaign jobs are well formed (they run outside the campaign's code paths)."""

from __future__ import annotations

from benchmarks import dask_scaling
from scenarios.campaign import CampaignSpec


class _InlineClient:
    """Just enough of ``dask.distributed.Client`` for ``warm_up``: tasks run at once, in this process."""

    def __init__(self) -> None:
        self.ran = []

    def scheduler_info(self) -> dict:
        return {"workers": {"tcp://127.0.0.1:1": {}}}

    def submit(self, fn, *args, workers=None, pure=True):
        self.ran.append(fn(*args))
        return self.ran[-1]

    def gather(self, futures):
        return futures


def test_dask_scaling_warm_up_runs_one_real_episode_per_worker():
    spec = CampaignSpec(scenarios=("s1",), strategies=("hybrid", "fast_cognitive"), runs=1, campaign_seed=5)
    client = _InlineClient()
    assert dask_scaling.warm_up(client, spec) > 0
    (records,) = client.ran
    assert [r["strategy"] for r in records] == ["hybrid"] and records[0]["run_index"] == 0
    assert records[0]["seed"]["campaign_seed"] == 6  # outside the campaign's own seed
