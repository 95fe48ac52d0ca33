"""The branches every strategy's tree is made of: the initial plume search, the reactive decision
branch, Source Declaration and Memory Recovery."""

from __future__ import annotations

from collections.abc import Callable

import py_trees

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import composites
from autonomy.strategies.leaves.decide import NoDecisionDue
from autonomy.strategies.leaves.declare import (
    ApproachEstimate,
    BeliefConverged,
    DeclarationConditions,
    DeclarationEllipse,
    DeclareSource,
    EllipseFlown,
    RefinedBeliefConverged,
)
from autonomy.strategies.leaves.moving import Moving
from autonomy.strategies.leaves.perceive import EvaluatingOdourState, PlumeNotFound, Sensing
from autonomy.strategies.leaves.plume_search import ZigZagUpflow
from autonomy.strategies.leaves.recover import RecoveryConditions, ReturnToContact

Evaluator = Callable[[], py_trees.behaviour.Behaviour]
"""Makes the leaf that turns readings into the detection and contact state (one per branch)."""


def declaration_branch(search: SearchParams, params: StrategyParams, namespace: str, *,
                       approach: bool = False) -> py_trees.behaviour.Behaviour:
    """? Source Declaration: declare once the ellipse is flown if the refined belief still has U_t < theta_1
    with its estimate inside the ellipse (otherwise the search goes on); start the ellipse when
    U_t < theta_1 near the estimate; with ``approach``, go to the estimate when U_t < theta_1 away from it."""
    children = [
        composites.Sequence("Declare", memory=False, children=[
            EllipseFlown(namespace=namespace), RefinedBeliefConverged(search, namespace=namespace),
            DeclareSource(namespace=namespace)]),
        composites.Sequence("Refine", memory=False, children=[
            DeclarationConditions(search, namespace=namespace),
            DeclarationEllipse(search, params, namespace=namespace)]),
    ]
    if approach:
        children.append(composites.Sequence("Approach", memory=False, children=[
            BeliefConverged(search, namespace=namespace), ApproachEstimate(search, params, namespace=namespace)]))
    return composites.Selector("Source Declaration", memory=False, children=children)


def recovery_branch(search: SearchParams, params: StrategyParams, namespace: str) -> py_trees.behaviour.Behaviour:
    return composites.Sequence("Memory Recovery", memory=False, children=[
        RecoveryConditions(search, namespace=namespace), ReturnToContact(search, params, namespace=namespace)])


def plume_search_branch(search: SearchParams, params: StrategyParams, namespace: str, *,
                        evaluate: Evaluator | None = None) -> py_trees.behaviour.Behaviour:
    """→ Initial Plume Search: sense, and zig-zag upflow until the first detection."""
    return composites.Sequence("Initial Plume Search", memory=False, children=[
        Sensing(params, namespace=namespace), _evaluator(search, params, namespace, evaluate),
        PlumeNotFound(namespace=namespace), ZigZagUpflow(search, params, namespace=namespace)])


def reactive_branch(name: str, search: SearchParams, params: StrategyParams, deliberative: py_trees.behaviour.Behaviour,
                    *, on_onset: bool, on_loss: bool, namespace: str, evaluate: Evaluator | None = None,
                    due: py_trees.behaviour.Behaviour | None = None) -> py_trees.behaviour.Behaviour:
    """‖ the reactive decision branch: Sensing, Evaluating Odour State, Trigger Conditions (which run
    the deliberative branch when a decision is due) and Moving, all ticked every tick in that order, so
    a decision taken on a reading moves the boat in the same tick. Succeeds once the source is declared.
    ``evaluate`` makes the odour-state leaf (default: Evaluating Odour State), ``due`` replaces the
    trigger conditions' No Decision Due?."""
    moving = Moving(namespace=namespace)
    due = due or NoDecisionDue(on_onset=on_onset, on_loss=on_loss, namespace=namespace)
    triggers = composites.Selector("Trigger Conditions", memory=False, children=[due, deliberative])
    return composites.Parallel(
        name, policy=py_trees.common.ParallelPolicy.SuccessOnSelected([moving], synchronise=False),
        children=[Sensing(params, namespace=namespace), _evaluator(search, params, namespace, evaluate),
                  triggers, moving])


def _evaluator(search: SearchParams, params: StrategyParams, namespace: str,
               evaluate: Evaluator | None) -> py_trees.behaviour.Behaviour:
    if evaluate is not None:
        return evaluate()
    return EvaluatingOdourState(search, contact_hold_s=params.contact_hold_s, namespace=namespace)
