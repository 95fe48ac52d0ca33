"""Episode seeding: one key per (campaign seed, scenario index, run index).

The strategy is not part of the key, so every strategy meets the same plume, current,
sensor noise and start in run *i* of a campaign. Each episode spawns named child
generators in a fixed order; a new consumer is appended at the end of ``CHILDREN`` so
that the streams of the existing ones never change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CHILDREN: tuple[str, ...] = ("plume", "current", "sensor", "filter", "strategy", "vehicle", "faults")


@dataclass(frozen=True)
class EpisodeSeed:
    """The reproducible identity of one episode's randomness."""

    campaign_seed: int
    scenario_index: int
    run_index: int

    def __post_init__(self) -> None:
        for name in ("campaign_seed", "scenario_index", "run_index"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {value!r}")

    @property
    def sequence(self) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.campaign_seed, spawn_key=(self.scenario_index, self.run_index))

    def generators(self) -> dict[str, np.random.Generator]:
        """Fresh generators, one per name in :data:`CHILDREN`, identical on every call."""
        parent = self.sequence
        return {
            name: np.random.Generator(
                np.random.PCG64(np.random.SeedSequence(parent.entropy, spawn_key=(*parent.spawn_key, i)))
            )
            for i, name in enumerate(CHILDREN)
        }

    def generator(self, name: str) -> np.random.Generator:
        if name not in CHILDREN:
            raise KeyError(f"unknown generator {name!r}; known: {', '.join(CHILDREN)}")
        return self.generators()[name]

    def as_dict(self) -> dict[str, int]:
        return {"campaign_seed": self.campaign_seed, "scenario_index": self.scenario_index,
                "run_index": self.run_index}
