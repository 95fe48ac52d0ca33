"""End to end: ``osl sitl`` and ``osl mission`` as separate processes, MAVLink over UDP and the
probe over TCP on loopback, as in the docker compose file and on the boat (only URLs change)."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pymap3d
import pytest
from pymavlink import mavutil

from scenarios import catalog
from sitl.transports import free_port
from tests.support.fault_mission import check_readings

pytestmark = pytest.mark.e2e
SPEED = 10.0  # fast enough for CI, slow enough for MAVSDK's wall-clock timers (see README, SITL)
MAV_CMD_DO_REPOSITION = 192
MAV_CMD_COMPONENT_ARM_DISARM = 400


def _osl(*args: str) -> list[str]:
    return [sys.executable, "-m", "scenarios.cli", *args]


class Sitl:
    def __init__(self, scenario: str, seed: int, log: Path) -> None:
        self.port = free_port()
        self.log = log
        self.proc = subprocess.Popen(
            _osl("sitl", "--scenario", scenario, "--seed", str(seed), "--speed", str(SPEED),
                 "--mavlink", f"udpout://127.0.0.1:{self.port}", "--gcs", "none",
                 "--sensor-out", "tcp://127.0.0.1:0", "--log", str(log)),
            stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(iter(self.proc.stdout.readline, "")), daemon=True)
        reader.start()
        self.lines = lines
        for _ in range(1200):
            if any(ln.startswith("osl sitl ready") for ln in lines) or self.proc.poll() is not None:
                break
            reader.join(0.05)
        ready = [ln for ln in lines if ln.startswith("osl sitl ready")]
        assert ready, f"osl sitl did not start: {lines}"
        self.sensor = json.loads(ready[0].split("ready", 1)[1])["sensor"].replace("tcp://", "socket://")

    def stop(self) -> dict:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        self.proc.wait(timeout=30)
        done = [ln for ln in self.lines if ln.startswith("osl sitl done")]
        return json.loads(done[-1].split("done", 1)[1]) if done else {}


@pytest.fixture
def sitl_factory(tmp_path):
    started: list[Sitl] = []

    def start(scenario: str, seed: int) -> Sitl:
        started.append(Sitl(scenario, seed, tmp_path / "sitl"))
        return started[-1]

    yield start
    for s in started:
        if s.proc.poll() is None:
            s.proc.kill()
            s.proc.wait(timeout=10)


def _tlog_messages(path: Path) -> list:
    log = mavutil.mavlink_connection(str(path), robust_parsing=True)
    messages = []
    while (msg := log.recv_match()) is not None:
        messages.append(msg)
    return messages


def _closest_approach_m(xy: list[tuple[float, float]], s: catalog.Scenario) -> float:
    return min(math.hypot(x - s.source.x_m, y - s.source.y_m) for x, y in xy)


# mondego flies Silkworm-Moth: since issue 15 (the belief regularised from its own cloud, no jitter floor)
# Hybrid finds mondego's platform in ~60 % of seeds (docs/fidelity.md), and this test is about the SITL
# path, the fence and the in-process comparison, which Silkworm-Moth (no belief) exercises the same way.
@pytest.mark.timeout(900)  # a mission at 10x (up to 3 min of wall time), its compile and its in-process twin
@pytest.mark.parametrize(("scenario", "strategy", "seed", "in_process"),
                         [("mondego", "silkworm", 1, True), ("s1", "hybrid", 2, False), ("s1", "weighted", 2, False),
                          ("s1", "policy:autonomy.strategies.policy:hybrid_switch", 2, False)])
def test_sitl_mission_finds_the_source(sitl_factory, tmp_path, scenario, strategy, seed, in_process):
    s = catalog.load_scenario(scenario)
    sitl = sitl_factory(scenario, seed)
    mission_dir = tmp_path / "mission"
    modules = tmp_path / "modules.json"
    args = ["mission", "--connect", f"udpin://127.0.0.1:{sitl.port}", "--sensor", sitl.sensor, "--strategy", strategy,
            "--field", scenario, "--seed", str(seed), "--log", str(mission_dir)]
    if s.platform is None:  # scored against the SITL's source (with a platform: the platform)
        args += ["--truth", f"{s.source.x_m},{s.source.y_m}"]
    # the boat's program as it runs, and what it loaded; on s1 a fresh numba cache: an install's first mission
    probe = (f"import json, sys; from scenarios.cli import main; code = main({args!r}); "
             f"open({str(modules)!r}, 'w').write(json.dumps(sorted(sys.modules))); sys.exit(code)")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "fresh-numba-cache")} if not in_process else None
    mission = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=600, env=env)
    summary = sitl.stop()
    assert mission.returncode == 0, mission.stdout + mission.stderr
    assert sitl.proc.returncode == 0
    assert summary["real_time_factor"] > 0.8 * SPEED

    m = json.loads((mission_dir / "measures.json").read_text())
    assert m["success"], m
    loaded = json.loads(modules.read_text())
    assert not [name for name in loaded if name.split(".")[0] in ("sitl", "vehicle_model")]
    assert [name for name in loaded if name.split(".")[0] == "scenarios"] == ["scenarios", "scenarios.cli"]
    if not in_process:  # compiled before the search (warm-up), not inside it (the paper's computation time)
        assert m["warmup_s"] > m["computation_time_s"], m
    assert m["sensor_stats"]["readings"] > 0 and m["sensor_stats"]["bad_lines"] == 0
    for name in ("trajectory.png", "readings.png", "trajectory.csv", "samples.csv", "decisions.jsonl", "ticks.jsonl",
                 "replay.json"):
        assert (mission_dir / name).stat().st_size > 0
    check = check_readings(sitl.log, mission_dir, s.field.probe)  # every reading the SITL sent in the search
    assert check.ok and check.kept > 0, check
    # the boat's decisions re-derived from what it recorded it saw (osl replay)
    from scenarios.cli import main

    assert main(["replay", str(mission_dir)]) == 0

    # ground truth: the hull (0.8 m long) never enters the exclusion circle
    with (sitl.log / "truth.csv").open() as f:
        rows = list(csv.DictReader(f))
    armed = [(float(r["x_m"]), float(r["y_m"])) for r in rows if r["armed"] == "1"]
    assert armed
    if s.exclusion_radius_m > 0:
        assert _closest_approach_m(armed, s) > s.exclusion_radius_m + 0.4

    # the .tlog on the wire agrees with the mission's own log
    messages = _tlog_messages(sitl.log / "sitl.tlog")
    commands = [msg for msg in messages if msg.get_type() in ("COMMAND_INT", "COMMAND_LONG")]
    assert any(c.command == MAV_CMD_COMPONENT_ARM_DISARM and c.param1 == 1 for c in commands)
    repositions = [c for c in commands if c.command == MAV_CMD_DO_REPOSITION]
    assert len(repositions) >= m["vehicle_commands"]["goto_location"] >= m["decisions"]
    if s.exclusion_radius_m > 0:
        fences = [msg for msg in messages if msg.get_type() == "MISSION_ITEM_INT" and msg.mission_type == 1]
        assert fences and fences[-1].param1 == pytest.approx(s.exclusion_radius_m)
    positions = [msg for msg in messages if msg.get_type() == "GLOBAL_POSITION_INT"]
    with (mission_dir / "trajectory.csv").open() as f:
        last = [row for row in csv.DictReader(f)][-1]
    e, n, _ = pymap3d.geodetic2enu(positions[-1].lat / 1e7, positions[-1].lon / 1e7, s.origin.alt_m,
                                   s.origin.lat_deg, s.origin.lon_deg, s.origin.alt_m)
    assert math.dist((e, n), (float(last["x_m"]), float(last["y_m"]))) < 3.0  # holding after the mission

    if in_process:  # the same seed in-process (dynamic mode): the same ending, and the comparison table
        from scenarios.compare import run_dynamic, sitl_arm_time_s, write_comparison

        episode = run_dynamic(s, strategy, seed, tmp_path / "dynamic", start_s=sitl_arm_time_s(sitl.log))
        d = episode.measures
        assert d["success"], d
        assert m["localisation_error_m"] < 5.0 and d["localisation_error_m"] < 5.0
        # trajectory samples <= 1 m apart: a chord between two of them outside radius + 0.4 m dips
        # < 0.1 m further in
        hull = [(x, y) for _, x, y in episode.trajectory]
        assert max(math.dist(a, b) for a, b in zip(hull, hull[1:], strict=False)) < 1.0
        assert _closest_approach_m(hull, s) > s.exclusion_radius_m + 0.4
        text = write_comparison(tmp_path)
        assert text.startswith(f"### mission: {s.id} · {strategy} · seed {seed}")
        assert "| Localisation error (m) |" in text and "### Means over 1 mission" in text


def test_mission_reports_an_absent_autopilot(tmp_path):
    port = free_port()
    done = subprocess.run(_osl("mission", "--connect", f"udpin://127.0.0.1:{port}", "--timeout", "2",
                               "--log", str(tmp_path)), capture_output=True, text=True, timeout=60)
    assert done.returncode == 3
    assert f"no autopilot (component 1) heard on 'udpin://127.0.0.1:{port}' within 2 s" in done.stderr


def test_table3_summarises_missions():
    from autonomy.app.records import table3

    ms = [{"success": True, "travelled_distance_m": 40.0, "distance_ratio": 2.0},
          {"success": False, "travelled_distance_m": 80.0, "distance_ratio": None}]
    text = table3(ms)
    assert "2 missions, success 50 %" in text
    assert "| Total travel distance (m) | 40.00 | 60.00 | 80.00 |" in text
    assert "| Distance ratio | 2.00 | 2.00 | 2.00 |" in text
    assert "| Total decisions (n) | n/a | n/a | n/a |" in text
