"""The one search loop: tick the strategy's tree on the ports until the end-of-search rule.

Every way of flying a search runs this loop: the in-process episode (``scenarios.episode``: the
world stepped one sensor period per tick, the mission clock its sim time) and the boat app
(``autonomy.app``: MAVSDK and the probe, the mission clock the autopilot's). What differs is only
``wait``, the caller's way of letting the mission clock reach the next tick (stepping the world, or
waiting on the link), and what it may report instead (the link lost, the operator's stop).

Each tick: take every reading the probe port has received since the last tick and read the
vehicle's clock and position, once (:class:`autonomy.tick_inputs.TickView`: the tree sees those
values for the whole tick, and they are recorded for ``osl replay``), follow the exclusion route
(:meth:`RoutedVehicle.follow`), tick the tree (its Sensing updates the belief with every reading, at
the position where it arrived), log the tick's position and every reading on the mission clock (time
since the search started), and apply the end-of-search rule (:func:`end_of_search`). At the end the
boat holds, and the paper's measures are derived from the log and the decision record
(:func:`autonomy.measures.measures`).
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autonomy.config import Caps, SearchParams, StrategyParams
from autonomy.exclusion import ExclusionZone
from autonomy.measures import measures
from autonomy.mission_log import MissionLog
from autonomy.ports import ConductivitySensor, Point, Sample, Vehicle
from autonomy.routing import RoutedVehicle
from autonomy.strategies.mission import NAMESPACE, Mission, MissionStatus
from autonomy.tick_inputs import TickInputs, TickView


class Outcome(enum.StrEnum):
    """How a search ended. Success is judged from it (:func:`judge`)."""

    DECLARED = "declared"  # the tree declared a source position
    TREE_FAILED = "tree_failed"  # no behaviour could act (e.g. no new sample for too long)
    REACHED_EXCLUSION = "reached_exclusion"  # arrived at the exclusion circle with a goal inside it
    PASSED_OVER = "passed_over"  # within the pass radius of the (known) source
    TIME_CAP = "time_cap"
    DISTANCE_CAP = "distance_cap"
    LOST_LINK = "lost_link"  # the mission clock stopped (``wait`` said so)
    STOPPED = "stopped"  # the operator's stop (SIGTERM)
    INTERRUPTED = "interrupted"  # Ctrl-C

    @property
    def found(self) -> bool:
        """The search ended at the source without a declaration to judge."""
        return self in (Outcome.PASSED_OVER, Outcome.REACHED_EXCLUSION)


@dataclass(frozen=True)
class Truth:
    """Where the source really is, when the search is scored against it (simulation, or a field
    trial with a known release point)."""

    source_xy: Point
    pass_radius_m: float  # passing within this distance of the source finds it
    success_radius_m: float  # a declaration within this distance of the source succeeds


@dataclass
class SearchResult:
    outcome: Outcome
    measures: dict[str, Any]
    log: MissionLog
    mission: Mission
    belief: Any
    zone: ExclusionZone | None
    routed: RoutedVehicle
    inputs: TickInputs  # what the tree saw at each tick, for a replay (autonomy.replay)
    extra: dict[str, Any] = field(default_factory=dict)
    ended_s: float = math.nan  # the vehicle's clock when the search took the probe's readings for the last time


Wait = Callable[[float], Outcome | None]
"""``wait(until_s)``: return once the vehicle's clock has reached ``until_s`` (None), or the reason
it will not (an :class:`Outcome`, e.g. LOST_LINK or STOPPED)."""


class Search:
    """One search, tick by tick: what :func:`run_search` loops over, and what a caller that steps
    several searches in one world (``scenarios.episode.simulate_together``) drives itself.

    ``Search(...)`` starts the search at the vehicle's current time; :meth:`tick` runs one tick (once
    the mission clock has reached :attr:`next_tick_s`) and returns how the search ended, or None;
    :meth:`finish` stops the tree, holds the boat and derives the measures.
    """

    def __init__(self, vehicle: Vehicle, sensor: ConductivitySensor, strategy: str, search: SearchParams,
                 strategy_params: StrategyParams, belief: Any, *, zone: ExclusionZone | None, tick_period_s: float,
                 caps: Caps, truth: Truth | None = None, trajectory_period_s: float = 1.0,
                 on_tick: Callable[[MissionLog, Mission], None] | None = None, namespace: str = NAMESPACE,
                 policy: Callable[[Any], Any] | None = None, inputs: TickInputs | None = None) -> None:
        self.belief = belief
        self.caps, self.truth, self.on_tick = caps, truth, on_tick
        self.tick_period_s = tick_period_s
        self.inputs = TickInputs() if inputs is None else inputs  # appended to: what the tree saw, tick by tick
        self.view = TickView(vehicle, sensor, self.inputs)  # what the tree sees: read once per tick
        self.routed = RoutedVehicle(self.view, zone)
        self.mission = Mission(strategy, self.routed, self.view, belief, search, strategy_params, cpu_clock=cpu_clock,
                               namespace=namespace, policy=policy)
        self.log = MissionLog(search.tau_d_gpm3, trajectory_period_s)
        self.start_s = self.view.time_s
        self.next_tick_s = self.start_s + tick_period_s
        self.log.observe(0.0, *self.view.position_m())

    def tick(self) -> Outcome | None:
        """One tick: read the ports, follow the route, tick the tree, log, apply the end-of-search rule."""
        self.next_tick_s += self.tick_period_s
        fresh = self.view.refresh()
        self.routed.follow()
        status = self.mission.tick()
        v = self.view
        self.log.observe(v.time_s - self.start_s, *v.position_m(), [_on_mission_clock(s, self.start_s) for s in fresh])
        if self.on_tick is not None:
            self.on_tick(self.log, self.mission)
        return end_of_search(status, self.routed, self.log, self.caps, self.truth)

    def finish(self, outcome: Outcome) -> SearchResult:
        """Log the readings that arrived after the last tick took them (a command can hold a tick up for
        seconds on a bad link; a pause for the link lasts until it returns or the search gives up), stop
        the tree, hold the boat, and the measures of everything recorded."""
        ended_s = self.view.vehicle.time_s
        self.log.record([_on_mission_clock(s, self.start_s) for s in self.view.sensor.drain()])
        hold_error = _stop(self.mission, self.routed)
        here = self.routed.zone_goal if outcome is Outcome.REACHED_EXCLUSION else self.log.position_m
        estimate, uncertainty = final_estimate(outcome, self.mission, self.belief, here)
        success = judge(outcome, estimate, self.truth)
        result = measures(self.log, self.mission, outcome=outcome, success=success, estimate_xy=estimate,
                          uncertainty_m=uncertainty, source_xy=None if self.truth is None else self.truth.source_xy)
        if hold_error:
            result["hold_error"] = hold_error
        return SearchResult(outcome, result, self.log, self.mission, self.belief, self.routed.zone, self.routed,
                            self.inputs, ended_s=ended_s)


def run_search(vehicle: Vehicle, sensor: ConductivitySensor, strategy: str, search: SearchParams,
               strategy_params: StrategyParams, belief: Any, *, wait: Wait, **options: Any) -> SearchResult:
    """Fly one search with ``strategy`` on a connected, armed ``vehicle`` to its end (``options``:
    those of :class:`Search`; ``zone``, ``tick_period_s`` and ``caps`` are required).

    The mission clock is ``vehicle.time_s`` minus its value now; samples are logged on it. Whatever
    ends the search the mission stops and the boat is told to hold; on Ctrl-C the measures are those
    of everything recorded until then; any other exception propagates after the hold.
    """
    run = Search(vehicle, sensor, strategy, search, strategy_params, belief, **options)
    outcome: Outcome | None = None
    try:
        while outcome is None:
            outcome = wait(run.next_tick_s) or run.tick()
    except KeyboardInterrupt:
        outcome = Outcome.INTERRUPTED
    except BaseException:
        _stop(run.mission, run.routed)
        raise
    return run.finish(outcome)


def _on_mission_clock(sample: Sample, start_s: float) -> Sample:
    return Sample(sample.time_s - start_s, sample.concentration_gpm3, sample.position_m)


def _stop(mission: Mission, routed: RoutedVehicle) -> str | None:
    """End the tree and hold the boat; the hold's error, if the link is gone."""
    mission.stop()
    try:
        routed.hold()
    except Exception as exc:  # the link may be gone; what was recorded is still returned
        return str(exc)
    return None


