"""Moving obstacles: axis-aligned boxes that follow a scripted, periodic path.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds. A box is ``[minx, miny, minz, maxx, maxy, maxz]``.
- Moving box ``m``: a fixed ``size[m] = (sx, sy, sz)`` (metres, all > 0) and keys
  ``key_start[m]:key_start[m + 1]`` of ``key_time (K,)`` (seconds, strictly increasing per
  box) and ``key_min (K, 3)`` (the box's minimum corner at that time). Between two keys the
  corner moves linearly; at time ``t`` the box is ``[p, p + size]`` with ``p = position(t)``.
- Span: ``last key time - first key time``. Mode ``loop`` (0) repeats the keys with period
  ``span`` (the corner jumps from the last key back to the first: repeat the first key at the
  end for a closed path); ``ping-pong`` (1) runs the keys forward then backward, period
  ``2 span``. Before the first key time the path repeats the same way (time is periodic).
- A moving box with one key stands still: it is a static box.
- Phase: ``u = s - floor(s / period) period`` with ``s = t - first key time``, clamped to
  ``[0, period]``; ping-pong reflects ``u > span`` to ``period - u``. The key segment is the
  last ``j`` with ``key_time[j] <= first + u`` (at most the second-to-last key) and
  ``alpha = (first + u - key_time[j]) / (key_time[j + 1] - key_time[j])`` clamped to
  ``[0, 1]``; ``p = key_min[j] + alpha (key_min[j + 1] - key_min[j])``. The kernels in
  ``scene.timed`` compute the same expressions in the same order, so positions agree to the bit.
- Path box: the AABB of the box over all its keys (``path_boxes``), a superset of where it
  can ever be (padded by ``PATH_PAD_M`` for the interpolation's rounding).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "MODES",
    "LOOP",
    "PING_PONG",
    "NO_MOVING",
    "PATH_PAD_M",
    "MovingBoxes",
    "moving_boxes_at",
    "moving_positions",
    "moving_problems",
    "path_boxes",
    "period_text",
    "travel_m",
]

LOOP = 0
PING_PONG = 1
#: Mode names as written in files, by mode number.
MODES: tuple[str, ...] = ("loop", "ping-pong")

# Interpolating between two keys can land an ulp outside them; growing the path box by far
# more than that keeps it a superset of every position (coordinates up to about 1e5 m).
PATH_PAD_M = 1e-9


def _ro(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class MovingBoxes:
    """The moving boxes of a scene as a struct of arrays (see the module glossary).

    ``M`` boxes, ``K`` keys in all; arrays are read-only. Shapes are checked, values are not
    (``moving_problems`` reports non-finite numbers, empty sizes and unordered key times).
    """

    size: np.ndarray  # (M, 3) float64, metres
    key_start: np.ndarray  # (M + 1,) int64
    key_time: np.ndarray  # (K,) float64, seconds
    key_min: np.ndarray  # (K, 3) float64, metres, the minimum corner at each key
    mode: np.ndarray  # (M,) int64, LOOP or PING_PONG
    kinds: tuple[str, ...] = ()  # (M,) what each box is, for drawing

    def __post_init__(self) -> None:
        size = np.array(self.size, dtype=np.float64).reshape(-1, 3)
        m = size.shape[0]
        start = np.array(self.key_start, dtype=np.int64).reshape(-1)
        if m == 0 and start.size == 0:
            start = np.zeros(1, dtype=np.int64)
        key_time = np.array(self.key_time, dtype=np.float64).reshape(-1)
        key_min = np.array(self.key_min, dtype=np.float64).reshape(-1, 3)
        mode = np.array(self.mode, dtype=np.int64).reshape(-1)
        if start.shape != (m + 1,) or start[0] != 0 or np.any(np.diff(start) < 1):
            raise ValueError(f"key_start must be ({m + 1},) from 0 with at least one key per "
                             f"box, got {start.tolist()}")
        if key_time.shape[0] != start[-1] or key_min.shape[0] != start[-1]:
            raise ValueError(f"{start[-1]} keys expected, got {key_time.shape[0]} times and "
                             f"{key_min.shape[0]} positions")
        if mode.shape != (m,) or np.any((mode != LOOP) & (mode != PING_PONG)):
            raise ValueError(f"mode must be ({m},) of {LOOP} (loop) or {PING_PONG} (ping-pong)")
        kinds = tuple(str(k) for k in self.kinds) if self.kinds else ("moving",) * m
        if len(kinds) != m:
            raise ValueError(f"{len(kinds)} kinds for {m} moving boxes")
        for name, arr in (("size", size), ("key_start", start), ("key_time", key_time),
                          ("key_min", key_min), ("mode", mode)):
            object.__setattr__(self, name, _ro(arr))
        object.__setattr__(self, "kinds", kinds)

    @classmethod
    def from_paths(cls, paths: list[tuple[Any, Any, Any, str]],
                   kinds: tuple[str, ...] = ()) -> MovingBoxes:
        """Moving boxes from ``(size (3,), times (k,), mins (k, 3), mode name)`` per box."""
        if not paths:
            return cls(np.zeros((0, 3)), np.zeros(1, dtype=np.int64), np.zeros(0),
                       np.zeros((0, 3)), np.zeros(0, dtype=np.int64), kinds)
        counts = [len(np.atleast_1d(p[1])) for p in paths]
        return cls(
            size=np.array([p[0] for p in paths], dtype=np.float64),
            key_start=np.concatenate(([0], np.cumsum(counts))),
            key_time=np.concatenate([np.atleast_1d(np.asarray(p[1], dtype=np.float64))
                                     for p in paths]),
            key_min=np.concatenate([np.asarray(p[2], dtype=np.float64).reshape(-1, 3)
                                    for p in paths]),
            mode=np.array([MODES.index(p[3]) for p in paths], dtype=np.int64),
            kinds=kinds,
        )

    @property
    def n_boxes(self) -> int:
        return int(self.size.shape[0])

    def keys(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """Key times ``(k,)`` and minimum corners ``(k, 3)`` of moving box ``m``."""
        a, b = int(self.key_start[m]), int(self.key_start[m + 1])
        return self.key_time[a:b], self.key_min[a:b]

    def period_s(self, m: int) -> float:
        """Seconds after which box ``m`` is where it was (0 for a box with one key)."""
        t, _ = self.keys(m)
        span = float(t[-1] - t[0])
        return 2.0 * span if self.mode[m] == PING_PONG else span

    def subset(self, keep: np.ndarray) -> MovingBoxes:
        """The moving boxes ``keep`` (indices or an ``(M,)`` bool mask), in order."""
        idx = np.arange(self.n_boxes)[keep]
        return MovingBoxes.from_paths(
            [(self.size[m], *self.keys(m), MODES[int(self.mode[m])]) for m in idx.tolist()],
            tuple(self.kinds[m] for m in idx.tolist()))

    def to_json_dict(self) -> list[dict[str, Any]]:
        """Plain data, metres and seconds: one dict per moving box."""
        out = []
        for m in range(self.n_boxes):
            t, p = self.keys(m)
            out.append({"kind": self.kinds[m], "size": self.size[m].tolist(),
                        "mode": MODES[int(self.mode[m])], "times": t.tolist(),
                        "min": p.tolist()})
        return out


NO_MOVING = MovingBoxes.from_paths([])


def moving_positions(moving: MovingBoxes, times: np.ndarray) -> np.ndarray:
    """Minimum corners ``(N, M, 3)`` float64 of every moving box at ``times (N,)`` seconds.

    The numpy statement of the glossary's formula (the oracle of the kernels' position).
    """
    ts = np.asarray(times, dtype=np.float64).reshape(-1)
    out = np.empty((ts.shape[0], moving.n_boxes, 3), dtype=np.float64)
    for m in range(moving.n_boxes):
        kt, kp = moving.keys(m)
        if kt.shape[0] == 1:
            out[:, m] = kp[0]
            continue
        first = kt[0]
        span = kt[-1] - first
        period = 2.0 * span if moving.mode[m] == PING_PONG else span
        s = ts - first
        u = s - np.floor(s / period) * period
        u = np.minimum(np.maximum(u, 0.0), period)
        if moving.mode[m] == PING_PONG:
            u = np.where(u > span, period - u, u)
        tt = first + u
        j = np.clip(np.searchsorted(kt, tt, side="right") - 1, 0, kt.shape[0] - 2)
        alpha = (tt - kt[j]) / (kt[j + 1] - kt[j])
        alpha = np.minimum(np.maximum(alpha, 0.0), 1.0)
        out[:, m] = kp[j] + alpha[:, None] * (kp[j + 1] - kp[j])
    return out


def moving_boxes_at(moving: MovingBoxes, t: float) -> np.ndarray:
    """Boxes ``(M, 6)`` float64 ``[minx, miny, minz, maxx, maxy, maxz]`` at time ``t`` seconds."""
    p = moving_positions(moving, np.array([t]))[0]
    return np.concatenate((p, p + moving.size), axis=1)


def path_boxes(moving: MovingBoxes) -> np.ndarray:
    """``(M, 6)`` float64: each moving box's AABB over all its keys, padded by ``PATH_PAD_M``;
    the box never leaves it."""
    out = np.empty((moving.n_boxes, 6), dtype=np.float64)
    for m in range(moving.n_boxes):
        _, kp = moving.keys(m)
        out[m, :3] = kp.min(axis=0) - PATH_PAD_M
        out[m, 3:] = kp.max(axis=0) + moving.size[m] + PATH_PAD_M
    return out


def moving_problems(moving: MovingBoxes) -> list[tuple[int, str]]:
    """``(box index, message)`` for each moving box that is not a valid path: a number that is
    not finite, a size that is not positive, key times not strictly increasing, or the box below
    the ground at every key."""
    out: list[tuple[int, str]] = []
    for m in range(moving.n_boxes):
        kt, kp = moving.keys(m)
        label = f"moving box {m} ({moving.kinds[m]})"
        if not (np.all(np.isfinite(moving.size[m])) and np.all(np.isfinite(kt))
                and np.all(np.isfinite(kp))):
            out.append((m, f"{label} has a size, time or position that is not a finite number"))
            continue
        for axis, name in enumerate("xyz"):
            if moving.size[m, axis] <= 0.0:
                out.append((m, f"{label} has size {name} {moving.size[m, axis]:.3g}, "
                               "which must be > 0"))
        steps = np.diff(kt)
        if np.any(steps <= 0.0):
            k = int(np.flatnonzero(steps <= 0.0)[0])
            out.append((m, f"{label}: key times must increase, but time {k + 1} "
                           f"({kt[k + 1]:.3g} s) is not after time {k} ({kt[k]:.3g} s)"))
        if np.all(kp[:, 1] + moving.size[m, 1] <= 0.0):
            out.append((m, f"{label} is below the ground at every key"))
    return out


def period_text(moving: MovingBoxes, m: int) -> str:
    """``"loop, 4 keys, period 6 s"``: a one-line description of box ``m``'s path."""
    n = int(moving.key_start[m + 1] - moving.key_start[m])
    if n == 1:
        return "still, 1 key"
    return f"{MODES[int(moving.mode[m])]}, {n} keys, period {moving.period_s(m):g} s"


def travel_m(moving: MovingBoxes, m: int) -> float:
    """Largest distance (metres) between the box's minimum corner at two of its keys."""
    _, kp = moving.keys(m)
    d = kp[:, None, :] - kp[None, :, :]
    return float(math.sqrt(float((d * d).sum(axis=2).max())))
