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
sensor port, and ticks the behaviour tree; the mission clock is the world's sim time.

Measures (paper, section 5): success (passed over the source, reached the exclusion circle
around it with a goal inside, or declared it within the success radius); movement time (sim
time), computation time (processor time in the tree: belief updates, metrics, decisions), and
their sum, the total search time; travelled distance; distance to the source at the first
detection and the distance ratio (travelled / that distance); localisation error and
uncertainty at the end; the decision counts of the paper's Table 3.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from autonomy.exclusion import ExclusionZone
from autonomy.ports import Sample
from autonomy.routing import RoutedVehicle
from autonomy.strategies.mission import NEEDS_BELIEF, Mission, MissionStatus
from autonomy.strategies.records import Behaviour
from scenarios.catalog import Scenario
from scenarios.seeding import EpisodeSeed
from sitl.autopilot import Autopilot, FenceCircle
from sitl.kinematic import KinematicAgent
from sitl.probe import ConductivityProbe
from sitl.world import River, World
from vehicle_model import plume as plume_model

MODES = ("kinematic", "dynamic")
RATE_HZ = {"kinematic": 10.0, "dynamic": 100.0}  # world ticks per second (physics)
GUIDANCE_RATE_HZ = 20.0
ROUTING_MARGIN_M = 1.0  # the planner's extra clearance around an exclusion circle
TRAJECTORY_PERIOD_S = 1.0
MAX_DETECTIONS_KEPT = 2000


class SimVehicle:
    """The ``Vehicle`` port over an in-process autopilot (or the kinematic agent)."""

    def __init__(self, world: World, speed_mps: float) -> None:
        self.world = world
        self.autopilot = world.autopilot
        self.speed_mps = speed_mps

    @property
    def time_s(self) -> float:
        return self.world.time_s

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
    river = River(state, gens["plume"], scenario.plume.dt_s)
    start = (scenario.start.x_m, scenario.start.y_m, scenario.start.heading_rad)
    if mode == "kinematic":
        vehicle = KinematicAgent(start=start, rate_hz=RATE_HZ[mode])
    else:
        vehicle = Autopilot(start=start, current_fn=river.current_at, physics_rate_hz=RATE_HZ[mode],
                            guidance_rate_hz=GUIDANCE_RATE_HZ)
    probe = ConductivityProbe(scenario.sensor, gens["sensor"])
    return World(vehicle, river, probe, scenario.sensor.depth_m, RATE_HZ[mode])


def make_belief(scenario: Scenario, rng: np.random.Generator):
    from autonomy.belief.particle_filter import ParticleBelief

    return ParticleBelief(scenario.search, water_depth_m=scenario.domain.depth_m,
                          sensor_depth_m=scenario.sensor.depth_m, source_depth_m=scenario.source.depth_m, rng=rng)


