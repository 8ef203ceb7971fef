"""What each avatar of a crowd has committed to, published as timed boxes, and the rule that
decides whether an avatar may commit to a clip.

Glossary (metres, seconds; boxes ``[minx, miny, minz, maxx, maxy, maxz]``, touching is free):
- Commitment of avatar ``a``: the clip it plays (its root clip), frame ``f`` shown at
  ``t_start + f / fps``, and a stand-still reservation: the clip's last frame box from the
  time that frame is shown on, for ``CrowdConfig.hold_s`` (forever, for any run). The
  reservation is where the avatar stands if it finds nothing else to commit to (a held pose).
- Published boxes: the clip's frames in chunks of ``chunk_frames`` (each chunk's box is the
  union of its frames and the next one, valid from its first frame's time to the next chunk's,
  widened by ``time_pad_s``), then the reservation. ``Board`` holds every avatar's.
- The rule (``Board.may_commit``): avatar ``a`` may commit to clip ``c`` from pose ``P`` at
  ``t0`` only if (1) every frame of it is free of the static world, the moving boxes and
  every other avatar's published boxes at the frame's time, and (2) its reservation meets no
  other avatar's published box valid at or after the reservation starts, and no moving box
  over ``hold_moving_horizon_s``. Committed motion has priority: a commitment is never
  revised by others, so the first to commit (within a frame, the first to step, see
  ``scheduler``) has the way.
- Why no two avatars overlap: the rule keeps all commitments pairwise disjoint in space and
  time (by induction: a new commitment replaces only the committing avatar's own, and is
  tested against all the others'); each avatar's shown boxes lie inside its commitment
  (playing the clip, then holding its last frame until it commits again).
"""

from __future__ import annotations

import math

import numpy as np

from motiontree.crowd.config import CROWD_DEFAULTS, CrowdConfig
from motiontree.motion.clip import ClipSet
from motiontree.scene.collision import clipset_kernel_args, frame_aabbs_world
from motiontree.scene.moving import MovingBoxes, moving_positions
from motiontree.scene.timed import TimedBoxes, TimedWorld, clip_is_free_at


def commitment_boxes(frame_boxes: np.ndarray, t_start_s: float, fps: float,
                     config: CrowdConfig = CROWD_DEFAULTS) -> TimedBoxes:
    """The published boxes of a clip whose frame boxes are ``frame_boxes (F, 6)`` (metres,
    world) and whose frame 0 is shown at ``t_start_s`` (see the module glossary)."""
    fb = np.asarray(frame_boxes, dtype=np.float64).reshape(-1, 6)
    n = fb.shape[0]
    g = max(1, int(config.chunk_frames))
    starts = np.arange(0, n, g)
    rows = np.empty((len(starts) + 1, 6))
    # Chunk i spans frames starts[i] .. starts[i] + g inclusive (the next chunk's first frame
    # too, so that consecutive chunks overlap), the last one up to the clip's end.
    rows[:-1, :3] = np.minimum.reduceat(fb[:, :3], starts, axis=0)
    rows[:-1, 3:] = np.maximum.reduceat(fb[:, 3:], starts, axis=0)
    rows[:-2, :3] = np.minimum(rows[:-2, :3], fb[starts[1:], :3])
    rows[:-2, 3:] = np.maximum(rows[:-2, 3:], fb[starts[1:], 3:])
    rows[-1] = fb[-1]
    pad = config.time_pad_s
    t0 = t_start_s + starts / fps - pad
    t1 = t_start_s + np.minimum(starts + g, n) / fps + pad
    t_hold = t_start_s + (n - 1) / fps
    return TimedBoxes(rows, np.append(t0, t_hold - pad), np.append(t1, t_hold + config.hold_s))


