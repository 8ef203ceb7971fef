"""Clips (named frame ranges in their own start frame) and the ``ClipSet`` used by the hot path.

Glossary:
- Axes: +Y up, ground y = 0, metres. Heading 0 faces +Z, positive heading turns toward +X.
- A ground pose is ``(x, z, heading)``. ``pose_compose(p, d)`` places a clip-frame offset
  ``d`` at world pose ``p``: ``x' = x + dx cos h + dz sin h``, ``z' = z - dx sin h + dz cos h``,
  ``h' = h + dh``.
- A clip of ``F`` frames is stored in its own start frame: at frame 0 the root is over the
  origin facing +Z. Its ``end_pose`` is the root's ground pose one frame after its last frame,
  which is where a successor clip's frame 0 is placed. Duration is ``F / fps``.
- Collision shape per frame: the convex hull of the joints' ground projections (``hull``,
  padded to a fixed vertex count by repeating a vertex) grown by ``margin_xz`` after rotation,
  and a vertical range ``y_range`` (joints plus margins). Rotating a hull gives exactly the
  axis-aligned box of the rotated joints, so the world AABB is tight, not a loose bound.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from motiontree.motion.quat import quat_about_axis, quat_mul, quat_rotate, quat_yaw
from motiontree.motion.skeleton import Motion, forward_kinematics


@dataclass(frozen=True)
class BodyMargins:
    """How far the body reaches beyond the joint centres, in metres."""

    side_m: float = 0.10  # flesh around limbs and torso, added on x and z after rotation
    top_m: float = 0.12  # skull above the head joint
    bottom_m: float = 0.0  # soles below the foot joints


DEFAULT_MARGINS = BodyMargins()


def pose_compose(pose: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """World pose ``(..., 3)`` after clip-frame offset ``delta (..., 3)`` from ``pose``."""
    if pose.ndim == 1 and delta.ndim == 1:
        # One pose (every avatar, every frame): the same arithmetic on scalars, without the
        # cost of stacking arrays.
        x1, z1, h1 = pose[0], pose[1], pose[2]
        dx1, dz1, dh1 = delta[0], delta[1], delta[2]
        c1, s1 = np.cos(h1), np.sin(h1)
        return np.array((x1 + dx1 * c1 + dz1 * s1, z1 - dx1 * s1 + dz1 * c1, h1 + dh1))
    x, z, h = pose[..., 0], pose[..., 1], pose[..., 2]
    dx, dz, dh = delta[..., 0], delta[..., 1], delta[..., 2]
    c, s = np.cos(h), np.sin(h)
    return np.stack((x + dx * c + dz * s, z - dx * s + dz * c, h + dh), axis=-1)


def to_world(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Clip-frame points ``(..., 3)`` placed at ground pose ``(3,)``: rotate about +Y, translate."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    out = np.empty_like(points, dtype=np.float64)
    out[..., 0] = pose[0] + points[..., 0] * c + points[..., 2] * s
    out[..., 1] = points[..., 1]
    out[..., 2] = pose[1] - points[..., 0] * s + points[..., 2] * c
    return out


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Convex hull vertices ``(H, 2)`` of ``points (N, 2)``, counter-clockwise (monotone chain).

    Degenerate inputs (all points equal or collinear) return the distinct extreme points.
    """
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[np.ndarray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[np.ndarray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


@dataclass(frozen=True, eq=False)
class Clip:
    """One clip in its own start frame (see the module glossary)."""

    name: str
    fps: float
    joint_names: tuple[str, ...]
    parents: np.ndarray  # (J,) int64
    positions: np.ndarray  # (F, J, 3) float32, metres, clip frame
    rotations: np.ndarray  # (F, J, 4) float64 local quaternions, root's in the clip frame
    translations: np.ndarray  # (F, J, 3) float64 local translations, root's in the clip frame
    root_track: np.ndarray  # (F, 3) float64 ground pose (x, z, heading) of the root per frame
    end_pose: np.ndarray  # (3,) float64 (dx, dz, dheading) where a successor starts
    aabb: np.ndarray  # (F, 6) float64 per-frame AABB [minx, miny, minz, maxx, maxy, maxz]
    tags: frozenset[str] = frozenset()
    source: str = ""  # where the frames came from, e.g. "file.bvh:120-160" or "builtin"

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def duration_s(self) -> float:
        return self.n_frames / self.fps

    @property
    def displacement(self) -> np.ndarray:
        """Root displacement ``(2,)`` (dx, dz) over the clip, metres, clip frame."""
        return self.end_pose[:2].copy()

    @property
    def turn_rad(self) -> float:
        """Heading change over the clip, radians; positive turns toward +X: a left turn."""
        return float(self.end_pose[2])


def clip_from_motion(
    motion: Motion,
    start: int,
    stop: int,
    name: str,
    tags: Sequence[str] = (),
    margins: BodyMargins = DEFAULT_MARGINS,
    heading_offset_rad: float = 0.0,
    source: str = "",
) -> Clip:
    """Cut frames ``[start, stop)`` of a metre-scaled, +Y-up motion into a clip.

    Frame ``stop`` (which must exist) gives the end pose. The root heading of a frame is the
    yaw of the root's rotated +Z axis plus ``heading_offset_rad`` (for takes whose rest pose
    does not face +Z). Raises ``ValueError`` for an empty or out-of-range frame range.
    """
    if not 0 <= start < stop < motion.n_frames:
        raise ValueError(
            f"clip {name!r}: frame range {start}-{stop} needs 0 <= start < stop < {motion.n_frames}"
        )
    rot = motion.rotations[start : stop + 1].copy()
    trans = motion.translations[start : stop + 1].copy()
    root_yaw = quat_yaw(rot[:, 0]) + heading_offset_rad
    x0, z0, h0 = trans[0, 0, 0], trans[0, 0, 2], root_yaw[0]
    # Move the root over the origin and turn it to face +Z.
    undo = quat_about_axis("Y", np.full(len(rot), -h0))
    rot[:, 0] = quat_mul(undo, rot[:, 0])
    shifted = trans[:, 0] - np.array([x0, 0.0, z0])
    trans[:, 0] = quat_rotate(undo, shifted)
    pos, _ = forward_kinematics(motion.parents, rot, trans)
    heading = np.unwrap(root_yaw - h0)
    track = np.stack((trans[:, 0, 0], trans[:, 0, 2], heading), axis=-1)
    frames = pos[:-1]
    lo = frames.min(axis=1)
    hi = frames.max(axis=1)
    lo[:, [0, 2]] -= margins.side_m
    hi[:, [0, 2]] += margins.side_m
    lo[:, 1] = np.maximum(lo[:, 1] - margins.bottom_m, 0.0)
    hi[:, 1] += margins.top_m
    return Clip(
        name=name,
        fps=float(motion.fps),
        joint_names=tuple(motion.joint_names),
        parents=np.asarray(motion.parents, dtype=np.int64),
        positions=frames.astype(np.float32),
        rotations=rot[:-1],
        translations=trans[:-1],
        root_track=track[:-1],
        end_pose=track[-1].copy(),
        aabb=np.concatenate((lo, hi), axis=1),
        tags=frozenset(tags),
        source=source,
    )


@dataclass(frozen=True, eq=False)
class ClipSet:
    """All clips of a library as flat arrays (structure of arrays) for the hot path.

    Frame arrays are concatenated over clips; clip ``c`` owns rows
    ``frame_offset[c]:frame_offset[c + 1]``.
    """

    clips: tuple[Clip, ...]
    names: tuple[str, ...]
    fps: float
    margin_xz: float  # metres, added on x and z to the rotated hull extents
    frame_offset: np.ndarray  # (C + 1,) int64
    hull: np.ndarray  # (T, K, 2) float64 per-frame hull of the joints' (x, z), clip frame
    y_range: np.ndarray  # (T, 2) float64 per-frame [min y, max y] with margins
    clip_hull: np.ndarray  # (C, K2, 2) float64 hull over all frames of a clip
    clip_y: np.ndarray  # (C, 2) float64 [min y, max y] over all frames
    end_pose: np.ndarray  # (C, 3) float64 (dx, dz, dheading)
    n_frames: np.ndarray  # (C,) int64

    @property
    def n_clips(self) -> int:
        return len(self.clips)

    def index(self, name: str) -> int:
        """Index of the clip called ``name``; ``KeyError`` if there is none."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no clip named {name!r}") from None

    def tagged(self, tag: str) -> np.ndarray:
        """Indices ``(n,)`` int64 of the clips carrying ``tag``."""
        return np.array([i for i, c in enumerate(self.clips) if tag in c.tags], dtype=np.int64)

    @staticmethod
    def from_clips(clips: Sequence[Clip], margins: BodyMargins = DEFAULT_MARGINS) -> ClipSet:
        """Pack clips (all at one fps and on one skeleton) into arrays."""
        if not clips:
            raise ValueError("a clip set needs at least one clip")
        fps = clips[0].fps
        names = tuple(c.name for c in clips)
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"clip names must be unique; repeated: {', '.join(dup)}")
        for c in clips:
            if abs(c.fps - fps) > 1e-9:
                raise ValueError(f"clip {c.name!r} is at {c.fps} fps, the others at {fps}")
        hulls = [
            [convex_hull_2d(f[:, [0, 2]]) for f in c.positions.astype(np.float64)] for c in clips
        ]
        k = max(len(h) for hs in hulls for h in hs)
        frame_hull = np.concatenate([[_pad(h, k) for h in hs] for hs in hulls])
        clip_hulls = [convex_hull_2d(np.concatenate(hs)) for hs in hulls]
        k2 = max(len(h) for h in clip_hulls)
        y_range = np.concatenate([c.aabb[:, [1, 4]] for c in clips])
        counts = np.array([c.n_frames for c in clips], dtype=np.int64)
        return ClipSet(
            clips=tuple(clips),
            names=names,
            fps=fps,
            margin_xz=margins.side_m,
            frame_offset=np.concatenate(([0], np.cumsum(counts))).astype(np.int64),
            hull=frame_hull,
            y_range=y_range,
            clip_hull=np.stack([_pad(h, k2) for h in clip_hulls]),
            clip_y=np.stack([(c.aabb[:, 1].min(), c.aabb[:, 4].max()) for c in clips]),
            end_pose=np.stack([c.end_pose for c in clips]),
            n_frames=counts,
        )


def clip_origin_pose(
    clipset: ClipSet, clip: int, frame: int, ground_pose: np.ndarray
) -> np.ndarray:
    """World pose ``(3,)`` float64 of clip ``clip``'s origin (its frame 0 root) when the root
    of frame ``frame`` is at world ground pose ``ground_pose (3,)`` (x, z metres, heading
    radians): the inverse of ``pose_compose(origin, root_track[frame])``.

    ``frame`` may be ``n_frames``, meaning the clip's ``end_pose`` (where a successor starts).
    Raises ``ValueError`` for a clip index or frame out of range, or a pose that is not three
    finite numbers.
    """
    if not 0 <= clip < clipset.n_clips:
        raise ValueError(f"clip index {clip} must lie in [0, {clipset.n_clips})")
    c = clipset.clips[clip]
    if not 0 <= frame <= c.n_frames:
        raise ValueError(f"frame {frame} of clip {c.name!r} must lie in [0, {c.n_frames}]")
    g = np.asarray(ground_pose, dtype=np.float64)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"ground_pose must be three finite numbers, got {g.tolist()}")
    dx, dz, dh = c.root_track[frame] if frame < c.n_frames else c.end_pose
    h = g[2] - dh
    cs, sn = np.cos(h), np.sin(h)
    return np.array([g[0] - (dx * cs + dz * sn), g[1] - (-dx * sn + dz * cs), h])


def _pad(hull: np.ndarray, k: int) -> np.ndarray:
    """Hull vertices padded to ``k`` rows by repeating the first (extremes are unchanged)."""
    out = np.empty((k, 2), dtype=np.float64)
    out[: len(hull)] = hull
    out[len(hull) :] = hull[0]
    return out
