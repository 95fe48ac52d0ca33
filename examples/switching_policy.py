"""A trained switching policy as an OSL strategy: ``--strategy policy:examples/switching_policy.py:policy``.

It loads the PPO model ``examples/train_switching.py`` saved (``$OSL_SWITCHING_MODEL``, default
``runs/train/switching_ppo.zip``) on its first call and answers each decision with the model's most
likely :class:`~autonomy.strategies.observation.Choice`. Needs the ``rl`` extra
(``pip install -e '.[rl]'``); it loads nothing of the simulator, so it flies on the boat too.
"""

from __future__ import annotations

import functools
import math
import os

import numpy as np

from autonomy.strategies.observation import FIELDS, Choice

DEFAULT_MODEL = "runs/train/switching_ppo.zip"
MODEL_ENV = "OSL_SWITCHING_MODEL"

# each observation entry divided by a typical size, so that the network sees numbers near 1
SCALE = {"estimate_m": 50.0, "uncertainty_m": 20.0, "plume_width_m": 10.0, "far_edge_distance_m": 20.0,
         "since_detection_s": 60.0, "detection_rate_hz": 1.0, "concentration_gpm3": 10.0, "contact": 1.0,
         "flow_direction_rad": math.pi, "mission_time_s": 1800.0}


def features(observation) -> np.ndarray:
    """The observation flattened in :data:`FIELDS` order and scaled (what the network sees)."""
    return np.concatenate([np.asarray(observation[key], dtype=np.float32).ravel() / SCALE[key]
                           for key in FIELDS]).astype(np.float32)


@functools.lru_cache(maxsize=1)
def _model(path: str):
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    return PPO.load(path, device="cpu")


def policy(observation) -> Choice:
    action, _ = _model(os.environ.get(MODEL_ENV, DEFAULT_MODEL)).predict(features(observation), deterministic=True)
    return Choice(int(action))
