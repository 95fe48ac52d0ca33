"""The one world builder: a scenario and a seed -> the simulated world, for episodes and ``osl sitl``.

The world is the scenario's Farrell plume (spun up for ``plume.warmup_s``) in its river, the vehicle
at the start pose and the conductivity probe (``sitl.world.World``). The vehicle is the paper's point
agent (``kinematic``) or the hull, thrusters and autopilot core (``dynamic``, also what ``osl sitl``
serves). The boat lies moored at its start pose (feels no current) until it is first armed.
"""

from __future__ import annotations

from pathlib import Path

from autonomy.seeding import EpisodeSeed
from scenarios.catalog import Scenario
from sitl.autopilot import Autopilot
from sitl.kinematic import KinematicAgent
from sitl.probe import ConductivityProbe
from sitl.world import Mooring, River, TruthLog, World
from vehicle_model import plume as plume_model

MODES = ("kinematic", "dynamic")
PHYSICS_RATE_HZ = {"kinematic": 10.0, "dynamic": 100.0}  # world ticks per second
GUIDANCE_RATE_HZ = 20.0  # the autopilot's guidance loop (dynamic)


def check_mode(mode: str) -> None:
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; known: {', '.join(MODES)} (sitl runs with osl sitl + osl mission)")


def build_river(scenario: Scenario, seed: EpisodeSeed) -> River:
    """The plume and its flow, spun up for ``plume.warmup_s``, on the seed's plume stream."""
    rng = seed.generator("plume")
    state = plume_model.init_plume(scenario.domain, scenario.source, scenario.flow, scenario.plume, rng)
    return River(plume_model.spin_up(state, rng), rng, scenario.plume.dt_s)


def build_world(scenario: Scenario, seed: EpisodeSeed, mode: str, *, river: River | None = None,
                truth_dir: str | Path | None = None) -> World:
    """The river (built here, or one shared with other worlds of the same scenario and seed), the
    vehicle at its start pose and the probe; ``truth_dir``: the folder of the ground-truth log
    (``truth.csv``), if one is kept."""
    check_mode(mode)
    gens = seed.generators()
    mooring = Mooring(build_river(scenario, seed) if river is None else river)  # no current until armed
    start = (scenario.start.x_m, scenario.start.y_m, scenario.start.heading_rad)
    rate_hz = PHYSICS_RATE_HZ[mode]
    if mode == "kinematic":
        vehicle = KinematicAgent(start=start, rate_hz=rate_hz)
    else:
        vehicle = Autopilot(start=start, current_fn=mooring, physics_rate_hz=rate_hz,
                            guidance_rate_hz=GUIDANCE_RATE_HZ)
    probe = ConductivityProbe(scenario.sensor, gens["sensor"])
    truth = TruthLog(truth_dir) if truth_dir is not None else None
    return World(vehicle, mooring, probe, scenario.sensor.depth_m, rate_hz, truth)