class Board:
    """Every avatar's published commitment (one per avatar, replaced when it commits again).

    ``world``: the static world and moving boxes (a ``TimedWorld``, its timed boxes unused);
    ``clipset``: the avatars' clips.
    """

    def __init__(self, n_avatars: int, world: TimedWorld, clipset: ClipSet,
                 config: CrowdConfig = CROWD_DEFAULTS) -> None:
        self.config = config
        self.world = world
        self.clipset = clipset
        self.fps = float(clipset.fps)
        self.published: list[TimedBoxes] = [TimedBoxes.empty() for _ in range(n_avatars)]
        # The same rows packed, one slot per avatar (as many rows as the longest clip's
        # commitment has), so that joining several avatars' is one indexing.
        g = max(1, int(config.chunk_frames))
        cap = max(int(math.ceil(int(n) / g)) for n in clipset.n_frames) + 1
        self._rows = np.zeros((n_avatars, cap, 6))
        self._t = np.zeros((n_avatars, cap, 2))
        self._count = np.zeros(n_avatars, dtype=np.int64)
        self._slot = np.arange(cap)
        self.version = np.zeros(n_avatars, dtype=np.int64)  # commitments made so far
        self.extent = np.full((n_avatars, 6), np.nan)  # bounding box of each commitment
        self._clip_args = clipset_kernel_args(clipset)
        self.checks = 0  # may_commit calls

    @property
    def n_avatars(self) -> int:
        return len(self.published)

    def commit(self, avatar: int, clip: int, pose: np.ndarray, t_start_s: float) -> TimedBoxes:
        """Publish ``avatar``'s commitment to ``clip`` from ground pose ``pose (3,)`` started at
        ``t_start_s``; returns its boxes."""
        boxes = commitment_boxes(frame_aabbs_world(self.clipset, clip, pose), t_start_s,
                                 self.fps, self.config)
        self.published[avatar] = boxes
        m = boxes.n_boxes
        if m > self._slot.size:  # a clip longer than its frame count said: widen the slots
            grow = m - self._slot.size
            self._rows = np.pad(self._rows, ((0, 0), (0, grow), (0, 0)))
            self._t = np.pad(self._t, ((0, 0), (0, grow), (0, 0)))
            self._slot = np.arange(m)
        self._rows[avatar, :m] = boxes.boxes
        self._t[avatar, :m, 0] = boxes.t_start
        self._t[avatar, :m, 1] = boxes.t_end
        self._count[avatar] = m
        self.version[avatar] += 1
        self.extent[avatar, :3] = boxes.boxes[:, :3].min(axis=0)
        self.extent[avatar, 3:] = boxes.boxes[:, 3:].max(axis=0)
        return boxes

    def near(self, avatar: int, box: np.ndarray) -> np.ndarray:
        """Indices of the other avatars whose commitment's bounding box meets ``box (6,)``."""
        e = self.extent
        b = np.asarray(box, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            hit = ((e[:, 0] < b[3]) & (b[0] < e[:, 3]) & (e[:, 2] < b[5]) & (b[2] < e[:, 5])
                   & (e[:, 1] < b[4]) & (b[1] < e[:, 4]))
        hit[avatar] = False
        return np.flatnonzero(hit)

    def others(self, avatars: np.ndarray) -> TimedBoxes:
        """The published boxes of ``avatars`` as one ``TimedBoxes``."""
        if len(avatars) == 0:
            return TimedBoxes.empty()
        ids = np.asarray(avatars, dtype=np.int64)
        used = self._slot[None, :] < self._count[ids][:, None]
        t = self._t[ids][used]
        return TimedBoxes.trusted(self._rows[ids][used], np.ascontiguousarray(t[:, 0]),
                                  np.ascontiguousarray(t[:, 1]))

    def may_commit(self, avatar: int, clip: int, pose: np.ndarray, t_start_s: float) -> bool:
        """The rule of the module glossary for ``avatar`` and ``clip`` from ``pose (3,)`` at
        ``t_start_s``."""
        self.checks += 1
        frames = frame_aabbs_world(self.clipset, clip, pose)
        whole = np.concatenate([frames[:, :3].min(axis=0), frames[:, 3:].max(axis=0)])
        others = self.others(self.near(avatar, whole))
        world = self.world.with_timed(others)
        wa, ma, ta = world.kernel_args()
        x, z, h = (float(v) for v in np.asarray(pose, dtype=np.float64)[:3])
        if not clip_is_free_at(int(clip), x, z, h, float(t_start_s), self.fps, self._clip_args,
                               wa, ma, ta, world.new_scratch()):
            return False
        hold = frames[-1]
        t_hold = float(t_start_s) + (frames.shape[0] - 1) / self.fps
        if others.n_boxes:
            b = others.boxes
            live = others.t_end > t_hold - self.config.time_pad_s
            meet = np.all((b[:, :3] < hold[3:]) & (hold[:3] < b[:, 3:]), axis=1)
            if np.any(live & meet):
                return False
        return not hold_meets_moving(hold, t_hold, self.world.moving, self.fps,
                                     self.config.hold_moving_horizon_s)


def hold_meets_moving(box: np.ndarray, t0_s: float, moving: MovingBoxes, fps: float,
                      horizon_s: float = CROWD_DEFAULTS.hold_moving_horizon_s) -> bool:
    """Whether a box ``(6,)`` held from ``t0_s`` meets a moving box at some frame time within
    ``horizon_s`` seconds (every ``1 / fps``)."""
    if moving.n_boxes == 0:
        return False
    times = t0_s + np.arange(int(math.ceil(horizon_s * fps)) + 1) / fps
    p = moving_positions(moving, times)  # (T, M, 3)
    hit = np.ones(p.shape[:2], dtype=bool)
    for k in range(3):
        hit &= (p[:, :, k] < box[k + 3]) & (box[k] < p[:, :, k] + moving.size[None, :, k])
    return bool(hit.any())
