"""SimClock: whole ticks with remainders, pacing against a wall clock the caller reads."""

from __future__ import annotations

import pytest

from sitl.clock import SimClock


def test_durations_become_whole_ticks_and_keep_the_remainder():
    clock = SimClock(100.0)
    assert [clock.advance(0.004) for _ in range(5)] == [0, 0, 1, 0, 1]
    assert clock.ticks == 2 and clock.time_s == pytest.approx(0.02)
    assert clock.advance(1.0) == 100
    for _ in range(1000):
        clock.advance(0.013)
    assert clock.ticks == 102 + 1300  # no drift after many non-multiple steps


def test_pacing_follows_the_speed_factor():
    clock = SimClock(100.0, speed=10.0)
    clock.start(wall_s=5.0)
    assert clock.due_ticks(5.0) == 0
    assert clock.due_ticks(5.5) == 500
    assert clock.due_ticks(5.5) == 0
    clock.set_speed(2.0, wall_s=6.0)
    assert clock.due_ticks(6.0) == 500  # the rest of the 10x stretch, then re-anchored
    assert clock.due_ticks(7.0) == 200
    assert clock.time_s == pytest.approx(12.0)


def test_a_backlog_is_dropped_beyond_max_ticks():
    clock = SimClock(100.0)
    clock.start(0.0)
    assert clock.due_ticks(10.0, max_ticks=50) == 50
    assert clock.due_ticks(10.5) == 50  # re-anchored at wall 10 s


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="rate_hz"):
        SimClock(0.0)
    with pytest.raises(ValueError, match="speed"):
        SimClock(100.0, speed=-1.0)
    with pytest.raises(ValueError, match="dt_s"):
        SimClock().advance(-0.1)
    with pytest.raises(RuntimeError, match="start"):
        SimClock().due_ticks(1.0)
