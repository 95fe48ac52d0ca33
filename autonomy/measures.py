"""The paper's measures of one search: their one definition (key, label, unit) and their values.

Every table reads :data:`MEASURES`: the paper's Table 2 (:data:`TABLE2`) and Table 3
(:data:`TABLE3`) in ``osl report``, ``osl demo`` and ``osl mission``, the SITL-against-in-process
comparison (:data:`COMPARED`) and ``osl run`` (:data:`SHOWN`). :func:`measures` derives the values
from what a search recorded (``autonomy.mission_log.MissionLog``) and its decision record; a campaign
record is that dict plus the episode's identity.

Definitions (paper, section 5): movement time is the mission-clock time of the search, computation
time the processor time spent in the tree (belief updates, metrics, decisions), their sum the total
search time; the distance ratio is the travelled distance over the straight-line distance from the
first detection to the source; localisation error and uncertainty (U_t) are taken at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from autonomy.mission_log import MissionLog
from autonomy.ports import Point


@dataclass(frozen=True)
class Measure:
    key: str
    label: str  # as the tables print it (the paper's wording)
    unit: str = ""  # "" for counts and ratios
    integer: bool = False

    @property
    def heading(self) -> str:
        """The label with its unit, e.g. ``Total search time (s)``; counts read ``(n)``."""
        unit = self.unit or ("n" if self.integer else "")
        return f"{self.label} ({unit})" if unit else self.label

    def format(self, value: Any) -> str:
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            return "n/a"
        if isinstance(value, bool):
            return "yes" if value else "no"
        if isinstance(value, float):
            return f"{value:.2f}"
        return str(value)


MEASURES: dict[str, Measure] = {m.key: m for m in (
    Measure("success", "Success"),
    Measure("outcome", "Outcome"),
    Measure("search_time_s", "Total search time", "s"),
    Measure("movement_time_s", "Total movement time", "s"),
    Measure("computation_time_s", "Total comput. time", "s"),
    Measure("travelled_distance_m", "Total travel distance", "m"),
    Measure("first_detection_distance_m", "Dist. to source, first detection", "m"),
    Measure("first_detection_time_s", "Time of first detection", "s"),
    Measure("distance_ratio", "Distance ratio"),
    Measure("localisation_error_m", "Localisation error", "m"),
    Measure("localisation_uncertainty_m", "Localisation uncertainty", "m"),
    Measure("decisions", "Total decisions", integer=True),
    Measure("behaviour_switches", "Behavior switches", integer=True),
    Measure("behaviour_continuations", "Behavior continuity", integer=True),
    Measure("crossflow_decisions", "Crossflow decisions", integer=True),
    Measure("source_directed_decisions", "Source directed decisions", integer=True),
    Measure("detections_n", "Detections", integer=True),
    Measure("samples_n", "Samples", integer=True),
    Measure("compute_per_decision_ms", "Comput. time per decision", "ms"),
    Measure("failure", "Failure"),
)}

TABLE2 = ("search_time_s", "travelled_distance_m", "distance_ratio")
"""The paper's Table 2 columns after the success rate (mean ± std over episodes)."""
TABLE3 = ("first_detection_distance_m", "travelled_distance_m", "distance_ratio", "computation_time_s",
          "movement_time_s", "search_time_s", "localisation_error_m", "localisation_uncertainty_m", "decisions",
          "behaviour_switches", "behaviour_continuations", "crossflow_decisions", "source_directed_decisions")
"""The paper's Table 3 rows (min, mean, max over field missions)."""
COMPARED = ("success", "outcome", "search_time_s", "travelled_distance_m", "distance_ratio", "localisation_error_m",
            "first_detection_distance_m", "first_detection_time_s", "decisions", "behaviour_switches",
            "crossflow_decisions", "source_directed_decisions", "detections_n", "samples_n")
"""The rows of the SITL-against-in-process comparison."""
SHOWN = ("success", "outcome", "search_time_s", "movement_time_s", "computation_time_s", "travelled_distance_m",
         "first_detection_distance_m", "distance_ratio", "localisation_error_m", "localisation_uncertainty_m",
         "decisions", "behaviour_switches", "behaviour_continuations", "crossflow_decisions",
         "source_directed_decisions", "compute_per_decision_ms", "failure")
"""What ``osl run`` prints for one episode."""


def measures(log: MissionLog, mission: Any, *, outcome: str, success: bool | None, estimate_xy: Point,
             uncertainty_m: float | None, source_xy: Point | None) -> dict[str, Any]:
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
        "outcome": str(outcome),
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
