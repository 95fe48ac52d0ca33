"""Policies for the policy-strategy and environment tests (``policy:tests.support.policies:NAME``)."""

from __future__ import annotations

import math

from autonomy.strategies.observation import Choice

TIMING = ("computation_time_s", "search_time_s", "compute_per_decision_ms")


def untimed(record: dict) -> dict:
    """A record without its processor-time measures (they differ from run to run)."""
    return {k: v for k, v in record.items() if k not in TIMING}


def always_recovery(observation) -> Choice:
    return Choice.RECOVERY


def always_declare(observation) -> Choice:
    return Choice.DECLARE


def toward_estimate(observation) -> tuple[float, float]:
    """Motion level: a leg straight at the estimated source, as long as the distance to it."""
    dx, dy = (float(v) for v in observation["estimate_m"])
    return math.atan2(dy, dx), math.hypot(dx, dy)


def says_nine(observation) -> int:
    return 9


NOT_CALLABLE = 3
