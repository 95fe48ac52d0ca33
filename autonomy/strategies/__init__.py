"""Search strategies as py_trees behaviour trees: Hybrid Fast-Cognitive (the paper's), Fast-Cognitive,
Silkworm-Moth and Infotaxis, the decision record and the mission that ticks them on the mission clock."""

from autonomy.strategies.mission import NEEDS_BELIEF, STRATEGIES, Mission, MissionStatus, create_tree
from autonomy.strategies.records import Behaviour, Decision, DecisionCounts, DecisionRecord, Declaration, Trigger

__all__ = ["NEEDS_BELIEF", "STRATEGIES", "Behaviour", "Decision", "DecisionCounts", "DecisionRecord", "Declaration",
           "Mission", "MissionStatus", "Trigger", "create_tree"]
