"""``osl mission``: fly a search on a MAVLink boat (the real one, or ``osl sitl``) with the probe.

It loads a field file (or a scenario's field part), checks every argument, loads the numba kernels
(compiling them on a fresh install) before it connects, then connects to the autopilot through
MAVSDK and to the conductivity probe through pyserial, uploads the platform's exclusion circle as a
fence, arms, runs the search (``autonomy.search.run_search``) until the source is declared or found
or a cap is hit, holds the boat, and writes the paper's measures, the logs and the pictures. The
only difference between the SITL and the river is the two URLs.

The logs are written as the search goes (``autonomy.app.records.MissionRecorder``) and
``measures.json`` on every way out, with the outcome and its reason: found, failed, a cap, the link
lost (``autonomy.app.link``: the search pauses through an outage and gives up after ``--link-loss-s``),
an error, Ctrl-C (exit 130) or SIGTERM (exit 143 before the search; during it, outcome ``stopped``) at
any stage (warm-up, discovery, health, fence, arm, search).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from pathlib import Path

from autonomy.app.link import DEFAULT_LINK_LOSS_S, LINK_QUIET_S
from autonomy.field import FieldConfig, Platform, load_field
from autonomy.search import Outcome, Truth, run_search
from autonomy.strategies.mission import needs_belief, strategy_argument
from autonomy.tomlconfig import ConfigError

EXIT_FAILED, EXIT_ERROR, EXIT_LINK, EXIT_INTERRUPTED, EXIT_TERMINATED = 1, 2, 3, 130, 143
STAGES = ("warm-up", "discovery", "health", "fence", "arm", "search")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _link_loss(text: str) -> float:
    value = _positive(text)
    if value <= LINK_QUIET_S:
        raise argparse.ArgumentTypeError(f"expected more than {LINK_QUIET_S:g} s (the link's quiet threshold), "
                                         f"got {text!r}")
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


def warm_up(config: FieldConfig) -> float:
    """Load (or, on a fresh install, compile) every numba kernel the belief-based strategies call before
    the search, so that no compile time lands in the paper's computation time: the belief's update,
    resampling (forced: whether two readings bring the ESS below the threshold depends on the site's
    prior) and metrics, and Infotaxis' expected entropy on the belief's read-only views. Returns the
    processor seconds it took. ``tests/autonomy/test_warm_up.py`` checks that a search compiles nothing."""
    import numpy as np

    t0 = time.process_time()
    belief = config.make_belief(np.random.default_rng(0))
    from autonomy.belief import summary
    from autonomy.belief.particle_filter import STRONG_SIGMAS
    from autonomy.strategies.infotaxis import candidate_entropies

    x, y = config.search.prior_x_m[0], 0.0
    strong = max(10.0 * config.search.tau_d_gpm3, STRONG_SIGMAS * config.search.sigma_m_gpm3)
    for c in (0.0, strong):  # a strong reading: resampling then keeps the sources upflow of it (keep_upflow)
        belief.update(x, y, c)
    belief.force_resample()
    summary(belief, x, y)
    candidate_entropies(belief, [(x, y)], config.search, config.strategy)
    return time.process_time() - t0


class _Terminated(Exception):
    """SIGTERM before the search started (during it, SIGTERM ends the search as STOPPED)."""


class _SetUpError(RuntimeError):
    """The boat or the probe could not be set up (connect, fence, arm)."""


class _Run:
    """Where the mission is (``stage``: one of STAGES), its stop event, and the SIGTERM handler."""

    def __init__(self) -> None:
        self.stage = STAGES[0]
        self.stop = threading.Event()

    def on_sigterm(self, *_: object) -> None:
        self.stop.set()
        if self.stage != "search":
            raise _Terminated()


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
    run = _Run()
    previous = signal.signal(signal.SIGTERM, run.on_sigterm) \
        if threading.current_thread() is threading.main_thread() else None
    try:
        return _mission(args, config, platform, truth, run, console)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _mission(args, config: FieldConfig, platform: Platform | None, truth: Truth | None, run: _Run, console) -> int:
    """Every way out of a mission writes ``measures.json`` (outcome and reason) to the log folder."""
    from rich.console import Console

    from autonomy.app.records import MissionRecorder, print_measures, save_mission, write_measures

    log_dir = None if args.warm_up else Path(args.log)

    def ended(outcome: str, reason: str, code: int) -> int:
        print(f"osl mission: {outcome}: {reason}", file=sys.stderr)
        if recorder is not None:
            recorder.close()
        if log_dir is not None:
            write_measures(log_dir, {"outcome": outcome, "reason": reason, "stage": run.stage, "success": None,
                                     "strategy": args.strategy, "field_id": config.id, "connect": args.connect})
        return code

    recorder = None
    try:
        warmup_s = warm_up(config) if needs_belief(args.strategy) or args.warm_up else 0.0
        console.print(f"belief kernels ready ({warmup_s:.1f} s of processor time, not part of the search)")
        if log_dir is None:
            return 0
        recorder = MissionRecorder(log_dir)
        result = _fly(args, config, platform, truth, console, run, recorder)
    except KeyboardInterrupt:
        return ended(str(Outcome.INTERRUPTED), f"Ctrl-C during {run.stage}", EXIT_INTERRUPTED)
    except _Terminated:
        return ended(str(Outcome.STOPPED), f"SIGTERM during {run.stage}", EXIT_TERMINATED)
    except _SetUpError as exc:
        return ended("error", f"{run.stage}: {exc}", EXIT_LINK)
    except Exception as exc:
        return ended("error", f"{run.stage}: {type(exc).__name__}: {exc}", EXIT_ERROR)
    result.measures["warmup_s"] = warmup_s
    save_mission(result, log_dir, config, title=f"{config.id} {args.strategy} via {args.connect}", recorder=recorder)
    if args.animate:
        from autonomy.animation import animate_mission

        console.print(f"wrote {animate_mission(log_dir, args.animate)}")
    print_measures(result.measures, console=Console())
    console.print(f"logs and pictures in {log_dir}")
    if result.outcome is Outcome.INTERRUPTED:
        return EXIT_INTERRUPTED
    if result.outcome is Outcome.LOST_LINK:
        return EXIT_LINK
    return EXIT_FAILED if result.measures["success"] is False else 0


def _fly(args: argparse.Namespace, config: FieldConfig, platform: Platform | None, truth: Truth | None, console,
         run: _Run, recorder):
    from autonomy.app.link import LinkWatch
    from autonomy.exclusion import ExclusionZone
    from autonomy.ezo_sensor import EzoConductivitySensor
    from autonomy.mavsdk_vehicle import GeoOrigin, MavsdkVehicle, VehicleError
    from autonomy.replay import save_replay_setup
    from autonomy.seeding import EpisodeSeed

    origin = GeoOrigin(config.origin.lat_deg, config.origin.lon_deg, config.origin.alt_m)
    vehicle = MavsdkVehicle(args.connect, origin=origin, speed_mps=config.search.agent_speed_mps)
    sensor = EzoConductivitySensor(args.sensor, clock=lambda: vehicle.time_s, calibration=config.probe,
                                   position=vehicle.position_m)
    try:
        try:
            console.print(f"connecting to the autopilot on {args.connect} ...")
            vehicle.connect(discovery_timeout_s=args.timeout, health_timeout_s=args.timeout,
                            on_stage=lambda stage: setattr(run, "stage", stage))
            sensor.start()
            zone = None
            run.stage = "fence"
            if platform is not None:
                vehicle.upload_exclusion(platform.x_m, platform.y_m, platform.radius_m)
                zone = ExclusionZone(platform.x_m, platform.y_m, platform.radius_m, margin_m=args.margin)
            filter_seed = _filter_seed(args)
            belief = None if filter_seed is None else config.make_belief(EpisodeSeed(*filter_seed).generator("filter"))
            run.stage = "arm"
            vehicle.arm()
        except (VehicleError, ConnectionError) as exc:
            raise _SetUpError(str(exc)) from None
        here = tuple(round(v, 1) for v in vehicle.position_m())
        console.print(f"armed; {args.strategy} search from {here} m")
        run.stage = "search"
        if run.stop.is_set():  # SIGTERM between the arm and the search
            raise _Terminated()
        watch = LinkWatch(vehicle, run.stop, args.link_loss_s, say=console.print)
        progress = _progress(console, args.progress_s)

        def on_tick(log, mission) -> None:
            recorder(log, mission)
            progress(log, mission)

        tick_period_s = 1.0 / config.probe.rate_hz
        save_replay_setup(args.log, field_path=args.field_path, strategy=args.strategy, filter_seed=filter_seed,
                          acceptance_radius_m=vehicle.acceptance_radius_m, tick_period_s=tick_period_s, zone=zone,
                          truth=truth)
        pre_search = len(sensor.drain())  # readings before the search: not the search's
        search_start_autopilot_s = vehicle.clock_zero_s + vehicle.time_s  # the autopilot's clock at that drain
        result = run_search(vehicle, sensor, args.strategy, config.search, config.strategy, belief, zone=zone,
                            wait=watch, tick_period_s=tick_period_s, caps=config.caps, truth=truth,
                            on_tick=on_tick, inputs=recorder.inputs)
    finally:
        sensor.close()
        vehicle.close()
    result.measures.update(strategy=args.strategy, field_id=config.id, connect=args.connect, sensor=args.sensor,
                           reason=_reason(result, watch), sensor_stats=vars(sensor.stats),
                           readings_before_search=pre_search, readings_after_search=len(sensor.drain()),
                           search_start_autopilot_s=search_start_autopilot_s,
                           search_end_autopilot_s=vehicle.clock_zero_s + result.ended_s,
                           vehicle_commands=dict(vehicle.commands_sent),
                           vehicle_commands_timed_out=dict(vehicle.commands_timed_out), **watch.summary())
    if vehicle.pending is not None:  # the last goto or hold was never acknowledged (the link was down)
        result.measures["unacknowledged_command"] = vehicle.pending
    return result


def _reason(result, watch) -> str:
    """Why the search ended, in words (the outcome says how)."""
    o, m = result.outcome, result.measures
    if o is Outcome.LOST_LINK:
        return watch.reason
    if o is Outcome.TREE_FAILED:
        return str(m.get("failure"))
    if o is Outcome.TIME_CAP:
        return f"time cap reached at {m.get('movement_time_s')} s"
    if o is Outcome.DISTANCE_CAP:
        return f"distance cap reached at {m.get('travelled_distance_m')} m"
    return {Outcome.DECLARED: "the tree declared a source position",
            Outcome.REACHED_EXCLUSION: "reached the exclusion circle with the goal inside it",
            Outcome.PASSED_OVER: "passed within the pass radius of the source",
            Outcome.STOPPED: "SIGTERM during the search",
            Outcome.INTERRUPTED: "Ctrl-C during the search"}[o]


def _filter_seed(args: argparse.Namespace) -> tuple[int, int, int] | None:
    """The ``EpisodeSeed`` whose "filter" stream the particle filter draws from (None without a belief):
    that of a simulated episode of this seed (``osl sitl --seed``), so a SITL mission and its
    in-process twin start from the same particles."""
    return (args.seed, 0, 0) if needs_belief(args.strategy) else None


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
    p.add_argument("--strategy", type=strategy_argument, default="hybrid", metavar="NAME|policy:MODULE:CALLABLE",
                   help="hybrid, fast_cognitive, silkworm, infotaxis, weighted, or a policy "
                   "(policy:package.module:callable or policy:path/to/file.py:callable; default hybrid)")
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
    p.add_argument("--link-loss-s", type=_link_loss, default=DEFAULT_LINK_LOSS_S,
                   help="give up (outcome lost_link) after the autopilot has not been heard this long, in mission "
                   f"seconds (the autopilot's clock); the search pauses after {LINK_QUIET_S:g} s "
                   f"(default {DEFAULT_LINK_LOSS_S:g})")
    p.add_argument("--progress-s", type=_positive, default=10.0, help="mission seconds between progress lines")
    p.add_argument("--log", default="runs/mission", help="folder for measures, logs and pictures")
    p.add_argument("--warm-up", action="store_true",
                   help="only load (on a fresh install: compile) the belief's kernels, then exit; every mission "
                   "does this before it connects, an image build can do it once (docker/Dockerfile)")
    p.add_argument("--animate", metavar="GIF|MP4",
                   help="after the mission, replay its log into this animation (MP4 needs ffmpeg)")
    p.set_defaults(handler=main)
    return p
