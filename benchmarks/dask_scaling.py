"""Dask scaling: the same campaign on 1, then 2, real ``dask worker`` processes [speed-up >= 1.8x].

Starts a ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 (``--nworkers 1 --nthreads 1``,
no dashboard), runs one small kinematic campaign (``scenarios.campaign.run_campaign`` with
``dask_client=``) on one worker, adds a second and runs it again into a fresh folder, checks that the
two campaigns' records are identical apart from processor times, and prints both wall times and the
speed-up with its verdict. Every process it starts is stopped when it ends, also on an error or Ctrl-C.

The campaign is timed on warm workers: before each timed run every worker runs one episode outside
the campaign (imports, numba caches loaded), because that cost is paid once per worker process, not
per episode, and would otherwise weigh on a 24-episode campaign as it never does on 1200 (it is
printed too). Dask's task stream shows where the rest goes: how long an episode computes on 1 and on
2 workers (longer on 2 when the machine's cores are shared with other work) and how busy the
workers were (idle time: scheduling, per-task overhead, the tail of the last episodes).

    python -m benchmarks.dask_scaling [--runs 4] [--scenarios s1,s2,s3] [--strategies fast_cognitive,hybrid]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from scenarios.campaign import CampaignSpec, EpisodeJob, run_campaign, run_job
from scenarios.records import Record

TARGET_SPEEDUP = 1.8
TIMING_FIELDS = ("revision", "computation_time_s", "search_time_s", "compute_per_decision_ms")
START_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 10.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Processes:
    """The scheduler and workers started here, each in its own process group; ``stop`` ends them all."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: list[subprocess.Popen] = []

    def start(self, name: str, *args: str) -> subprocess.Popen:
        log = (self.log_dir / f"{name}.log").open("w")
        proc = subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        log.close()
        self.procs.append(proc)
        return proc

    def stop(self) -> None:
        for proc in reversed(self.procs):  # workers first, then the scheduler
            _signal_group(proc, signal.SIGTERM)  # the whole group: a nanny and its worker process
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for proc in self.procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                _signal_group(proc, signal.SIGKILL)
                proc.wait(timeout=STOP_TIMEOUT_S)
        self.procs.clear()


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:  # the group is gone already
        pass


def _interrupted(signum, frame) -> None:
    raise KeyboardInterrupt  # a SIGTERM stops the benchmark as Ctrl-C does, through the clean-up


@contextmanager
def cluster(log_dir: Path) -> Iterator[tuple[str, Processes]]:
    """A running scheduler on 127.0.0.1 (no workers yet); everything is stopped on exit."""
    procs = Processes(log_dir)
    previous = signal.signal(signal.SIGTERM, _interrupted)
    try:
        port = free_port()
        procs.start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")
        yield f"tcp://127.0.0.1:{port}", procs
    finally:
        procs.stop()
        signal.signal(signal.SIGTERM, previous)


def add_worker(procs: Processes, address: str, index: int, log_dir: Path) -> None:
    procs.start(f"worker-{index}", "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                "--host", "127.0.0.1", "--local-directory", str(log_dir / f"worker-{index}"),
                "--death-timeout", str(int(START_TIMEOUT_S)))


def warm_up(client, spec: CampaignSpec) -> float:
    """Run one episode outside the campaign on every worker (its own seed); wall seconds."""
    job = EpisodeJob(spec.scenarios[0], 0, (spec.strategies[0],), spec.mode, 0, spec.campaign_seed + 1)
    t0 = time.perf_counter()
    futures = [client.submit(run_job, job, workers=[w], pure=False) for w in client.scheduler_info()["workers"]]
    client.gather(futures)
    return time.perf_counter() - t0


def busy_seconds(task_stream: list[dict]) -> list[float]:
    """Each task's compute time on its worker (from Dask's task stream)."""
    return [ss["stop"] - ss["start"] for task in task_stream for ss in task["startstops"]
            if ss["action"] == "compute"]


def untimed(records: list[Record]) -> list[str]:
    return sorted(json.dumps({k: v for k, v in r.items() if k not in TIMING_FIELDS}, sort_keys=True)
                  for r in records)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=4)
    parser.add_argument("--scenarios", default="s1,s2,s3")
    parser.add_argument("--strategies", default="fast_cognitive,hybrid")
    args = parser.parse_args()
    from dask.distributed import Client, get_task_stream

    spec = CampaignSpec(tuple(args.scenarios.split(",")), tuple(args.strategies.split(",")), args.runs,
                        campaign_seed=16)
    n_episodes = len(spec.scenarios) * len(spec.strategies) * spec.runs
    walls: dict[int, float] = {}
    records: dict[int, list[Record]] = {}
    episode_s: dict[int, float] = {}
    with tempfile.TemporaryDirectory(prefix="dask-scaling-") as tmp, cluster(Path(tmp)) as (address, procs):
        with Client(address, timeout=START_TIMEOUT_S) as client:
            for n_workers in (1, 2):
                add_worker(procs, address, n_workers, Path(tmp))
                client.wait_for_workers(n_workers, timeout=START_TIMEOUT_S)
                warm = warm_up(client, spec)
                with get_task_stream(client) as stream:
                    t0 = time.perf_counter()
                    records[n_workers] = run_campaign(spec, Path(tmp) / f"on-{n_workers}", dask_client=client,
                                                      progress=False)
                    walls[n_workers] = time.perf_counter() - t0
                busy = busy_seconds(stream.data)
                episode_s[n_workers] = sum(busy) / len(busy)
                print(f"{n_workers} worker{'s' if n_workers > 1 else ' '}: {n_episodes} episodes in "
                      f"{walls[n_workers]:.1f} s ({n_episodes / walls[n_workers] * 60:.0f} per minute); "
                      f"an episode computes {episode_s[n_workers]:.2f} s on average, the workers were busy "
                      f"{sum(busy) / (n_workers * walls[n_workers]):.0%} of the wall time; warm-up episode on each "
                      f"worker first: {warm:.1f} s", flush=True)
    same = untimed(records[1]) == untimed(records[2])
    if len(records[1]) != n_episodes or not same:
        raise SystemExit(f"records differ between 1 and 2 workers ({len(records[1])} and {len(records[2])} "
                         f"records of {n_episodes}): the campaign is not reproducible")
    speedup = walls[1] / walls[2]
    print(f"records identical apart from processor times; speed-up 1 -> 2 workers {speedup:.2f}x "
          f"[>= {TARGET_SPEEDUP}x: {'met' if speedup >= TARGET_SPEEDUP else 'NOT met'}] "
          f"(machine: {os.cpu_count()} cores)")
    print(f"  where it goes: an episode computes {episode_s[2] / episode_s[1] - 1:+.0%} longer on 2 workers than on 1 "
          f"(the cores are shared: with nothing else running this is ~0), so {2 * episode_s[1] / episode_s[2]:.2f}x "
          f"was possible; the rest is time the workers were idle (scheduling, the last episodes' tail)")


if __name__ == "__main__":
    main()
