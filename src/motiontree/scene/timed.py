"""The time-aware collision query: clip ``c`` from ground pose ``P`` started at time ``t0``.

Glossary:
- Axes and boxes as in ``scene.collision``: +Y up, metres, radians; a box is
  ``[minx, miny, minz, maxx, maxy, maxz]``; overlap is of open intervals (touching is free).
- Frame time: frame ``f`` of a clip started at ``t0`` (seconds) is shown at
  ``t0 + f / fps``. The clip's time window is ``[t0, t0 + (F - 1) / fps]``.
- Moving box: a box on a scripted path (``scene.moving``); at frame ``f`` it is where its path
  puts it at the frame's time.
- Timed box: a box valid over ``[t_start, t_end)`` seconds (``TimedBoxes``): what another
  avatar publishes for the frames it committed to. Frame ``f`` meets it only when
  ``t_start <= t0 + f / fps < t_end``.
- A candidate is free iff the static query (``collision.clip_range_is_free``: static boxes and
  floor bounds) says free and no frame box overlaps a moving box at the frame's time or a timed
  box valid at that time.
- Broad phase, per moving box: its path box (over all keys) against the whole-clip box, then
  its swept box over the clip's time window (positions at both ends of the window and at every
  key passed inside it, padded by ``PATH_PAD_M``); only boxes passing both go frame by frame.
  Timed boxes pass when their interval meets the window and their box meets the whole-clip box.

``clip_is_free_at`` is the numba kernel (``ClipArrays``, ``WorldArrays``, ``MovingArrays``,
``TimedArrays`` bundles); ``feasible_at_numpy`` is its brute-force numpy oracle, every frame
against every box, the same expressions in the same order, so the two agree to the bit.
``crowd_collisions`` is the independent check of avatars' trajectories.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from motiontree.motion.clip import ClipSet
from motiontree.scene.collision import (
    BROAD_PAD_M,
    ClipArrays,
    CollisionWorld,
    WorldArrays,
    _check_candidates,
    _frame_boxes,
    boxes_overlap,
    clipset_kernel_args,
    feasible_batch_numpy,
    placed_extent,
    rows_free_arrays,
)
from motiontree.scene.moving import (
    NO_MOVING,
    PATH_PAD_M,
    PING_PONG,
    MovingBoxes,
    moving_positions,
    moving_problems,
    path_boxes,
)

__all__ = [
    "MovingArrays",
    "TimedArrays",
    "TimedBoxes",
    "TimedWorld",
    "CrowdCollisions",
    "clip_is_free_at",
    "crowd_collisions",
    "feasible_at",
    "feasible_at_kernel",
    "feasible_at_numpy",
]

# Key phases are compared with this slack (seconds): including a key just outside the time
# window only loosens the swept box, never drops a collision.
_PHASE_SLACK_S = 1e-6


class MovingArrays(NamedTuple):
    """Moving boxes as the kernels read them (``moving_kernel_args``); see ``scene.moving``.

    - ``size``: ``(M, 3)`` float64 metres; ``key_start``: ``(M + 1,)`` int64;
      ``key_time``: ``(K,)`` float64 seconds; ``key_min``: ``(K, 3)`` float64 metres;
      ``mode``: ``(M,)`` int64 (0 loop, 1 ping-pong); ``path_box``: ``(M, 6)`` float64.
    """

    size: np.ndarray
    key_start: np.ndarray
    key_time: np.ndarray
    key_min: np.ndarray
    mode: np.ndarray
    path_box: np.ndarray


class TimedArrays(NamedTuple):
    """Timed boxes as the kernels read them: ``boxes (N, 6)`` float64 metres, ``t_start (N,)``
    and ``t_end (N,)`` float64 seconds (box ``j`` is there for ``t_start[j] <= t < t_end[j]``)."""

    boxes: np.ndarray
    t_start: np.ndarray
    t_end: np.ndarray


def moving_kernel_args(moving: MovingBoxes) -> MovingArrays:
    """``moving``'s arrays as one ``MovingArrays`` bundle."""
    return MovingArrays(
        np.ascontiguousarray(moving.size, dtype=np.float64),
        np.ascontiguousarray(moving.key_start, dtype=np.int64),
        np.ascontiguousarray(moving.key_time, dtype=np.float64),
        np.ascontiguousarray(moving.key_min, dtype=np.float64),
        np.ascontiguousarray(moving.mode, dtype=np.int64),
        np.ascontiguousarray(path_boxes(moving), dtype=np.float64),
    )


