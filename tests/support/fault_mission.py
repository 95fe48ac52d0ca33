"""One SITL mission under faults: ``osl sitl`` with fault options and ``osl mission`` against it, as
separate processes on 127.0.0.1, and what it left behind. Used by ``tests/e2e/test_faults.py`` and
``benchmarks/faults.py``."""

from __future__ import annotations

import bisect
import csv
import json
import math
import re
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from autonomy.field import Probe, load_field
from scenarios import catalog
from scenarios.sitl_app import SitlProcess
from sitl.transports import free_port

SPEED = 10.0
MISSION_FILES = ("measures.json", "trajectory.csv", "samples.csv", "decisions.jsonl", "ticks.jsonl", "replay.json")

FAULTS: dict[str, list[str]] = {
    "none": [],
    "loss20": ["--loss-up", "0.2", "--loss-down", "0.2"],
    "outage5": ["--outage", "{t}+5"],
    "outage30": ["--outage", "{t}+30"],
    "probe_silent15": ["--probe-fault", "silent@{t}+15"],
    "probe_garbage": ["--probe-fault", "garbage@{t}+5"],
    "gps_loss10": ["--gps-loss", "{t}+10"],
}
"""The fault matrix: ``osl sitl`` options, ``{t}`` the sim time the fault starts (mid-search)."""


def field_file(tmp: Path, time_cap_s: float) -> Path:
    """The mondego scenario with a shorter time cap, as a file of its own (name = stem)."""
    text = (catalog.BUILTIN_DIR / "mondego.toml").read_text()
    text = re.sub(r'^name = "mondego"', 'name = "faultsite"', text, count=1, flags=re.M)
    text, n = re.subn(r"^(\[caps\][^\[]*?)time_s = [0-9.]+", rf"\g<1>time_s = {time_cap_s:g}", text, count=1,
                      flags=re.M | re.S)
    assert n == 1, "mondego.toml: no [caps] time_s"
    path = tmp / "faultsite.toml"
    path.write_text(text)
    return path


@dataclass(frozen=True)
class ReadingsCheck:
    """The readings the SITL's probe sent during the search (its ``probe.csv``, rows sent, between the
    search's start and end on the autopilot's clock) against the mission's ``samples.csv``."""

    sent: int  # readings the SITL sent during the search
    kept: int  # rows of samples.csv
    ends: tuple[int, int] | None  # samples.csv's first and last rows, in readings from the window's (None:
    # its values are not a run of the SITL's, converted as the mission converts them)

    @property
    def ok(self) -> bool:
        """Every reading sent during the search is in samples.csv, with its value, give or take one at each end."""
        return self.ends is not None and max(map(abs, self.ends)) <= 1


def check_readings(sitl_dir: Path, log_dir: Path, probe: Probe) -> ReadingsCheck:
    """Compare what the SITL sent during the search with ``samples.csv``; the search is the mission's
    ``search_start_autopilot_s`` to ``search_end_autopilot_s`` (its first and last take of the probe's
    readings), on the SITL's sim clock."""
    m = json.loads((log_dir / "measures.json").read_text())
    with (sitl_dir / "probe.csv").open() as f:
        sent = [r for r in csv.DictReader(f) if r["sent"] == "1"]
    with (log_dir / "samples.csv").open() as f:
        kept = [r["concentration_gpm3"] for r in csv.DictReader(f)]
    times = [float(r["time_s"]) for r in sent]
    first = bisect.bisect_left(times, m["search_start_autopilot_s"])
    end = bisect.bisect_right(times, m["search_end_autopilot_s"])
    values = [f"{max(0.0, probe.concentration_gpm3(float(r['value_uScm']))):.4f}" for r in sent]
    ends = next(((a, first + a + len(kept) - end) for a in (0, -1, 1, -2, 2, -3, 3)
                 if first + a >= 0 and values[first + a:first + a + len(kept)] == kept), None)
    return ReadingsCheck(end - first, len(kept), ends)


