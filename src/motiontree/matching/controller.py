"""The motion matching controller: the peer the feasible motion tree is compared with.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians; heading 0 faces +Z, positive heading
  turns toward +X. A ground pose is ``(x, z, heading)``; world commands are ``(x, z)``.
- Query: the current frame's pose features (its database row: feet, hip) and the desired
  trajectory the command asks for (``motiontree.motion.spring.desired_trajectory`` from the
  shown ground pose, the root's ground velocity, the command's world direction and the
  configured speed), in the current ground frame, normalised like the rows.
- Candidate row ``j``: a frame whose pose matches the one shown now; a jump shows frame ``j``
  at the avatar's ground pose this frame and plays on from there (Holden's rule). Continuing
  is the row shown now, so its pose features match the query exactly.
- Cadence: ``interrupt`` searches every ``search_interval_frames`` frames and whenever the
  command changes (its direction turns by more than ``command_change_rad``, or it starts or
  stops); it jumps when the best match costs less than continuing by ``switch_margin``.
  Candidates in the playing clip within ``same_clip_window`` frames of the row shown are not
  jumps and are skipped, and so are rows shown in the last ``reselect_history_frames`` frames
  (UE5 Pose Search's pose reselect history: without it the avatar can loop through the same
  few frames, e.g. the standing start of a walk that a wall then stops each time).
- Clip end (``select_next``): a forced search over the whole database, no margin (Clavet's and
  Holden's rule at the end of an animation), with the pose features of the continuation's
  frame 0 (what the graph would show at the end pose): that row is one candidate, the
  inertialized switch hides the others' mismatch.
- Obstacle rule (the canned table's): a candidate whose next ``horizon_s`` (frames
  ``[f, f + H)`` from its start frame ``f``, on through its clip's continuation past the end,
  as the features run), placed with frame ``f`` at the avatar's ground pose, collides is
  skipped (and so are its clip's frames within ``same_clip_window`` of it, which would mostly
  collide as well); candidates are tried in cost order, at
  most ``max_candidates``. At a search where continuing would collide within the horizon the
  best free candidate is taken, margin or not. When no candidate is free the avatar stops: a
  clip that stays put (idle, stay, stop; frame 0, free in all its frames) is put on and the
  selection is a forced stop (``SelectStatus.FALLBACK``); when none of those is free either,
  ``select_next`` holds (``HOLD``) and ``interrupt`` plays on. ``blind`` switches the rule
  off: every candidate counts as free.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motiontree.matching.database import (
    MATCHING_DEFAULTS,
    MatchingConfig,
    MatchingDatabase,
    database_build,
)
from motiontree.matching.search import make_search
from motiontree.motion.clip import clip_origin_pose, pose_compose
from motiontree.motion.spring import desired_trajectory, full_speed
from motiontree.planner import Budget, GrowReport, GrowStop, Selection, SelectStatus
from motiontree.scene.collision import CollisionWorld, clip_range_is_free, clipset_kernel_args


class MatchingPlanner:
    """Motion matching behind ``motiontree.planner.protocol.InterruptingPlanner`` (see the
    module glossary). ``graph``: a ``MotionGraph``; ``world``: the scene's ``CollisionWorld``.
    It keeps no tree: ``grow`` does nothing and ``size`` is 1."""

    def __init__(
        self,
        graph: Any,
        world: CollisionWorld,
        config: MatchingConfig = MATCHING_DEFAULTS,
        database: MatchingDatabase | None = None,
    ) -> None:
        self.graph = graph
        self.clipset = graph.clipset
        self.world = world
        self.config = config
        self.db = database if database is not None else database_build(graph, config)
        self._search = make_search(self.db.features, config.search, config.kdtree_min_rows)
        self._clips = clipset_kernel_args(self.clipset)
        self._world = world.kernel_args()
        self._scratch = world.new_scratch()
        self._horizon = max(1, int(round(config.horizon_s * self.clipset.fps)))
        self._speed = config.speed_mps if config.speed_mps is not None else full_speed(
            self.clipset)
        self._stops = self._stop_clips()
        self._allowed = np.ones(self.db.n_rows, dtype=np.bool_)
        self._clip = -1
        self._origin = np.zeros(3)
        self._u = np.zeros(2)
        self._u_searched = np.zeros(2)
        self._since_search = 0
        # Frame count at which each row was last shown (reselect history).
        self._tick = 0
        self._shown_at = np.full(self.db.n_rows, -(2**62), dtype=np.int64)
        self.searches = 0
        self.jumps = 0

    # -- the protocol --------------------------------------------------------------------------

    @property
    def name(self) -> str:
        return "mm-blind" if self.config.blind else "mm"

    @property
    def size(self) -> int:
        return 1 if self._clip >= 0 else 0

    def reset(self, clip: int, pose: np.ndarray) -> None:
        """The clip playing is ``clip`` from world ``pose (3,)`` (its frame 0); ``ValueError``
        if it collides there (blind or not: the start must be free)."""
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        n = int(self.clipset.n_frames[clip])
        if not self._range_free(int(clip), 0, n, pose, always=True):
            raise ValueError(f"clip {self.clipset.names[clip]!r} collides from pose "
                             f"({pose[0]:.2f}, {pose[1]:.2f})")
        self._clip = int(clip)
        self._origin = pose.copy()
        self._since_search = 0

    def set_command(self, u_world: np.ndarray) -> None:
        """The player's command as a world direction ``(2,)`` (x, z); zero means come to rest."""
        self._u = np.asarray(u_world, dtype=np.float64).reshape(2).copy()

    def grow(self, budget: Budget) -> GrowReport:  # noqa: ARG002  (no tree to grow)
        return GrowReport(0, 0, 0.0, 0.0, GrowStop.EMPTY)

    def select_next(self, force_clip: int | None = None) -> Selection:
        """At the playing clip's end: ``force_clip`` from its frame 0, else a forced search
        (see the module glossary)."""
        if self._clip < 0:
            raise RuntimeError("call MatchingPlanner.reset(clip, pose) first")
        end = pose_compose(self._origin, np.asarray(self.clipset.end_pose[self._clip]))
        self._since_search = 0
        if force_clip is not None:
            return self._take(int(force_clip), 0, end, SelectStatus.OK, 0)
        nxt = int(self.db.continuation[self._clip])
        if nxt >= 0:
            query = self._query(nxt, 0, end)
        else:
            query = self._query(self._clip, int(self.clipset.n_frames[self._clip]) - 1, end)
        self._u_searched = self._u.copy()
        self.searches += 1
        row, _, tests = self._best_free(query, end, -1)
        if row >= 0:
            return self._take(int(self.db.row_clip[row]), int(self.db.row_frame[row]), end,
                              SelectStatus.OK, tests)
        stop = self._stop(end, tests)
        if stop is not None:
            return stop
        return Selection(self._clip, end, SelectStatus.HOLD, tests + len(self._stops))

    def interrupt(self, clip: int, frame: float, pose: np.ndarray) -> Selection | None:
        """Once per frame while a clip plays: a jump when a search finds a better match (see
        the module glossary), else ``None``."""
        if self._clip < 0:
            raise RuntimeError("call MatchingPlanner.reset(clip, pose) first")
        self._tick += 1
        n_clip = int(self.clipset.n_frames[int(clip)])
        self._shown_at[self.db.row(int(clip), min(int(math.floor(frame)), n_clip - 1))] = self._tick
        self._since_search += 1
        if self._since_search < self.config.search_interval_frames and not self._command_changed():
            return None
        self._since_search = 0
        self._u_searched = self._u.copy()
        self.searches += 1
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        clip = int(clip)
        n = int(self.clipset.n_frames[clip])
        i = min(int(math.floor(frame)), n - 1)
        query = self._query(clip, i, pose)
        cur = self.db.row(clip, i)
        cont_cost = float(np.sum((self.db.features[cur] - query) ** 2))
        tests = 0
        cont_free = True
        if not self.config.blind:
            cont_free, tests = self._ahead_free(clip, i + 1, self._origin)
        limit = cont_cost - self.config.switch_margin if cont_free else None
        row, cost, t = self._best_free(query, pose, cur, clip=clip, frame=i, limit=limit)
        tests += t
        if row >= 0 and (not cont_free or cost < cont_cost - self.config.switch_margin):
            self.jumps += 1
            return self._take(int(self.db.row_clip[row]), int(self.db.row_frame[row]), pose,
                              SelectStatus.OK, tests)
        if not cont_free:
            return self._stop(pose, tests)
        return None

    # -- the search ----------------------------------------------------------------------------

    def _command_changed(self) -> bool:
        a, b = self._u, self._u_searched
        na, nb = math.hypot(*a), math.hypot(*b)
        if (na < 1e-6) != (nb < 1e-6):
            return True
        if na < 1e-6:
            return False
        cos = float(np.dot(a, b)) / (na * nb)
        return cos < math.cos(self.config.command_change_rad)

    def _query(self, clip: int, frame: int, pose: np.ndarray) -> np.ndarray:
        """The normalised query ``(27,)`` at frame ``frame`` of ``clip`` shown at ``pose``."""
        db, cfg = self.db, self.config
        row = db.row(clip, frame)
        raw = db.raw[row].copy()
        h = float(pose[2])
        c, s = math.cos(h), math.sin(h)
        lv = db.root_vel[row]
        vel = np.array([lv[0] * c + lv[1] * s, -lv[0] * s + lv[1] * c])
        times = tuple(k / self.clipset.fps for k in cfg.future_frames)
        pos, fac = desired_trajectory(pose[:2], vel, h, self._u, self._speed,
                                      (cfg.velocity_halflife_s, cfg.facing_halflife_s), times)
        dx, dz = pos[:, 0] - pose[0], pos[:, 1] - pose[1]
        raw[0:6] = np.stack((dx * c - dz * s, dx * s + dz * c), axis=1).reshape(-1)
        dh = fac - h
        raw[6:12] = np.stack((np.sin(dh), np.cos(dh)), axis=1).reshape(-1)
        return db.normalize(raw)

    def _best_free(
        self,
        query: np.ndarray,
        pose: np.ndarray,
        skip_row: int,
        clip: int = -1,
        frame: int = 0,
        limit: float | None = None,
    ) -> tuple[int, float, int]:
        """The least-cost row whose next ``horizon`` frames are free with that row's frame at
        ``pose``, in cost order (at most ``max_candidates`` tried; ``limit``: stop once costs
        reach it). Skips ``skip_row`` and rows of ``clip`` within the same-clip window of
        ``frame``. Returns ``(row, cost, tests)``, row -1 when none."""
        allowed = self._allowed
        allowed[:] = self._tick - self._shown_at > self.config.reselect_history_frames
        if skip_row >= 0:
            allowed[skip_row] = False
        if clip >= 0:
            w = self.config.same_clip_window
            n = int(self.clipset.n_frames[clip])
            lo, hi = max(0, frame - w), min(n, frame + w + 1)
            allowed[self.db.row(clip, lo) : self.db.row(clip, 0) + hi] = False
        tests = 0
        for _ in range(self.config.max_candidates):
            row, cost = self._search(query, allowed)
            if row < 0 or (limit is not None and cost >= limit):
                return -1, math.inf, tests
            if self.config.blind:
                return int(row), float(cost), tests
            c, f = int(self.db.row_clip[row]), int(self.db.row_frame[row])
            free, t = self._ahead_free(c, f, clip_origin_pose(self.clipset, c, f, pose))
            tests += t
            if free:
                return int(row), float(cost), tests
            # Its neighbours in the clip would mostly collide too: try other motions first.
            w = self.config.same_clip_window
            n = int(self.clipset.n_frames[c])
            allowed[self.db.row(c, max(0, f - w)) : self.db.row(c, 0) + min(n, f + w + 1)] = False
        return -1, math.inf, tests

    def _ahead_free(self, clip: int, frame: int, origin: np.ndarray) -> tuple[bool, int]:
        """Whether the ``horizon`` frames from ``frame`` of ``clip`` (origin at ``origin``) are
        free, continuing through the clip's continuation at its end as the features do;
        returns ``(free, tests)``."""
        left = self._horizon
        tests = 0
        c, f, o = clip, frame, np.asarray(origin, dtype=np.float64)
        while left > 0 and c >= 0:
            n = int(self.clipset.n_frames[c])
            if f < n:
                stop = min(f + left, n)
                tests += 1
                if not self._range_free(c, f, stop, o):
                    return False, tests
                left -= stop - f
            o = pose_compose(o, np.asarray(self.clipset.end_pose[c]))
            c, f = int(self.db.continuation[c]), 0
        return True, tests

    # -- selections ----------------------------------------------------------------------------

    def _take(self, clip: int, frame: int, pose: np.ndarray, status: SelectStatus,
              tests: int) -> Selection:
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        self._clip = clip
        self._origin = pose.copy() if frame == 0 else clip_origin_pose(self.clipset, clip,
                                                                       frame, pose)
        return Selection(clip, pose.copy(), status, tests, frame)

    def _stop(self, pose: np.ndarray, tests: int) -> Selection | None:
        """A forced stop at ``pose``: the first stop clip free in all its frames (None: none)."""
        for c in self._stops:
            tests += 1
            if self._range_free(int(c), 0, int(self.clipset.n_frames[c]), pose):
                return self._take(int(c), 0, pose, SelectStatus.FALLBACK, tests)
        return None

    def _range_free(self, clip: int, f0: int, f1: int, origin: np.ndarray,
                    always: bool = False) -> bool:
        """Frames ``[f0, f1)`` of ``clip`` free with its origin at ``origin``; True when blind,
        unless ``always``."""
        if self.config.blind and not always:
            return True
        return bool(clip_range_is_free(clip, f0, f1, float(origin[0]), float(origin[1]),
                                       float(origin[2]), self._clips, self._world,
                                       self._scratch))

    def _stop_clips(self) -> np.ndarray:
        """Clips a forced stop puts on: idle first, then any that stay, then stops (the
        order of the tree's fallback)."""
        order: list[int] = []
        for tag in ("idle", "stay", "stop"):
            for c in self.clipset.tagged(tag):
                if int(c) not in order:
                    order.append(int(c))
        return np.array(order, dtype=np.int64)


def make_mm(graph: Any, world: CollisionWorld,
            config: MatchingConfig | None = None) -> MatchingPlanner:
    """Motion matching with the obstacle rule (``mm``)."""
    cfg = config or MATCHING_DEFAULTS
    if cfg.blind:
        raise ValueError("make_mm wants a config with blind=False (use make_mm_blind)")
    return MatchingPlanner(graph, world, cfg)


def make_mm_blind(graph: Any, world: CollisionWorld,
                  config: MatchingConfig | None = None) -> MatchingPlanner:
    """Motion matching without the obstacle rule (``mm-blind``)."""
    from dataclasses import replace

    return MatchingPlanner(graph, world, replace(config or MATCHING_DEFAULTS, blind=True))
