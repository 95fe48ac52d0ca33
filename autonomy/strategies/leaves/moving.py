"""Moving: following the plan of the newest decision."""

from __future__ import annotations

from py_trees.common import Status

from autonomy.strategies.leaves.base import OslBehaviour
from autonomy.strategies.state import NAMESPACE, Plan


class Moving(OslBehaviour):
    """Follows the current plan waypoint by waypoint; a new plan replaces the current goal at once.
    SUCCESS (and hold) once the source is declared; the move is cancelled if interrupted."""

    READS = ("plan", "state/declared")
    WRITES = ("plan_waypoint",)

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Moving", namespace=namespace)
        self.plan_id: int | None = None
        self._shown: tuple[int, int] | None = None  # (decision, waypoint index) the feedback message shows

    def initialise(self) -> None:
        self.plan_id = None

    def update(self) -> Status:
        if self.bb.get("state/declared") is not None:
            self.helm.cancel(by=self)
            self.feedback_message, self._shown = "source declared", None
            return Status.SUCCESS
        plan: Plan | None = self.bb.get("plan")
        if plan is None:
            self.feedback_message, self._shown = "no plan", None
            return Status.RUNNING
        index = self.bb.get("plan_waypoint")
        if plan.decision != self.plan_id:
            self.plan_id, index = plan.decision, 0
        elif self.helm.goal_reached() and index < len(plan.waypoints_m) - 1:
            index += 1
        self.bb.set("plan_waypoint", index)
        goal = plan.waypoints_m[index]
        self.helm.goto(goal, by=self)
        if self._shown != (plan.decision, index):  # format the message once per goal
            self._shown = (plan.decision, index)
            self.feedback_message = f"{plan.behaviour} to ({goal[0]:.1f}, {goal[1]:.1f})"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.helm.cancel(by=self)
