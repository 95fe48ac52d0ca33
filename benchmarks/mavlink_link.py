"""``osl sitl`` with MAVSDK connected: real-time factor, command-to-ack latency, faithful speed.

1. Real-time factor: the boat flies a goto in the mondego river (plume, current, hull,
   autopilot) while MAVSDK is connected and subscribed to position; the achieved factor at
   each requested speed comes from the SITL's own closing line (sim time / wall time). At
   ``--speed 100000`` it runs flat out, so that figure is the machine's capacity.
2. Latency: a raw pymavlink ground station sends COMMAND_LONG (REQUEST_MESSAGE) and times
   the COMMAND_ACK on the wall clock, at speed 1 and flat out; MAVSDK's blocking
   ``get_param_float`` is timed too (its own overhead included).
3. Faithful speed, in still water (so that the start time does not matter):
   a. a MAVSDK mission (upload, arm, start): the autopilot flies it on the sim clock, so the
      item times and the end point should not depend on the speed;
   b. MAVSDK in the loop, as the autonomy's vehicle port drives the boat (next goto when
      telemetry shows the goal reached): the physics per leg should not depend on the speed,
      but the client's reaction between legs is wall-clock latency, so in sim time it grows
      with the speed, and with it the chain's total.

Run: python -m benchmarks.mavlink_link   (about 4 minutes; figures vary with machine load)
"""

# ruff: noqa: E402
from __future__ import annotations

import csv
import math
import statistics
import tempfile
import time
from pathlib import Path

from mavsdk import ComponentType, Configuration, Mavsdk, log_subscribe
from mavsdk.plugins.action import Action
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import Telemetry
from pymavlink.dialects.v20 import common as ml

from scenarios.catalog import BUILTIN_DIR, load_scenario
from scenarios.sitl_app import SitlProcess
from sitl.geo import LocalFrame
from sitl.transports import free_port

MONDEGO = load_scenario("mondego")
FRAME = LocalFrame(MONDEGO.origin.lat_deg, MONDEGO.origin.lon_deg, MONDEGO.origin.alt_m)
CHAIN = [(41.0, 0.0), (41.0, 6.0), (35.0, 6.0), (35.0, 0.0)]
NAV_ACC_RAD = 1.0


def still_water_scenario(directory: Path) -> Path:
    """mondego with the river stopped (no mean flow, no noise, no dam swing)."""
    text = (BUILTIN_DIR / "mondego.toml").read_text()
    lines, section = [], ""
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        section = line.strip() if line.startswith("[") else section
        if section == "[flow]" and key in ("speed_mps", "noise_gain", "speed_min_mps", "speed_max_mps",
                                           "swing_period_s", "bank_slowdown_fraction"):
            line = f"{key} = 0.0"
        lines.append(line.replace('name = "mondego"', 'name = "still"'))
    path = directory / "still.toml"
    path.write_text("\n".join(lines) + "\n")
    load_scenario(str(path))  # validates
    return path


class Client:
    def __init__(self, port: int):
        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        self.system = self.mavsdk.first_autopilot(10.0)
        assert self.system is not None, "no autopilot"
        self.tel, self.action, self.param = Telemetry(self.system), Action(self.system), Param(self.system)
        deadline = time.monotonic() + 10
        while not self.tel.health_all_ok() and time.monotonic() < deadline:
            time.sleep(0.05)
        self.tel.subscribe_position(lambda p, _ud: None)

    def local(self) -> tuple[float, float]:
        p = self.tel.position()
        x, y, _ = FRAME.to_local(p.latitude_deg, p.longitude_deg)
        return x, y

    def goto(self, x: float, y: float) -> None:
        lat, lon, alt = FRAME.to_geodetic(x, y)
        self.action.goto_location(lat, lon, alt, 0.0)

    def close(self) -> None:
        self.system.destroy()
        self.mavsdk.destroy()


def start(speed: float, scenario: str, log_dir: Path | None = None, gcs_port: int | None = None):
    api = free_port()
    args = ["--scenario", scenario, "--speed", str(speed), "--mavlink", f"udpout://127.0.0.1:{api}",
            "--gcs", f"udpout://127.0.0.1:{gcs_port}" if gcs_port else "none", "--sensor-out", "none"]
    if log_dir is not None:
        args += ["--log", str(log_dir)]
    return SitlProcess(args), api


