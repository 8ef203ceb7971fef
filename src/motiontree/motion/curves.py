"""Easing curves from 0 to 1 on [0, 1], each written once, clamped outside the interval.

Glossary:
- ``u``: the curve's parameter, unitless; below 0 it is taken as 0 and above 1 as 1.
- smoothstep: the cubic Hermite ease ``3u^2 - 2u^3``: zero slope at both ends (C1 joins).
  Blends of poses and the playback's fade of a transition offset use it.
- smootherstep: Perlin's quintic ease ``6u^5 - 15u^4 + 10u^3``: zero slope and zero curvature
  at both ends (C2 joins). The procedural library's speed ramps use it, so that acceleration
  starts and ends at zero.

Each takes a Python float (and returns one: playback calls it per frame, where numpy's
per-call cost would dominate) or an array of any shape (and returns a float64 array of that
shape).
"""

from __future__ import annotations

from typing import overload

import numpy as np


@overload
def smoothstep(u: float) -> float: ...
@overload
def smoothstep(u: np.ndarray) -> np.ndarray: ...
def smoothstep(u: float | np.ndarray) -> float | np.ndarray:
    """Cubic ease ``3u^2 - 2u^3`` of ``u`` clamped to [0, 1]."""
    if isinstance(u, np.ndarray):
        v = np.clip(u.astype(np.float64), 0.0, 1.0)
        return v * v * (3.0 - 2.0 * v)
    x = min(1.0, max(0.0, float(u)))
    return x * x * (3.0 - 2.0 * x)


@overload
def smootherstep(u: float) -> float: ...
@overload
def smootherstep(u: np.ndarray) -> np.ndarray: ...
def smootherstep(u: float | np.ndarray) -> float | np.ndarray:
    """Quintic ease ``6u^5 - 15u^4 + 10u^3`` of ``u`` clamped to [0, 1]."""
    if isinstance(u, np.ndarray):
        v = np.clip(u.astype(np.float64), 0.0, 1.0)
        return v * v * v * (10.0 + v * (-15.0 + 6.0 * v))
    x = min(1.0, max(0.0, float(u)))
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def smootherstep_rate(u: float | np.ndarray) -> np.ndarray:
    """Derivative of ``smootherstep`` with respect to ``u``: ``30 u^2 (1 - u)^2`` inside
    (0, 1), 0 outside (where the clamped curve is flat); float64 of ``u``'s shape."""
    v = np.asarray(u, dtype=np.float64)
    inside = (v > 0.0) & (v < 1.0)
    return np.where(inside, 30.0 * v * v * (1.0 - v) ** 2, 0.0)
