"""Test doubles for the strategy tests: a kinematic point agent, a scripted sensor and a blackboard
holding a mission's initial state."""

from __future__ import annotations

import math

import py_trees
from py_trees.common import Access

from autonomy.ports import Sample
from autonomy.strategies import MissionStatus
from autonomy.strategies.helm import Helm
from autonomy.strategies.records import DecisionRecord
from autonomy.strategies.state import KEYS, NAMESPACE


class KinematicAgent:
    """A point moving straight to its goal at ``speed_mps`` when stepped; implements the Vehicle port
    and logs every command."""

    def __init__(self, x_m: float = 0.0, y_m: float = 0.0, *, speed_mps: float = 0.5, time_s: float = 0.0) -> None:
        self.x, self.y = float(x_m), float(y_m)
        self.speed_mps = speed_mps
        self.t = float(time_s)
        self.goal: tuple[float, float] | None = None
        self.heading = 0.0
        self.commands: list[tuple] = []
        self.travelled_m = 0.0

    @property
    def time_s(self) -> float:
        return self.t

    def position_m(self) -> tuple[float, float]:
        return (self.x, self.y)

    def heading_rad(self) -> float:
        return self.heading

    def goto(self, x_m: float, y_m: float) -> None:
        self.commands.append(("goto", x_m, y_m, self.t))
        self.goal = (x_m, y_m)

    def goal_reached(self) -> bool:
        return self.goal is None or (self.x, self.y) == self.goal

    def hold(self) -> None:
        self.commands.append(("hold", self.t))
        self.goal = None

    def step(self, dt_s: float) -> None:
        self.t += dt_s
        if self.goal is None:
            return
        dx, dy = self.goal[0] - self.x, self.goal[1] - self.y
        d = math.hypot(dx, dy)
        reach = self.speed_mps * dt_s
        if d <= reach:
            self.x, self.y = self.goal
            self.travelled_m += d
        else:
            self.heading = math.atan2(dy, dx)
            self.x += reach * dx / d
            self.y += reach * dy / d
            self.travelled_m += reach

    def teleport(self, x_m: float, y_m: float) -> None:
        self.x, self.y = float(x_m), float(y_m)


class ScriptedSensor:
    """Hands over the samples pushed since the last drain; ``latest`` is the last pushed."""

    def __init__(self) -> None:
        self.sample: Sample | None = None
        self._queue: list[Sample] = []

    def push(self, time_s: float, concentration_gpm3: float, position_m=None) -> None:
        self.sample = Sample(time_s, concentration_gpm3, position_m)
        self._queue.append(self.sample)

    def latest(self) -> Sample | None:
        return self.sample

    def drain(self) -> list[Sample]:
        taken, self._queue = self._queue, []
        return taken


class RecordingBelief:
    """Records the readings it is given (for the Sensing tests)."""

    def __init__(self) -> None:
        self.readings: list[tuple[float, float, float]] = []

    def update(self, x_m: float, y_m: float, concentration_gpm3: float) -> bool:
        self.readings.append((x_m, y_m, concentration_gpm3))
        return math.isfinite(concentration_gpm3) and concentration_gpm3 >= 0


def mission_board(started_s: float = 0.0, namespace: str = NAMESPACE) -> py_trees.blackboard.Client:
    """A blackboard client with write access to every mission key, set to its initial value."""
    board = py_trees.blackboard.Client(name="test board", namespace=namespace)
    for key, (_, initial) in KEYS.items():
        board.register_key(key, access=Access.WRITE)
        board.set(key, initial())
    board.set("state/started_s", started_s)
    return board


class FakeClock:
    """A processor clock that advances by ``step`` at every reading."""

    def __init__(self, step: float = 0.001) -> None:
        self.now, self.step = 0.0, step

    def __call__(self) -> float:
        self.now += self.step
        return self.now


