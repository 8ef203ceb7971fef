"""The one conversion between the core's axes and Panda3D's.

Glossary:
- Core: right-handed, +Y up, ground y = 0, metres; heading 0 faces +Z and positive heading
  turns toward +X (a left turn, since +X is on the left of a figure facing +Z).
- Panda3D: right-handed, +Z up, +Y forward.
- The map ``(x, y, z) -> (x, -z, y)`` is a rotation (determinant +1) of -90 degrees about +X,
  so handedness is kept: a left turn in the core is a left turn on the screen. Core +Z (heading
  0) becomes Panda -Y; core +X stays +X.
"""

from __future__ import annotations

import numpy as np


def to_panda(points: np.ndarray) -> np.ndarray:
    """Core points ``(..., 3)`` (x, y, z) metres, +Y up -> Panda points ``(..., 3)``, +Z up."""
    p = np.asarray(points, dtype=np.float64)
    out = np.empty(p.shape, dtype=np.float64)
    out[..., 0] = p[..., 0]
    out[..., 1] = -p[..., 2]
    out[..., 2] = p[..., 1]
    return out


def from_panda(points: np.ndarray) -> np.ndarray:
    """Inverse of ``to_panda``: Panda points ``(..., 3)`` -> core points ``(..., 3)``."""
    p = np.asarray(points, dtype=np.float64)
    out = np.empty(p.shape, dtype=np.float64)
    out[..., 0] = p[..., 0]
    out[..., 1] = p[..., 2]
    out[..., 2] = -p[..., 1]
    return out
