"""The py_trees behaviours every strategy is built from, and the state they share.

Lifecycle (py_trees): configuration in ``__init__`` (so ``osl tree`` renders a tree with no boat),
ports in ``setup(**kwargs)`` (``helm``, ``sensor``, ``belief``, ``record``, ``cpu_clock``), a goal
sent when a move starts, a non-blocking ``update`` and the move cancelled in ``terminate``.

Shared state lives on the py_trees blackboard under one namespace per mission (``/osl`` by
default; :data:`KEYS` lists every key with its meaning and initial value); the mission writes the
initial values and removes the keys when it ends, so nothing leaks from one episode to the next.

Time is the mission clock only (``Vehicle.time_s``): every goal carries a time budget (its travel
time at the agent speed times ``move_timeout_factor`` plus ``move_timeout_margin_s``) after which it
is abandoned, and the mission fails when the sensor has sent nothing new for ``sensor_timeout_s``.
py_trees' own timers read the wall clock and are not used.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import py_trees
from py_trees.common import Access, Status

from autonomy.belief import metrics
from autonomy.config import SearchParams, StrategyParams
from autonomy.ports import ConductivitySensor, Sample, Vehicle
from autonomy.strategies import moves
from autonomy.strategies.moves import Point
from autonomy.strategies.records import Behaviour, DecisionRecord, Declaration, Trigger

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
    "state/plume_found": ("a reading has reached tau_d", lambda: False),
    "state/memory": ("every detection, as Contact, for Memory Recovery", list),
    "state/revisited": ("memory indices already revisited by Memory Recovery", set),
    "state/due": ("the decision due this tick (Due) or None", lambda: None),
    "state/parameters": ("belief-derived parameters of the decision being taken (BeliefParameters)", lambda: None),
    "state/summary": ("belief summary of the decision being taken", lambda: None),
    "state/crossflow_sign": ("sign of the last crossflow deviation (0: none yet)", lambda: 0),
    "state/u1_m": ("U_t at the first decision after the plume search (alpha = U_t / U_1)", lambda: math.nan),
    "state/declared": ("the declared source position, once declared", lambda: None),
    "state/failure": ("why the mission failed, if it did", lambda: None),
    "plan": ("the goal being followed (Plan) or None", lambda: None),
    "plan_waypoint": ("index of the plan waypoint being flown", lambda: 0),
    "moth/casts": ("Silkworm-Moth cast legs flown since the last surge", lambda: 0),
    "moth/spiral_legs": ("Silkworm-Moth spiral legs flown since the last surge", lambda: 0),
}


class Helm:
    """The one place behaviours command the vehicle.

    A goal goes out at once; a cancel is held until the end of the tick and dropped if another
    behaviour sends a goal in the same tick, so a move pre-empted by a new decision never stops the
    boat in between. Sending the goal already being followed again is a no-op.
    """

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.goal_m: Point | None = None
        self._cancel_pending = False

    @property
    def time_s(self) -> float:
        return self.vehicle.time_s

    def position_m(self) -> Point:
        x, y = self.vehicle.position_m()
        return (float(x), float(y))

    def goto(self, goal_m: Point) -> None:
        self._cancel_pending = False
        if goal_m != self.goal_m:
            self.vehicle.goto(float(goal_m[0]), float(goal_m[1]))
            self.goal_m = goal_m

    def goal_reached(self) -> bool:
        return self.goal_m is not None and self.vehicle.goal_reached()

    def cancel(self) -> None:
        if self.goal_m is not None:
            self._cancel_pending = True

    def end_tick(self) -> None:
        if self._cancel_pending:
            self.vehicle.hold()
            self.goal_m = None
            self._cancel_pending = False


class OslBehaviour(py_trees.behaviour.Behaviour):
    """A behaviour with a namespaced blackboard client and the ports it names in ``PORTS``."""

    READS: tuple[str, ...] = ()
    WRITES: tuple[str, ...] = ()
    PORTS: tuple[str, ...] = ("helm",)

    def __init__(self, name: str, *, namespace: str = NAMESPACE) -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name, namespace=namespace)
        for key in set(self.READS) - set(self.WRITES):
            self.bb.register_key(key, access=Access.READ)
        for key in self.WRITES:
            self.bb.register_key(key, access=Access.WRITE)

    def setup(self, **kwargs: Any) -> None:
        for port in self.PORTS:
            if kwargs.get(port) is None:
                raise ValueError(f"{self.name} ({type(self).__name__}) needs setup({port}=...)")
            setattr(self, port, kwargs[port])


class Condition(OslBehaviour):
    """SUCCESS when :meth:`check` holds, FAILURE otherwise."""

    def check(self) -> bool:
        raise NotImplementedError

    def update(self) -> Status:
        return Status.SUCCESS if self.check() else Status.FAILURE


# --------------------------------------------------------------------------- sensing


class Sensing(OslBehaviour):
    """Takes the newest conductivity sample and, if there is a belief, updates it at the agent's
    position. Each sample is consumed once, however many Sensing nodes the tree holds. FAILURE when
    no new sample has come for ``sensor_timeout_s`` of mission time."""

    READS = ("state/started_s",)
    WRITES = ("state/sample", "state/failure")
    PORTS = ("helm", "sensor")

    def __init__(self, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Sensing", namespace=namespace)
        self.timeout_s = params.sensor_timeout_s
        self.belief: Any = None
        self.sensor: ConductivitySensor

    def setup(self, **kwargs: Any) -> None:
        super().setup(**kwargs)
        self.belief = kwargs.get("belief")

    def update(self) -> Status:
        now = self.helm.time_s
        last: Sample | None = self.bb.get("state/sample")
        sample = self.sensor.latest()
        if sample is not None and (last is None or sample.time_s > last.time_s):
            self.bb.set("state/sample", sample)
            if self.belief is not None:
                x, y = self.helm.position_m()
                self.belief.update(x, y, sample.concentration_gpm3)
            last = sample
        since = last.time_s if last is not None else self.bb.get("state/started_s")
        if now - since > self.timeout_s:
            self.bb.set("state/failure", f"no new conductivity sample for {now - since:.1f} s "
                                         f"(sensor_timeout_s = {self.timeout_s:g})")
            return Status.FAILURE
        self.feedback_message = "no sample yet" if last is None else f"c = {last.concentration_gpm3:.3g} g/m^3"
        return Status.SUCCESS


class EvaluatingOdourState(OslBehaviour):
    """Detection state c_t >= tau_d of the newest valid reading, and the contact state the decisions
    use: in contact while the newest detection is less than ``contact_hold_s`` older than the newest
    reading (with a hold of 0, contact is c_t >= tau_d itself). Counts contact onsets and keeps every
    detection in memory. A NaN or infinite reading leaves the state unchanged.

    The hold is what keeps a 2 Hz reading stream from a patchy plume from flipping the Hybrid's
    behaviour on every sample at the plume's fringe: one reading under tau_d between two detections
    is not a loss of contact."""

    READS = ("state/sample", "state/contact", "state/last_detection_s")
    WRITES = ("state/evaluated_s", "state/concentration_gpm3", "state/detected", "state/last_detection_s",
              "state/contact", "state/onsets", "state/plume_found", "state/memory")

    def __init__(self, search: SearchParams, *, contact_hold_s: float = 0.0, namespace: str = NAMESPACE) -> None:
        super().__init__("Evaluating Odour State", namespace=namespace)
        if not contact_hold_s >= 0:
            raise ValueError(f"contact_hold_s must be >= 0, got {contact_hold_s!r}")
        self.tau_d = search.tau_d_gpm3
        self.hold_s = contact_hold_s

    def update(self) -> Status:
        sample: Sample | None = self.bb.get("state/sample")
        if sample is None or sample.time_s <= self.bb.get("state/evaluated_s"):
            return Status.SUCCESS
        self.bb.set("state/evaluated_s", sample.time_s)
        c = sample.concentration_gpm3
        if not math.isfinite(c):
            return Status.SUCCESS
        detected = c >= self.tau_d
        if detected:
            self.bb.get("state/memory").append(Contact(sample.time_s, self.helm.position_m(), c))
            if not self.bb.get("state/contact"):
                self.bb.set("state/onsets", self.bb.get("state/onsets") + 1)
            self.bb.set("state/plume_found", True)
            self.bb.set("state/last_detection_s", sample.time_s)
            contact = True
        else:
            contact = sample.time_s - self.bb.get("state/last_detection_s") < self.hold_s
        self.bb.set("state/detected", detected)
        self.bb.set("state/contact", contact)
        self.bb.set("state/concentration_gpm3", c)
        self.feedback_message = "detecting" if detected else ("in contact" if contact else "no detection")
        return Status.SUCCESS


class PlumeNotFound(Condition):
    """No reading has reached tau_d yet."""

    READS = ("state/plume_found",)

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Plume Not Found?", namespace=namespace)

    def check(self) -> bool:
        return not self.bb.get("state/plume_found")


class OdourDetected(Condition):
    """In contact with the plume (c_t >= tau_d, held for ``contact_hold_s``; see EvaluatingOdourState)."""

    READS = ("state/contact",)

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Odour Detected?", namespace=namespace)

    def check(self) -> bool:
        return bool(self.bb.get("state/contact"))


# --------------------------------------------------------------------------- moving


def time_budget_s(start: Point, waypoints: tuple[Point, ...], search: SearchParams, params: StrategyParams) -> float:
    """How long a path may take on the mission clock before it is abandoned."""
    travel_s = moves.path_length_m(start, waypoints) / search.agent_speed_mps
    return params.move_timeout_factor * travel_s + params.move_timeout_margin_s


class ZigZagUpflow(OslBehaviour):
    """Initial plume search: legs at +-``zigzag_angle_deg`` from upflow across the whole crossflow width
    of the prior's search box, each ending on the box's crossflow edge farther from the agent (so the
    first leg crosses the box even from a start outside it), until the plume is found. A leg that
    would pass the box's upflow end turns the zig-zag downflow (and back again at the downflow end),
    so the search stays over the prior. Each leg is a recorded decision; the leg is cancelled when
    the behaviour is interrupted."""

    READS = ("state/concentration_gpm3", "state/detected")
    PORTS = ("helm", "record", "cpu_clock")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Zig-Zag Upflow", namespace=namespace)
        self.search, self.params = search, params
        self.along = 1  # +1 zig-zagging upflow, -1 downflow
        self.deadline_s = math.inf
        self.record: DecisionRecord

    def initialise(self) -> None:
        self.along = 1
        self._start_leg(Trigger.START)

    def _start_leg(self, trigger: Trigger) -> None:
        t0 = self.cpu_clock()
        here = self.helm.position_m()
        goal, heading, self.along = zigzag_leg(here, self.along, self.search, self.params)
        now = self.helm.time_s
        self.deadline_s = now + time_budget_s(here, (goal,), self.search, self.params)
        self.helm.goto(goal)
        length = moves.distance_m(here, goal)
        self.record.add(time_s=now, position_m=here, behaviour=Behaviour.PLUME_SEARCH, trigger=trigger,
                        waypoints_m=(goal,), concentration_gpm3=self.bb.get("state/concentration_gpm3"),
                        detected=self.bb.get("state/detected"), compute_s=self.cpu_clock() - t0,
                        detail={"along": self.along, "heading_rad": heading, "length_m": length})
        self.feedback_message = f"leg to ({goal[0]:.1f}, {goal[1]:.1f})"

    def update(self) -> Status:
        reached = self.helm.goal_reached()
        if reached or self.helm.time_s > self.deadline_s:
            self._start_leg(Trigger.ARRIVAL if reached else Trigger.TIMEOUT)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.helm.cancel()


def zigzag_leg(here: Point, along: int, search: SearchParams, params: StrategyParams) -> tuple[Point, float, int]:
    """The next plume-search leg from ``here``: ``(goal, heading, along)``. The leg runs at
    ``zigzag_angle_deg`` from upflow (``along`` = +1) or downflow (-1) to the crossflow edge of the
    prior box farther from the agent; ``along`` flips when that leg would leave the box along the flow.
    A leg shorter than ``zigzag_leg_m`` (a box narrower than that) is stretched to it."""
    up = moves.upflow_rad(search.flow_direction_rad)
    (up_low, up_high), (low, high) = moves.box_extent(search.prior_x_m, search.prior_y_m, search.flow_direction_rad)
    here_up, here_cross = moves.flow_coordinates(here, search.flow_direction_rad)
    target = high if high - here_cross >= here_cross - low else low
    side = 1 if target >= here_cross else -1
    a = math.radians(params.zigzag_angle_deg)
    length = max(abs(target - here_cross) / math.sin(a), params.zigzag_leg_m)
    advance = length * math.cos(a)
    if along > 0 and here_up + advance > up_high:
        along = -1
    elif along < 0 and here_up - advance < up_low:
        along = 1
    heading = (up if along > 0 else up + math.pi) + along * side * a
    return moves.leg(here, heading, length), heading, along


class Moving(OslBehaviour):
    """Follows the current plan waypoint by waypoint; a new plan replaces the current goal at once.
    SUCCESS (and hold) once the source is declared; the move is cancelled if interrupted."""

    READS = ("plan", "state/declared")
    WRITES = ("plan_waypoint",)

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Moving", namespace=namespace)
        self.plan_id: int | None = None

    def initialise(self) -> None:
        self.plan_id = None

    def update(self) -> Status:
        if self.bb.get("state/declared") is not None:
            self.helm.cancel()
            self.feedback_message = "source declared"
            return Status.SUCCESS
        plan: Plan | None = self.bb.get("plan")
        if plan is None:
            self.feedback_message = "no plan"
            return Status.RUNNING
        index = self.bb.get("plan_waypoint")
        if plan.decision != self.plan_id:
            self.plan_id, index = plan.decision, 0
        elif self.helm.goal_reached() and index < len(plan.waypoints_m) - 1:
            index += 1
        self.bb.set("plan_waypoint", index)
        goal = plan.waypoints_m[index]
        self.helm.goto(goal)
        self.feedback_message = f"{plan.behaviour} to ({goal[0]:.1f}, {goal[1]:.1f})"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.helm.cancel()


# --------------------------------------------------------------------------- triggers and decisions


class NoDecisionDue(OslBehaviour):
    """Trigger conditions. SUCCESS while the current plan goes on; FAILURE, with the reason written to
    ``state/due``, when a decision is due: no plan yet, the plan's last waypoint reached, its time
    budget spent, or (for a pre-emptible plan) a detection onset (``on_onset``) or a loss of contact
    (``on_loss``) since it was decided."""

    READS = ("plan", "plan_waypoint", "state/contact", "state/onsets")
    WRITES = ("state/due",)
    PORTS = ("helm", "cpu_clock")

    def __init__(self, *, on_onset: bool, on_loss: bool, namespace: str = NAMESPACE) -> None:
        super().__init__("No Decision Due?", namespace=namespace)
        self.on_onset, self.on_loss = on_onset, on_loss

    def due(self) -> Trigger | None:
        plan: Plan | None = self.bb.get("plan")
        if plan is None:
            return Trigger.START
        if self.bb.get("plan_waypoint") == len(plan.waypoints_m) - 1 and self.helm.goal_reached():
            return Trigger.ARRIVAL
        if self.helm.time_s > plan.deadline_s:
            return Trigger.TIMEOUT
        if plan.preemptible:
            onset = self.on_onset and self.bb.get("state/onsets") > plan.onsets
            loss = self.on_loss and plan.detected and not self.bb.get("state/contact")
            if onset or loss:
                return Trigger.DETECTION
        return None

    def update(self) -> Status:
        trigger = self.due()
        if trigger is None:
            self.bb.set("state/due", None)
            return Status.SUCCESS
        self.bb.set("state/due", Due(trigger, self.cpu_clock()))
        self.feedback_message = f"decision due: {trigger}"
        return Status.FAILURE


class Decide(OslBehaviour):
    """A decision leaf: :meth:`decide` returns the waypoints and the numbers behind them, or None when
    it does not apply (FAILURE, so that a selector tries the next). The decision is recorded with the
    processor time since the trigger was noticed, and becomes the plan that Moving follows."""

    behaviour: Behaviour
    preemptible = True
    READS = ("state/due", "state/contact", "state/onsets", "state/concentration_gpm3", "state/summary",
             "state/parameters")
    WRITES = ("plan",)
    PORTS = ("helm", "record", "cpu_clock")

    def __init__(self, name: str, search: SearchParams, params: StrategyParams, *,
                 namespace: str = NAMESPACE) -> None:
        super().__init__(name, namespace=namespace)
        self.search, self.params = search, params
        self.record: DecisionRecord

    def decide(self) -> Move | None:
        raise NotImplementedError

    def update(self) -> Status:
        move = self.decide()
        if move is None:
            return Status.FAILURE
        self.commit(move)
        return Status.SUCCESS

    def commit(self, move: Move) -> None:
        behaviour = move.behaviour or self.behaviour
        due: Due = self.bb.get("state/due")
        now, here = self.helm.time_s, self.helm.position_m()
        detected = bool(self.bb.get("state/contact"))
        decision = self.record.add(
            time_s=now, position_m=here, behaviour=behaviour, trigger=due.trigger, waypoints_m=move.waypoints_m,
            concentration_gpm3=self.bb.get("state/concentration_gpm3"), detected=detected,
            belief=self.bb.get("state/summary"), compute_s=self.cpu_clock() - due.cpu_s, detail=move.detail)
        self.bb.set("plan", Plan(
            decision=decision.index, behaviour=behaviour, waypoints_m=decision.waypoints_m, issued_s=now,
            deadline_s=now + time_budget_s(here, decision.waypoints_m, self.search, self.params),
            detected=detected, onsets=self.bb.get("state/onsets"), preemptible=self.preemptible))
        self.feedback_message = f"{behaviour} to ({decision.goal_m[0]:.1f}, {decision.goal_m[1]:.1f})"

    @property
    def parameters(self) -> BeliefParameters:
        return self.bb.get("state/parameters")


class DeriveParameters(OslBehaviour):
    """The deliberative branch's first step: the belief summary at the agent (kept for the decision
    record) and the parameters the decisions use; at the first decision, U_1 (the uncertainty
    alpha = U_t / U_1 is measured against)."""

    READS = ("state/u1_m",)
    WRITES = ("state/summary", "state/parameters", "state/u1_m")
    PORTS = ("helm", "belief")

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Belief-Derived Parameters", namespace=namespace)

    def update(self) -> Status:
        x, y = self.helm.position_m()
        summary = metrics.summary(self.belief, x, y)
        self.bb.set("state/summary", summary)
        self.bb.set("state/parameters", parameters_from_summary(summary))
        if math.isnan(self.bb.get("state/u1_m")):
            self.bb.set("state/u1_m", float(summary.uncertainty_m))
        return Status.SUCCESS


def uncertainty_ratio(uncertainty_m: float, u1_m: float) -> float:
    """alpha = U_t / U_1, clipped to [0, 1] (0 when U_1 is 0)."""
    return min(max(uncertainty_m / u1_m, 0.0), 1.0) if u1_m > 0 else 0.0


def parameters_from_summary(summary: Any) -> BeliefParameters:
    """The decision inputs from a ``metrics.BeliefSummary``."""
    edges = summary.boundaries
    return BeliefParameters(estimate_m=(float(summary.mean[0]), float(summary.mean[1])),
                            uncertainty_m=float(summary.uncertainty_m), source_std_m=tuple(summary.source_std_m),
                            plume_width_m=float(summary.plume_width_m), far_edge_m=tuple(edges.farther_xy_m),
                            far_edge_distance_m=float(edges.farther_distance_m))


# --------------------------------------------------------------------------- supporting behaviours


class EllipseFlown(Condition):
    """The plan just finished (reached or timed out) was the declaration ellipse."""

    READS = ("plan", "state/due")

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Ellipse Flown?", namespace=namespace)

    def check(self) -> bool:
        plan: Plan | None = self.bb.get("plan")
        due: Due | None = self.bb.get("state/due")
        return (plan is not None and plan.behaviour is Behaviour.DECLARATION and due is not None
                and due.trigger in (Trigger.ARRIVAL, Trigger.TIMEOUT))


class RefinedBeliefConverged(Condition):
    """After the ellipse: the refined belief still meets the declaration condition, U_t < theta_1, and its
    estimate still lies inside the ellipse just flown (the ellipse surrounded the source it refined). If
    not, the ellipse's readings moved or widened the belief and the search goes on."""

    READS = ("plan", "state/parameters")
    PORTS = ("helm", "record")

    def __init__(self, search: SearchParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Refined Belief Converged?", namespace=namespace)
        self.search = search

    def check(self) -> bool:
        p: BeliefParameters = self.bb.get("state/parameters")
        if not p.uncertainty_m < self.search.theta1_m:
            return False
        ellipse = self.record[self.bb.get("plan").decision].detail
        along, across = moves.flow_coordinates((p.estimate_m[0] - ellipse["centre_x_m"],
                                                p.estimate_m[1] - ellipse["centre_y_m"]),
                                               self.search.flow_direction_rad)
        return (along / ellipse["r_along_m"]) ** 2 + (across / ellipse["r_across_m"]) ** 2 <= 1.0


class DeclareSource(OslBehaviour):
    """Declares the current estimate as the source (after the ellipse has refined the belief)."""

    READS = ("state/parameters", "state/summary")
    WRITES = ("state/declared",)
    PORTS = ("helm", "record")

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Declare Source", namespace=namespace)

    def update(self) -> Status:
        p: BeliefParameters = self.bb.get("state/parameters")
        self.record.declare(Declaration(time_s=self.helm.time_s, position_m=self.helm.position_m(),
                                        source_m=p.estimate_m, uncertainty_m=p.uncertainty_m,
                                        belief=self.bb.get("state/summary")))
        self.bb.set("state/declared", p.estimate_m)
        self.feedback_message = f"source declared at ({p.estimate_m[0]:.1f}, {p.estimate_m[1]:.1f})"
        return Status.SUCCESS


class DeclarationConditions(Condition):
    """U_t < theta_1 and the agent within theta_2 of the estimated source."""

    READS = ("state/parameters",)

    def __init__(self, search: SearchParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Declaration Conditions?", namespace=namespace)
        self.search = search

    def check(self) -> bool:
        p: BeliefParameters = self.bb.get("state/parameters")
        near = moves.distance_m(self.helm.position_m(), p.estimate_m) < self.search.theta2_m
        return near and p.uncertainty_m < self.search.theta1_m


class DeclarationEllipse(Decide):
    """An ellipse around the estimated source aligned with the flow, its radii ``ellipse_scale`` times
    the standard deviations of the estimate along and across the flow (at least
    ``ellipse_min_radius_m``), flown once to refine the belief; not pre-empted by detections."""

    behaviour = Behaviour.DECLARATION
    preemptible = False

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Declaration Ellipse", search, params, namespace=namespace)

    def decide(self) -> Move:
        p = self.parameters
        phi = self.search.flow_direction_rad
        # The belief gives the standard deviations along x and y; project them on the flow axes
        # (exact when the flow runs along x or y, as in every catalog scenario).
        sx, sy = p.source_std_m
        along = math.hypot(sx * math.cos(phi), sy * math.sin(phi))
        across = math.hypot(sx * math.sin(phi), sy * math.cos(phi))
        r_along = max(self.params.ellipse_scale * along, self.params.ellipse_min_radius_m)
        r_across = max(self.params.ellipse_scale * across, self.params.ellipse_min_radius_m)
        waypoints = moves.ellipse_waypoints(p.estimate_m, r_along, r_across, phi, self.params.ellipse_points,
                                            self.helm.position_m())
        return Move(waypoints, {"r_along_m": r_along, "r_across_m": r_across, "uncertainty_m": p.uncertainty_m,
                                "centre_x_m": p.estimate_m[0], "centre_y_m": p.estimate_m[1]})


class BeliefConverged(Condition):
    """U_t < theta_1 while the agent is theta_2 or farther from the estimated source."""

    READS = ("state/parameters",)

    def __init__(self, search: SearchParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Belief Converged Away From The Estimate?", namespace=namespace)
        self.search = search

    def check(self) -> bool:
        p: BeliefParameters = self.bb.get("state/parameters")
        far = moves.distance_m(self.helm.position_m(), p.estimate_m) >= self.search.theta2_m
        return far and p.uncertainty_m < self.search.theta1_m


class ApproachEstimate(Decide):
    """Source Declaration's approach: once the belief has converged (U_t < theta_1), go straight to the
    estimated source (legs of at most ``max_step_m``, each re-aimed at the newest estimate) so that the
    declaration conditions can be met. A crossflow move at gamma from the source direction, as long as
    the distance to the estimate, leaves the agent farther from it each time (by a factor
    sqrt(2 - 2 cos gamma), 1.29 at 80 degrees), so without this a converged belief with no contact never
    brings the agent within theta_2. Labelled source-directed."""

    behaviour = Behaviour.SOURCE_DIRECTED

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Approach Estimate", search, params, namespace=namespace)

    def decide(self) -> Move:
        p, here = self.parameters, self.helm.position_m()
        angle = moves.source_angle_rad(here, p.estimate_m, self.search.flow_direction_rad)
        length = min(moves.distance_m(here, p.estimate_m), self.params.max_step_m)
        return Move((moves.leg(here, angle, length),), {"length_m": length, "angle_rad": angle,
                                                        "uncertainty_m": p.uncertainty_m})


class RecoveryConditions(Condition):
    """The agent within theta_2 of the estimate while U_t > theta_1 (a sign of belief divergence), and
    a remembered detection lies farther than theta_2 away and farther than theta_1 from every place
    already revisited (theta_1, the uncertainty the belief must reach to declare, is the resolution at
    which two detections are the same place)."""

    READS = ("state/parameters", "state/memory", "state/revisited")

    def __init__(self, search: SearchParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Recovery Conditions?", namespace=namespace)
        self.search = search

    def check(self) -> bool:
        p: BeliefParameters = self.bb.get("state/parameters")
        here = self.helm.position_m()
        if moves.distance_m(here, p.estimate_m) >= self.search.theta2_m or p.uncertainty_m <= self.search.theta1_m:
            return False
        return best_contact(self.bb.get("state/memory"), self.bb.get("state/revisited"), here,
                            self.search.theta2_m, self.search.theta1_m) is not None


def best_contact(memory: list[Contact], revisited: set[int], here: Point, min_distance_m: float,
                 visited_radius_m: float) -> int | None:
    """Index of the strongest remembered detection farther than ``min_distance_m`` from ``here`` and
    farther than ``visited_radius_m`` from every detection already revisited. Detections keep coming
    while the agent flies back and forth, so marking only the revisited one would let new detections
    at the same places refill the memory, and Memory Recovery would loop (issue 15: one S3 run
    alternated v_e and recovery 138 times until the time cap); a place is revisited once."""
    visited = [memory[i].position_m for i in revisited]
    best, best_c = None, -math.inf
    for i, contact in enumerate(memory):
        if contact.concentration_gpm3 <= best_c or moves.distance_m(here, contact.position_m) <= min_distance_m:
            continue
        if any(moves.distance_m(v, contact.position_m) <= visited_radius_m for v in visited):
            continue
        best, best_c = i, contact.concentration_gpm3
    return best


class ReturnToContact(Decide):
    """Memory Recovery: go back to the strongest remembered detection at a place not yet revisited."""

    behaviour = Behaviour.RECOVERY
    READS = (*Decide.READS, "state/memory")
    WRITES = (*Decide.WRITES, "state/revisited")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Return To Contact", search, params, namespace=namespace)

    def decide(self) -> Move | None:
        memory, revisited = self.bb.get("state/memory"), self.bb.get("state/revisited")
        index = best_contact(memory, revisited, self.helm.position_m(), self.search.theta2_m, self.search.theta1_m)
        if index is None:
            return None
        self.bb.set("state/revisited", revisited | {index})
        contact = memory[index]
        return Move((contact.position_m,), {"contact_concentration_gpm3": contact.concentration_gpm3,
                                            "contact_time_s": contact.time_s})


def declaration_branch(search: SearchParams, params: StrategyParams, namespace: str, *,
                       approach: bool = False) -> py_trees.behaviour.Behaviour:
    """? Source Declaration: declare once the ellipse is flown if the refined belief still has U_t < theta_1
    with its estimate inside the ellipse (otherwise the search goes on); start the ellipse when
    U_t < theta_1 near the estimate; with ``approach``, go to the estimate when U_t < theta_1 away from it."""
    children = [
        py_trees.composites.Sequence("Declare", memory=False, children=[
            EllipseFlown(namespace=namespace), RefinedBeliefConverged(search, namespace=namespace),
            DeclareSource(namespace=namespace)]),
        py_trees.composites.Sequence("Refine", memory=False, children=[
            DeclarationConditions(search, namespace=namespace),
            DeclarationEllipse(search, params, namespace=namespace)]),
    ]
    if approach:
        children.append(py_trees.composites.Sequence("Approach", memory=False, children=[
            BeliefConverged(search, namespace=namespace), ApproachEstimate(search, params, namespace=namespace)]))
    return py_trees.composites.Selector("Source Declaration", memory=False, children=children)


def recovery_branch(search: SearchParams, params: StrategyParams, namespace: str) -> py_trees.behaviour.Behaviour:
    return py_trees.composites.Sequence("Memory Recovery", memory=False, children=[
        RecoveryConditions(search, namespace=namespace), ReturnToContact(search, params, namespace=namespace)])


def plume_search_branch(search: SearchParams, params: StrategyParams, namespace: str) -> py_trees.behaviour.Behaviour:
    """→ Initial Plume Search: sense, and zig-zag upflow until the first detection."""
    return py_trees.composites.Sequence("Initial Plume Search", memory=False, children=[
        Sensing(params, namespace=namespace),
        EvaluatingOdourState(search, contact_hold_s=params.contact_hold_s, namespace=namespace),
        PlumeNotFound(namespace=namespace), ZigZagUpflow(search, params, namespace=namespace)])


def reactive_branch(name: str, search: SearchParams, params: StrategyParams, deliberative: py_trees.behaviour.Behaviour,
                    *, on_onset: bool, on_loss: bool, namespace: str) -> py_trees.behaviour.Behaviour:
    """‖ the reactive decision branch: Sensing, Evaluating Odour State, Trigger Conditions (which run
    the deliberative branch when a decision is due) and Moving, all ticked every tick in that order, so
    a decision taken on a reading moves the boat in the same tick. Succeeds once the source is declared."""
    moving = Moving(namespace=namespace)
    triggers = py_trees.composites.Selector("Trigger Conditions", memory=False, children=[
        NoDecisionDue(on_onset=on_onset, on_loss=on_loss, namespace=namespace), deliberative])
    return py_trees.composites.Parallel(
        name, policy=py_trees.common.ParallelPolicy.SuccessOnSelected([moving], synchronise=False),
        children=[Sensing(params, namespace=namespace),
                  EvaluatingOdourState(search, contact_hold_s=params.contact_hold_s, namespace=namespace),
                  triggers, moving])


def next_crossflow_sign(previous: int, here: Point, p: BeliefParameters, flow_direction_rad: float) -> int:
    """Crossflow deviations alternate sides; the first turns towards the farther estimated plume boundary."""
    if previous:
        return -previous
    return moves.side_of(here, moves.source_angle_rad(here, p.estimate_m, flow_direction_rad), p.far_edge_m)