def real_time_factor(speed: float, wall_s: float) -> dict:
    proc, api = start(speed, "mondego")
    client = Client(api)
    try:
        client.action.arm()
        client.goto(MONDEGO.start.x_m + 30.0, 8.0)
        time.sleep(wall_s)
    finally:
        client.close()
        proc.stop()
    return proc.done


def ack_latencies_ms(speed: float, n: int = 200) -> tuple[list[float], list[float]]:
    import socket
    gcs_port = free_port()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", gcs_port))
    sock.settimeout(1.0)
    proc, api = start(speed, "mondego", gcs_port=gcs_port)
    client = Client(api)
    tx, rx = ml.MAVLink(None, 250, 190), ml.MAVLink(None, 250, 190)
    rx.robust_parsing = True
    raw, sdk = [], []
    try:
        client.action.arm()
        client.goto(MONDEGO.start.x_m + 30.0, 8.0)
        _, peer = sock.recvfrom(65535)
        for _ in range(n):
            frame = bytes(ml.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0).pack(tx))
            t0 = time.perf_counter()
            sock.sendto(frame, peer)
            acked = False
            while not acked:
                data, _ = sock.recvfrom(65535)
                acked = any(m.get_type() == "COMMAND_ACK" for m in rx.parse_buffer(data) or [])
            raw.append((time.perf_counter() - t0) * 1e3)
            time.sleep(0.005)
        for _ in range(50):
            t0 = time.perf_counter()
            client.param.get_param_float("NAV_ACC_RAD")
            sdk.append((time.perf_counter() - t0) * 1e3)
    finally:
        client.close()
        proc.stop()
        sock.close()
    return raw, sdk


def read_truth(log_dir: Path) -> tuple[list[dict], list[dict]]:
    with (log_dir / "truth.csv").open() as f:
        rows = list(csv.DictReader(f))
    with (log_dir / "events.csv").open() as f:
        events = list(csv.DictReader(f))
    return rows, events


def mission_run(speed: float, scenario: str, log_dir: Path) -> dict:
    """Upload CHAIN as a MAVSDK mission and start it; the autopilot flies it on the sim clock."""
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
    proc, api = start(speed, scenario, log_dir)
    client = Client(api)
    try:
        mission = Mission(client.system)
        items = []
        for x, y in CHAIN:
            lat, lon, _ = FRAME.to_geodetic(x, y)
            items.append(MissionItem(lat, lon, 0.0, math.nan, False, math.nan, math.nan, None, math.nan, math.nan,
                                     NAV_ACC_RAD, math.nan, math.nan, None))
        mission.upload_mission(MissionPlan(items))
        client.action.arm()
        mission.start_mission()
        deadline = time.monotonic() + 200.0 / speed + 10.0
        while not mission.is_mission_finished() and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        client.close()
        proc.stop()
    rows, events = read_truth(log_dir)
    t_start = next(float(e["time_s"]) for e in events if e["kind"] == "mode_changed" and "-> MISSION" in e["text"])
    reached = [float(e["time_s"]) - t_start for e in events if e["kind"] == "mission_item_reached"]
    end = next(r for r in rows if float(r["time_s"]) >= t_start + reached[-1])
    return {"rtf": proc.done["real_time_factor"], "reached": reached, "end": (float(end["x_m"]), float(end["y_m"]))}