def end_of_search(status: MissionStatus, routed: RoutedVehicle, log: MissionLog, caps: Caps,
                  truth: Truth | None) -> Outcome | None:
    """Why the search ends after this tick (None while it goes on): the tree declared or gave up, the
    boat reached the exclusion circle with a goal inside it, it passed over the (known) source, or a
    cap was hit."""
    if status is MissionStatus.DECLARED:
        return Outcome.DECLARED
    if status is MissionStatus.FAILED:
        return Outcome.TREE_FAILED
    if routed.reached_zone:
        return Outcome.REACHED_EXCLUSION
    here = log.position_m
    if truth is not None and here is not None and math.dist(here, truth.source_xy) <= truth.pass_radius_m:
        return Outcome.PASSED_OVER
    if log.time_s >= caps.time_s:
        return Outcome.TIME_CAP
    if log.travelled_m >= caps.distance_m:
        return Outcome.DISTANCE_CAP
    return None


def final_estimate(outcome: Outcome, mission: Mission, belief: Any, here: Point | None) -> tuple[Point, float | None]:
    """Where the search says the source is, and the belief's uncertainty U_t then.

    Declared: the declared point. Passed over or arrived at the exclusion circle: ``here`` (the
    agent's position, or the goal inside the circle it was heading for). Otherwise the belief's
    weighted-mean estimate, or ``here`` without a belief.
    """
    uncertainty = mean = None
    if belief is not None:
        from autonomy.belief import metrics

        uncertainty = float(metrics.uncertainty_m(belief))
        mean = metrics.estimate_mean(belief)
    here = (math.nan, math.nan) if here is None else here
    if outcome is Outcome.DECLARED and mission.declared_source_m is not None:
        x, y = mission.declared_source_m
        return (float(x), float(y)), uncertainty
    if outcome.found or mean is None:
        return (float(here[0]), float(here[1])), uncertainty
    return (float(mean[0]), float(mean[1])), uncertainty


def judge(outcome: Outcome, estimate_xy: Point, truth: Truth | None) -> bool | None:
    """Success as the paper counts it; None when a declaration cannot be judged (source unknown)."""
    if outcome.found:
        return True
    if truth is None:
        return None
    return outcome is Outcome.DECLARED and math.dist(estimate_xy, truth.source_xy) <= truth.success_radius_m


def cpu_clock() -> float:
    """The processor time the paper's computation time is measured on."""
    return time.process_time()
