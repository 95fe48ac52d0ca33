"""``osl mission`` (the autonomy on a MAVLink boat) and ``osl demo`` (SITL + mission, no set-up).

``osl mission`` is what runs on the boat's computer: it connects to the autopilot through MAVSDK
and to the conductivity probe through pyserial, uploads the exclusion circle around the source
platform as a fence, arms, runs the strategy's behaviour tree until the source is declared or
found or a cap is hit, holds the boat, and writes the paper's measures and pictures. The only
difference between the SITL and the river is the two URLs.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from scenarios import catalog

TABLE3 = (("first_detection_distance_m", "Dist. to source, first detection (m)"),
          ("travelled_distance_m", "Total travel distance (m)"), ("distance_ratio", "Distance ratio"),
          ("computation_time_s", "Total comput. time (s)"), ("movement_time_s", "Total movement time (s)"),
          ("search_time_s", "Total search time (s)"), ("localisation_error_m", "Localisation error (m)"),
          ("localisation_uncertainty_m", "Localisation uncertainty (m)"), ("decisions", "Total decisions (n)"),
          ("behaviour_switches", "Behavior switches (n)"), ("behaviour_continuations", "Behavior continuity (n)"),
          ("crossflow_decisions", "Crossflow decisions (n)"),
          ("source_directed_decisions", "Source directed decisions (n)"))


def _exclusion(text: str | None, scenario: catalog.Scenario, vehicle) -> tuple[float, float, float] | None:
    """(x, y, radius) in the local frame: from ``lat,lon,radius`` or from the scenario's source."""
    if text:
        try:
            lat, lon, radius = (float(v) for v in text.split(","))
        except ValueError:
            raise catalog.ScenarioError(f"--exclusion: expected lat,lon,radius_m, got {text!r}") from None
        if radius <= 0:
            raise catalog.ScenarioError(f"--exclusion: radius must be > 0, got {radius}")
        return (*vehicle.to_local(lat, lon), radius)
    if scenario.source.exclusion_radius_m > 0:
        return (scenario.source.x_m, scenario.source.y_m, scenario.source.exclusion_radius_m)
    return None


def mission_main(args: argparse.Namespace) -> int:
    from autonomy.exclusion import ExclusionZone
    from autonomy.ezo_sensor import EzoConductivitySensor
    from autonomy.field_mission import run_mission
    from autonomy.mavsdk_vehicle import GeoOrigin, MavsdkVehicle, VehicleError
    from autonomy.strategies.mission import NEEDS_BELIEF
    from scenarios.episode import make_belief
    from scenarios.seeding import EpisodeSeed

    scenario = catalog.load_scenario(args.scenario, args.scenario_dir)
    console = Console(stderr=True)
    log_dir = Path(args.log)
    log_dir.mkdir(parents=True, exist_ok=True)
    origin = GeoOrigin(scenario.origin.lat_deg, scenario.origin.lon_deg, scenario.origin.alt_m)
    vehicle = MavsdkVehicle(args.connect, origin=origin, speed_mps=scenario.search.agent_speed_mps)
    try:
        console.print(f"connecting to the autopilot on {args.connect} ...")
        vehicle.connect(discovery_timeout_s=args.timeout, health_timeout_s=args.timeout)
    except VehicleError as exc:
        print(f"osl mission: error: {exc}", file=sys.stderr)
        vehicle.close()
        return 3
    sensor = EzoConductivitySensor(args.sensor, clock=lambda: vehicle.time_s,
                                   baseline_uScm=scenario.sensor.baseline_uScm,
                                   uScm_per_gpm3=scenario.sensor.uScm_per_gpm3)
    try:
        sensor.start()
    except ConnectionError as exc:
        print(f"osl mission: error: {exc}", file=sys.stderr)
        vehicle.close()
        return 3
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set()) if threading.current_thread() is \
        threading.main_thread() else None
    try:
        excl = _exclusion(args.exclusion, scenario, vehicle)
        zone = None
        if excl is not None:
            vehicle.upload_exclusion(*excl)
            zone = ExclusionZone(*excl, margin_m=args.margin)
        source_xy = (excl[0], excl[1]) if excl is not None else (
            (scenario.source.x_m, scenario.source.y_m) if args.truth else None)
        belief = make_belief(scenario, EpisodeSeed(args.seed, 0, 0).generator("filter")) \
            if args.strategy in NEEDS_BELIEF else None
        vehicle.arm()
        console.print(f"armed; {args.strategy} search from {tuple(round(v, 1) for v in vehicle.position_m())} m")
        last = [0.0]

        def progress(log, mission):
            if log.time_s - last[0] >= args.progress_s:
                last[0] = log.time_s
                x, y = log.position_m
                console.print(f"t {log.time_s:6.1f} s  at ({x:6.1f}, {y:6.1f}) m  {log.travelled_m:6.1f} m travelled  "
                              f"{len(log.detections)} detections  {len(mission.record)} decisions")

        result = run_mission(vehicle, sensor, args.strategy, scenario.search, scenario.strategy, belief, zone=zone,
                             time_cap_s=scenario.caps.time_s, distance_cap_m=scenario.caps.distance_m,
                             source_xy=source_xy, success_radius_m=scenario.success_radius_m,
                             pass_radius_m=scenario.source.radius_m, on_tick=progress, stop=stop)
    except VehicleError as exc:
        print(f"osl mission: error: {exc}", file=sys.stderr)
        return 3
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        sensor.close()
        vehicle.close()
    result.measures.update(strategy=args.strategy, scenario_id=scenario.id, connect=args.connect,
                           sensor=args.sensor, sensor_stats=vars(sensor.stats),
                           vehicle_commands=dict(vehicle.commands_sent))
    save_mission(result, log_dir, scenario, title=f"{scenario.id} {args.strategy} via {args.connect}")
    print_measures(result.measures, console=Console())
    console.print(f"logs and pictures in {log_dir}")
    return 0 if result.measures["success"] is not False else 1


