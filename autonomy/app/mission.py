"""``osl mission``: fly a search on a MAVLink boat (the real one, or ``osl sitl``) with the probe.

It loads a field file (or a scenario's field part), checks every argument, loads the numba kernels
(compiling them on a fresh install) before it connects, then connects to the autopilot through
MAVSDK and to the conductivity probe through pyserial, uploads the platform's exclusion circle as a
fence, arms, runs the search (``autonomy.search.run_search``) until the source is declared or found
or a cap is hit, holds the boat, and writes the paper's measures, the logs and the pictures. The
only difference between the SITL and the river is the two URLs.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from pathlib import Path

from autonomy.field import FieldConfig, Platform, load_field
from autonomy.search import Outcome, Truth, Wait, run_search
from autonomy.strategies.mission import NEEDS_BELIEF, STRATEGIES
from autonomy.tomlconfig import ConfigError

EXIT_FAILED, EXIT_ERROR, EXIT_LINK, EXIT_INTERRUPTED = 1, 2, 3, 130
STALE_LINK_WALL_S = 5.0  # the autopilot's clock standing still this long (wall) is a lost link


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _numbers(text: str, n: int, what: str) -> tuple[float, ...]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected {what} ({n} finite numbers), got {text!r}")
    return values


def _exclusion(text: str) -> tuple[float, float, float]:
    lat, lon, radius = _numbers(text, 3, "lat,lon,radius_m")
    if not -90 <= lat <= 90 or not -180 <= lon <= 180:
        raise argparse.ArgumentTypeError(f"latitude must be within ±90 and longitude within ±180 deg, got {text!r}")
    if radius <= 0:
        raise argparse.ArgumentTypeError(f"radius must be > 0 m, got {text!r}")
    return lat, lon, radius


def _point(text: str) -> tuple[float, float]:
    return _numbers(text, 2, "x_m,y_m")  # type: ignore[return-value]


def platform_from_exclusion(config: FieldConfig, exclusion: tuple[float, float, float]) -> Platform:
    """The ``--exclusion LAT,LON,RADIUS_M`` circle in the field's local frame (its origin)."""
    import pymap3d

    o = config.origin
    e, n, _ = pymap3d.geodetic2enu(exclusion[0], exclusion[1], o.alt_m, o.lat_deg, o.lon_deg, o.alt_m)
    return Platform(float(e), float(n), exclusion[2])


def wait_on_clock(vehicle, stop: threading.Event, stale_after_wall_s: float = STALE_LINK_WALL_S) -> Wait:
    """The field's pacing: wait (on the wall clock: link-level) until the autopilot's clock reaches
    the next tick; LOST_LINK if it stands still for ``stale_after_wall_s``, STOPPED on ``stop``."""

    def wait(until_s: float) -> Outcome | None:
        deadline = time.monotonic() + stale_after_wall_s
        while vehicle.time_s < until_s:
            if stop.is_set():
                return Outcome.STOPPED
            if time.monotonic() > deadline:
                return Outcome.LOST_LINK
            stop.wait(0.01)
        return None

    return wait


def warm_up(config: FieldConfig) -> float:
    """Load (or, on a fresh install, compile) the belief's numba kernels before the search, so that
    no compile time lands in the paper's computation time; returns the processor seconds it took."""
    import numpy as np

    t0 = time.process_time()
    belief = config.make_belief(np.random.default_rng(0))
    from autonomy.belief import summary

    x, y = config.search.prior_x_m[0], 0.0
    for c in (0.0, 10.0 * config.search.tau_d_gpm3):
        belief.update(x, y, c)
    summary(belief, x, y)
    return time.process_time() - t0