@dataclass(frozen=True, eq=False)
class TimedBoxes:
    """Boxes valid over time intervals (see the module glossary); arrays read-only.

    ``boxes (N, 6)`` float64 metres, ``t_start (N,)`` and ``t_end (N,)`` float64 seconds.
    Raises ``ValueError`` for mismatched shapes, non-finite numbers, ``min > max`` or
    ``t_end < t_start`` (an empty interval ``t_end == t_start`` is allowed and never hits).
    """

    boxes: np.ndarray
    t_start: np.ndarray
    t_end: np.ndarray

    def __post_init__(self) -> None:
        b = np.ascontiguousarray(self.boxes, dtype=np.float64).reshape(-1, 6)
        t0 = np.ascontiguousarray(self.t_start, dtype=np.float64).reshape(-1)
        t1 = np.ascontiguousarray(self.t_end, dtype=np.float64).reshape(-1)
        if t0.shape != (b.shape[0],) or t1.shape != (b.shape[0],):
            raise ValueError(f"t_start and t_end must have shape ({b.shape[0]},)")
        if not (np.all(np.isfinite(b)) and np.all(np.isfinite(t0)) and np.all(np.isfinite(t1))):
            raise ValueError("timed boxes and times must be finite")
        if np.any(b[:, :3] > b[:, 3:]):
            raise ValueError("a timed box has a minimum above its maximum")
        if np.any(t1 < t0):
            raise ValueError("a timed box ends before it starts")
        for name, arr in (("boxes", b), ("t_start", t0), ("t_end", t1)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def empty(cls) -> TimedBoxes:
        return cls(np.zeros((0, 6)), np.zeros(0), np.zeros(0))

    @classmethod
    def concat(cls, parts: Sequence[TimedBoxes]) -> TimedBoxes:
        """The boxes of ``parts`` one after the other. They were checked when made, so this
        skips the checks (a crowd joins its neighbours' commitments many times a frame)."""
        if not parts:
            return cls.empty()
        return cls.trusted(np.concatenate([p.boxes for p in parts]),
                           np.concatenate([p.t_start for p in parts]),
                           np.concatenate([p.t_end for p in parts]))

    @classmethod
    def trusted(cls, boxes: np.ndarray, t_start: np.ndarray, t_end: np.ndarray) -> TimedBoxes:
        """Boxes already known valid (taken from checked ones), without the checks: new
        contiguous float64 arrays ``(N, 6)``, ``(N,)``, ``(N,)``, made read-only here."""
        out = cls.__new__(cls)
        for name, arr in (("boxes", boxes), ("t_start", t_start), ("t_end", t_end)):
            arr.setflags(write=False)
            object.__setattr__(out, name, arr)
        return out

    @classmethod
    def from_frames(cls, frame_boxes: np.ndarray, t0: float, fps: float) -> TimedBoxes:
        """Frame ``f`` of ``frame_boxes (F, 6)`` valid over ``[t0 + f / fps, t0 + (f + 1) / fps)``:
        the frames an avatar committed to, starting at ``t0`` seconds."""
        f = np.arange(len(frame_boxes), dtype=np.float64)
        return cls(frame_boxes, t0 + f / fps, t0 + (f + 1.0) / fps)

    @property
    def n_boxes(self) -> int:
        return int(self.boxes.shape[0])

    def kernel_args(self) -> TimedArrays:
        return TimedArrays(self.boxes, self.t_start, self.t_end)


class TimedWorld:
    """A static ``CollisionWorld``, moving boxes and timed boxes: what ``feasible_at`` tests.

    ``moving`` and ``timed`` default to none. ``with_timed`` swaps the timed boxes (they change
    every frame in a crowd) and keeps the rest. Raises ``ValueError`` with the first problem
    of ``moving`` (``moving_problems``): the kernel assumes valid paths.
    """

    def __init__(self, world: CollisionWorld, moving: MovingBoxes = NO_MOVING,
                 timed: TimedBoxes | None = None) -> None:
        problems = moving_problems(moving)
        if problems:
            raise ValueError(problems[0][1])
        self.world = world
        self.moving = moving
        self.timed = timed if timed is not None else TimedBoxes.empty()
        self._moving_args = moving_kernel_args(moving)

    def with_timed(self, timed: TimedBoxes) -> TimedWorld:
        out = TimedWorld.__new__(TimedWorld)
        out.world, out.moving, out.timed = self.world, self.moving, timed
        out._moving_args = self._moving_args
        return out

    def kernel_args(self) -> tuple[WorldArrays, MovingArrays, TimedArrays]:
        return self.world.kernel_args(), self._moving_args, self.timed.kernel_args()

    def new_scratch(self) -> np.ndarray:
        """A zeroed ``(1 + 2 B + M + N,)`` int64 buffer for ``clip_is_free_at`` (one per
        thread): the static query's scratch, then the moving and timed candidate lists."""
        return np.zeros(1 + 2 * self.world.n_boxes + self.moving.n_boxes + self.timed.n_boxes,
                        dtype=np.int64)


# Internals take plain arrays: reading an array out of a NamedTuple inside a loop costs a
# reference count update each time, which would dominate the per-frame work.
@njit(cache=True, nogil=True, inline="always")
def _phase(key_start: np.ndarray, key_time: np.ndarray, mode: np.ndarray, m: int,
           t: float) -> float:
    """Phase ``u`` of box ``m`` at time ``t`` (glossary of ``scene.moving``) before the
    ping-pong reflection; 0 for a box with one key."""
    k0 = key_start[m]
    k1 = key_start[m + 1]
    if k1 - k0 == 1:
        return 0.0
    first = key_time[k0]
    span = key_time[k1 - 1] - first
    period = 2.0 * span if mode[m] == PING_PONG else span
    s = t - first
    u = s - math.floor(s / period) * period
    return min(max(u, 0.0), period)


@njit(cache=True, nogil=True, inline="always")
def _position(key_start: np.ndarray, key_time: np.ndarray, key_min: np.ndarray,
              mode: np.ndarray, m: int, t: float) -> tuple[float, float, float]:
    """Moving box ``m``'s minimum corner ``(x, y, z)`` at time ``t`` (seconds), metres."""
    k0 = key_start[m]
    k1 = key_start[m + 1]
    if k1 - k0 == 1:
        return key_min[k0, 0], key_min[k0, 1], key_min[k0, 2]
    first = key_time[k0]
    span = key_time[k1 - 1] - first
    period = 2.0 * span if mode[m] == PING_PONG else span
    u = _phase(key_start, key_time, mode, m, t)
    if mode[m] == PING_PONG and u > span:
        u = period - u
    tt = first + u
    j = k0
    while j < k1 - 2 and key_time[j + 1] <= tt:
        j += 1
    alpha = (tt - key_time[j]) / (key_time[j + 1] - key_time[j])
    alpha = min(max(alpha, 0.0), 1.0)
    return (key_min[j, 0] + alpha * (key_min[j + 1, 0] - key_min[j, 0]),
            key_min[j, 1] + alpha * (key_min[j + 1, 1] - key_min[j, 1]),
            key_min[j, 2] + alpha * (key_min[j + 1, 2] - key_min[j, 2]))


@njit(cache=True, nogil=True, inline="always")
def _swept_overlaps(size: np.ndarray, key_start: np.ndarray, key_time: np.ndarray,
                    key_min: np.ndarray, mode: np.ndarray, path_box: np.ndarray, m: int,
                    ta: float, tb: float, cminx: float, cminz: float, cmaxx: float, cmaxz: float,
                    cy0: float, cy1: float) -> bool:
    """Whether box ``m``'s swept box over ``[ta, tb]`` overlaps the whole-clip box."""
    pb = path_box
    if not (pb[m, 0] < cmaxx and cminx < pb[m, 3] and pb[m, 2] < cmaxz and cminz < pb[m, 5]
            and pb[m, 1] < cy1 and cy0 < pb[m, 4]):
        return False
    k0 = key_start[m]
    k1 = key_start[m + 1]
    if k1 - k0 == 1:
        return True
    first = key_time[k0]
    span = key_time[k1 - 1] - first
    period = 2.0 * span if mode[m] == PING_PONG else span
    if tb - ta >= period:
        return True  # the window sees the whole path: the path box is the swept box
    lo0, lo1, lo2 = _position(key_start, key_time, key_min, mode, m, ta)
    hi0 = lo0
    hi1 = lo1
    hi2 = lo2
    v0, v1, v2 = _position(key_start, key_time, key_min, mode, m, tb)
    lo0 = min(lo0, v0)
    lo1 = min(lo1, v1)
    lo2 = min(lo2, v2)
    hi0 = max(hi0, v0)
    hi1 = max(hi1, v1)
    hi2 = max(hi2, v2)
    ua = _phase(key_start, key_time, mode, m, ta) - _PHASE_SLACK_S
    ub = ua + (tb - ta) + 2.0 * _PHASE_SLACK_S
    for k in range(k0, k1):
        # A key's phases: r, and (ping-pong) 2 span - r on the way back; the window may wrap
        # past the period once.
        r = key_time[k] - first
        passed = (ua <= r <= ub) or (ua <= r + period <= ub)
        if mode[m] == PING_PONG:
            back = period - r
            passed = passed or (ua <= back <= ub) or (ua <= back + period <= ub)
        if passed:
            lo0 = min(lo0, key_min[k, 0])
            lo1 = min(lo1, key_min[k, 1])
            lo2 = min(lo2, key_min[k, 2])
            hi0 = max(hi0, key_min[k, 0])
            hi1 = max(hi1, key_min[k, 1])
            hi2 = max(hi2, key_min[k, 2])
    return (lo0 - PATH_PAD_M < cmaxx and cminx < hi0 + size[m, 0] + PATH_PAD_M
            and lo2 - PATH_PAD_M < cmaxz and cminz < hi2 + size[m, 2] + PATH_PAD_M
            and lo1 - PATH_PAD_M < cy1 and cy0 < hi1 + size[m, 1] + PATH_PAD_M)


@njit(cache=True, nogil=True, inline="always")
def _free_at(
    c: int,
    x: float,
    z: float,
    heading: float,
    t0: float,
    fps: float,
    frame_offset: np.ndarray,
    hull: np.ndarray,
    y_range: np.ndarray,
    clip_poly: np.ndarray,
    clip_y: np.ndarray,
    margin: float,
    boxes: np.ndarray,
    bounds: np.ndarray,
    grid_origin: np.ndarray,
    grid_cell: float,
    grid_shape: np.ndarray,
    cell_start: np.ndarray,
    cell_items: np.ndarray,
    size: np.ndarray,
    key_start: np.ndarray,
    key_time: np.ndarray,
    key_min: np.ndarray,
    mode: np.ndarray,
    path_box: np.ndarray,
    tboxes: np.ndarray,
    t_start: np.ndarray,
    t_end: np.ndarray,
    scratch: np.ndarray,
) -> bool:
    """``clip_is_free_at`` on the bundles' arrays, in the bundles' field order."""
    r0 = frame_offset[c]
    r1 = frame_offset[c + 1]
    if not rows_free_arrays(c, r0, r1, x, z, heading, frame_offset, hull, y_range, clip_poly,
                            clip_y, margin, boxes, bounds, grid_origin, grid_cell, grid_shape,
                            cell_start, cell_items, scratch):
        return False
    if size.shape[0] == 0 and tboxes.shape[0] == 0:
        return True
    return _moving_free(c, r0, r1, x, z, heading, t0, fps, hull, y_range, clip_poly, clip_y,
                        margin, boxes.shape[0], size, key_start, key_time, key_min, mode,
                        path_box, tboxes, t_start, t_end, scratch)


# Not inlined: the static query's code stays as it is alone.
@njit(cache=True, nogil=True)
def _moving_free(
    c: int,
    r0: int,
    r1: int,
    x: float,
    z: float,
    heading: float,
    t0: float,
    fps: float,
    hull: np.ndarray,
    y_range: np.ndarray,
    clip_poly: np.ndarray,
    clip_y: np.ndarray,
    margin: float,
    n_static: int,
    size: np.ndarray,
    key_start: np.ndarray,
    key_time: np.ndarray,
    key_min: np.ndarray,
    mode: np.ndarray,
    path_box: np.ndarray,
    tboxes: np.ndarray,
    t_start: np.ndarray,
    t_end: np.ndarray,
    scratch: np.ndarray,
) -> bool:
    """The moving and timed part of ``clip_is_free_at`` for frame rows ``[r0, r1)`` of clip
    ``c``; candidate lists go to ``scratch`` after the static query's ``1 + 2 n_static``."""
    nm = size.shape[0]
    nt = tboxes.shape[0]
    cs = math.cos(heading)
    sn = math.sin(heading)
    cminx, cminz, cmaxx, cmaxz = placed_extent(
        clip_poly, c, x, z, cs, sn, margin + BROAD_PAD_M
    )
    cy0 = clip_y[c, 0]
    cy1 = clip_y[c, 1]
    ta = t0
    tb = t0 + (r1 - r0 - 1) / fps

    base = 1 + 2 * n_static
    n_m = 0
    for m in range(nm):
        if _swept_overlaps(size, key_start, key_time, key_min, mode, path_box, m, ta, tb,
                           cminx, cminz, cmaxx, cmaxz, cy0, cy1):
            scratch[base + n_m] = m
            n_m += 1
    tbase = base + nm
    n_t = 0
    for j in range(nt):
        if (t_start[j] <= tb and ta < t_end[j]
                and tboxes[j, 0] < cmaxx and cminx < tboxes[j, 3] and tboxes[j, 2] < cmaxz
                and cminz < tboxes[j, 5] and tboxes[j, 1] < cy1 and cy0 < tboxes[j, 4]):
            scratch[tbase + n_t] = j
            n_t += 1
    if n_m == 0 and n_t == 0:
        return True

    for f in range(r1 - 1, r0 - 1, -1):
        t = t0 + (f - r0) / fps
        y0 = y_range[f, 0]
        y1 = y_range[f, 1]
        fminx, fminz, fmaxx, fmaxz = placed_extent(hull, f, x, z, cs, sn, margin)
        for i in range(n_m):
            m = scratch[base + i]
            px, py, pz = _position(key_start, key_time, key_min, mode, m, t)
            if (px < fmaxx and fminx < px + size[m, 0] and pz < fmaxz and fminz < pz + size[m, 2]
                    and py < y1 and y0 < py + size[m, 1]):
                return False
        for i in range(n_t):
            j = scratch[tbase + i]
            if (t_start[j] <= t and t < t_end[j]
                    and tboxes[j, 1] < y1 and y0 < tboxes[j, 4]
                    and tboxes[j, 0] < fmaxx and fminx < tboxes[j, 3]
                    and tboxes[j, 2] < fmaxz and fminz < tboxes[j, 5]):
                return False
    return True


@njit(cache=True, nogil=True)
def clip_is_free_at(
    c: int,
    x: float,
    z: float,
    heading: float,
    t0: float,
    fps: float,
    clips: ClipArrays,
    world: WorldArrays,
    moving: MovingArrays,
    timed: TimedArrays,
    scratch: np.ndarray,
) -> bool:
    """True iff clip ``c`` with its frame 0 root at ground pose ``(x, z, heading)`` (metres,
    radians) and started at ``t0`` seconds is free in every frame (see the module glossary).

    ``fps``: frames per second of the clip set. ``clips`` from ``clipset_kernel_args``,
    ``world`` from ``CollisionWorld.kernel_args``, ``moving`` from ``moving_kernel_args``,
    ``timed`` from ``TimedBoxes.kernel_args``; ``scratch`` from ``TimedWorld.new_scratch``
    (``(1 + 2 B + M + N,)`` int64, modified in place, one per thread). With no moving and no
    timed boxes this is ``clip_is_free``. Allocates nothing. A compiled loop over many
    candidates should unpack the bundles once, as ``feasible_at_kernel`` does.
    """
    return _free_at(c, x, z, heading, t0, fps, clips.frame_offset, clips.hull, clips.y_range,
                    clips.clip_poly, clips.clip_y, clips.margin, world.boxes, world.bounds,
                    world.grid_origin, world.grid_cell, world.grid_shape, world.cell_start,
                    world.cell_items, moving.size, moving.key_start, moving.key_time,
                    moving.key_min, moving.mode, moving.path_box, timed.boxes, timed.t_start,
                    timed.t_end, scratch)


@njit(cache=True, nogil=True)
def feasible_at_kernel(
    clips: np.ndarray,
    poses: np.ndarray,
    t0: np.ndarray,
    out: np.ndarray,
    fps: float,
    clip_arrays: ClipArrays,
    world: WorldArrays,
    moving: MovingArrays,
    timed: TimedArrays,
    scratch: np.ndarray,
) -> None:
    """``out[i] = clip_is_free_at(clips[i], *poses[i], t0[i], ...)`` for ``clips (N,)`` int64,
    ``poses (N, 3)`` float64, ``t0 (N,)`` float64 seconds and ``out (N,)`` bool."""
    fo, hull, yr, poly, cy, margin = clip_arrays
    boxes, bounds, go, gc, gs, cst, cit = world
    size, ks, kt, km, mode, pb = moving
    tbx, ts, te = timed
    if size.shape[0] == 0 and tbx.shape[0] == 0:
        # Nothing moves: the static query alone, without the moving part's call in the loop
        # (its array arguments cost reference counting on every candidate even when unused).
        for i in range(clips.shape[0]):
            c = clips[i]
            out[i] = rows_free_arrays(c, fo[c], fo[c + 1], poses[i, 0], poses[i, 1],
                                      poses[i, 2], fo, hull, yr, poly, cy, margin, boxes,
                                      bounds, go, gc, gs, cst, cit, scratch)
        return
    for i in range(clips.shape[0]):
        out[i] = _free_at(clips[i], poses[i, 0], poses[i, 1], poses[i, 2], t0[i], fps, fo, hull,
                          yr, poly, cy, margin, boxes, bounds, go, gc, gs, cst, cit, size, ks,
                          kt, km, mode, pb, tbx, ts, te, scratch)


def _start_times(t0: float | np.ndarray, n: int) -> np.ndarray:
    ts = np.ascontiguousarray(np.broadcast_to(np.asarray(t0, dtype=np.float64), (n,)))
    if not np.all(np.isfinite(ts)):
        raise ValueError("start times must be finite")
    return ts


def feasible_at(world: TimedWorld, clipset: ClipSet, clips: np.ndarray, poses: np.ndarray,
                t0: float | np.ndarray) -> np.ndarray:
    """Feasibility ``(N,)`` bool of ``clips (N,)`` int64 from ``poses (N, 3)`` float64
    ``(x, z, heading)`` started at ``t0`` (a float or ``(N,)`` float64, seconds).

    Raises ``ValueError`` for mismatched shapes, clip indices outside the clip set or start
    times that are not finite.
    """
    cl, ps = _check_candidates(clipset, clips, poses)
    ts = _start_times(t0, cl.shape[0])
    out = np.empty(cl.shape[0], dtype=np.bool_)
    feasible_at_kernel(cl, ps, ts, out, float(clipset.fps), clipset_kernel_args(clipset),
                       *world.kernel_args(), world.new_scratch())
    return out


def feasible_at_numpy(boxes: np.ndarray, bounds: np.ndarray, moving: MovingBoxes,
                      timed: TimedBoxes, clipset: ClipSet, clips: np.ndarray, poses: np.ndarray,
                      t0: float | np.ndarray) -> np.ndarray:
    """Brute-force oracle of ``feasible_at``: every frame against every static, moving and
    timed box, no grid and no broad phase. The static world is ``boxes (B, 6)`` and
    ``bounds (4,)``; the rest as in ``feasible_at``."""
    free = feasible_batch_numpy(boxes, bounds, clipset, clips, poses)
    cl, ps = _check_candidates(clipset, clips, poses)
    ts = _start_times(t0, cl.shape[0])
    if cl.shape[0] == 0 or (moving.n_boxes == 0 and timed.n_boxes == 0):
        return free
    frames, owner = _frame_boxes(clipset, cl, ps)
    local = np.arange(owner.shape[0]) - np.repeat(np.cumsum(clipset.n_frames[cl])
                                                  - clipset.n_frames[cl], clipset.n_frames[cl])
    times = ts[owner] + local.astype(np.float64) / float(clipset.fps)
    bad = np.zeros(frames.shape[0], dtype=np.bool_)
    if moving.n_boxes:
        p = moving_positions(moving, times)  # (R, M, 3)
        hit = np.ones(p.shape[:2], dtype=np.bool_)
        for k in range(3):
            hit &= p[:, :, k] < frames[:, None, k + 3]
            hit &= frames[:, None, k] < p[:, :, k] + moving.size[None, :, k]
        bad |= hit.any(axis=1)
    if timed.n_boxes:
        live = (timed.t_start[None, :] <= times[:, None]) & (times[:, None] < timed.t_end[None, :])
        bad |= (live & boxes_overlap(frames, timed.boxes)).any(axis=1)
    hit_c = np.zeros(cl.shape[0], dtype=np.bool_)
    np.logical_or.at(hit_c, owner, bad)
    return free & ~hit_c


class CrowdCollisions(NamedTuple):
    """Per avatar, which trajectory rows collide: ``moving[a]`` with a moving box at the row's
    time, ``avatars[a]`` with another avatar's box at the same frame; ``(N_a,)`` bool each."""

    moving: list[np.ndarray]
    avatars: list[np.ndarray]

    @property
    def n_moving(self) -> int:
        return int(sum(int(h.sum()) for h in self.moving))

    @property
    def n_avatars(self) -> int:
        return int(sum(int(h.sum()) for h in self.avatars))


def _aabbs(trajectory: dict[str, np.ndarray]) -> np.ndarray:
    lo = [np.asarray(trajectory[f"aabb_min_{a}"], dtype=np.float64) for a in "xyz"]
    hi = [np.asarray(trajectory[f"aabb_max_{a}"], dtype=np.float64) for a in "xyz"]
    return np.stack(lo + hi, axis=1).reshape(-1, 6)


def crowd_collisions(trajectories: Sequence[dict[str, np.ndarray]],
                     moving: MovingBoxes = NO_MOVING) -> CrowdCollisions:
    """Count collisions from trajectories alone (the CSV columns), with no planner state.

    ``trajectories``: per avatar, columns ``frame`` (int), ``t`` (seconds) and
    ``aabb_min_x .. aabb_max_z`` (metres), one row per frame. A row collides with a moving
    box that overlaps its AABB at time ``t``, and with another avatar whose row of the same
    ``frame`` overlaps it (open intervals, as ``trajectory_collisions`` for walls; touching
    is free). Both avatars of an overlapping pair are counted.
    """
    boxes = [_aabbs(tr) for tr in trajectories]
    frames = [np.asarray(tr["frame"], dtype=np.int64).reshape(-1) for tr in trajectories]
    hit_m = []
    for tr, b in zip(trajectories, boxes, strict=True):
        h = np.zeros(b.shape[0], dtype=np.bool_)
        if moving.n_boxes and b.shape[0]:
            p = moving_positions(moving, np.asarray(tr["t"], dtype=np.float64))
            ov = np.ones(p.shape[:2], dtype=np.bool_)
            for k in range(3):
                ov &= (p[:, :, k] < b[:, None, k + 3]) & (b[:, None, k] < p[:, :, k]
                                                           + moving.size[None, :, k])
            h = np.asarray(ov.any(axis=1), dtype=np.bool_)
        hit_m.append(h)
    hit_a = [np.zeros(b.shape[0], dtype=np.bool_) for b in boxes]
    for a in range(len(boxes)):
        for o in range(a + 1, len(boxes)):
            common, ia, io = np.intersect1d(frames[a], frames[o], return_indices=True)
            if common.size == 0:
                continue
            ba, bo = boxes[a][ia], boxes[o][io]
            ov = np.all((ba[:, :3] < bo[:, 3:]) & (bo[:, :3] < ba[:, 3:]), axis=1)
            hit_a[a][ia[ov]] = True
            hit_a[o][io[ov]] = True
    return CrowdCollisions(hit_m, hit_a)