def save_mission(result, log_dir: Path, scenario: catalog.Scenario, *, title: str) -> None:
    import numpy as np

    from scenarios.mission_plots import plot_mission

    (log_dir / "measures.json").write_text(json.dumps(result.measures, indent=2, default=str) + "\n")
    np.savetxt(log_dir / "trajectory.csv", result.log.trajectory, delimiter=",", header="time_s,x_m,y_m",
               comments="", fmt="%.3f")
    np.savetxt(log_dir / "samples.csv", result.log.samples, delimiter=",",
               header="time_s,x_m,y_m,concentration_gpm3", comments="", fmt="%.4f")
    with (log_dir / "decisions.jsonl").open("w") as f:
        for d in result.mission.record:
            f.write(json.dumps({"index": d.index, "time_s": d.time_s, "position_m": d.position_m,
                                "behaviour": str(d.behaviour), "trigger": str(d.trigger),
                                "waypoints_m": d.waypoints_m, "concentration_gpm3": d.concentration_gpm3}) + "\n")
    plot_mission(result, scenario.domain, tau_d_gpm3=scenario.search.tau_d_gpm3,
                 uScm_per_gpm3=scenario.sensor.uScm_per_gpm3, out_dir=log_dir, title=title)


def print_measures(m: dict, console: Console) -> None:
    table = Table(title=f"mission: {'success' if m['success'] else 'failure' if m['success'] is False else 'unjudged'}"
                        f" ({m['outcome']})")
    table.add_column("Metric (the paper's Table 3)")
    table.add_column("value", justify="right")
    for key, label in TABLE3:
        v = m.get(key)
        table.add_row(label, "n/a" if v is None else f"{v:.2f}" if isinstance(v, float) else str(v))
    console.print(table)


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def demo_main(args: argparse.Namespace) -> int:
    """Start ``osl sitl`` on a scenario, run ``osl mission`` against it, stop the SITL; with
    ``--missions N``, N such missions (seeds seed..seed+N-1) and the paper's Table 3 over them;
    with ``--compare``, each mission's in-process dynamic episode and ``compare.md``."""
    from scenarios import compare

    out = Path(args.log)
    codes, measures = [], []
    for k in range(args.missions):
        seed = args.seed + k
        folder = out if args.missions == 1 else out / f"mission-{k + 1}"
        codes.append(_demo_one(args, seed, folder))
        path = folder / "mission" / "measures.json"
        if path.exists():
            measures.append(json.loads(path.read_text()))
        if args.compare:
            try:
                start_s = compare.sitl_arm_time_s(folder / "sitl")
            except (FileNotFoundError, ValueError):  # the SITL never armed: nothing to line up with
                start_s = 0.0
            Console(stderr=True).print(f"the same seed {seed} in-process (dynamic mode), armed at the SITL's "
                                       f"arm time {start_s:.2f} s ...")
            compare.run_dynamic(catalog.load_scenario(args.scenario, args.scenario_dir), args.strategy, seed,
                                folder / "dynamic", start_s=start_s)
    if args.missions > 1:
        table = table3(measures)
        (out / "table3.md").write_text(table + "\n")
        print(table)
    if args.compare:
        try:
            print(compare.write_comparison(out))
        except FileNotFoundError as exc:  # no mission left measures to compare
            print(f"osl demo: error: {exc}", file=sys.stderr)
    return max(codes)