def simulate(scenario: Scenario, strategy: str, seed: EpisodeSeed, mode: str = "kinematic") -> Episode:
    """Run one episode to its end (success, declaration, failure or a cap)."""
    world = build_world(scenario, seed, mode)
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
    vehicle = RoutedVehicle(SimVehicle(world, scenario.search.agent_speed_mps), zone)
    sensor = SimSensor(world.probe)
    belief = make_belief(scenario, gens["filter"]) if strategy in NEEDS_BELIEF else None
    mission = Mission(strategy, vehicle, sensor, belief, scenario.search, scenario.strategy,
                      cpu_clock=time.process_time)

    ticks_per_sample = round(RATE_HZ[mode] / scenario.sensor.rate_hz)
    if ticks_per_sample < 1 or abs(ticks_per_sample - RATE_HZ[mode] / scenario.sensor.rate_hz) > 1e-9:
        raise ValueError(f"{scenario.id}: sensor.rate_hz must divide {RATE_HZ[mode]:g} Hz")
    tau_d = scenario.search.tau_d_gpm3
    x, y = vehicle.position_m()
    travelled = 0.0
    trajectory = [(0.0, x, y)]
    next_traj_t = TRAJECTORY_PERIOD_S
    detections: list[tuple[float, float, float, float]] = []
    first_detection: tuple[float, float, float] | None = None  # time, distance to source, travelled so far
    outcome = ""
    while not outcome:
        world.advance(ticks_per_sample)
        t = world.time_s
        sample = sensor.sample(t)
        status = mission.tick()
        nx, ny = vehicle.position_m()
        travelled += math.hypot(nx - x, ny - y)
        x, y = nx, ny
        if t >= next_traj_t:
            trajectory.append((t, x, y))
            next_traj_t += TRAJECTORY_PERIOD_S
        if sample.concentration_gpm3 >= tau_d:
            detections.append((t, x, y, sample.concentration_gpm3))
            if first_detection is None:
                first_detection = (t, math.dist((x, y), source), travelled)
        if status is MissionStatus.DECLARED:
            outcome = "declared"
        elif status is MissionStatus.FAILED:
            outcome = "tree_failed"
        elif vehicle.reached_zone:
            outcome = "reached_exclusion"
        elif math.dist((x, y), source) <= scenario.source.radius_m:
            outcome = "passed_over"
        elif t >= scenario.caps.time_s:
            outcome = "time_cap"
        elif travelled >= scenario.caps.distance_m:
            outcome = "distance_cap"
    if mission.status is MissionStatus.RUNNING:
        mission.stop()
    if trajectory[-1][0] != world.time_s:
        trajectory.append((world.time_s, x, y))

    here = vehicle.goal if outcome == "reached_exclusion" else (x, y)  # the goal inside the circle
    estimate, uncertainty = _final_estimate(outcome, mission, belief, here)
    error = math.dist(estimate, source)
    success = outcome in ("passed_over", "reached_exclusion") or (
        outcome == "declared" and error <= scenario.success_radius_m)
    counts = mission.record.counts()
    movement_s = world.time_s
    compute_s = mission.compute_s
    measures = {
        "success": success,
        "outcome": outcome,
        "failure": mission.failure,
        "movement_time_s": movement_s,
        "computation_time_s": compute_s,
        "search_time_s": movement_s + compute_s,
        "travelled_distance_m": travelled,
        "first_detection_time_s": None if first_detection is None else first_detection[0],
        "first_detection_distance_m": None if first_detection is None else first_detection[1],
        "distance_ratio": None if first_detection is None or first_detection[1] <= 0
        else travelled / first_detection[1],
        "localisation_error_m": error,
        "localisation_uncertainty_m": uncertainty,
        "estimate_xy": list(estimate),
        "start_xy": [scenario.start.x_m, scenario.start.y_m],
        "source_xy": list(source),
        "detections_n": len(detections),
        "decisions": counts.decisions,
        "behaviour_switches": counts.switches,
        "behaviour_continuations": counts.continuations,
        "crossflow_decisions": counts.crossflow,
        "source_directed_decisions": counts.source_directed,
        "plume_search_legs": counts.plume_search_legs,
        "decisions_by_behaviour": dict(counts.by_behaviour),
        "compute_per_decision_ms": 1e3 * compute_s / max(1, len(mission.record)),
        "ticks": mission.ticks,
    }
    return Episode(scenario, strategy, mode, seed, measures, np.array(trajectory), np.array(detections).reshape(-1, 4),
                   mission, world, belief)


def _final_estimate(outcome: str, mission: Mission, belief: Any, here: tuple[float, float]):
    """Where the search says the source is, and the belief's uncertainty U_t then.

    Declared: the declared point. Passed over: the agent's position (it is at the source). At
    the exclusion circle: the goal inside it that the agent was heading for. Otherwise: the belief's estimate, or the agent's position without one.
    """
    uncertainty = None
    if belief is not None:
        from autonomy.belief import metrics

        uncertainty = float(metrics.uncertainty_m(belief))
    if outcome == "declared" and mission.declared_source_m is not None:
        return tuple(mission.declared_source_m), uncertainty
    if outcome in ("passed_over", "reached_exclusion") or belief is None:
        return here, uncertainty
    from autonomy.belief import metrics

    mean = metrics.estimate_mean(belief)
    return (float(mean[0]), float(mean[1])), uncertainty


def run_episode(scenario: Scenario, strategy: str, seed: EpisodeSeed, mode: str = "kinematic") -> dict[str, Any]:
    """The campaign's episode function: one episode's record (measures, trajectory, detections)."""
    return simulate(scenario, strategy, seed, mode).record()


def declaration_waypoints(episode: Episode) -> list[tuple[float, float]]:
    """The waypoints of the declaration ellipse, if one was flown."""
    for d in episode.mission.record:
        if d.behaviour is Behaviour.DECLARATION:
            return list(d.waypoints_m)
    return []
