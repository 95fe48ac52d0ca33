"""benchmarks.campaign's processor-time breakdown: one row per scenario whose parts add up to the group,
and the methods it times put back afterwards."""

from __future__ import annotations

import re

import pytest

from benchmarks.campaign import breakdown
from sitl import world


def test_breakdown_rows_add_up_and_the_timed_methods_are_restored(capsys):
    before = (world.River.step, world.World._sample, world.World.move)
    breakdown(1, ["hybrid"])
    assert (world.River.step, world.World._sample, world.World.move) == before
    rows = [line for line in capsys.readouterr().out.splitlines() if re.match(r"s[123]-v\d", line)]
    assert len(rows) == 3
    for row in rows:
        numbers = [float(v) for v in re.findall(r"-?\d+\.\d+|\d+", row.split(maxsplit=1)[1])]
        group, parts = numbers[0], numbers[1:11:2]  # river, probes, boats, strategies, the rest (each with its %)
        assert group > 0 and all(p >= 0 for p in parts[:4])
        assert sum(parts) == pytest.approx(group, abs=0.03)  # five parts, each rounded to 0.01
        steps, in_group, alone = numbers[11:14]
        assert steps > 0 and in_group > 0 and alone > 0