def table3(measures: list[dict]) -> str:
    """The paper's Table 3 (min, mean, max over missions) as Markdown, with the success rate."""
    import numpy as np

    done = [m for m in measures if m.get("success") is not None]
    rate = 100.0 * sum(bool(m["success"]) for m in done) / max(1, len(done))
    lines = [f"{len(measures)} missions, success {rate:.0f} %", "",
             "| Metric | Min | Mean | Max |", "|---|---|---|---|"]
    for key, label in TABLE3:
        values = np.array([m[key] for m in measures if m.get(key) is not None], dtype=float)
        cells = [f"{f(values):.2f}" for f in (np.min, np.mean, np.max)] if values.size else ["n/a"] * 3
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _demo_one(args: argparse.Namespace, seed: int, out: Path) -> int:
    port = _free_udp_port()
    cmd = [sys.executable, "-m", "scenarios.cli", *sum((["--scenario-dir", d] for d in args.scenario_dir), []),
           "sitl", "--scenario", args.scenario, "--speed", str(args.speed), "--seed", str(seed),
           "--mavlink", f"udpout://127.0.0.1:{port}", "--gcs", "none", "--sensor-out", "tcp://127.0.0.1:0",
           "--log", str(out / "sitl")]
    console = Console(stderr=True)
    console.print(f"starting the SITL: {' '.join(cmd[2:])}")
    sitl = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        line = _read_ready(sitl, timeout_s=120.0)
        ready = json.loads(line.split("ready", 1)[1])
        sensor_url = ready["sensor"].replace("tcp://", "socket://")
        margs = argparse.Namespace(connect=f"udpin://127.0.0.1:{port}", sensor=sensor_url, strategy=args.strategy,
                                   scenario=args.scenario, scenario_dir=args.scenario_dir, exclusion=None,
                                   log=str(out / "mission"), seed=seed, timeout=30.0, margin=1.0, truth=True,
                                   progress_s=10.0)
        return mission_main(margs)
    finally:
        if sitl.poll() is None:
            sitl.send_signal(signal.SIGINT)
        try:
            tail = sitl.communicate(timeout=20)[0]
        except subprocess.TimeoutExpired:
            sitl.kill()
            tail = sitl.communicate()[0]
        done = [ln for ln in (tail or "").splitlines() if ln.startswith("osl sitl done")]
        if done:
            console.print(done[-1])


def _read_ready(proc: subprocess.Popen, timeout_s: float) -> str:
    """The SITL's 'osl sitl ready {json}' line (it prints it once its links are up)."""
    box: list[str] = []
    reader = threading.Thread(target=lambda: box.extend(iter(proc.stdout.readline, "")), daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for ln in box:
            if ln.startswith("osl sitl ready"):
                return ln
        if proc.poll() is not None:
            raise RuntimeError(f"osl sitl exited with code {proc.returncode} before it was ready")
        reader.join(0.05)
    raise RuntimeError(f"osl sitl was not ready within {timeout_s:g} s")


def add_parsers(sub: argparse._SubParsersAction) -> None:
    from scenarios.run_app import STRATEGY_NAMES

    mission = sub.add_parser("mission", help="run the search on a MAVLink boat (SITL or real) with the probe")
    mission.add_argument("--connect", default="udpin://0.0.0.0:14540",
                         help="MAVSDK URL of the autopilot: udpin://0.0.0.0:14540, tcpout://host:5760, "
                         "serial:///dev/ttyACM0:921600 (default udpin://0.0.0.0:14540)")
    mission.add_argument("--sensor", default="socket://127.0.0.1:5760",
                         help="pyserial URL or device of the EZO-EC probe: /dev/ttyUSB0, socket://host:port")
    mission.add_argument("--strategy", choices=STRATEGY_NAMES, default="hybrid")
    mission.add_argument("--scenario", default="mondego", help="search parameters, site origin, sensor calibration")
    mission.add_argument("--exclusion", metavar="LAT,LON,RADIUS_M",
                         help="the source platform's no-go circle (default: the scenario's, if any)")
    mission.add_argument("--margin", type=float, default=1.0, help="routing clearance outside the circle (m)")
    mission.add_argument("--truth", action="store_true",
                         help="score against the scenario's source position (SITL) when no --exclusion is given")
    mission.add_argument("--seed", type=int, default=0, help="seed of the particle filter")
    mission.add_argument("--timeout", type=float, default=30.0, help="discovery and health timeout (wall s)")
    mission.add_argument("--progress-s", type=float, default=10.0, help="mission seconds between progress lines")
    mission.add_argument("--log", default="runs/mission", help="folder for measures, logs and pictures")
    mission.set_defaults(handler=mission_main)

    demo = sub.add_parser("demo", help="the default SITL mission: osl sitl + osl mission on mondego, no set-up")
    demo.add_argument("--scenario", default="mondego")
    demo.add_argument("--strategy", choices=STRATEGY_NAMES, default="hybrid")
    demo.add_argument("--speed", type=float, default=10.0,
                      help="SITL speed factor (default 10: the highest at which a MAVSDK mission stays faithful)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the first mission (plume, sensor, belief)")
    demo.add_argument("--missions", type=int, default=1,
                      help="run this many missions (seeds seed, seed+1, ...) and print Table 3 over them")
    demo.add_argument("--compare", action="store_true",
                      help="also run each seed in-process (dynamic mode) and write compare.md (see osl compare)")
    demo.add_argument("--log", default="runs/demo")
    demo.set_defaults(handler=demo_main)
