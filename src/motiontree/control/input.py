"""Keys and stick to a camera-space command.

Glossary:
- Camera space: ``x`` right on the screen, ``y`` up on the screen (on the ground: away from the
  camera). A command is ``(2,)`` float64 of length 1 (a direction) or 0 (no key: come to rest).
- Keys: the arrow keys ``up``, ``down``, ``left``, ``right`` and ``w``, ``a``, ``s``, ``d``
  (the same four directions). Two keys at right angles give a diagonal; opposite keys cancel.
- Direction index ``k`` in 0..7: the eight key directions clockwise from "up" in 45 degree
  steps: 0 up, 1 up-right, 2 right, 3 down-right, 4 down, 5 down-left, 6 left, 7 up-left.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

KEY_VECTORS: dict[str, tuple[float, float]] = {
    "up": (0.0, 1.0),
    "down": (0.0, -1.0),
    "left": (-1.0, 0.0),
    "right": (1.0, 0.0),
    "w": (0.0, 1.0),
    "s": (0.0, -1.0),
    "a": (-1.0, 0.0),
    "d": (1.0, 0.0),
}

#: Arrow keys that make each of the eight directions (index as in the glossary).
DIRECTION_KEYS: tuple[tuple[str, ...], ...] = (
    ("up",),
    ("up", "right"),
    ("right",),
    ("down", "right"),
    ("down",),
    ("down", "left"),
    ("left",),
    ("up", "left"),
)


def keys_to_command(keys: Iterable[str]) -> np.ndarray:
    """Camera-space command ``(2,)`` float64 for the held ``keys`` (unknown names are ignored).

    Returns a unit vector, or zeros when no key is held or the keys cancel out.
    """
    x = y = 0.0
    for k in set(keys):
        kv = KEY_VECTORS.get(k.lower())
        if kv is not None:
            x += kv[0]
            y += kv[1]
    # "w" and "up" together mean up once, not twice as fast.
    x, y = min(max(x, -1.0), 1.0), min(max(y, -1.0), 1.0)
    n = math.hypot(x, y)
    return np.array([x / n, y / n]) if n > 0.0 else np.zeros(2, dtype=np.float64)


def stick_to_command(x: float, y: float, deadzone: float = 0.2) -> np.ndarray:
    """Camera-space command ``(2,)`` from an analog stick (``x`` right, ``y`` up, each in [-1, 1]).

    Inside the dead zone the command is zero; outside, the direction is kept and the length
    rescaled from ``deadzone..1`` to ``0..1`` (the planner only uses the direction).
    """
    n = math.hypot(x, y)
    if not math.isfinite(n) or n <= deadzone:
        return np.zeros(2, dtype=np.float64)
    scale = min(1.0, (n - deadzone) / (1.0 - deadzone)) / n
    return np.array([x * scale, y * scale], dtype=np.float64)


def direction_vector(k: int) -> np.ndarray:
    """Unit camera-space vector ``(2,)`` of direction index ``k`` (see the glossary)."""
    a = (k % 8) * math.pi / 4.0
    return np.array([math.sin(a), math.cos(a)], dtype=np.float64)


def direction_keys(k: int) -> tuple[str, ...]:
    """The arrow keys to hold for direction index ``k``."""
    return DIRECTION_KEYS[k % 8]


def best_direction(command: np.ndarray) -> int | None:
    """Index of the key direction closest to camera-space ``command (2,)``; None for zero."""
    n = math.hypot(float(command[0]), float(command[1]))
    if n == 0.0:
        return None
    a = math.atan2(float(command[0]), float(command[1]))
    return int(round(a / (math.pi / 4.0))) % 8
