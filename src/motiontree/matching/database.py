"""The motion matching database: every clip frame of a graph as one row of features.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians; heading 0 faces +Z, positive heading
  turns toward +X. A ground pose is ``(x, z, heading)``.
- Row: one clip frame; clip ``c``'s frames are rows ``frame_offset[c]:frame_offset[c + 1]``
  (the clip set's own order), so ``row -> (clip, frame)`` is ``row_clip``, ``row_frame``.
- Frame's ground frame: the ground pose of the row's root, as origin, facing +Z. Every feature
  is in it, so a row matches wherever and however the avatar is turned.
- Features (``FEATURE_GROUPS`` in order, 27 numbers):
  ``traj_pos`` the root's ground position (x, z) 10, 20 and 30 frames on (6);
  ``traj_dir`` the facing direction (sin, cos of the heading change) at the same frames (6);
  ``foot_pos`` left and right foot joint positions, metres (6); ``foot_vel`` their velocities,
  m/s (6); ``hip_vel`` the root joint's velocity, m/s (3).
- Past the clip end the future continues through the clip's continuation: the clip itself
  when it is its own successor, else its first successor in the graph (placed at its end
  pose), and so on; a clip without successors holds its end pose. A clamped future would
  read "stops here" at every clip's last second and the search would favour clip ends for
  a walking query; the graph knows what plays next. Velocities at a clip's last frame are the
  last frame interval's.
- Normalisation (Clavet, Holden): each column has its mean taken out and is divided by its
  group's standard deviation (the mean of the group's column deviations, so a group keeps
  its internal proportions), then multiplied by the group's weight. The squared distance of
  two normalised rows is the matching cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from motiontree.motion.spring import TRAJECTORY_DEFAULTS

#: Feature groups and their widths, in column order.
FEATURE_GROUPS: tuple[tuple[str, int], ...] = (
    ("traj_pos", 6),
    ("traj_dir", 6),
    ("foot_pos", 6),
    ("foot_vel", 6),
    ("hip_vel", 3),
)
N_FEATURES = sum(w for _, w in FEATURE_GROUPS)


@dataclass(frozen=True)
class MatchingConfig:
    """Every default of motion matching: features, search, cadence, obstacles."""

    # Future samples of the trajectory features, clip frames (1/3, 2/3 and 1 s at 30 fps).
    future_frames: tuple[int, int, int] = (10, 20, 30)
    # Joint names tried, in order, for the left and the right foot.
    left_foot: tuple[str, ...] = ("LeftFoot", "LeftAnkle", "lfoot", "LeftToe")
    right_foot: tuple[str, ...] = ("RightFoot", "RightAnkle", "rfoot", "RightToe")
    # Group weights (Holden's demo defaults), applied after normalisation.
    weight_traj_pos: float = 1.0
    weight_traj_dir: float = 1.5
    weight_foot_pos: float = 0.75
    weight_foot_vel: float = 1.0
    weight_hip_vel: float = 1.0
    # Search backend: "brute" (numba kernel), "kdtree" (scipy cKDTree) or "auto" (brute
    # below ``kdtree_min_rows`` rows, where it measured faster, the k-d tree above: see
    # docs/MATCHING.md).
    search: str = "auto"
    kdtree_min_rows: int = 5000
    # Search every this many frames (30 fps: about 0.167 s), and whenever the command changes.
    search_interval_frames: int = 5
    # A command whose direction turns by more than this counts as changed.
    command_change_rad: float = math.radians(10.0)
    # Jump only when the best match costs less than continuing by this much (cost units: the
    # normalised squared distance).
    switch_margin: float = 0.5
    # Candidates in the same clip this close (frames) to the frame that plays next are not
    # jumps: they are skipped.
    same_clip_window: int = 6
    # Rows shown within this many frames (2 s at 30 fps) are not candidates: no loops through
    # the same few frames (docs/MATCHING.md has the measurements); 0 turns the history off.
    reselect_history_frames: int = 60
    # Goal speed of the desired trajectory, m/s; None: the ground speed of the fastest clip
    # (a held key asks for full speed).
    speed_mps: float | None = None
    velocity_halflife_s: float = TRAJECTORY_DEFAULTS.velocity_halflife_s
    facing_halflife_s: float = TRAJECTORY_DEFAULTS.facing_halflife_s
    # Obstacle rule: a candidate whose next ``horizon_s`` (from its start frame, placed at the
    # avatar's pose) collides is skipped; at most ``max_candidates`` are tried per search.
    horizon_s: float = 0.5
    max_candidates: int = 48
    # No obstacle rule at all (``mm-blind``).
    blind: bool = False

    def weights(self) -> np.ndarray:
        """Per-group weights ``(5,)`` in ``FEATURE_GROUPS`` order."""
        return np.array([self.weight_traj_pos, self.weight_traj_dir, self.weight_foot_pos,
                         self.weight_foot_vel, self.weight_hip_vel])


MATCHING_DEFAULTS = MatchingConfig()


def _joint(names: tuple[str, ...], wanted: tuple[str, ...]) -> int:
    low = [n.lower() for n in names]
    for w in wanted:
        if w.lower() in low:
            return low.index(w.lower())
    raise ValueError(f"no joint named any of {', '.join(wanted)} (joints: {', '.join(names)})")


def continuation(graph: Any) -> np.ndarray:
    """Clip that plays after each clip ``(C,)`` int64 in the features (see the glossary;
    -1: no successor)."""
    out = np.full(graph.clipset.n_clips, -1, dtype=np.int64)
    for c in range(graph.clipset.n_clips):
        succ = np.asarray(graph.successors(c))
        if len(succ):
            out[c] = c if np.any(succ == c) else int(succ[0])
    return out


def _to_local(dx: np.ndarray, dz: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World (or clip-frame) offsets into a ground frame of heading ``h`` (inverse of
    ``pose_compose``'s rotation)."""
    c, s = np.cos(h), np.sin(h)
    return dx * c - dz * s, dx * s + dz * c