def main(args: argparse.Namespace) -> int:
    from rich.console import Console

    console = Console(stderr=True)
    try:
        config = load_field(args.field_path)
    except ConfigError as exc:
        print(f"osl mission: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    platform = platform_from_exclusion(config, args.exclusion) if args.exclusion else config.platform
    if args.truth is not None:
        truth_xy = args.truth
    else:
        truth_xy = None if platform is None else (platform.x_m, platform.y_m)
    truth = None if truth_xy is None else Truth(truth_xy, config.pass_radius_m, config.success_radius_m)
    warmup_s = warm_up(config) if args.strategy in NEEDS_BELIEF or args.warm_up else 0.0
    console.print(f"belief kernels ready ({warmup_s:.1f} s of processor time, not part of the search)")
    if args.warm_up:
        return 0
    log_dir = Path(args.log)
    log_dir.mkdir(parents=True, exist_ok=True)
    try:
        result = _fly(args, config, platform, truth, console)
    except KeyboardInterrupt:
        print("osl mission: interrupted before the search started", file=sys.stderr)
        return EXIT_INTERRUPTED
    except _SetUpError as exc:
        print(f"osl mission: error: {exc}", file=sys.stderr)
        return EXIT_LINK
    result.measures["warmup_s"] = warmup_s
    from autonomy.app.records import print_measures, save_mission

    save_mission(result, log_dir, config, title=f"{config.id} {args.strategy} via {args.connect}")
    from autonomy.replay import save_replay_inputs

    save_replay_inputs(result, log_dir, field_path=args.field_path, strategy=args.strategy,
                       filter_seed=(args.seed, 0, 0) if args.strategy in NEEDS_BELIEF else None,
                       acceptance_radius_m=result.routed.inner.acceptance_radius_m,
                       tick_period_s=1.0 / config.probe.rate_hz, truth=truth)
    if args.animate:
        from autonomy.animation import animate_mission

        console.print(f"wrote {animate_mission(log_dir, args.animate)}")
    print_measures(result.measures, console=Console())
    console.print(f"logs and pictures in {log_dir}")
    if result.outcome is Outcome.INTERRUPTED:
        return EXIT_INTERRUPTED
    return EXIT_FAILED if result.measures["success"] is False else 0


class _SetUpError(RuntimeError):
    """The boat or the probe could not be set up (connect, fence, arm)."""


def _fly(args: argparse.Namespace, config: FieldConfig, platform: Platform | None, truth: Truth | None, console):
    from autonomy.exclusion import ExclusionZone
    from autonomy.ezo_sensor import EzoConductivitySensor
    from autonomy.mavsdk_vehicle import GeoOrigin, MavsdkVehicle, VehicleError

    origin = GeoOrigin(config.origin.lat_deg, config.origin.lon_deg, config.origin.alt_m)
    vehicle = MavsdkVehicle(args.connect, origin=origin, speed_mps=config.search.agent_speed_mps)
    sensor = EzoConductivitySensor(args.sensor, clock=lambda: vehicle.time_s, calibration=config.probe)
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set()) \
        if threading.current_thread() is threading.main_thread() else None
    try:
        try:
            console.print(f"connecting to the autopilot on {args.connect} ...")
            vehicle.connect(discovery_timeout_s=args.timeout, health_timeout_s=args.timeout)
            sensor.start()
            zone = None
            if platform is not None:
                vehicle.upload_exclusion(platform.x_m, platform.y_m, platform.radius_m)
                zone = ExclusionZone(platform.x_m, platform.y_m, platform.radius_m, margin_m=args.margin)
            belief = config.make_belief(_filter_rng(args.seed)) if args.strategy in NEEDS_BELIEF else None
            vehicle.arm()
        except (VehicleError, ConnectionError) as exc:
            raise _SetUpError(str(exc)) from None
        here = tuple(round(v, 1) for v in vehicle.position_m())
        console.print(f"armed; {args.strategy} search from {here} m")
        result = run_search(vehicle, sensor, args.strategy, config.search, config.strategy, belief, zone=zone,
                            wait=wait_on_clock(vehicle, stop), tick_period_s=1.0 / config.probe.rate_hz,
                            caps=config.caps, truth=truth, on_tick=_progress(console, args.progress_s))
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        sensor.close()
        vehicle.close()
    result.measures.update(strategy=args.strategy, field_id=config.id, connect=args.connect, sensor=args.sensor,
                           sensor_stats=vars(sensor.stats), vehicle_commands=dict(vehicle.commands_sent))
    return result


def _filter_rng(seed: int):
    """The particle filter's generator: the stream of a simulated episode of this seed (``osl sitl
    --seed``), so a SITL mission and its in-process twin start from the same particles."""
    from autonomy.seeding import EpisodeSeed

    return EpisodeSeed(seed, 0, 0).generator("filter")


def _progress(console, every_s: float):
    last = [0.0]

    def progress(log, mission) -> None:
        if log.time_s - last[0] >= every_s:
            last[0] = log.time_s
            x, y = log.position_m
            console.print(f"t {log.time_s:6.1f} s  at ({x:6.1f}, {y:6.1f}) m  {log.travelled_m:6.1f} m travelled  "
                          f"{len(log.detections)} detections  {len(mission.record)} decisions")

    return progress


def add_parser(sub: argparse._SubParsersAction, field_ref_help: str = "") -> argparse.ArgumentParser:
    """The ``mission`` subcommand. The dispatcher resolves ``--field``/``--scenario`` to
    ``args.field_path`` (a file, or a name among the scenario folders)."""
    p = sub.add_parser("mission", help="run the search on a MAVLink boat (SITL or real) with the probe")
    p.add_argument("--connect", default="udpin://0.0.0.0:14540",
                   help="MAVSDK URL of the autopilot: udpin://0.0.0.0:14540, tcpout://host:5760, "
                   "serial:///dev/ttyACM0:921600 (default udpin://0.0.0.0:14540)")
    p.add_argument("--sensor", default="socket://127.0.0.1:5760",
                   help="pyserial URL or device of the EZO-EC probe: /dev/ttyUSB0, socket://host:port")
    p.add_argument("--strategy", choices=tuple(STRATEGIES), default="hybrid")
    p.add_argument("--field", "--scenario", dest="field", default="mondego", metavar="FILE|NAME",
                   help="the field file (site origin, probe calibration, platform, search and strategy "
                   "parameters, caps), or a scenario whose field part to use" + field_ref_help + " (default mondego)")
    p.add_argument("--exclusion", type=_exclusion, metavar="LAT,LON,RADIUS_M",
                   help="the source platform's no-go circle (default: the field file's platform, if any)")
    p.add_argument("--margin", type=float, default=1.0, help="routing clearance outside the circle (m)")
    p.add_argument("--truth", type=_point, metavar="X_M,Y_M",
                   help="score against this source position (local metres; SITL), when there is no platform")
    p.add_argument("--seed", type=int, default=0, help="seed of the particle filter")
    p.add_argument("--timeout", type=_positive, default=30.0, help="discovery and health timeout (wall s, > 0)")
    p.add_argument("--progress-s", type=_positive, default=10.0, help="mission seconds between progress lines")
    p.add_argument("--log", default="runs/mission", help="folder for measures, logs and pictures")
    p.add_argument("--warm-up", action="store_true",
                   help="only load (on a fresh install: compile) the belief's kernels, then exit; every mission "
                   "does this before it connects, an image build can do it once (docker/Dockerfile)")
    p.add_argument("--animate", metavar="GIF|MP4",
                   help="after the mission, replay its log into this animation (MP4 needs ffmpeg)")
    p.set_defaults(handler=main)
    return p
