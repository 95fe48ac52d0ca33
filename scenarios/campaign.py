"""Campaigns: many episodes over scenarios x strategies x runs, locally or on a Dask cluster.

Every episode is keyed by (scenario, strategy, mode, run); its randomness comes from
``EpisodeSeed(campaign_seed, scenario_index, run_index)``, so every strategy meets the same
plume and start in run *i*, and a record does not depend on which worker ran it. A job is one
(scenario, run) with the strategies it still lacks: they fly in one shared river
(``scenarios.episode.run_episodes``), which is built and stepped once for all of them, each record
the one its episode gives alone. Records are appended as jobs finish (``records.jsonl`` in the output
folder); starting the same campaign again runs only what is missing.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from autonomy.seeding import EpisodeSeed
from scenarios import catalog
from scenarios.records import RECORDS_FILE, Record, append_record, code_revision, load_records, record_key

DEFAULT_EPISODE_FN = "scenarios.episode:run_episodes"  # (scenario, strategies, seed, mode) -> records
CAMPAIGN_FILE = "campaign.json"


@dataclass(frozen=True)
class EpisodeJob:
    """Everything a worker needs to run the episodes of one (scenario, run); small and picklable."""

    scenario: str
    scenario_index: int
    strategies: tuple[str, ...]
    mode: str
    run_index: int
    campaign_seed: int
    scenario_dirs: tuple[str, ...] = ()
    episode_fn: str = DEFAULT_EPISODE_FN
    revision: str = "unknown"

    @property
    def seed(self) -> EpisodeSeed:
        return EpisodeSeed(self.campaign_seed, self.scenario_index, self.run_index)


@lru_cache(maxsize=32)
def _scenario(ref: str, dirs: tuple[str, ...]) -> catalog.Scenario:
    return catalog.load_scenario(ref, dirs)


def _resolve(path: str) -> Callable[..., dict[str, Any]]:
    module, _, name = path.partition(":")
    if not module or not name:
        raise ValueError(f"episode function must be 'module:function', got {path!r}")
    return getattr(importlib.import_module(module), name)


def run_job(job: EpisodeJob) -> list[Record]:
    """Run the job's episodes (in whatever process) and return their complete records."""
    scenario = _scenario(job.scenario, job.scenario_dirs)
    results = _resolve(job.episode_fn)(scenario, job.strategies, job.seed, job.mode)
    return [{
        "scenario_id": scenario.id,
        "scenario_version": scenario.version,
        "strategy": strategy,
        "mode": job.mode,
        "run_index": job.run_index,
        "seed": job.seed.as_dict(),
        "revision": job.revision,
        **measures,
    } for strategy, measures in zip(job.strategies, results, strict=True)]


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign runs. Stored as ``campaign.json`` beside the records."""

    scenarios: tuple[str, ...]
    strategies: tuple[str, ...]
    runs: int
    campaign_seed: int = 0
    mode: str = "kinematic"

    def __post_init__(self) -> None:
        if not self.scenarios or not self.strategies:
            raise ValueError("a campaign needs at least one scenario and one strategy")
        if self.runs < 1:
            raise ValueError(f"runs must be at least 1, got {self.runs}")

    def jobs(self, scenario_dirs: Sequence[str] = (), episode_fn: str = DEFAULT_EPISODE_FN,
             revision: str = "unknown", done: Callable[[str, str, int], bool] = lambda *_: False
             ) -> Iterator[EpisodeJob]:
        """One job per (run, scenario) with the strategies not ``done(scenario, strategy, run)``."""
        for run in range(self.runs):
            for s_index, scenario in enumerate(self.scenarios):
                todo = tuple(st for st in self.strategies if not done(scenario, st, run))
                if todo:
                    yield EpisodeJob(scenario, s_index, todo, self.mode, run, self.campaign_seed,
                                     tuple(scenario_dirs), episode_fn, revision)


def _check_spec(out: Path, spec: CampaignSpec) -> None:
    """A folder holds one campaign: the same scenarios, seed and mode (more runs or strategies may be added)."""
    path = out / CAMPAIGN_FILE
    mine = json.loads(json.dumps(asdict(spec)))
    if path.exists():
        theirs = json.loads(path.read_text())
        for key in ("scenarios", "campaign_seed", "mode"):
            if mine[key] != theirs.get(key):
                raise ValueError(f"{path}: this folder holds a campaign with {key}={theirs.get(key)!r}, "
                                 f"not {mine[key]!r}; use another --out")
    path.write_text(json.dumps(mine, indent=2) + "\n")


def run_campaign(spec: CampaignSpec, out_dir: str | os.PathLike, *, workers: int = 1,
                 dask_address: str | None = None, dask_client: Any = None,
                 scenario_dirs: Sequence[str] = (), episode_fn: str = DEFAULT_EPISODE_FN,
                 progress: bool = True) -> list[Record]:
    """Run every episode of ``spec`` that has no record in ``out_dir`` yet; return all records.

    ``workers`` local processes by default; a Dask scheduler address (``tcp://host:8786``)
    or an existing ``dask.distributed.Client`` sends the episodes to a cluster instead.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _check_spec(out, spec)
    records_path = out / RECORDS_FILE
    records = load_records(records_path, repair=True)
    done = {record_key(r) for r in records}
    for s in spec.scenarios:  # fail early on a bad scenario, before any worker starts
        _scenario(s, tuple(scenario_dirs))
    ids = {s: _scenario(s, tuple(scenario_dirs)).id for s in spec.scenarios}
    todo = list(spec.jobs(scenario_dirs, episode_fn, code_revision(),
                          done=lambda sc, st, run: (ids[sc], st, spec.mode, run) in done))

    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, disable=not progress, transient=False) as bar:
        task = bar.add_task("episodes", total=sum(len(j.strategies) for j in todo))
        for finished in _execute(todo, workers, dask_address, dask_client):
            for record in finished:
                append_record(records_path, record)
                records.append(record)
            bar.advance(task, len(finished))
    return records


def _execute(jobs: list[EpisodeJob], workers: int, dask_address: str | None,
             dask_client: Any) -> Iterable[list[Record]]:
    if not jobs:
        return
    if dask_client is not None or dask_address:
        yield from _execute_dask(jobs, dask_address, dask_client)
        return
    if workers <= 1:
        for job in jobs:
            yield run_job(job)
        return
    import multiprocessing

    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        pending: set[Future] = set()
        queue = iter(jobs)
        for job in queue:  # keep a bounded number in flight so a kill wastes little
            pending.add(pool.submit(run_job, job))
            if len(pending) >= 2 * workers:
                break
        while pending:
            complete, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in complete:
                yield future.result()
                nxt = next(queue, None)
                if nxt is not None:
                    pending.add(pool.submit(run_job, nxt))


def _execute_dask(jobs: list[EpisodeJob], address: str | None, client: Any) -> Iterable[list[Record]]:
    from dask.distributed import Client, as_completed

    own = client is None
    if own:
        client = Client(address)
    try:
        futures = client.map(run_job, jobs, pure=False)
        for future in as_completed(futures):
            yield future.result()
    finally:
        if own:
            client.close()
