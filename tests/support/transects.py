"""Sampling paths shared by the belief tests and benchmarks/belief.py."""

from __future__ import annotations

import math

import numpy as np


def zigzag(x0: float = 60.0, x1: float = 160.0, half_width_m: float = 8.0) -> np.ndarray:
    """A zig-zag upflow (+x, against the flow) at 0.5 m/s sampled at 2 Hz, legs 60 degrees off upflow."""
    step, ang, pts, x, y, side = 0.25, math.radians(60.0), [], x0, 0.0, 1
    while x < x1:
        x += step * math.cos(ang)
        y += side * step * math.sin(ang)
        if abs(y) > half_width_m:
            side = -side
        pts.append((x, y))
    return np.array(pts)
