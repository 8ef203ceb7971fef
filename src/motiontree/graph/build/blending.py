"""The blend a transition is drawn with, as joint positions, to measure its foot slide.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians. Heading 0 faces +Z; positive turns
  toward +X, the avatar's left.
- Blend: the player (``control.playback``) starts the new clip at the old clip's end pose on
  the ground; the difference in root height and in every joint's rotation, the root's taken
  relative to its heading, with their rates, decays by the playback's inertialization
  (``motion.inertialize``) over ``blend_s``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from motiontree.motion.clip import Clip
from motiontree.motion.inertialize import Inertializer, angular_velocity
from motiontree.motion.quat import quat_about_axis, quat_conj, quat_mul
from motiontree.motion.skeleton import forward_kinematics


def _root_relative(clip: Clip) -> np.ndarray:
    """Local rotations ``(F, J, 4)`` with the root's heading taken out."""
    rot = np.array(clip.rotations, dtype=np.float64)
    rot[:, 0] = quat_mul(quat_about_axis("Y", -clip.root_track[:, 2]), rot[:, 0])
    return rot


def _blend_pose(a: Clip, b: Clip, blend_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations ``(n, J, 4)`` and translations ``(n, J, 3)`` of ``b``'s first
    ``n = blend_frames + 1`` frames as drawn after ``a`` (see ``blend_positions``)."""
    n = min(blend_frames + 1, b.n_frames)
    ra = _root_relative(a)
    ya = np.asarray(a.translations[:, 0, 1], dtype=np.float64)
    if a.n_frames >= 2:
        after = quat_mul(ra[-1], quat_mul(quat_conj(ra[-2]), ra[-1]))
        y_after = 2.0 * ya[-1] - ya[-2]
    else:
        after, y_after = ra[-1], ya[-1]
    rb_all = _root_relative(b)
    rb = rb_all[:n]
    yb_all = np.asarray(b.translations[:, 0, 1], dtype=np.float64)
    yb = yb_all[:n]
    # The playback's inertialization (motion.inertialize): rates over a's last frame interval
    # (to the frame after) and over b's first.
    fps = float(b.fps)
    src_w = angular_velocity(ra[-1], after, 1.0 / fps)
    k1 = 1 if b.n_frames >= 2 else 0
    dst_w = angular_velocity(rb_all[0], rb_all[k1], 1.0 / fps)
    ins = (
        Inertializer.transition(after, src_w, rb[0], dst_w, y_after, (y_after - ya[-1]) * fps,
                                yb[0], (yb_all[k1] - yb[0]) * fps, blend_frames / fps)
        if blend_frames > 0 else Inertializer.none(rb.shape[1])
    )
    rot = np.empty_like(rb)
    y = np.empty(n)
    for k in range(n):
        if ins.active(k / fps):
            q_off, y_off = ins.offset(k / fps)
            rot[k], y[k] = quat_mul(q_off, rb[k]), yb[k] + y_off
        else:
            rot[k], y[k] = rb[k], yb[k]
    # b's ground track placed at a's end pose.
    ex, ez, eh = a.end_pose
    tx, tz, th = b.root_track[:n, 0], b.root_track[:n, 1], b.root_track[:n, 2]
    c, s = math.cos(eh), math.sin(eh)
    gx, gz, gh = ex + tx * c + tz * s, ez - tx * s + tz * c, eh + th
    rot[:, 0] = quat_mul(quat_about_axis("Y", gh), rot[:, 0])
    trans = np.array(b.translations[:n], dtype=np.float64)
    trans[:, 0, 0], trans[:, 0, 1], trans[:, 0, 2] = gx, y, gz
    return rot, trans


def blend_positions(a: Clip, b: Clip, blend_frames: int) -> np.ndarray:
    """Joint positions ``(blend_frames + 2, J, 3)`` float64, metres, in ``a``'s start frame, as
    the player draws them where ``b`` follows ``a``: ``a``'s last frame, then ``b``'s frames
    ``0 .. blend_frames`` with the boundary offset fading out (``control.playback``: ``b``
    starts at ``a``'s end pose; the offset is taken from ``a`` extrapolated one frame past its
    end, to ``b``'s first frame, in root height and in every joint's rotation, the root's
    relative to its heading, with their rates; it decays by ``motion.inertialize``'s quintic
    over ``blend_frames`` frames).
    """
    return blend_positions_many([(a, b)], blend_frames)[0]


def blend_positions_many(pairs: Sequence[tuple[Clip, Clip]], blend_frames: int) -> list[np.ndarray]:
    """``blend_positions`` of many clip pairs, with one forward kinematics pass for all."""
    if not pairs:
        return []
    poses = [_blend_pose(a, b, blend_frames) for a, b in pairs]
    rot = np.concatenate([r for r, _ in poses])
    trans = np.concatenate([t for _, t in poses])
    pos, _ = forward_kinematics(pairs[0][1].parents, rot, trans)
    out = []
    k = 0
    for (a, _), (r, _) in zip(pairs, poses, strict=True):
        out.append(np.concatenate((a.positions[-1:].astype(np.float64), pos[k : k + len(r)])))
        k += len(r)
    return out
