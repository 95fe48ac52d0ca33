"""A policy in the tree: the leaf that asks it, the conditions on its answer, and the motion-level leg."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from py_trees.common import Status

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import moves
from autonomy.strategies.leaves.base import Condition, OslBehaviour
from autonomy.strategies.leaves.decide import Decide
from autonomy.strategies.observation import Choice, Observation, observe, parse_action
from autonomy.strategies.records import Behaviour
from autonomy.strategies.state import NAMESPACE, BeliefParameters, Move


class AskPolicy(OslBehaviour):
    """Builds the observation (``autonomy.strategies.observation``) from the belief-derived parameters and
    the detection state, calls the policy and writes its parsed answer to ``state/policy_action``."""

    READS = ("state/parameters", "state/contact", "state/concentration_gpm3", "state/sample",
             "state/last_detection_s", "state/memory", "state/started_s")
    WRITES = ("state/policy_action",)

    def __init__(self, policy: Callable[[Observation], Any], search: SearchParams, *, name: str = "Ask Policy",
                 namespace: str = NAMESPACE) -> None:
        super().__init__(name, namespace=namespace)
        self.policy, self.search = policy, search

    def observation(self) -> Observation:
        p: BeliefParameters = self.bb.get("state/parameters")
        sample = self.bb.get("state/sample")
        now = self.helm.time_s
        return observe(p, self.helm.position_m(), contact=bool(self.bb.get("state/contact")),
                       concentration_gpm3=self.bb.get("state/concentration_gpm3"),
                       newest_reading_s=now if sample is None else sample.time_s,
                       last_detection_s=self.bb.get("state/last_detection_s"), memory=self.bb.get("state/memory"),
                       flow_direction_rad=self.search.flow_direction_rad,
                       mission_time_s=now - self.bb.get("state/started_s"))

    def update(self) -> Status:
        action = parse_action(self.policy(self.observation()))
        self.bb.set("state/policy_action", action)
        self.feedback_message = f"policy: {action.name if isinstance(action, Choice) else action}"
        return Status.SUCCESS


class Chose(Condition):
    """The policy's answer is ``choice``."""

    READS = ("state/policy_action",)

    def __init__(self, choice: Choice, *, namespace: str = NAMESPACE) -> None:
        super().__init__(f"Chose {choice.name.replace('_', ' ').title()}?", namespace=namespace)
        self.choice = choice

    def check(self) -> bool:
        return self.bb.get("state/policy_action") is self.choice


class ChoseLeg(Condition):
    """The policy answered at the motion level (a heading and a length)."""

    READS = ("state/policy_action",)

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Chose A Leg?", namespace=namespace)

    def check(self) -> bool:
        return isinstance(self.bb.get("state/policy_action"), tuple)


class PolicyLeg(Decide):
    """The motion level: a leg along the policy's heading, its length clamped to [min_step_m, max_step_m]."""

    behaviour = Behaviour.POLICY_LEG
    READS = (*Decide.READS, "state/policy_action")

    def __init__(self, search: SearchParams, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Policy Leg", search, params, namespace=namespace)

    def decide(self) -> Move:
        heading, length = self.bb.get("state/policy_action")
        length = moves.clamp_step(length, self.params)
        return Move((moves.leg(self.helm.position_m(), heading, length),), {"length_m": length, "angle_rad": heading})
