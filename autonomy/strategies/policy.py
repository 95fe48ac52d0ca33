"""Any policy as a strategy: ``policy:package.module:callable`` (or ``policy:path/to/file.py:callable``).

The callable maps the documented observation (``autonomy.strategies.observation``) to an action: a
:class:`~autonomy.strategies.observation.Choice` (decision level) or (heading_rad, length_m) (motion
level). It flies in the Hybrid's tree in the Detection Switch's place; Source Declaration and Memory
Recovery keep their own triggers before it, exactly as in the Hybrid:

    ? Policy Switch
    ├── → Policy Decision
    │   ├── Ask Policy                       observation -> policy -> state/policy_action
    │   └── ? Chosen Behaviour
    │       ├── → Chose Source Directed?, Source-Directed Vector v_e
    │       ├── → Chose Crossflow?, Crossflow Vector v_x
    │       ├── → Chose Recovery?, Return To Contact
    │       ├── → Chose Declare?, Declare Source        (the estimate now, no ellipse)
    │       └── → Chose A Leg?, Policy Leg               (motion level)
    └── Crossflow Vector v_x                 when a recovery has no remembered detection left to revisit

:func:`hybrid_switch` is the paper's Detection Switch as such a policy: ``policy:autonomy.strategies.policy:
hybrid_switch`` gives the records of ``hybrid`` (``tests/autonomy/test_policy.py``).

Nothing here loads the simulator: the boat app flies policies too.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
from collections.abc import Callable
from pathlib import Path
from typing import Any

import py_trees

from autonomy.config import SearchParams, StrategyParams
from autonomy.strategies import composites, hybrid
from autonomy.strategies.leaves.declare import DeclareSource
from autonomy.strategies.leaves.policy import AskPolicy, Chose, ChoseLeg, PolicyLeg
from autonomy.strategies.leaves.recover import ReturnToContact
from autonomy.strategies.observation import Choice, Observation

PREFIX = "policy:"
Policy = Callable[[Observation], Any]


def is_policy(strategy: str) -> bool:
    """Whether a strategy name names a policy (``policy:...``)."""
    return strategy.startswith(PREFIX)


def hybrid_switch(observation: Observation) -> Choice:
    """The paper's Detection Switch: source-directed while in contact with the plume, crossflow otherwise."""
    return Choice.SOURCE_DIRECTED if observation["contact"][0] > 0.5 else Choice.CROSSFLOW


@functools.lru_cache(maxsize=64)
def load_policy(strategy: str) -> Policy:
    """The callable named by ``policy:package.module:callable`` or ``policy:path/to/file.py:callable``;
    a name that does not resolve to a callable is refused with what was wrong."""
    if not is_policy(strategy):
        raise ValueError(f"{strategy!r} is not a policy strategy (expected {PREFIX}package.module:callable)")
    module_name, sep, attr = strategy[len(PREFIX):].rpartition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"{strategy!r}: expected {PREFIX}package.module:callable or {PREFIX}path/to/file.py:callable")
    if module_name.endswith(".py"):
        path = Path(module_name)
        if not path.is_file():
            raise ValueError(f"{strategy!r}: no file {path}")
        spec = importlib.util.spec_from_file_location(f"osl_policy_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    else:
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ValueError(f"{strategy!r}: cannot import {module_name}: {exc}") from exc
    policy = getattr(module, attr, None)
    if not callable(policy):
        raise ValueError(f"{strategy!r}: {module_name} has no callable {attr!r}")
    return policy


def build(search: SearchParams, params: StrategyParams, *, namespace: str, policy: Policy,
          name: str = "Policy") -> py_trees.behaviour.Behaviour:
    """The Hybrid's tree with ``policy`` where the Detection Switch is."""
    def chosen(choice: Choice, leaf: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
        return composites.Sequence(f"{choice.name.replace('_', ' ').title()}", memory=False,
                                            children=[Chose(choice, namespace=namespace), leaf])

    behaviours = composites.Selector("Chosen Behaviour", memory=False, children=[
        chosen(Choice.SOURCE_DIRECTED, hybrid.SourceDirectedVector(search, params, namespace=namespace)),
        chosen(Choice.CROSSFLOW, hybrid.CrossflowVector(search, params, namespace=namespace)),
        chosen(Choice.RECOVERY, ReturnToContact(search, params, namespace=namespace)),
        chosen(Choice.DECLARE, DeclareSource(namespace=namespace)),
        composites.Sequence("Leg", memory=False, children=[
            ChoseLeg(namespace=namespace), PolicyLeg(search, params, namespace=namespace)]),
    ])
    switch = composites.Selector("Policy Switch", memory=False, children=[
        composites.Sequence("Policy Decision", memory=False, children=[
            AskPolicy(policy, search, namespace=namespace), behaviours]),
        hybrid.CrossflowVector(search, params, namespace=namespace),
    ])
    return hybrid.tree(search, params, switch, namespace=namespace, name=name, reactive_name=f"{name} OSL")
