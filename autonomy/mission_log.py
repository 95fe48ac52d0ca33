"""What a search records as it runs, and the paper's measures derived from it.

Shared by the in-process episodes and the MAVSDK field/SITL mission, so both report the same
numbers the same way: travelled distance, distance to the source at the first detection and the
distance ratio (travelled / that distance), movement, computation and total search time,
localisation error and uncertainty, and the decision counts of the paper's Table 3.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from autonomy.ports import Sample


class MissionLog:
    """Fed once per tick with the time, the position and the newest sample."""

    def __init__(self, tau_d_gpm3: float, trajectory_period_s: float = 1.0) -> None:
        self.tau_d_gpm3 = tau_d_gpm3
        self.period_s = trajectory_period_s
        self.travelled_m = 0.0
        self._trajectory: list[tuple[float, float, float]] = []
        self._samples: list[tuple[float, float, float, float]] = []
        self._last_sample_t = -math.inf
        self._next_t = -math.inf
        self.first_detection: tuple[float, float, float] | None = None  # time_s, x_m, y_m
        self.first_detection_travelled_m: float | None = None
        self._here: tuple[float, float, float] | None = None

    def observe(self, time_s: float, x_m: float, y_m: float, sample: Sample | None) -> None:
        if self._here is not None:
            self.travelled_m += math.hypot(x_m - self._here[1], y_m - self._here[2])
        self._here = (time_s, x_m, y_m)
        if time_s >= self._next_t:
            self._trajectory.append(self._here)
            self._next_t = time_s + self.period_s
        if sample is not None and sample.time_s > self._last_sample_t:
            self._last_sample_t = sample.time_s
            c = sample.concentration_gpm3
            self._samples.append((sample.time_s, x_m, y_m, c))
            if c >= self.tau_d_gpm3 and self.first_detection is None:
                self.first_detection = (sample.time_s, x_m, y_m)
                self.first_detection_travelled_m = self.travelled_m

    @property
    def position_m(self) -> tuple[float, float] | None:
        return None if self._here is None else self._here[1:]

    @property
    def time_s(self) -> float:
        return 0.0 if self._here is None else self._here[0]

    @property
    def trajectory(self) -> np.ndarray:
        """(n, 3): time_s, x_m, y_m every ``trajectory_period_s``, and the last position."""
        rows = list(self._trajectory)
        if self._here is not None and (not rows or rows[-1] != self._here):
            rows.append(self._here)
        return np.array(rows, dtype=float).reshape(-1, 3)

    @property
    def samples(self) -> np.ndarray:
        """(n, 4): time_s, x_m, y_m, concentration_gpm3 of every sample."""
        return np.array(self._samples, dtype=float).reshape(-1, 4)

    @property
    def detections(self) -> np.ndarray:
        s = self.samples
        return s[s[:, 3] >= self.tau_d_gpm3]


def measures(log: MissionLog, mission: Any, *, outcome: str, success: bool | None, estimate_xy: tuple[float, float],
             uncertainty_m: float | None, source_xy: tuple[float, float] | None) -> dict[str, Any]:
    """The paper's measures of one search. ``source_xy`` (the truth) may be unknown (None):
    then the measures that need it are None."""
    counts = mission.record.counts()
    movement_s = log.time_s
    compute_s = mission.compute_s
    first = log.first_detection
    first_distance = None if first is None or source_xy is None else math.dist(first[1:], source_xy)
    error = None if source_xy is None else math.dist(estimate_xy, source_xy)
    return {
        "success": success,
        "outcome": outcome,
        "failure": mission.failure,
        "movement_time_s": movement_s,
        "computation_time_s": compute_s,
        "search_time_s": movement_s + compute_s,
        "travelled_distance_m": log.travelled_m,
        "first_detection_time_s": None if first is None else first[0],
        "first_detection_distance_m": first_distance,
        "distance_ratio": None if not first_distance else log.travelled_m / first_distance,
        "localisation_error_m": error,
        "localisation_uncertainty_m": uncertainty_m,
        "estimate_xy": [float(estimate_xy[0]), float(estimate_xy[1])],
        "source_xy": None if source_xy is None else [float(source_xy[0]), float(source_xy[1])],
        "samples_n": len(log.samples),
        "detections_n": len(log.detections),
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


def final_estimate(outcome: str, mission: Any, belief: Any, here: tuple[float, float]
                   ) -> tuple[tuple[float, float], float | None]:
    """Where the search says the source is, and the belief's uncertainty U_t then.

    Declared: the declared point. Passed over or arrived at the exclusion circle: ``here`` (the
    caller passes the agent's position, or the goal inside the circle it was heading for).
    Otherwise the belief's weighted-mean estimate, or ``here`` without a belief.
    """
    uncertainty = None
    mean = None
    if belief is not None:
        from autonomy.belief import metrics

        uncertainty = float(metrics.uncertainty_m(belief))
        mean = metrics.estimate_mean(belief)
    if outcome == "declared" and mission.declared_source_m is not None:
        x, y = mission.declared_source_m
        return (float(x), float(y)), uncertainty
    if outcome in ("passed_over", "reached_exclusion") or mean is None:
        return (float(here[0]), float(here[1])), uncertainty
    return (float(mean[0]), float(mean[1])), uncertainty


def end_of_search(status: Any, routed: Any, log: MissionLog, *, source_xy: tuple[float, float] | None,
                  pass_radius_m: float, time_cap_s: float, distance_cap_m: float) -> str:
    """Why the search ends after this tick ('' while it goes on): the tree declared or gave up, the
    boat reached the exclusion circle with a goal inside it, it passed over the (known) source, or a
    cap was hit."""
    from autonomy.strategies.mission import MissionStatus

    if status is MissionStatus.DECLARED:
        return "declared"
    if status is MissionStatus.FAILED:
        return "tree_failed"
    if routed.reached_zone:
        return "reached_exclusion"
    here = log.position_m
    if source_xy is not None and here is not None and math.dist(here, source_xy) <= pass_radius_m:
        return "passed_over"
    if log.time_s >= time_cap_s:
        return "time_cap"
    if log.travelled_m >= distance_cap_m:
        return "distance_cap"
    return ""


def judge(outcome: str, estimate_xy: tuple[float, float], source_xy: tuple[float, float] | None,
          success_radius_m: float) -> bool | None:
    """Success as the paper counts it; None when a declaration cannot be judged (source unknown)."""
    if outcome in ("passed_over", "reached_exclusion"):
        return True
    if source_xy is None:
        return None
    return outcome == "declared" and math.dist(estimate_xy, source_xy) <= success_radius_m
