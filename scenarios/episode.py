"""One episode: a scenario, a strategy, a seed and a mode -> the paper's measures.

Modes (``design.md``):

- ``kinematic``: the paper's simulations — a point agent moving straight to each goal at the
  search speed (``sitl.kinematic.KinematicAgent``);
- ``dynamic``: the hull, the two T200 thrusters, the river current and the autopilot core
  (``sitl.autopilot.Autopilot``), stepped in-process with no sockets.

Both use the same world as ``osl sitl`` (``sitl.world``: the Farrell plume and its flow, the
conductivity probe with its lag, noise and quantisation) and the same autonomy code as a field
mission (``autonomy.strategies.Mission`` over the ``Vehicle`` and ``ConductivitySensor``
ports). The loop advances the world by one sensor period, hands the probe's reading to the
sensor port, and ticks the behaviour tree; the mission clock is the world's sim time since the
mission started (arming).

``start_s`` lets the world run before the mission starts, as the SITL's does while MAVSDK
connects, checks health, uploads the fence and arms (15-18 s of sim time at 10x): the river and
the plume evolve, the disarmed boat lies moored at its start pose (no current, no thrust), and
the probe is read once per sensor period as the SITL's EZO board streams from boot. The
measures' times count from the mission start, as a SITL mission's do.

Measures (paper, section 5): success (passed over the source, reached the exclusion circle
around it with a goal inside, or declared it within the success radius); movement time (sim
time), computation time (processor time in the tree: belief updates, metrics, decisions), and
their sum, the total search time; travelled distance; distance to the source at the first
detection and the distance ratio (travelled / that distance); localisation error and
uncertainty at the end; the decision counts of the paper's Table 3.
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from autonomy.exclusion import ExclusionZone
from autonomy.mission_log import MissionLog, end_of_search, final_estimate, judge, measures
from autonomy.ports import Sample
from autonomy.routing import RoutedVehicle
from autonomy.strategies.mission import NEEDS_BELIEF, Mission
from autonomy.strategies.records import Behaviour
from scenarios.catalog import Scenario
from scenarios.seeding import EpisodeSeed
from sitl.autopilot import Autopilot, FenceCircle
from sitl.kinematic import KinematicAgent
from sitl.probe import ConductivityProbe
from sitl.world import Mooring, River, World
from vehicle_model import plume as plume_model

MODES = ("kinematic", "dynamic")
RATE_HZ = {"kinematic": 10.0, "dynamic": 100.0}  # world ticks per second (physics)
GUIDANCE_RATE_HZ = 20.0
ROUTING_MARGIN_M = 1.0  # the planner's extra clearance around an exclusion circle
TRAJECTORY_PERIOD_S = 1.0
MAX_DETECTIONS_KEPT = 2000


class SimVehicle:
    """The ``Vehicle`` port over an in-process autopilot (or the kinematic agent)."""

    def __init__(self, world: World, speed_mps: float, start_ticks: int = 0) -> None:
        self.world = world
        self.autopilot = world.autopilot
        self.speed_mps = speed_mps
        self.start_ticks = start_ticks

    @property
    def time_s(self) -> float:
        """The mission clock: sim time since the mission started."""
        return (self.world.ticks - self.start_ticks) * self.world.tick_s

    def position_m(self) -> tuple[float, float]:
        st = self.autopilot.status()
        return (st.x_m, st.y_m)

    def heading_rad(self) -> float:
        return self.autopilot.status().heading_rad

    def goto(self, x_m: float, y_m: float) -> None:
        ack = self.autopilot.reposition(x_m, y_m, self.speed_mps)
        if not ack.ok:
            raise RuntimeError(f"reposition to ({x_m:.1f}, {y_m:.1f}) refused: {ack.reason}")

    def goal_reached(self) -> bool:
        st = self.autopilot.status()
        return st.goal is None or st.goal_reached or st.fence_hold

    def hold(self) -> None:
        self.autopilot.hold()


class SimSensor:
    """The ``ConductivitySensor`` port over the probe: one reading per sensor period, as the
    sensor board sends them, converted to concentration above the baseline (clipped at zero,
    as the field port does)."""

    def __init__(self, probe: ConductivityProbe) -> None:
        self.probe = probe
        self._latest: Sample | None = None

    def sample(self, time_s: float) -> Sample:
        reading = self.probe.read()
        self._latest = Sample(time_s, max(0.0, self.probe.sensor.concentration_gpm3(reading)))
        return self._latest

    def latest(self) -> Sample | None:
        return self._latest


@dataclass
class Episode:
    """What happened in one episode: the measures plus what the plots need."""

    scenario: Scenario
    strategy: str
    mode: str
    seed: EpisodeSeed
    measures: dict[str, Any]
    trajectory: np.ndarray  # (n, 3): time_s, x_m, y_m at TRAJECTORY_PERIOD_S
    detections: np.ndarray  # (n, 4): time_s, x_m, y_m, concentration_gpm3 of samples >= tau_d
    mission: Mission
    world: World
    belief: Any = None
    extra: dict[str, Any] = field(default_factory=dict)
    start_s: float = 0.0  # sim time of the world when the mission started (armed)

    def record(self) -> dict[str, Any]:
        """The campaign record: measures, trajectory and detections as plain lists."""
        return {**self.measures, "trajectory": np.round(self.trajectory, 2).tolist(),
                "detections": np.round(self.detections[:MAX_DETECTIONS_KEPT], 3).tolist()}


def build_world(scenario: Scenario, seed: EpisodeSeed, mode: str) -> World:
    """The river, the plume (spun up), the vehicle at its start pose and the probe."""
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; known: {', '.join(MODES)} (sitl runs with osl sitl + osl mission)")
    gens = seed.generators()
    state = plume_model.init_plume(scenario.domain, scenario.source, scenario.flow, scenario.plume, gens["plume"])
    state = plume_model.spin_up(state, gens["plume"])
    mooring = Mooring(River(state, gens["plume"], scenario.plume.dt_s))  # no current until armed
    start = (scenario.start.x_m, scenario.start.y_m, scenario.start.heading_rad)
    if mode == "kinematic":
        vehicle = KinematicAgent(start=start, rate_hz=RATE_HZ[mode])
    else:
        vehicle = Autopilot(start=start, current_fn=mooring, physics_rate_hz=RATE_HZ[mode],
                            guidance_rate_hz=GUIDANCE_RATE_HZ)
    probe = ConductivityProbe(scenario.sensor, gens["sensor"])
    return World(vehicle, mooring, probe, scenario.sensor.depth_m, RATE_HZ[mode])


def make_belief(scenario: Scenario, rng: np.random.Generator):
    from autonomy.belief.particle_filter import ParticleBelief

    return ParticleBelief(scenario.search, water_depth_m=scenario.domain.depth_m,
                          sensor_depth_m=scenario.sensor.depth_m, source_depth_m=scenario.source.depth_m, rng=rng)


def _start_ticks(start_s: float, rate_hz: float) -> int:
    if isinstance(start_s, bool) or not isinstance(start_s, numbers.Real) or not math.isfinite(start_s) \
            or start_s < 0:
        raise ValueError(f"start_s must be a finite number of seconds >= 0, got {start_s!r}")
    return round(start_s * rate_hz)


def _before_the_mission(world: World, ticks: int, ticks_per_sample: int) -> None:
    """Run the world ``ticks`` physics ticks with the boat disarmed (moored at its start pose),
    reading the probe once per sensor period as the SITL's EZO board does from boot."""
    for _ in range(ticks // ticks_per_sample):
        world.advance(ticks_per_sample)
        world.probe.read()  # nobody listens yet, but the reading draws the sensor noise
    world.advance(ticks % ticks_per_sample)


def simulate(scenario: Scenario, strategy: str, seed: EpisodeSeed, mode: str = "kinematic", *,
             start_s: float = 0.0) -> Episode:
    """Run one episode to its end (success, declaration, failure or a cap). The mission starts
    (fence, arming) after ``start_s`` of sim time (rounded to the physics tick) of the world
    running with the boat moored; the measures' times count from then."""
    start_ticks = _start_ticks(start_s, RATE_HZ[mode]) if mode in MODES else 0
    world = build_world(scenario, seed, mode)
    ticks_per_sample = round(RATE_HZ[mode] / scenario.sensor.rate_hz)
    if ticks_per_sample < 1 or abs(ticks_per_sample - RATE_HZ[mode] / scenario.sensor.rate_hz) > 1e-9:
        raise ValueError(f"{scenario.id}: sensor.rate_hz must divide {RATE_HZ[mode]:g} Hz")
    _before_the_mission(world, start_ticks, ticks_per_sample)
    gens = seed.generators()
    ap = world.autopilot
    source = (scenario.source.x_m, scenario.source.y_m)
    zone = None
    if scenario.source.exclusion_radius_m > 0:
        ack = ap.upload_fence([FenceCircle(*source, scenario.source.exclusion_radius_m)])
        if not ack.ok:
            raise RuntimeError(f"fence upload refused: {ack.reason}")
        zone = ExclusionZone(*source, scenario.source.exclusion_radius_m, margin_m=ROUTING_MARGIN_M)
    ack = ap.arm()
    if not ack.ok:
        raise RuntimeError(f"arming refused: {ack.reason}")
    sim_vehicle = SimVehicle(world, scenario.search.agent_speed_mps, start_ticks)
    vehicle = RoutedVehicle(sim_vehicle, zone)
    sensor = SimSensor(world.probe)
    belief = make_belief(scenario, gens["filter"]) if strategy in NEEDS_BELIEF else None
    mission = Mission(strategy, vehicle, sensor, belief, scenario.search, scenario.strategy,
                      cpu_clock=time.process_time)
    log = MissionLog(scenario.search.tau_d_gpm3, TRAJECTORY_PERIOD_S)
    log.observe(sim_vehicle.time_s, *vehicle.position_m(), None)
    outcome = ""
    while not outcome:
        world.advance(ticks_per_sample)
        sample = sensor.sample(sim_vehicle.time_s)
        status = mission.tick()
        x, y = vehicle.position_m()
        log.observe(sim_vehicle.time_s, x, y, sample)
        outcome = end_of_search(status, vehicle, log, source_xy=source, pass_radius_m=scenario.source.radius_m,
                                time_cap_s=scenario.caps.time_s, distance_cap_m=scenario.caps.distance_m)
    here = vehicle.zone_goal if outcome == "reached_exclusion" else (x, y)  # the goal inside the circle
    mission.stop()
    estimate, uncertainty = final_estimate(outcome, mission, belief, here)
    success = judge(outcome, estimate, source, scenario.success_radius_m)
    result = measures(log, mission, outcome=outcome, success=success, estimate_xy=estimate,
                      uncertainty_m=uncertainty, source_xy=source)
    result["start_xy"] = [scenario.start.x_m, scenario.start.y_m]
    return Episode(scenario, strategy, mode, seed, result, log.trajectory, log.detections, mission, world, belief,
                   start_s=start_ticks * world.tick_s)


def run_episode(scenario: Scenario, strategy: str, seed: EpisodeSeed, mode: str = "kinematic") -> dict[str, Any]:
    """The campaign's episode function: one episode's record (measures, trajectory, detections)."""
    return simulate(scenario, strategy, seed, mode).record()


def declaration_waypoints(episode: Episode) -> list[tuple[float, float]]:
    """The waypoints of the declaration ellipse, if one was flown."""
    for d in episode.mission.record:
        if d.behaviour is Behaviour.DECLARATION:
            return list(d.waypoints_m)
    return []