def goto_chain(speed: float, scenario: str, log_dir: Path, position_hz: float) -> dict:
    """MAVSDK in the loop: the next goto when telemetry shows the goal reached."""
    proc, api = start(speed, scenario, log_dir)
    client = Client(api)
    try:
        client.tel.set_rate_position(position_hz)
        client.action.arm()
        for x, y in CHAIN:
            client.goto(x, y)
            deadline = time.monotonic() + 200.0 / speed + 10.0
            while math.dist(client.local(), (x, y)) > NAV_ACC_RAD and time.monotonic() < deadline:
                time.sleep(0.002)
        time.sleep(0.5 / speed + 0.2)  # let the 10 Hz ground truth catch the last arrival
    finally:
        client.close()
        proc.stop()
    rows, _ = read_truth(log_dir)
    def at(r, kx, ky):
        return (float(r[kx]), float(r[ky]))

    legs, reactions, t_reached = [], [], None
    for goal in CHAIN:  # from the ground truth (10 Hz): goal set -> hull within NAV_ACC_RAD
        t_set = next(float(r["time_s"]) for r in rows
                     if r["goal_x_m"] != "nan" and math.dist(at(r, "goal_x_m", "goal_y_m"), goal) < 0.05)
        t_in = next(float(r["time_s"]) for r in rows
                    if float(r["time_s"]) >= t_set and math.dist(at(r, "x_m", "y_m"), goal) <= NAV_ACC_RAD)
        if t_reached is not None:
            reactions.append(t_set - t_reached)
        legs.append(t_in - t_set)
        t_reached = t_in
    t0 = next(float(r["time_s"]) for r in rows if r["goal_x_m"] != "nan")
    return {"rtf": proc.done["real_time_factor"], "legs": legs, "reactions": reactions, "total": t_reached - t0}


def spread(values: list[float]) -> str:
    q = statistics.quantiles(values, n=20)
    return f"median {statistics.median(values):6.2f}  p95 {q[-1]:6.2f}  max {max(values):6.2f}"


def main() -> None:
    log_subscribe(lambda level, msg, file, line: True)
    print("1. real-time factor, MAVSDK connected, mondego (plume + current + hull + autopilot), 8 s wall each")
    for speed in (1.0, 10.0, 100.0, 1000.0, 100000.0):
        runs = [real_time_factor(speed, 8.0) for _ in range(3 if speed > 1000.0 else 1)]
        rtfs = [r["real_time_factor"] for r in runs]
        extra = f"  (best of 3, spread {min(rtfs):.0f}-{max(rtfs):.0f}; flat out)" if len(runs) > 1 else ""
        print(f"   --speed {speed:6g}: achieved {max(rtfs):8.1f}x{extra}")

    print("2. command -> COMMAND_ACK on the wall clock (pymavlink GCS, 200 REQUEST_MESSAGE), ms")
    for speed in (1.0, 100000.0):
        raw, sdk = ack_latencies_ms(speed)
        print(f"   --speed {speed:6g}: raw ack {spread(raw)}")
        print(f"   {'':15s}MAVSDK get_param_float {spread(sdk)}")

    with tempfile.TemporaryDirectory() as tmp:
        scenario = str(still_water_scenario(Path(tmp)))
        print("3a. faithful speed, MAVSDK mission (upload, start; the autopilot flies it): sim s from the start of")
        print("    the mission to each item reached, still water, 4 items, 24 m")
        print("    speed  achieved  items reached at                     end vs 1x")
        base = None
        for speed in (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0):
            r = mission_run(speed, scenario, Path(tmp) / f"mission-{speed:g}")
            base = base or r
            reached = " ".join(f"{t:7.2f}" for t in r["reached"])
            print(f"    {speed:5g}  {r['rtf']:8.2f}  {reached:36s}  {math.dist(r['end'], base['end']):6.3f} m")
        print("3b. MAVSDK in the loop (next goto when telemetry shows the goal reached): sim s per leg (goto ->")
        print("    reached), the client's reaction between legs, the chain's total")
        print("    speed  pos Hz  achieved  legs                          reaction/leg  total   vs 1x")
        # 50 Hz is the API link's default (PX4 onboard rates); 10 Hz is a ground station's
        runs = [(speed, 50.0) for speed in (1.0, 2.0, 5.0, 10.0, 20.0, 50.0)] + [(1.0, 10.0), (10.0, 10.0)]
        base = {}
        for speed, hz in runs:
            r = goto_chain(speed, scenario, Path(tmp) / f"chain-{speed:g}-{hz:g}", hz)
            base.setdefault(hz, r)
            legs = " ".join(f"{t:6.2f}" for t in r["legs"])
            react = statistics.mean(r["reactions"])
            print(f"    {speed:5g}  {hz:6g}  {r['rtf']:8.2f}  {legs:28s}  {react:11.2f}  {r['total']:6.2f}  "
                  f"{(r['total'] / base[hz]['total'] - 1) * 100:+5.1f} %")


if __name__ == "__main__":
    main()
