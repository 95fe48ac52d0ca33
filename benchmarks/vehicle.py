"""Real-time factor of the simulated boat on one core: hull + thrusters + pack, and with the autopilot.

Target (issue 4): >= 2000x at 100 Hz physics for hull + thrusters + autopilot. The autopilot flies
a 200 m mission in a 1.5 m/s river; a front-end steps one guidance period (0.05 s) per call, a
campaign larger chunks. Each figure is the best of several repeats, with the spread.
Run: python -m benchmarks.vehicle
"""

from __future__ import annotations

import math
import os
import statistics
import time

from sitl.autopilot import Autopilot, Waypoint
from sitl.kinematic import KinematicAgent
from vehicle_model.boat import Boat

SIM_S = 600.0
REPEATS = 5


def mission() -> list[Waypoint]:
    return [Waypoint(40.0 * math.cos(a), 40.0 * math.sin(a)) for a in (0.0, 2.1, 4.2)] + [Waypoint(0.0, 0.0)]


def time_autopilot(chunk_s: float) -> float:
    ap = Autopilot(current_fn=lambda t_s, x_m, y_m: (-1.5, 0.0))
    ap.arm()
    ap.upload_mission(mission())
    ap.start_mission()
    n = round(SIM_S / chunk_s)
    t0 = time.perf_counter()
    for _ in range(n):
        ap.step(chunk_s)
        ap.status()
    return time.perf_counter() - t0


def time_plant() -> float:
    boat = Boat(dt_s=0.01)
    t0 = time.perf_counter()
    for _ in range(round(SIM_S / 0.05)):  # commands change at 20 Hz, as from the guidance
        boat.step(0.3, 0.25, (-1.5, 0.0), n_steps=5)
    return time.perf_counter() - t0


def time_kinematic() -> float:
    agent = KinematicAgent()
    agent.arm()
    agent.upload_mission(mission())
    agent.start_mission()
    t0 = time.perf_counter()
    for _ in range(round(SIM_S / 0.5)):
        agent.step(0.5)
    return time.perf_counter() - t0


def report(name: str, run) -> None:
    run()  # compile / warm up
    factors = [SIM_S / run() for _ in range(REPEATS)]
    print(f"{name:58s} best {max(factors):8.0f}x  median {statistics.median(factors):8.0f}x  "
          f"worst {min(factors):8.0f}x")


def main() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    print(f"real-time factor (sim s / wall s) over {SIM_S:g} s of sim time, {REPEATS} repeats, one core")
    report("plant: hull + 2 T200 + pack, 100 Hz", time_plant)
    report("autopilot + plant, 100 Hz physics / 20 Hz guidance, step(0.05)", lambda: time_autopilot(0.05))
    report("autopilot + plant, 100 Hz physics / 20 Hz guidance, step(1.0)", lambda: time_autopilot(1.0))
    report("kinematic agent, 20 Hz, step(0.5)", time_kinematic)


if __name__ == "__main__":
    main()
