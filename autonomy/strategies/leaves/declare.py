"""Source Declaration: the declaration ellipse, the declaration itself, and the approach to a
converged estimate."""

from __future__ import annotations

import math

from py_trees.common import Status

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.leaves.base import Condition, OslBehaviour
from autonomy.strategies.leaves.decide import Decide
from autonomy.strategies.records import Behaviour, Declaration, Trigger
from autonomy.strategies.state import NAMESPACE, BeliefParameters, Due, Move, Plan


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
