"""The cognitive half of every strategy: a Gaussian plume model and a particle filter over the source.

Runs on the boat: imports nothing from the simulator. See ``gaussian_plume`` (the forward model),
``particle_filter`` (:class:`ParticleBelief`) and ``metrics`` (what the strategies read off it).
"""

from autonomy.belief.gaussian_plume import THETA_NAMES, concentration, concentration_reference
from autonomy.belief.metrics import (
    BeliefSummary,
    PlumeBoundaries,
    estimate_map,
    estimate_mean,
    plume_boundaries,
    plume_width_m,
    source_std_m,
    summary,
    uncertainty_m,
)
from autonomy.belief.particle_filter import LIKELIHOODS, ParticleBelief

__all__ = [
    "LIKELIHOODS",
    "THETA_NAMES",
    "BeliefSummary",
    "ParticleBelief",
    "PlumeBoundaries",
    "concentration",
    "concentration_reference",
    "estimate_map",
    "estimate_mean",
    "plume_boundaries",
    "plume_width_m",
    "source_std_m",
    "summary",
    "uncertainty_m",
]
