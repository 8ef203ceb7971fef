"""The blend a transition is drawn with, as joint positions, to measure its foot slide.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians. Heading 0 faces +Z; positive turns
  toward +X, the avatar's left.
- Blend: the transition as baked (``motion.segment.baked_transition``, what a graph cut into
  segments shows and collision-checks): the new clip starts at the old clip's end pose on the
  ground; the difference in root height and in every joint's rotation, the root's taken
  relative to its heading, with their rates, decays by the inertialization
  (``motion.inertialize``) over ``blend_s``, and planted feet are held still
  (``motion.footlock``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motiontree.motion.clip import Clip, to_world
from motiontree.motion.footlock import FOOTLOCK_DEFAULTS, FootLockConfig
from motiontree.motion.segment import baked_transition_frames
from motiontree.motion.skeleton import forward_kinematics


def _blend_pose(
    a: Clip, b: Clip, blend_frames: int, footlock: FootLockConfig | None
) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations ``(n, J, 4)`` and translations ``(n, J, 3)`` (``b``'s clip frame) of the
    ``n = blend_frames + 1`` frames drawn after ``a``: the blend and the frame after it."""
    n = min(blend_frames, b.n_frames)
    if n < 1:
        return np.array(b.rotations[:1]), np.array(b.translations[:1])
    return baked_transition_frames(a, a.n_frames, b, 0, n, footlock)


def blend_positions(
    a: Clip, b: Clip, blend_frames: int, footlock: FootLockConfig | None = FOOTLOCK_DEFAULTS
) -> np.ndarray:
    """Joint positions ``(blend_frames + 2, J, 3)`` float64, metres, in ``a``'s start frame,
    where ``b`` follows ``a``: ``a``'s last frame, then ``b``'s frames ``0 .. blend_frames - 1``
    as the baked transition shows them (the boundary offset fading out over ``blend_frames``
    frames, planted feet held by ``footlock``, None: not), then ``b``'s frame
    ``blend_frames`` where the transition ends (fewer when ``b`` is shorter).
    """
    return blend_positions_many([(a, b)], blend_frames, footlock)[0]


def blend_positions_many(
    pairs: Sequence[tuple[Clip, Clip]],
    blend_frames: int,
    footlock: FootLockConfig | None = FOOTLOCK_DEFAULTS,
) -> list[np.ndarray]:
    """``blend_positions`` of many clip pairs, with one forward kinematics pass for all."""
    if not pairs:
        return []
    poses = [_blend_pose(a, b, blend_frames, footlock) for a, b in pairs]
    rot = np.concatenate([r for r, _ in poses])
    trans = np.concatenate([t for _, t in poses])
    pos, _ = forward_kinematics(pairs[0][1].parents, rot, trans)
    out = []
    k = 0
    for (a, _), (r, _) in zip(pairs, poses, strict=True):
        drawn = to_world(pos[k : k + len(r)], a.end_pose)
        out.append(np.concatenate((a.positions[-1:].astype(np.float64), drawn)))
        k += len(r)
    return out