@dataclass
class FaultRun:
    fault: str
    seed: int
    exit_code: int
    log_dir: Path
    sitl_dir: Path
    sitl_done: dict
    stderr: str
    field_path: Path
    measures: dict = field(default_factory=dict)

    @property
    def missing_files(self) -> list[str]:
        return [name for name in MISSION_FILES if not (self.log_dir / name).is_file()]

    def samples(self) -> list[dict]:
        with (self.log_dir / "samples.csv").open() as f:
            return list(csv.DictReader(f))

    def readings_check(self) -> ReadingsCheck:
        return check_readings(self.sitl_dir, self.log_dir, load_field(self.field_path).probe)

    def readings_accounted(self) -> tuple[int, int]:
        """(readings the mission's probe port received, readings it kept: before the search + every row
        of samples.csv + after the search)."""
        m = self.measures
        kept = m.get("readings_before_search", 0) + len(self.samples()) + m.get("readings_after_search", 0)
        return m.get("sensor_stats", {}).get("readings", 0), kept

    def closest_to_exclusion_m(self, scenario: catalog.Scenario) -> float:
        """The hull's closest approach to the platform's circle (negative: inside), from truth.csv."""
        p = scenario.platform
        with (self.sitl_dir / "truth.csv").open() as f:
            rows = list(csv.DictReader(f))
        return min(math.hypot(float(r["x_m"]) - p.x_m, float(r["y_m"]) - p.y_m) for r in rows) - p.radius_m


def run_fault_mission(tmp: Path, fault: str, seed: int, *, time_cap_s: float = 200.0, fault_at_s: float = 60.0,
                      link_loss_s: float | None = None, timeout_s: float = 300.0) -> FaultRun:
    """Fly one mission under ``fault`` (a key of FAULTS); every process is stopped before it returns.

    The mission starts first and the SITL once the mission is connecting (its kernels loaded), so that
    the SITL's sim time at the start of the search is small and about the same in every run: the
    faults, scheduled on the SITL's sim time, then fall in the search."""
    tmp.mkdir(parents=True, exist_ok=True)
    path = field_file(tmp, time_cap_s)
    port, probe_port = free_port(), free_port(socket.SOCK_STREAM)
    options = [o.format(t=f"{fault_at_s:g}") for o in FAULTS[fault]]
    sitl_dir, log_dir = tmp / "sitl", tmp / "mission"
    cmd = [sys.executable, "-m", "scenarios.cli", "mission", "--connect", f"udpin://127.0.0.1:{port}",
           "--sensor", f"socket://127.0.0.1:{probe_port}", "--field", str(path), "--seed", str(seed),
           "--log", str(log_dir), "--timeout", "120", "--progress-s", "1000"]
    if link_loss_s is not None:
        cmd += ["--link-loss-s", f"{link_loss_s:g}"]
    mission = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(mission.stderr.readline, "")), daemon=True)
    reader.start()
    sitl = None
    try:
        deadline = time.monotonic() + timeout_s
        while not any("connecting to the autopilot" in ln for ln in lines) and mission.poll() is None \
                and time.monotonic() < deadline:
            reader.join(0.05)
        sitl = SitlProcess(["--scenario", str(path), "--seed", str(seed), "--speed", f"{SPEED:g}",
                            "--mavlink", f"udpout://127.0.0.1:{port}", "--gcs", "none",
                            "--sensor-out", f"tcp://127.0.0.1:{probe_port}", "--log", str(sitl_dir), *options])
        try:
            mission.wait(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            mission.kill()
            mission.wait()
    finally:
        if mission.poll() is None:
            mission.kill()
            mission.wait()
        if sitl is not None:
            sitl.stop()
        reader.join(5.0)
    run = FaultRun(fault, seed, mission.returncode, log_dir, sitl_dir, {} if sitl is None else sitl.done or {},
                   "".join(lines), path)
    if (log_dir / "measures.json").is_file():
        run.measures = json.loads((log_dir / "measures.json").read_text())
    return run
