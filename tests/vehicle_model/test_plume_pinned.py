"""The plume's bits are pinned: campaign results stay valid across speed-ups.

The hashes were recorded when the walk's increments became uniform (commit d93e680; from commit
edf2f8c to b75900a they were Gaussian, and the hashes began 4ef06372 and b2349a9b). A change that alters the
random stream (which draws, their order, their sizes) or the arithmetic of a step changes them; such a
change also changes every recorded episode, so it must not be taken silently.
"""

from __future__ import annotations

import hashlib
import struct

import numpy as np
import pytest

from scenarios.catalog import load_scenario
from vehicle_model import plume as pl

# scenario -> sha256 of the state after init_plume(seed 2024) and PINNED_STEPS steps at the scenario's dt,
# then one shortened step of 0.037 s (advance's last step); the generator's next double and the concentration
# along the source's axis at three depths are hashed too.
PINNED = {
    "s3": "12d99a613d388fd7bdb674c869071e4d857721e952f38c464b4ef56eb9660672",
    "mondego": "a10265d2966723bec4713f81db3106b70855cf451a2e99c27886d6157b8ca261",
}
PINNED_STEPS = 1500


def state_digest(state: pl.PlumeState, rng: np.random.Generator) -> str:
    h = hashlib.sha256()
    for a in (state.x_m, state.y_m, state.depth_m, state.r2_m2, state.flow.u_mps, state.flow.v_mps,
              state.flow.noise):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(struct.pack("<5d", state.time_s, state.flow.time_s, state.released_g, state.removed_g,
                         rng.random()))
    source = state.source
    xs = source.x_m - np.linspace(0.0, 60.0, 13)
    for depth in (0.0, source.depth_m, state.domain.depth_m):
        h.update(np.asarray(pl.concentration_at(state, xs, source.y_m, depth)).tobytes())
    return h.hexdigest()


def pinned_run(name: str) -> tuple[pl.PlumeState, np.random.Generator]:
    s = load_scenario(name)
    rng = np.random.default_rng(2024)
    state = pl.init_plume(s.domain, s.source, s.flow, s.plume, rng)
    for _ in range(PINNED_STEPS):
        state = pl.step(state, s.plume.dt_s, rng)
    return pl.step(state, 0.037, rng), rng


@pytest.mark.parametrize("name", sorted(PINNED))
def test_plume_run_is_bit_for_bit_the_recorded_one(name):
    state, rng = pinned_run(name)
    assert state.n_filaments > 300  # a developed plume, not an empty one
    assert state_digest(state, rng) == PINNED[name]
