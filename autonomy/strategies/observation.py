"""The observation a switching policy sees at each decision, and the actions it may answer with.

One builder serves the boat (a policy flown as a strategy, ``autonomy.strategies.policy``) and the
Gymnasium environment (``scenarios.gym_env``), so a policy trained in one meets the same numbers in
the other. Every entry is a float32 array:

=====================  =====  ==============================================================
key                    shape  meaning
=====================  =====  ==============================================================
estimate_m             (2,)   the belief's estimated source minus the boat's position, ENU m
uncertainty_m          (1,)   U_t = sqrt(trace Sigma_xy) of the belief, m
plume_width_m          (1,)   the estimated plume width sigma_y at the boat, m
far_edge_distance_m    (1,)   distance to the farther estimated plume boundary crosswind, m
since_detection_s      (1,)   time from the newest detection to the newest reading, s
detection_rate_hz      (1,)   detections per second over the last RECENT_WINDOW_S of readings
concentration_gpm3     (1,)   the newest valid reading, g/m^3
contact                (1,)   1 when in contact (a detection within contact_hold_s), else 0
flow_direction_rad     (1,)   the direction the water flows towards, (-pi, pi]
mission_time_s         (1,)   mission-clock time since the search started, s
=====================  =====  ==============================================================

Actions: at the **decision** level an integer :class:`Choice` (source-directed v_e, crossflow v_x,
memory recovery, declare the estimate); at the **motion** level a pair (heading_rad, length_m), the
next leg in ENU, its length clamped to the strategy's [min_step_m, max_step_m].
"""

from __future__ import annotations

import enum
import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

from autonomy.strategies import moves
from autonomy.strategies.state import BeliefParameters, Contact

RECENT_WINDOW_S = 30.0  # the window of detection_rate_hz

#: key -> (shape, low, high): the bounds of :func:`observation_space`
FIELDS: dict[str, tuple[tuple[int, ...], float, float]] = {
    "estimate_m": ((2,), -math.inf, math.inf),
    "uncertainty_m": ((1,), 0.0, math.inf),
    "plume_width_m": ((1,), 0.0, math.inf),
    "far_edge_distance_m": ((1,), 0.0, math.inf),
    "since_detection_s": ((1,), 0.0, math.inf),
    "detection_rate_hz": ((1,), 0.0, math.inf),
    "concentration_gpm3": ((1,), 0.0, math.inf),
    "contact": ((1,), 0.0, 1.0),
    "flow_direction_rad": ((1,), -math.pi, math.pi),
    "mission_time_s": ((1,), 0.0, math.inf),
}

Observation = dict[str, np.ndarray]


class Choice(enum.IntEnum):
    """The decision-level actions."""

    SOURCE_DIRECTED = 0
    CROSSFLOW = 1
    RECOVERY = 2
    DECLARE = 3


def observe(parameters: BeliefParameters, here: moves.Point, *, contact: bool, concentration_gpm3: float,
            newest_reading_s: float, last_detection_s: float, memory: Sequence[Contact], flow_direction_rad: float,
            mission_time_s: float) -> Observation:
    """The observation at a decision (see the module's table)."""
    recent = sum(1 for c in memory if c.time_s > newest_reading_s - RECENT_WINDOW_S)
    values = {
        "estimate_m": (parameters.estimate_m[0] - here[0], parameters.estimate_m[1] - here[1]),
        "uncertainty_m": parameters.uncertainty_m,
        "plume_width_m": parameters.plume_width_m,
        "far_edge_distance_m": parameters.far_edge_distance_m,
        "since_detection_s": max(newest_reading_s - last_detection_s, 0.0),
        "detection_rate_hz": recent / RECENT_WINDOW_S,
        "concentration_gpm3": max(concentration_gpm3, 0.0),
        "contact": 1.0 if contact else 0.0,
        "flow_direction_rad": moves.wrap_rad(flow_direction_rad),
        "mission_time_s": max(mission_time_s, 0.0),
    }
    obs = {key: np.asarray(value, dtype=np.float32).reshape(FIELDS[key][0]) for key, value in values.items()}
    for key, value in obs.items():
        if not np.all(np.isfinite(value)):
            raise ValueError(f"observation {key} is not finite: {value.tolist()} (the belief has degenerated)")
    return obs


def zero_observation() -> Observation:
    """An observation of zeros (the environment's, for an episode that ended before its first decision)."""
    return {key: np.zeros(shape, dtype=np.float32) for key, (shape, _, _) in FIELDS.items()}


def observation_space() -> Any:
    """The observation as a ``gymnasium.spaces.Dict`` (gymnasium is imported only here)."""
    from gymnasium import spaces

    return spaces.Dict({key: spaces.Box(low, high, shape, dtype=np.float32) for key, (shape, low, high)
                        in FIELDS.items()})


def parse_action(action: Any) -> Choice | tuple[float, float]:
    """A policy's answer as a :class:`Choice` (decision level) or (heading_rad, length_m) (motion
    level); anything else is refused with what was wrong."""
    array = np.asarray(action)
    if array.shape == () and (isinstance(action, numbers.Integral) or np.issubdtype(array.dtype, np.integer)):
        value = int(array)
        if value not in tuple(Choice):
            raise ValueError(f"decision action must be one of {[f'{c.value}={c.name}' for c in Choice]}, "
                             f"got {value}")
        return Choice(value)
    if array.shape == (2,) and np.issubdtype(array.dtype, np.number):
        heading, length = (float(v) for v in array)
        if not (math.isfinite(heading) and math.isfinite(length)) or length < 0:
            raise ValueError(f"motion action must be a finite heading_rad and a length_m >= 0, got {array.tolist()}")
        return heading, length
    raise ValueError(f"a policy must return an integer Choice (0-3) or (heading_rad, length_m), got {action!r}")
