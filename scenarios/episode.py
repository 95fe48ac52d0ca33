"""One episode: a scenario, a strategy, a seed and a mode -> the paper's measures.

Modes (``design.md``):

- ``kinematic``: the paper's simulations — a point agent moving straight to each goal at the
  search speed (``sitl.kinematic.KinematicAgent``);
- ``dynamic``: the hull, the two T200 thrusters, the river current and the autopilot core
  (``sitl.autopilot.Autopilot``), stepped in-process with no sockets.

Both use the same world as ``osl sitl`` (``scenarios.worlds.build_world``: the Farrell plume and
its flow, the conductivity probe with its lag, noise and quantisation) and the same search runner as
a field mission (``autonomy.search.run_search`` over the ``Vehicle`` and ``ConductivitySensor``
ports). This module only builds the world and paces its clock: before each tick the world advances
by one sensor period and the probe's reading goes to the sensor port; the mission clock is the
world's sim time since the mission started (arming).

``start_s`` lets the world run before the mission starts, as the SITL's does while MAVSDK
connects, checks health, uploads the fence and arms (15-18 s of sim time at 10x): the river and
the plume evolve, the disarmed boat lies moored at its start pose (no current, no thrust), and
the probe is read once per sensor period as the SITL's EZO board streams from boot. The
measures' times count from the mission start, as a SITL mission's do.

The measures are the paper's (``autonomy.measures``), judged against the scenario's source.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from autonomy.exclusion import ExclusionZone
from autonomy.field import Probe
from autonomy.ports import Point, Sample, at_goal
from autonomy.search import Outcome, Search, SearchResult, Truth
from autonomy.seeding import EpisodeSeed
from autonomy.strategies.mission import NAMESPACE, Mission, needs_belief
from autonomy.strategies.records import Behaviour
from scenarios.catalog import Scenario
from scenarios.worlds import MODES, PHYSICS_RATE_HZ, build_river, build_world, check_mode
from sitl.autopilot import FenceCircle
from sitl.kinematic import KinematicAgent
from sitl.probe import ConductivityProbe
from sitl.world import World

ROUTING_MARGIN_M = 1.0  # the planner's extra clearance around an exclusion circle
TRAJECTORY_PERIOD_S = 1.0
MAX_DETECTIONS_KEPT = 2000
__all__ = ["MODES", "Episode", "simulate", "simulate_together", "run_episode", "run_episodes", "SimVehicle",
           "SimSensor", "declaration_waypoints"]


class SimVehicle:
    """The ``Vehicle`` port over an in-process autopilot (or the kinematic agent)."""

    def __init__(self, world: World, speed_mps: float, start_ticks: int = 0) -> None:
        self.world = world
        self.autopilot = world.autopilot
        self.speed_mps = speed_mps
        self.start_ticks = start_ticks
        self.goal: Point | None = None
        # the paper's point agent lands on its goals; the autopilot accepts within NAV_ACC_RAD
        kinematic = isinstance(self.autopilot, KinematicAgent)
        self.acceptance_radius_m = 0.0 if kinematic else self.autopilot.get_param("NAV_ACC_RAD")

    @property
    def time_s(self) -> float:
        """The mission clock: sim time since the mission started."""
        return (self.world.ticks - self.start_ticks) * self.world.tick_s

    def position_m(self) -> Point:
        st = self.autopilot.status()
        return (st.x_m, st.y_m)

    def heading_rad(self) -> float:
        return self.autopilot.status().heading_rad

    def goto(self, x_m: float, y_m: float) -> None:
        ack = self.autopilot.reposition(x_m, y_m, self.speed_mps)
        if not ack.ok:
            raise RuntimeError(f"reposition to ({x_m:.1f}, {y_m:.1f}) refused: {ack.reason}")
        self.goal = (x_m, y_m)

    def goal_reached(self) -> bool:
        return at_goal(self.position_m(), self.goal, self.acceptance_radius_m)

    def hold(self) -> None:
        self.autopilot.hold()
        self.goal = None


class SimSensor:
    """The ``ConductivitySensor`` port over the probe: one reading per sensor period, as the
    sensor board sends them, converted with the field's calibration to concentration above the
    baseline (clipped at zero, as the field port does)."""

    def __init__(self, probe: ConductivityProbe, calibration: Probe) -> None:
        self.probe = probe
        self.calibration = calibration
        self._latest: Sample | None = None
        self._fresh: list[Sample] = []

    def sample(self, time_s: float) -> Sample:
        reading = self.probe.read()
        self._latest = Sample(time_s, max(0.0, self.calibration.concentration_gpm3(reading)))
        self._fresh.append(self._latest)
        return self._latest

    def latest(self) -> Sample | None:
        return self._latest

    def drain(self) -> list[Sample]:
        taken, self._fresh = self._fresh, []
        return taken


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
    result: SearchResult | None = None

    @property
    def outcome(self) -> Outcome:
        return Outcome(self.measures["outcome"])

    def record(self) -> dict[str, Any]:
        """The campaign record: measures, trajectory and detections as plain lists, and the decisions
        (exact: ``osl replay`` compares a replay with them)."""
        return {**self.measures, "trajectory": np.round(self.trajectory, 2).tolist(),
                "detections": np.round(self.detections[:MAX_DETECTIONS_KEPT], 3).tolist(),
                "decision_log": [d.row() for d in self.mission.record]}


def _start_ticks(start_s: float, rate_hz: float) -> int:
    if isinstance(start_s, bool) or not isinstance(start_s, numbers.Real) or not math.isfinite(start_s) \
            or start_s < 0:
        raise ValueError(f"start_s must be a finite number of seconds >= 0, got {start_s!r}")
    return round(start_s * rate_hz)


def simulate(scenario: Scenario, strategy: str, seed: EpisodeSeed, mode: str = "kinematic", *,
             start_s: float = 0.0, policy: Callable[[Any], Any] | None = None, namespace: str = NAMESPACE) -> Episode:
    """Run one episode to its end (success, declaration, failure or a cap). The mission starts
    (fence, arming) after ``start_s`` of sim time (rounded to the physics tick) of the world
    running with the boat moored; the measures' times count from then. ``policy``: the callable of a
    ``policy:...`` strategy, when the caller holds it (the Gymnasium environment); ``namespace``: the
    mission's blackboard namespace (episodes run side by side in one process need distinct ones)."""
    return simulate_together(scenario, (strategy,), seed, mode, start_s=start_s, policy=policy, namespace=namespace)[0]