def _extended_track(clipset: Any, cont: np.ndarray, c: int, extra: int) -> np.ndarray:
    """Root ground poses ``(F + extra, 3)`` of clip ``c`` followed by its continuations."""
    parts = [np.asarray(clipset.clips[c].root_track, dtype=np.float64)]
    base = np.zeros(3)
    have, cur = parts[0].shape[0], c
    n_want = parts[0].shape[0] + extra
    while have < n_want:
        end = clipset.end_pose[cur]
        ch, sh = math.cos(base[2]), math.sin(base[2])
        base = np.array([base[0] + end[0] * ch + end[1] * sh,
                         base[1] - end[0] * sh + end[1] * ch, base[2] + end[2]])
        nxt = int(cont[cur])
        if nxt < 0:
            parts.append(np.repeat(base[None], n_want - have, axis=0))
            break
        tr = np.asarray(clipset.clips[nxt].root_track, dtype=np.float64)
        cb, sb = math.cos(base[2]), math.sin(base[2])
        placed = np.stack((base[0] + tr[:, 0] * cb + tr[:, 1] * sb,
                           base[1] - tr[:, 0] * sb + tr[:, 1] * cb, base[2] + tr[:, 2]), axis=1)
        parts.append(placed)
        have += placed.shape[0]
        cur = nxt
    return np.concatenate(parts)[:n_want]


