"""The mission loop for a boat on a MAVLink link: the simulated one (``osl sitl``) or the real one.

It ticks the strategy's behaviour tree on the mission clock (the autopilot's time), once per
``tick_period_s``, until the source is declared or found, the tree gives up, a cap is hit, the
autopilot's clock stops advancing (lost link), or the operator interrupts; then it holds the
boat. Everything recorded so far is returned, whatever ended the mission.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autonomy.config import SearchParams, StrategyParams
from autonomy.exclusion import ExclusionZone
from autonomy.mission_log import MissionLog, end_of_search, final_estimate, judge, measures
from autonomy.ports import ConductivitySensor, Sample
from autonomy.routing import RoutedVehicle
from autonomy.strategies.mission import Mission


@dataclass
class FieldResult:
    measures: dict[str, Any]
    log: MissionLog
    mission: Mission
    belief: Any
    zone: ExclusionZone | None
    extra: dict[str, Any] = field(default_factory=dict)


def _wait_for_clock(vehicle: Any, after_s: float, stale_after_wall_s: float, stop: threading.Event) -> bool:
    """Wait (on the wall clock: link-level pacing) until the mission clock passes ``after_s``;
    False if it does not move for ``stale_after_wall_s`` of wall time or ``stop`` is set."""
    deadline = time.monotonic() + stale_after_wall_s
    while vehicle.time_s < after_s:
        if stop.is_set() or time.monotonic() > deadline:
            return False
        stop.wait(0.01)
    return True


def _since(sample: Sample | None, start_s: float) -> Sample | None:
    """The sample stamped on the mission clock (the log's), not the vehicle's."""
    return None if sample is None else Sample(sample.time_s - start_s, sample.concentration_gpm3)


def run_mission(vehicle: Any, sensor: ConductivitySensor, strategy: str, search: SearchParams,
                strategy_params: StrategyParams, belief: Any, *, zone: ExclusionZone | None,
                time_cap_s: float, distance_cap_m: float, source_xy: tuple[float, float] | None = None,
                success_radius_m: float = 5.0, pass_radius_m: float = 1.0, tick_period_s: float = 0.5,
                stale_link_s: float = 5.0, on_tick: Callable[[MissionLog, Mission], None] | None = None,
                stop: threading.Event | None = None) -> FieldResult:
    """Run one search on a connected, armed ``vehicle`` (a Vehicle with ``hold()``)."""
    stop = stop or threading.Event()
    routed = RoutedVehicle(vehicle, zone)
    mission = Mission(strategy, routed, sensor, belief, search, strategy_params, cpu_clock=time.process_time)
    log = MissionLog(search.tau_d_gpm3)
    start_s = vehicle.time_s
    log.observe(0.0, *vehicle.position_m(), None)
    outcome = ""
    next_tick = start_s + tick_period_s
    try:
        while not outcome:
            if not _wait_for_clock(vehicle, next_tick, stale_link_s, stop):
                outcome = "stopped" if stop.is_set() else "lost_link"
                break
            next_tick += tick_period_s
            status = mission.tick()
            x, y = vehicle.position_m()
            log.observe(vehicle.time_s - start_s, x, y, _since(sensor.latest(), start_s))
            if on_tick is not None:
                on_tick(log, mission)
            outcome = end_of_search(status, routed, log, source_xy=source_xy, pass_radius_m=pass_radius_m,
                                    time_cap_s=time_cap_s, distance_cap_m=distance_cap_m)
    except KeyboardInterrupt:
        outcome = "interrupted"
    finally:
        here = routed.zone_goal if outcome == "reached_exclusion" else log.position_m
        mission.stop()
        try:
            vehicle.hold()
        except Exception as exc:  # the link may be gone; what was recorded is still returned
            outcome = outcome or "lost_link"
            log_error = str(exc)
        else:
            log_error = None
    estimate, uncertainty = final_estimate(outcome, mission, belief, here)
    success = judge(outcome, estimate, source_xy, success_radius_m)
    result = measures(log, mission, outcome=outcome, success=success, estimate_xy=estimate,
                      uncertainty_m=uncertainty, source_xy=source_xy)
    if log_error:
        result["hold_error"] = log_error
    return FieldResult(result, log, mission, belief, zone)
