"""Shared fixtures."""

from __future__ import annotations

import py_trees
import pytest

from autonomy.strategies.mission import Mission


@pytest.fixture(autouse=True)
def clean_blackboard():
    """py_trees keeps one process-wide blackboard: every test starts and ends with it empty. A test that
    leaves a mission holding its blackboard namespace fails here (and the namespace is released), so the
    leak is reported where it happened instead of as "in use" errors in the tests after it."""
    py_trees.blackboard.Blackboard.clear()
    yield
    leaked = sorted(Mission._active)
    Mission._active.clear()
    py_trees.blackboard.Blackboard.clear()
    if leaked:
        pytest.fail(f"the test left missions holding blackboard namespaces {leaked} (Mission.close releases one)")