def raw_features(graph: Any, config: MatchingConfig = MATCHING_DEFAULTS) -> dict[str, np.ndarray]:
    """Unnormalised features ``(N, 27)`` float64 of every clip frame (see the glossary), with
    ``root_vel`` ``(N, 2)`` the root's ground velocity (m/s, the frame's ground frame)."""
    cs = graph.clipset
    fps = float(cs.fps)
    cont = continuation(graph)
    names = cs.clips[0].joint_names
    lf, rf = _joint(names, config.left_foot), _joint(names, config.right_foot)
    fut = np.asarray(config.future_frames, dtype=np.int64)
    rows = []
    root_vel = []
    for c, clip in enumerate(cs.clips):
        n = clip.n_frames
        track = _extended_track(cs, cont, c, int(fut.max()) + 1)
        x, z, h = track[:n, 0], track[:n, 1], track[:n, 2]
        cols = []
        for k in fut:
            px, pz = _to_local(track[k : k + n, 0] - x, track[k : k + n, 1] - z, h)
            cols += [px, pz]
        for k in fut:
            dh = track[k : k + n, 2] - h
            cols += [np.sin(dh), np.cos(dh)]
        pos = np.asarray(clip.positions, dtype=np.float64)
        for j in (lf, rf):
            px, pz = _to_local(pos[:, j, 0] - x, pos[:, j, 2] - z, h)
            cols += [px, pos[:, j, 1], pz]
        if n >= 2:
            vel = np.diff(pos, axis=0) * fps
            vel = np.concatenate((vel, vel[-1:]))
            tv = (track[1 : n + 1, :2] - track[:n, :2]) * fps
        else:
            vel = np.zeros_like(pos)
            tv = np.zeros((n, 2))
        for j in (lf, rf, 0):
            vx, vz = _to_local(vel[:, j, 0], vel[:, j, 2], h)
            cols += [vx, vel[:, j, 1], vz]
        rows.append(np.stack(cols, axis=1))
        root_vel.append(np.stack(_to_local(tv[:, 0], tv[:, 1], h), axis=1))
    return {"features": np.concatenate(rows), "root_vel": np.concatenate(root_vel)}


@dataclass(frozen=True, eq=False)
class MatchingDatabase:
    """Every clip frame as one row (structure of arrays, see the module glossary)."""

    features: np.ndarray  # (N, 27) float64 normalised and weighted
    raw: np.ndarray  # (N, 27) float64 as measured
    mean: np.ndarray  # (27,) float64 column means
    scale: np.ndarray  # (27,) float64 weight / group deviation per column
    root_vel: np.ndarray  # (N, 2) float64 root ground velocity, m/s, the row's ground frame
    row_clip: np.ndarray  # (N,) int64
    row_frame: np.ndarray  # (N,) int64
    frame_offset: np.ndarray  # (C + 1,) int64
    continuation: np.ndarray  # (C,) int64 clip the future continues through, -1 none

    @property
    def n_rows(self) -> int:
        return int(self.features.shape[0])

    @property
    def n_features(self) -> int:
        return int(self.features.shape[1])

    def row(self, clip: int, frame: int) -> int:
        """Row of clip ``clip``'s frame ``frame``."""
        return int(self.frame_offset[clip]) + int(frame)

    def normalize(self, raw: np.ndarray) -> np.ndarray:
        """Raw feature vectors ``(..., 27)`` normalised and weighted like the rows."""
        return (np.asarray(raw, dtype=np.float64) - self.mean) * self.scale


def database_build(graph: Any, config: MatchingConfig = MATCHING_DEFAULTS) -> MatchingDatabase:
    """The database of ``graph``'s clips (see the module glossary)."""
    got = raw_features(graph, config)
    raw = got["features"]
    mean = raw.mean(axis=0)
    std = raw.std(axis=0)
    scale = np.empty(N_FEATURES)
    col = 0
    for (_, width), w in zip(FEATURE_GROUPS, config.weights(), strict=True):
        dev = float(std[col : col + width].mean())
        scale[col : col + width] = w / dev if dev > 1e-9 else 0.0
        col += width
    cs = graph.clipset
    counts = np.asarray(cs.n_frames, dtype=np.int64)
    return MatchingDatabase(
        features=(raw - mean) * scale,
        raw=raw,
        mean=mean,
        scale=scale,
        root_vel=got["root_vel"],
        row_clip=np.repeat(np.arange(cs.n_clips, dtype=np.int64), counts),
        row_frame=np.concatenate([np.arange(n, dtype=np.int64) for n in counts]),
        frame_offset=np.asarray(cs.frame_offset, dtype=np.int64),
        continuation=continuation(graph),
    )
