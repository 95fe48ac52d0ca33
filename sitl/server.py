"""The SITL process's event loop: sim-clock physics paced against wall-clock links.

One thread does everything, in turns:

1. step the world by the physics ticks that the wall clock says are due (``SimClock`` at
   ``speed`` x wall time), but no more than fit in ``TURN_BUDGET_S`` of computing (measured
   as it goes): a machine that cannot keep up runs slower than asked (the backlog is
   dropped) instead of starving the links;
   then switch the scheduled faults (``sitl.faults``) that are due by the new sim time;
2. hand the autopilot's events to the MAVLink front-end (MISSION_ITEM_REACHED, STATUSTEXT...);
3. emit what the sensor board owes by the new sim time;
4. the front-end's wall-clock work: telemetry streams, watchdogs, transfer retries;
5. wait in ``select`` for link and sensor input until the next thing is due (at most
   ``TURN_S``), and handle what arrives at once (a command is acked in the same turn).

Commands therefore take effect at the next physics tick after they arrive; link timing
(heartbeats, acks, MAVSDK's timeouts) stays on the wall clock at any speed. ``stop()``
(from a signal handler) ends the loop at the next turn; ``close()`` closes logs and sockets.
"""

from __future__ import annotations

import math
import select
import time
from collections.abc import Callable
from dataclasses import dataclass

from sitl.clock import SimClock
from sitl.faults import FaultInjector
from sitl.mavlink import Px4Frontend, TlogWriter
from sitl.serial_ports import SensorBoard
from sitl.world import World

TURN_S = 0.02  # longest wait between physics turns (wall)
TURN_BUDGET_S = 0.02  # longest stretch of physics per turn (wall), so links are served at least at ~50 Hz
FLUSH_S = 1.0


@dataclass
class RunStats:
    wall_s: float = 0.0
    sim_s: float = 0.0
    turns: int = 0
    behind_turns: int = 0

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.nan


class SitlServer:
    def __init__(self, world: World, frontend: Px4Frontend, clock: SimClock, sensor: SensorBoard | None = None,
                 tlog: TlogWriter | None = None, wall: Callable[[], float] = time.monotonic,
                 faults: FaultInjector | None = None) -> None:
        self.world = world
        self.faults = faults
        self.frontend = frontend
        self.clock = clock
        self.sensor = sensor
        self.tlog = tlog
        self.wall = wall
        self.stats = RunStats()
        self._stop = False
        self._closed = False

    def stop(self, *_args) -> None:
        """Ask the loop to end (safe to call from a signal handler)."""
        self._stop = True

    def run(self, duration_s: float | None = None) -> RunStats:
        """Serve until ``stop()`` or until ``duration_s`` of sim time have passed."""
        start_wall = self.wall()
        start_sim = self.world.time_s
        self.clock.start(start_wall)
        next_flush = start_wall + FLUSH_S
        tick_cost_s = 1e-4  # wall seconds per physics tick, learnt as it goes
        self._dispatch_events()
        while not self._stop:
            now = self.wall()
            max_ticks = max(1, int(TURN_BUDGET_S / tick_cost_s))
            due = self.clock.due_ticks(now, max_ticks=max_ticks)
            if due == max_ticks:
                self.stats.behind_turns += 1  # the clock dropped backlog: running slower than asked
            if duration_s is not None:
                due = min(due, max(0, round((start_sim + duration_s - self.world.time_s) / self.world.tick_s)))
            switch_s = self.faults.next_switch_s() if self.faults is not None else math.inf
            if math.isfinite(switch_s):  # stop at the next fault switch, so it happens at its sim time
                due = min(due, max(0, math.ceil((switch_s - self.world.time_s) / self.world.tick_s - 1e-6)))
            self.world.advance(due)
            if due >= 10:
                tick_cost_s = 0.8 * tick_cost_s + 0.2 * (self.wall() - now) / due
            if self.faults is not None:
                self.faults.update(self.world.time_s)  # scheduled faults switch on the sim clock
            self._dispatch_events()
            if self.sensor is not None:
                self.sensor.poll(self.world.time_s)
            self.frontend.service()
            self._dispatch_events()
            self.stats.turns += 1
            if duration_s is not None and self.world.time_s - start_sim >= duration_s:
                break
            if now >= next_flush:
                next_flush = now + FLUSH_S
                self._flush()
            self._wait(now)
        self.stats.wall_s = self.wall() - start_wall
        self.stats.sim_s = self.world.time_s - start_sim
        return self.stats

    def _wait(self, now: float) -> None:
        next_tick_wall = now + self.clock.tick_s / self.clock.speed
        deadline = min(self.frontend.next_due_wall(), max(next_tick_wall, now + 0.001), now + TURN_S)
        if self.sensor is not None:
            sensor_due = self.sensor.device.next_due_s()
            if math.isfinite(sensor_due):
                deadline = min(deadline, now + max(0.0, sensor_due - self.world.time_s) / self.clock.speed)
        fds = self.frontend.fds()
        sensor_fds = self.sensor.fds() if self.sensor is not None else []
        try:
            readable, _, _ = select.select([*fds, *sensor_fds], [], [], max(0.0, deadline - self.wall()))
        except (InterruptedError, ValueError, OSError):
            return
        for fd in readable:
            if fd in fds:
                self.frontend.on_readable(fds[fd], fd)
            elif self.sensor is not None:
                self.sensor.on_readable(fd, self.world.time_s)
        if readable:
            self._dispatch_events()

    def _dispatch_events(self) -> None:
        events = self.world.pop_events()
        if events:
            self.frontend.on_events(events)

    def _flush(self) -> None:
        if self.tlog is not None:
            self.tlog.flush()
        if self.world.truth is not None:
            self.world.truth.flush()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for link in self.frontend.links:
            link.transport.close()
        if self.sensor is not None:
            self.sensor.close()
        if self.tlog is not None:
            self.tlog.close()
        if self.world.truth is not None:
            self.world.truth.close()
