"""Shared fixtures."""

from __future__ import annotations

import py_trees
import pytest


@pytest.fixture(autouse=True)
def clean_blackboard():
    """py_trees keeps one process-wide blackboard: every test starts and ends with it empty."""
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()
