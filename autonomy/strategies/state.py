"""The state the behaviours share: the blackboard schema and the values stored in it.

Shared state lives on the py_trees blackboard under one namespace per mission (``/osl`` by
default; :data:`KEYS` lists every key with its meaning and initial value); the mission writes the
initial values and removes the keys when it ends, so nothing leaks from one episode to the next.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from autonomy.strategies.moves import Point
from autonomy.strategies.records import Behaviour, Trigger

NAMESPACE = "/osl"


@dataclass(frozen=True)
class Contact:
    """A reading at or above the detection threshold, kept for Memory Recovery."""

    time_s: float
    position_m: Point
    concentration_gpm3: float


@dataclass(frozen=True)
class Plan:
    """The goal being followed: the waypoints of one decision and what may interrupt it."""

    decision: int  # index of the decision in the record
    behaviour: Behaviour
    waypoints_m: tuple[Point, ...]
    issued_s: float
    deadline_s: float  # mission-clock time after which the plan is abandoned
    detected: bool  # contact state when it was decided
    onsets: int  # contact onsets counted when it was decided
    preemptible: bool  # whether a change of detection state may interrupt it


@dataclass(frozen=True)
class Due:
    """A decision is due this tick: why, and the processor time when it was noticed."""

    trigger: Trigger
    cpu_s: float


@dataclass(frozen=True)
class Move:
    """What a decision leaf chose: waypoints, the numbers behind them and, when the leaf labels its
    decisions itself (Fast-Cognitive), the behaviour."""

    waypoints_m: tuple[Point, ...]
    detail: dict[str, float]
    behaviour: Behaviour | None = None


@dataclass(frozen=True)
class BeliefParameters:
    """What the belief tells the decisions: the estimated source, the uncertainty U_t, the standard
    deviations of x_s and y_s, the estimated plume width sigma_y at the agent and the farther of the
    two estimated plume boundaries crosswind of the agent."""

    estimate_m: Point
    uncertainty_m: float
    source_std_m: tuple[float, float]
    plume_width_m: float
    far_edge_m: Point
    far_edge_distance_m: float


KEYS: dict[str, tuple[str, Callable[[], Any]]] = {
    "state/started_s": ("mission-clock time the mission started", lambda: math.nan),
    "state/sample": ("newest sample consumed (Sample) or None", lambda: None),
    "state/evaluated_s": ("time of the newest sample evaluated for detection", lambda: -math.inf),
    "state/concentration_gpm3": ("newest valid reading", lambda: math.nan),
    "state/detected": ("newest valid reading >= tau_d", lambda: False),
    "state/last_detection_s": ("sample time of the newest valid reading >= tau_d", lambda: -math.inf),
    "state/contact": ("in contact with the plume: a detection within the last contact_hold_s", lambda: False),
    "state/onsets": ("number of contact onsets (no contact -> detection)", lambda: 0),
    "state/plume_found": ("a reading has reached tau_d (and the plume was not lost since)", lambda: False),
    "state/memory": ("every detection, as Contact, for Memory Recovery", list),
    "state/revisited": ("memory indices already revisited by Memory Recovery", set),
    "state/due": ("the decision due this tick (Due) or None", lambda: None),
    "state/parameters": ("belief-derived parameters of the decision being taken (BeliefParameters)", lambda: None),
    "state/summary": ("belief summary of the decision being taken", lambda: None),
    "state/policy_action": ("a policy's answer at the decision being taken (Choice or (heading_rad, length_m))",
                            lambda: None),
    "state/crossflow_sign": ("sign of the last crossflow deviation (0: none yet)", lambda: 0),
    "state/u1_m": ("U_t at the first decision after the plume search (alpha = U_t / U_1)", lambda: math.nan),
    "state/declared": ("the declared source position, once declared", lambda: None),
    "state/failure": ("why the mission failed, if it did", lambda: None),
    "plan": ("the goal being followed (Plan) or None", lambda: None),
    "plan_waypoint": ("index of the plan waypoint being flown", lambda: 0),
    "moth/casts": ("Silkworm-Moth cast legs flown since the last surge", lambda: 0),
    "moth/spiral_legs": ("Silkworm-Moth spiral legs flown since the last surge", lambda: 0),
    "weighted/filter": ("Weighted: the contact filter (ContactFilter), made at the first reading", lambda: None),
    "weighted/map": ("Weighted: the map of readings (ReadingMap), made at the first reading", lambda: None),
    "weighted/p_contact": ("Weighted: P(in the plume) after the newest reading", lambda: 0.0),
    "weighted/recovered_cells": ("Weighted: map cells Memory Recovery has already gone back to", set),
    "weighted/withdrawals": ("Weighted: declarations withdrawn because the belief diverged", lambda: 0),
}