def simulate_together(scenario: Scenario, strategies: Sequence[str], seed: EpisodeSeed, mode: str = "kinematic", *,
                      start_s: float = 0.0, policy: Callable[[Any], Any] | None = None,
                      namespace: str = NAMESPACE) -> list[Episode]:
    """The episodes of several strategies on one seed, in one shared river: nothing a boat does
    changes the plume or the current, so the river is built (spun up) and stepped once for all, and
    each boat, its probe and its belief keep the streams they would have alone. Each episode is the one
    :func:`simulate` gives for that strategy, bit for bit (``tests/scenarios/test_episode.py``). If
    anything raises on the way, the missions started release their blackboards first."""
    check_mode(mode)
    if not strategies:
        raise ValueError("simulate_together needs at least one strategy")
    rate_hz = PHYSICS_RATE_HZ[mode]
    start_ticks = _start_ticks(start_s, rate_hz)
    ticks_per_sample = round(rate_hz / scenario.field.probe.rate_hz)
    if ticks_per_sample < 1 or abs(ticks_per_sample - rate_hz / scenario.field.probe.rate_hz) > 1e-9:
        raise ValueError(f"{scenario.id}: probe.rate_hz must divide {rate_hz:g} Hz")
    river = build_river(scenario, seed)
    boats = [_Boat(scenario, strategy, seed, mode, build_world(scenario, seed, mode, river=river), start_ticks,
                   namespace=f"{namespace.rstrip('/')}/{i}" if len(strategies) > 1 else namespace, policy=policy)
             for i, strategy in enumerate(strategies)]
    try:
        for _ in range(start_ticks // ticks_per_sample):  # the world runs with the boats moored
            _in_step(boats, ticks_per_sample)
            for boat in boats:
                boat.world.probe.read()  # nobody listens yet, but the reading draws the sensor noise
        _in_step(boats, start_ticks % ticks_per_sample)
        for boat in boats:
            boat.start()
        running = list(boats)
        while running:
            _in_step(running, ticks_per_sample)
            for boat in running:
                boat.sensor.sample(boat.vehicle.time_s)
                boat.outcome = boat.search.tick()
            running = [boat for boat in running if boat.outcome is None]
    except BaseException:
        for boat in boats:
            if hasattr(boat, "search"):
                boat.search.mission.close()
        raise
    return [boat.episode() for boat in boats]


def _in_step(boats: Sequence[_Boat], ticks: int) -> None:
    """Advance the boats' worlds ``ticks`` physics ticks in lockstep, as ``World.advance`` does one:
    every boat moves in the river as it is, then the shared river steps and every probe reads it."""
    while ticks > 0:
        n = boats[0].world.ticks_to_plume_step(ticks)
        for boat in boats:
            boat.world.move(n)
        for boat in boats:
            boat.world.river_step()
        ticks -= n


class _Boat:
    """One strategy's boat, probe, belief and search in a (possibly shared) river."""

    def __init__(self, scenario: Scenario, strategy: str, seed: EpisodeSeed, mode: str, world: World,
                 start_ticks: int, namespace: str, policy: Callable[[Any], Any] | None = None) -> None:
        self.scenario, self.strategy, self.seed, self.mode, self.world = scenario, strategy, seed, mode, world
        self.start_ticks, self.namespace, self.policy = start_ticks, namespace, policy
        self.outcome: Outcome | None = None

    def start(self) -> None:
        """Fence, arm, and start the search (at the world's current time)."""
        scenario, world = self.scenario, self.world
        zone = None
        if scenario.platform is not None:
            p = scenario.platform
            ack = world.autopilot.upload_fence([FenceCircle(p.x_m, p.y_m, p.radius_m)])
            if not ack.ok:
                raise RuntimeError(f"fence upload refused: {ack.reason}")
            zone = ExclusionZone(p.x_m, p.y_m, p.radius_m, margin_m=ROUTING_MARGIN_M)
        ack = world.autopilot.arm()
        if not ack.ok:
            raise RuntimeError(f"arming refused: {ack.reason}")
        self.vehicle = SimVehicle(world, scenario.search.agent_speed_mps, self.start_ticks)
        self.sensor = SimSensor(world.probe, scenario.field.probe)
        self.belief = scenario.field.make_belief(self.seed.generator("filter")) \
            if needs_belief(self.strategy) else None
        truth = Truth((scenario.source.x_m, scenario.source.y_m), scenario.field.pass_radius_m,
                      scenario.success_radius_m)
        self.search = Search(self.vehicle, self.sensor, self.strategy, scenario.search, scenario.strategy, self.belief,
                             zone=zone, tick_period_s=1.0 / scenario.field.probe.rate_hz, caps=scenario.caps,
                             truth=truth, trajectory_period_s=TRAJECTORY_PERIOD_S, namespace=self.namespace,
                             policy=self.policy)

    def episode(self) -> Episode:
        result = self.search.finish(self.outcome)
        result.measures["start_xy"] = [self.scenario.start.x_m, self.scenario.start.y_m]
        log = result.log
        return Episode(self.scenario, self.strategy, self.mode, self.seed, result.measures, log.trajectory,
                       log.detections, result.mission, self.world, self.belief,
                       start_s=self.start_ticks * self.world.tick_s, result=result)


def run_episode(scenario: Scenario, strategy: str, seed: EpisodeSeed, mode: str = "kinematic") -> dict[str, Any]:
    """One episode's record (measures, trajectory, detections)."""
    return simulate(scenario, strategy, seed, mode).record()


def run_episodes(scenario: Scenario, strategies: Sequence[str], seed: EpisodeSeed, mode: str = "kinematic"
                 ) -> list[dict[str, Any]]:
    """The campaign's episode function: the records of ``strategies`` on one seed, in one shared river."""
    return [episode.record() for episode in simulate_together(scenario, strategies, seed, mode)]


def declaration_waypoints(episode: Episode) -> list[Point]:
    """The waypoints of the declaration ellipse, if one was flown."""
    for d in episode.mission.record:
        if d.behaviour is Behaviour.DECLARATION:
            return list(d.waypoints_m)
    return []
