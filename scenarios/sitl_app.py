"""``osl sitl``: build the simulated boat from a scenario and serve it (the composition root).

The world is the scenario's plume (spun up for ``plume.warmup_s``) and river current, the
boat at the scenario's start pose with the autopilot core, and the conductivity probe;
MAVLink goes out on the API link (``--mavlink``, MAVSDK) and the ground-station link
(``--gcs``), the EZO-EC stream on a pty or TCP port (``--sensor-out``). The boat is moored
at the start pose (feels no current) until it is first armed. The scenario's
exclusion circle around the source is preloaded as the autopilot's geofence (as if the
operator had uploaded it on site) unless ``--no-scenario-fence``.

On start it prints one line, ``osl sitl ready {json}``, with the addresses it serves (the
pty path, the TCP port actually bound); on SIGINT/SIGTERM it stops, closes the logs and
prints ``osl sitl done {json}`` with the achieved real-time factor.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

from autonomy.seeding import EpisodeSeed
from scenarios import worlds
from scenarios.catalog import Scenario, load_scenario
from scenarios.worlds import build_world
from sitl.autopilot import FenceCircle
from sitl.clock import SimClock
from sitl.ezo import EzoEc
from sitl.faults import FaultInjector, Faults
from sitl.faulty_link import FaultyLink
from sitl.geo import LocalFrame
from sitl.mavlink import Px4Frontend, TlogWriter
from sitl.serial_ports import ProbeLog, SensorBoard, open_sensor_port
from sitl.server import SitlServer
from sitl.transports import open_link

PHYSICS_RATE_HZ = worlds.PHYSICS_RATE_HZ["dynamic"]
DEFAULT_API = "udpout://127.0.0.1:14540"


def build_sitl(scenario: Scenario, *, seed: int = 0, speed: float = 1.0, mavlink: list[str] | None = None,
               gcs: str | None = None, sensor_out: str | None = None, log_dir: str | Path | None = None,
               scenario_fence: bool = True, boot_unix_s: float | None = None, bind: str | None = None,
               faults: Faults | None = None) -> SitlServer:
    """``faults``: what to inject (default: the scenario's ``[faults]``)."""
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"--speed must be > 0, got {speed}")
    faults = scenario.faults if faults is None else faults
    gens = EpisodeSeed(seed, 0, 0).generators()
    world = build_world(scenario, EpisodeSeed(seed, 0, 0), "dynamic", truth_dir=log_dir)
    autopilot, probe, truth = world.autopilot, world.probe, world.truth
    world.advance(1)  # the first step loads (or compiles) the numba kernels: before the clock starts
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg, scenario.origin.alt_m)
    tlog = TlogWriter(Path(log_dir) / "sitl.tlog") if log_dir is not None else None
    frontend = Px4Frontend(autopilot, frame, boot_unix_s=time.time() if boot_unix_s is None else boot_unix_s,
                           tlog=tlog)
    injector = FaultInjector(faults, gens["faults"], truth.event if truth is not None else None) if faults.any \
        else None
    if injector is not None:
        injector.on_gps = lambda lost: frontend.failures.set("gps", "schedule", lost)

    def link(name: str, url: str):
        transport = open_link(url, bind=bind)
        return FaultyLink(transport, name, injector, frontend.wall) if injector and faults.on_link(name) else transport

    probe_log = None
    try:
        for i, url in enumerate(mavlink or []):
            name = f"api{i}" if i else "api"
            frontend.add_link(name, link(name, url), onboard=True)
        if gcs:
            frontend.add_link("gcs", link("gcs", gcs))
        sensor = None
        if sensor_out:
            decimals = max(0, -math.floor(math.log10(scenario.sensor.resolution_uScm))) \
                if scenario.sensor.resolution_uScm > 0 else 2
            read = injector.stuck_reading(probe.read) if injector is not None else probe.read
            ezo = EzoEc(read, default_interval_s=1.0 / scenario.field.probe.rate_hz, decimals=decimals)
            probe_log = ProbeLog(Path(log_dir) / "probe.csv") if log_dir is not None else None
            sensor = SensorBoard(open_sensor_port(sensor_out), ezo, injector, probe_log)
    except OSError:  # a port that cannot be opened: close what was opened, logs included, and say so
        for link in frontend.links:
            link.transport.close()
        for log in (probe_log, tlog, truth):
            if log is not None:
                log.close()
        raise
    if scenario_fence and scenario.platform is not None:
        p = scenario.platform
        frontend.preload_fence([FenceCircle(p.x_m, p.y_m, p.radius_m)])
    server = SitlServer(world, frontend, SimClock(PHYSICS_RATE_HZ, speed), sensor, tlog, faults=injector)
    if log_dir is not None:
        meta = {"scenario": scenario.id, "seed": seed, "speed": speed, "origin": asdict(scenario.origin),
                "start": asdict(scenario.start), "source": asdict(scenario.source),
                "platform": None if scenario.platform is None else asdict(scenario.platform),
                "addresses": addresses(server), "faults": asdict(faults)}
        (Path(log_dir) / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    return server


def addresses(server: SitlServer) -> dict:
    out: dict = {"mavlink": {}}
    for link in server.frontend.links:
        t = link.transport
        out["mavlink"][link.name] = {"url": str(t.url), "local": list(t.local_address)}
    if server.sensor is not None:
        out["sensor"] = server.sensor.port.url
    return out


def fault_stats(server: SitlServer) -> dict:
    """Per faulty link: datagrams lost / dropped in outages, each way; and the fault events."""
    links = {link.name: dataclasses.asdict(link.transport.stats) for link in server.frontend.links
             if isinstance(link.transport, FaultyLink)}
    return {"links": links, "events": len(server.faults.events)} if server.faults is not None else {}


FAULT_OPTIONS = {"loss_up": "loss_up", "loss_down": "loss_down", "latency": "latency_s", "jitter": "jitter_s",
                 "fault_links": "links", "outage": "outages", "probe_fault": "probe", "gps_loss": "gps_loss"}
"""The fault options' argparse names -> the ``sitl.faults.Faults`` fields they set."""


def add_fault_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("faults (override the scenario's [faults]; see sitl/faults.py)")
    g.add_argument("--loss-up", type=float, metavar="P", help="fraction of datagrams from the clients lost")
    g.add_argument("--loss-down", type=float, metavar="P", help="fraction of the vehicle's frames lost")
    g.add_argument("--latency", type=float, metavar="S", help="one-way delay of every datagram (wall s)")
    g.add_argument("--jitter", type=float, metavar="S", help="plus uniform [0, S) per datagram (wall s)")
    g.add_argument("--fault-links", metavar="NAMES", help="links the link faults act on: all (default), api, gcs")
    g.add_argument("--outage", action="append", metavar="T+D", help="MAVLink silent from sim time T for D s "
                   "(repeatable)")
    g.add_argument("--probe-fault", action="append", metavar="KIND@T+D",
                   help="silent|stuck|garbage|disconnect from sim time T for D s (repeatable)")
    g.add_argument("--gps-loss", action="append", metavar="T+D", help="GPS lost from sim time T for D s (repeatable)")


def faults_from_args(args: argparse.Namespace, base: Faults) -> Faults:
    """``base`` (the scenario's) with the fault options given on the command line; repeated ones joined."""
    given = {field: getattr(args, dest) for dest, field in FAULT_OPTIONS.items() if getattr(args, dest) is not None}
    return dataclasses.replace(base, **{k: ", ".join(v) if isinstance(v, list) else v for k, v in given.items()})


def run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, args.scenario_dir)
    try:
        faults = faults_from_args(args, scenario.faults)
        server = build_sitl(scenario, seed=args.seed, speed=args.speed, mavlink=args.mavlink or [DEFAULT_API],
                            gcs=None if args.gcs == "none" else args.gcs,
                            sensor_out=None if args.sensor_out == "none" else args.sensor_out,
                            log_dir=args.log, scenario_fence=not args.no_scenario_fence, bind=args.bind,
                            faults=faults)
    except (ValueError, OSError) as exc:
        print(f"osl: error: sitl: {exc}", file=sys.stderr)
        return 2
    previous = {sig: signal.signal(sig, server.stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        print("osl sitl ready " + json.dumps({"scenario": scenario.id, "speed": args.speed, **addresses(server)}),
              flush=True)
        stats = server.run(duration_s=args.duration)
    finally:
        server.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    print("osl sitl done " + json.dumps({"sim_s": round(stats.sim_s, 3), "wall_s": round(stats.wall_s, 3),
                                         "real_time_factor": round(stats.real_time_factor, 3),
                                         "behind_turns": stats.behind_turns,
                                         "mavlink_frames": sum(link.received for link in server.frontend.links),
                                         "mavlink_bad_frames": sum(link.bad for link in server.frontend.links),
                                         "mavlink_errors": server.frontend.errors,
                                         "probe_readings_sent": server.sensor.readings_sent if server.sensor else 0,
                                         "faults": fault_stats(server)}), flush=True)
    return 0


class SitlProcess:
    """``osl sitl`` as a child process: started, waited for (its ready line), stopped.

    ``args`` are the ``osl sitl`` options; ``ready`` is the parsed ready line (addresses),
    ``done`` the parsed closing line after ``stop()``. Used by tests, benchmarks and the
    ``sitl`` episode mode; everything on 127.0.0.1."""

    def __init__(self, args: list[str], ready_timeout_s: float = 120.0, env: dict | None = None) -> None:
        cmd = [sys.executable, "-m", "scenarios.cli", "sitl", *args]
        self._stderr_file = tempfile.TemporaryFile("w+")  # a pipe could fill up and block the child
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self._stderr_file, text=True,
                                     env={**os.environ, **(env or {})})
        self.done: dict | None = None
        self.stderr = ""
        deadline = time.monotonic() + ready_timeout_s
        line = ""
        while time.monotonic() < deadline:
            readable, _, _ = select.select([self.proc.stdout], [], [], 0.1)
            if readable:
                line = self.proc.stdout.readline()
                if line.startswith("osl sitl ready ") or not line:
                    break
            if self.proc.poll() is not None:
                break
        if not line.startswith("osl sitl ready "):
            self.stop()
            raise RuntimeError(f"osl sitl did not start: {line!r}\n{self.stderr[-2000:]}")
        self.ready = json.loads(line[len("osl sitl ready "):])

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 15.0) -> int:
        """Signal the process, wait for it, read its closing line; the exit code."""
        if self._stderr_file.closed:  # stopped already
            return self.proc.returncode
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            out, _ = self.proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        self._stderr_file.seek(0)
        self.stderr = self._stderr_file.read()
        self._stderr_file.close()
        for line in (out or "").splitlines():
            if line.startswith("osl sitl done "):
                self.done = json.loads(line[len("osl sitl done "):])
        return self.proc.returncode

    def __enter__(self) -> SitlProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sitl", help="serve the simulated boat: MAVLink (PX4), the EZO-EC probe, logs",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="mondego", help="scenario name, id or TOML path (default: mondego)")
    p.add_argument("--speed", type=float, default=1.0, help="sim seconds per wall second (default 1)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed of the episode's randomness (default 0)")
    p.add_argument("--mavlink", action="append", metavar="URL",
                   help=f"API link (repeatable; default {DEFAULT_API}): udpout|udpin|tcpin|tcpout://host:port")
    p.add_argument("--gcs", default="udpout://127.0.0.1:14550", metavar="URL",
                   help="ground-station link (default udpout://127.0.0.1:14550; 'none' for none)")
    p.add_argument("--sensor-out", default="tcp://127.0.0.1:5760", metavar="tcp://HOST:PORT|pty|none",
                   help="where the EZO-EC probe talks (default tcp://127.0.0.1:5760)")
    p.add_argument("--bind", metavar="HOST", help="local address of the udpout links' sockets (default "
                   "127.0.0.1 for loopback peers, else 0.0.0.0; containers: 0.0.0.0)")
    p.add_argument("--log", metavar="DIR", help="write sitl.tlog, truth.csv, events.csv, probe.csv (every probe "
                   "reading) and meta.json here")
    p.add_argument("--duration", type=float, metavar="SIM_S", help="stop after this much sim time")
    p.add_argument("--no-scenario-fence", action="store_true",
                   help="do not preload the scenario's exclusion circle as a geofence")
    add_fault_options(p)
    p.set_defaults(handler=run)