def ports(agent: KinematicAgent, sensor: ScriptedSensor | None = None, **extra) -> dict:
    """The setup() keyword arguments of a behaviour under test."""
    return {"helm": Helm(agent), "sensor": sensor or ScriptedSensor(), "record": DecisionRecord(),
            "cpu_clock": FakeClock(), **extra}


class StaticPlume:
    """A steady Gaussian plume from a surface point source with a surface sensor (the test world):
    C = Q / (2 pi d sqrt(D_y D_z)) exp(-u r^2 / (4 D_y d)) at downflow distance d > 0, crossflow offset r."""

    def __init__(self, source_m=(140.0, 0.0), q_gps=20.0, dy_m2ps=0.05, dz_m2ps=0.05, flow_speed_mps=1.0,
                 flow_direction_rad=math.pi) -> None:
        self.source_m, self.q, self.dy, self.dz = source_m, q_gps, dy_m2ps, dz_m2ps
        self.u, self.phi = flow_speed_mps, flow_direction_rad

    def concentration(self, x_m: float, y_m: float) -> float:
        ex, ey = x_m - self.source_m[0], y_m - self.source_m[1]
        d = ex * math.cos(self.phi) + ey * math.sin(self.phi)
        r = -ex * math.sin(self.phi) + ey * math.cos(self.phi)
        if d <= 0:
            return 0.0
        return self.q / (2 * math.pi * d * math.sqrt(self.dy * self.dz)) * math.exp(-self.u * r * r / (4 * self.dy * d))


class IntermittentPlume:
    """The plume seen through patchy turbulence: each reading is 0 with probability ``gap_probability``."""

    def __init__(self, plume: StaticPlume, gap_probability: float, rng) -> None:
        self.plume, self.p, self.rng = plume, gap_probability, rng
        self.source_m = plume.source_m

    def concentration(self, x_m: float, y_m: float) -> float:
        return 0.0 if self.rng.random() < self.p else self.plume.concentration(x_m, y_m)


class Outcome:
    """How a scripted episode ended."""

    def __init__(self, *, passed: bool, declared_error_m: float | None, time_s: float, travelled_m: float,
                 closest_m: float) -> None:
        self.passed, self.declared_error_m = passed, declared_error_m
        self.time_s, self.travelled_m, self.closest_m = time_s, travelled_m, closest_m

    def found(self, declaration_radius_m: float = 5.0) -> bool:
        return self.passed or (self.declared_error_m is not None and self.declared_error_m <= declaration_radius_m)

    def __repr__(self) -> str:
        return (f"Outcome(passed={self.passed}, declared_error_m={self.declared_error_m}, time_s={self.time_s:.1f}, "
                f"travelled_m={self.travelled_m:.1f}, closest_m={self.closest_m:.2f})")


def run_episode(mission, agent: KinematicAgent, sensor: ScriptedSensor, plume: StaticPlume, *, rate_hz: float = 2.0,
                substeps: int = 5, max_time_s: float = 1800.0, pass_radius_m: float = 2.0) -> Outcome:
    """Sample, tick, move, until the source is passed over (within ``pass_radius_m``), declared, the
    mission fails or ``max_time_s`` of mission time is spent."""
    dt = 1.0 / rate_hz / substeps
    closest = math.inf
    while agent.time_s < max_time_s:
        sensor.push(agent.time_s, plume.concentration(*agent.position_m()))
        if mission.tick() is not MissionStatus.RUNNING:
            break
        for _ in range(substeps):
            agent.step(dt)
            closest = min(closest, math.dist(agent.position_m(), plume.source_m))
        if closest <= pass_radius_m:
            break
    passed = closest <= pass_radius_m
    mission.stop()
    declared = mission.declared_source_m
    error = None if declared is None else math.dist(declared, plume.source_m)
    return Outcome(passed=passed, declared_error_m=error, time_s=agent.time_s, travelled_m=agent.travelled_m,
                   closest_m=closest)
