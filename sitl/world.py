"""The simulated world stepped on one sim clock: river and plume, the boat, the probe.

``River`` holds the plume state (which carries the flow field) and advances it at the
plume's own step. The autopilot feels the surface current at the hull through a
``Mooring``: until the boat is first armed it is moored at its start pose (held at the bank,
as in the field until the mission starts) and feels no current; from then on it feels the
river's. ``World`` steps the autopilot in whole physics ticks and, on every plume step,
advances the river, exposes the probe to the concentration at its position (hull centre,
``probe_depth_m`` deep) and writes a ground-truth row.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TextIO

import numpy as np

from sitl.autopilot import Autopilot, Event
from sitl.probe import ConductivityProbe
from vehicle_model import plume as plume_model


class River:
    """The plume (and its flow field) in sim time; ``current_at`` is the autopilot's current.

    Nothing a boat does changes the river, so several worlds may share one (the strategies of one
    campaign run, ``scenarios.episode.simulate_together``): each world asks for the river at its own
    plume step (:meth:`advance_to`), and the river steps once for all of them."""

    def __init__(self, state: plume_model.PlumeState, rng: np.random.Generator, dt_s: float) -> None:
        if not dt_s > 0:
            raise ValueError(f"plume dt_s must be > 0, got {dt_s}")
        self.state = state
        self.rng = rng
        self.dt_s = dt_s
        self.steps = 0  # plume steps taken since the river was handed to its world(s)

    def advance_to(self, steps: int) -> None:
        """Step until ``steps`` plume steps have been taken; a world behind the river is an error."""
        if steps < self.steps:
            raise RuntimeError(f"a world at plume step {steps} fell behind its shared river (step {self.steps})")
        while self.steps < steps:
            self.step()

    def current_at(self, time_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        u, v = plume_model.current_at(self.state, x_m, y_m)
        return float(u), float(v)

    def step(self) -> None:
        self.state = plume_model.step(self.state, self.dt_s, self.rng)
        self.steps += 1

    def concentration_gpm3(self, x_m: float, y_m: float, depth_m: float) -> float:
        return float(plume_model.concentration_at(self.state, x_m, y_m, depth_m))


class Mooring:
    """The current the boat feels (``current_fn`` of the autopilot): none while moored."""

    def __init__(self, river: River, moored: bool = True) -> None:
        self.river = river
        self.moored = moored

    def __call__(self, time_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        if self.moored:
            return 0.0, 0.0
        return self.river.current_at(time_s, x_m, y_m)


TRUTH_COLUMNS = ("time_s", "x_m", "y_m", "heading_rad", "vx_mps", "vy_mps", "mode", "armed", "goal_x_m",
                 "goal_y_m", "thrust_left_n", "thrust_right_n", "battery_voltage_v", "current_u_mps",
                 "current_v_mps", "concentration_gpm3", "probe_uScm")


class TruthLog:
    """Ground truth as CSV: one row per plume step (``truth.csv``) and the autopilot's events
    (``events.csv``)."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self._rows_file: TextIO = (self.directory / "truth.csv").open("w", newline="")
        self._events_file: TextIO = (self.directory / "events.csv").open("w", newline="")
        self._rows = csv.writer(self._rows_file)
        self._events = csv.writer(self._events_file)
        self._rows.writerow(TRUTH_COLUMNS)
        self._events.writerow(("time_s", "kind", "severity", "text"))

    def row(self, values: tuple) -> None:
        self._rows.writerow(values)

    def event(self, ev: Event) -> None:
        self._events.writerow((f"{ev.time_s:.3f}", ev.kind, ev.severity, ev.text))

    def flush(self) -> None:
        self._rows_file.flush()
        self._events_file.flush()

    def close(self) -> None:
        self._rows_file.close()
        self._events_file.close()


class World:
    """Everything that runs on the sim clock, stepped in whole physics ticks."""

    def __init__(self, autopilot: Autopilot, mooring: Mooring, probe: ConductivityProbe, probe_depth_m: float,
                 physics_rate_hz: float, truth: TruthLog | None = None) -> None:
        self.autopilot = autopilot
        self.mooring = mooring
        self.river = river = mooring.river
        self.probe = probe
        self.probe_depth_m = probe_depth_m
        self.tick_s = 1.0 / physics_rate_hz
        ratio = river.dt_s * physics_rate_hz
        self.ticks_per_plume_step = int(round(ratio))
        if self.ticks_per_plume_step < 1 or abs(ratio - self.ticks_per_plume_step) > 1e-9:
            raise ValueError(f"the plume step ({river.dt_s} s) must be a whole number of physics ticks "
                             f"(1/{physics_rate_hz} s)")
        self.ticks = 0
        self._river_steps0 = river.steps  # the river's step count when this world's clock was 0
        self.truth = truth
        self.concentration_gpm3 = 0.0
        self._sample()

    @property
    def time_s(self) -> float:
        return self.ticks * self.tick_s

    def advance(self, ticks: int) -> None:
        """Step ``ticks`` physics ticks; the river and the probe at every plume step."""
        while ticks > 0:
            n = self.ticks_to_plume_step(ticks)
            self.move(n)
            self.river_step()
            ticks -= n

    def ticks_to_plume_step(self, ticks: int) -> int:
        """How many of ``ticks`` to move before the next plume step (at most ``ticks``)."""
        return min(ticks, self.ticks_per_plume_step - self.ticks % self.ticks_per_plume_step)

    def move(self, ticks: int) -> None:
        """Step the vehicle ``ticks`` physics ticks in the river as it is (no plume step in between)."""
        if self.mooring.moored and self.autopilot.armed:
            self.mooring.moored = False  # armed since the last step: cast off
        self.autopilot.step(ticks * self.tick_s)
        self.ticks += ticks

    def river_step(self) -> None:
        """At a plume step: the river steps (once, if it is shared) and the probe reads it."""
        if self.ticks % self.ticks_per_plume_step == 0:
            self.river.advance_to(self._river_steps0 + self.ticks // self.ticks_per_plume_step)
            self._sample()

    def _sample(self) -> None:
        x_m, y_m = self.autopilot.position_m()
        self.concentration_gpm3 = self.river.concentration_gpm3(x_m, y_m, self.probe_depth_m)
        self.probe.expose(self.time_s, self.concentration_gpm3)
        if self.truth is not None:
            st = self.autopilot.status()
            u, v = self.river.current_at(self.time_s, st.x_m, st.y_m)
            gx, gy = st.goal if st.goal is not None else (math.nan, math.nan)
            self.truth.row((f"{self.time_s:.2f}", f"{st.x_m:.3f}", f"{st.y_m:.3f}", f"{st.heading_rad:.4f}",
                            f"{st.vx_mps:.3f}", f"{st.vy_mps:.3f}", st.mode.name, int(st.armed), f"{gx:.3f}",
                            f"{gy:.3f}", f"{st.thrust_left_n:.2f}", f"{st.thrust_right_n:.2f}",
                            f"{st.battery_voltage_v:.3f}", f"{u:.3f}", f"{v:.3f}",
                            f"{self.concentration_gpm3:.5g}", f"{self.probe.lagged_uScm:.3f}"))

    def pop_events(self) -> list[Event]:
        """The autopilot's events since the last call (also written to the truth log)."""
        events = self.autopilot.pop_events()
        if self.truth is not None:
            for ev in events:
                self.truth.event(ev)
        return events
