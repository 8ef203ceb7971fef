"""Frame ranges of a clip as clips of their own, and transitions baked into them.

Glossary:
- Axes: +Y up, ground y = 0, metres, radians; heading 0 faces +Z, positive turns toward +X.
- A clip is stored in its own start frame (root over the origin facing +Z at frame 0, see
  ``motion.clip``). A *segment* ``[f0, f1)`` of a clip is stored the same way: its frame 0 is
  the clip's frame ``f0``, moved and turned so the root is over the origin facing +Z. Its end
  pose is the clip's root ground pose at ``f1`` (the clip's ``end_pose`` when ``f1`` is the
  clip's length) seen from frame ``f0``.
- Root-relative rotation: joint 0's rotation with the ground heading taken out,
  ``yaw(-heading) * q_root``; blending offsets never fight the heading of the ground pose.
- A baked transition: the frames of a target range with the offset of the switch added, the
  one playback hides every clip change with (``motion.inertialize``: the offset between the
  pose the avatar is leaving and the target's, in root height, root-relative and local joint
  rotations and their rates, decayed by Bollo's quintic), decayed to nothing by the end of the
  range, with the feet planted in it held still (``motion.footlock``: contact detection and a
  two-bone IK fix-up of the legs, the root shifted across the ground to meet a foot that stays
  planted past the range's end). The result is a clip whose frames are exactly what the avatar
  shows, so the collision test checks the blend itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from motiontree.motion.clip import BodyMargins, Clip, clip_from_motion
from motiontree.motion.footlock import (
    FOOTLOCK_DEFAULTS,
    FootLockConfig,
    Legs,
    foot_contacts,
    leg_chains,
    lock_feet,
)
from motiontree.motion.inertialize import Inertializer, angular_velocity
from motiontree.motion.quat import quat_about_axis, quat_conj, quat_mul, quat_normalize, quat_yaw
from motiontree.motion.skeleton import Motion

__all__ = [
    "baked_transition",
    "baked_transition_frames",
    "clip_frame_after",
    "pose_inverse",
    "relative_pose",
    "root_relative",
    "segment_clip",
]

def pose_inverse(pose: np.ndarray) -> np.ndarray:
    """Ground pose ``(3,)`` ``q`` with ``pose_compose(pose, q)`` the origin facing +Z."""
    x, z, h = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = np.cos(h), np.sin(h)
    return np.array([-(x * c - z * s), -(x * s + z * c), -h])


def relative_pose(base: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Ground pose ``pose (..., 3)`` seen from ground pose ``base (3,)``: the ``d`` with
    ``pose_compose(base, d) == pose``."""
    pose = np.asarray(pose, dtype=np.float64)
    c, s = np.cos(base[2]), np.sin(base[2])
    dx = pose[..., 0] - base[0]
    dz = pose[..., 1] - base[1]
    return np.stack((dx * c - dz * s, dx * s + dz * c, pose[..., 2] - base[2]), axis=-1)


def clip_frame_after(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(J, 4)`` and translations ``(J, 3)`` of the frame after ``clip``'s last.

    The root stands on the clip's end pose (its ground position and heading) at the last
    frame's height; the other joints repeat the last frame. Only its root is ever read as a
    pose (the end pose of a clip's last segment); as a blend source it is the pose a
    successor starts from when boundaries match.
    """
    rot = np.array(clip.rotations[-1], dtype=np.float64)
    trans = np.array(clip.translations[-1], dtype=np.float64)
    turn = float(clip.end_pose[2] - clip.root_track[-1, 2])
    rot[0] = quat_mul(quat_about_axis("Y", turn), rot[0])
    trans[0, 0] = clip.end_pose[0]
    trans[0, 2] = clip.end_pose[1]
    return rot, trans


def _frames_with_after(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    rot_after, trans_after = clip_frame_after(clip)
    rot = np.concatenate((np.asarray(clip.rotations, np.float64), rot_after[None]))
    trans = np.concatenate((np.asarray(clip.translations, np.float64), trans_after[None]))
    return rot, trans


def _heading_offset(clip: Clip) -> float:
    # The clip's headings are the root's yaw plus a take-specific offset (a rest pose that does
    # not face +Z); re-cutting must keep it so that every heading stays the same.
    off = float(clip.root_track[0, 2] - quat_yaw(np.asarray(clip.rotations[0, 0])))
    return float((off + np.pi) % (2.0 * np.pi) - np.pi)


def _as_clip(
    clip: Clip,
    rotations: np.ndarray,
    translations: np.ndarray,
    name: str,
    tags: Sequence[str],
    margins: BodyMargins,
    source: str,
) -> Clip:
    n = rotations.shape[0]
    motion = Motion(
        joint_names=list(clip.joint_names),
        parents=np.asarray(clip.parents, dtype=np.int64),
        offsets=np.asarray(translations[0], dtype=np.float64),
        channels=[() for _ in clip.joint_names],
        fps=clip.fps,
        rotations=rotations,
        translations=translations,
    )
    return clip_from_motion(
        motion, 0, n - 1, name, tags, margins, heading_offset_rad=_heading_offset(clip),
        source=source,
    )


def _check_range(clip: Clip, f0: int, f1: int) -> None:
    if not 0 <= f0 < f1 <= clip.n_frames:
        raise ValueError(
            f"segment {f0}-{f1} of clip {clip.name!r} needs 0 <= f0 < f1 <= {clip.n_frames}"
        )


def segment_clip(
    clip: Clip,
    f0: int,
    f1: int,
    name: str,
    tags: Sequence[str] | None = None,
    margins: BodyMargins | None = None,
) -> Clip:
    """Frames ``[f0, f1)`` of ``clip`` as a clip in their own start frame (module glossary).

    ``tags`` default to the clip's; ``margins`` to the default body margins (pass the clip
    set's, e.g. ``BodyMargins(side_m=clipset.margin_xz)``). ``ValueError`` unless
    ``0 <= f0 < f1 <= clip.n_frames``.
    """
    _check_range(clip, f0, f1)
    rot, trans = _frames_with_after(clip)
    return _as_clip(
        clip,
        rot[f0 : f1 + 1].copy(),
        trans[f0 : f1 + 1].copy(),
        name,
        sorted(clip.tags) if tags is None else tags,
        margins or BodyMargins(),
        f"{clip.source or clip.name}[{f0}:{f1}]",
    )


def root_relative(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """Root-relative local rotations ``(F + 1, J, 4)`` and root heights ``(F + 1,)`` of every
    frame of ``clip`` and the frame after its last (``clip_frame_after``)."""
    rot, trans = _frames_with_after(clip)
    heading = np.append(clip.root_track[:, 2], clip.end_pose[2]) - _heading_offset(clip)
    rot = rot.copy()
    rot[:, 0] = quat_mul(quat_about_axis("Y", -heading), rot[:, 0])
    return rot, trans[:, 0, 1].copy()


def baked_transition_frames(
    source: Clip,
    source_frame: int,
    target: Clip,
    f0: int,
    f1: int,
    footlock: FootLockConfig | None = FOOTLOCK_DEFAULTS,
) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations ``(n + 1, J, 4)`` and translations ``(n + 1, J, 3)`` (metres, the
    target's clip frame) of ``baked_transition``'s ``n = f1 - f0`` frames and the frame after
    them (target frame ``f1``, placed where the transition ends). ``footlock`` None leaves
    the feet to the inertialization alone. Same errors as ``baked_transition``.
    """
    if not 0 <= source_frame <= source.n_frames:
        raise ValueError(
            f"frame {source_frame} of clip {source.name!r} is outside 0-{source.n_frames}"
        )
    _check_range(target, f0, f1)
    if source.joint_names != target.joint_names:
        raise ValueError(f"clips {source.name!r} and {target.name!r} have different skeletons")
    dt = 1.0 / target.fps
    src_rot, src_y = root_relative(source)
    tgt_rot, tgt_y = root_relative(target)
    if source.n_frames >= 2:
        # Leaving at the clip's end, the avatar moves on as playback draws it: the last frame
        # interval's motion once more, not a repeated frame (``control.playback``).
        f = source.n_frames
        src_rot[f] = quat_normalize(quat_mul(src_rot[f - 1], quat_mul(
            quat_conj(src_rot[f - 2]), src_rot[f - 1])))
        src_y[f] = 2.0 * src_y[f - 1] - src_y[f - 2]
    # Rates as the avatar arrives at the source frame, and as the target leaves its start.
    a0, a1 = (source_frame - 1, source_frame) if source_frame > 0 else (0, 1)
    inert = Inertializer.transition(
        src_rot[source_frame], angular_velocity(src_rot[a0], src_rot[a1], dt),
        tgt_rot[f0], angular_velocity(tgt_rot[f0], tgt_rot[f0 + 1], dt),
        float(src_y[source_frame]), float(src_y[a1] - src_y[a0]) / dt,
        float(tgt_y[f0]), float(tgt_y[f0 + 1] - tgt_y[f0]) / dt,
        (f1 - f0) * dt,
    )
    n = f1 - f0
    rot, trans = _frames_with_after(target)
    rot = rot[f0 : f1 + 1].copy()
    trans = trans[f0 : f1 + 1].copy()
    heading = np.append(target.root_track[:, 2], target.end_pose[2])[f0:f1] - _heading_offset(
        target
    )
    for k in range(n):
        q_off, y_off = inert.offset(k * dt)
        local = quat_mul(q_off, tgt_rot[f0 + k])
        local[0] = quat_mul(quat_about_axis("Y", heading[k]), local[0])
        rot[k] = local
        trans[k, 0, 1] = tgt_y[f0 + k] + y_off
    if footlock is not None:
        legs, tgt_contact, floor = _clip_feet(target, footlock)
        if legs.n_legs:
            _, src_contact, _ = _clip_feet(source, footlock)
            rows = np.minimum(np.arange(f0, f1 + 1), target.n_frames - 1)
            contact = tgt_contact[rows]
            # A foot planted as the avatar leaves the source is held from the switch on.
            contact[0] |= src_contact[min(source_frame, source.n_frames - 1)]
            rot, trans, _ = lock_feet(
                target.parents, rot, trans, legs, contact, target.fps, footlock, floor
            )
    return rot, trans


@lru_cache(maxsize=1024)
def _clip_feet(clip: Clip, config: FootLockConfig) -> tuple[Legs, np.ndarray, np.ndarray]:
    """The legs of ``clip``'s skeleton, their contacts ``(F, L)`` over its frames and each
    joint's lowest height ``(J,)`` metres (a clip is baked into many transitions)."""
    legs = leg_chains(clip.parents, clip.positions, config)
    contact = foot_contacts(clip.positions, legs, clip.fps, config)
    floor = np.asarray(clip.positions[:, :, 1], dtype=np.float64).min(axis=0)
    return legs, contact, floor


def baked_transition(
    source: Clip,
    source_frame: int,
    target: Clip,
    f0: int,
    f1: int,
    name: str,
    tags: Sequence[str] | None = None,
    margins: BodyMargins | None = None,
    footlock: FootLockConfig | None = FOOTLOCK_DEFAULTS,
    frames: tuple[np.ndarray, np.ndarray] | None = None,
) -> Clip:
    """Frames ``[f0, f1)`` of ``target`` entered from ``source``'s frame ``source_frame``.

    The avatar shows ``source`` up to ``source_frame`` (``source.n_frames`` means the frame after
    its last) and goes on with ``target`` from ``f0``. Frame ``k`` of the result is target frame
    ``f0 + k`` plus the inertialization offset of that switch ``k / fps`` seconds after it,
    decayed over the range's ``(f1 - f0) / fps`` seconds: frame 0 is the source's pose at
    ``source_frame``, moving as the source moved into it, and the offset is zero, with zero
    rate, where the range ends. Feet planted in the range are held still (``footlock``, None:
    not). The ground track is the target's (the avatar starts where the source left it, as
    every transition does), shifted by at most ``footlock.max_root_shift_m`` to meet a foot
    still planted where the range ends. Same frame conventions and errors as
    ``segment_clip``. ``frames``: what ``baked_transition_frames`` gave for the same
    arguments, when the caller has it already.
    """
    rot, trans = (
        baked_transition_frames(source, source_frame, target, f0, f1, footlock)
        if frames is None
        else frames
    )
    return _as_clip(
        target,
        rot,
        trans,
        name,
        sorted(target.tags) if tags is None else tags,
        margins or BodyMargins(),
        f"{source.source or source.name}[{source_frame}]->{target.source or target.name}"
        f"[{f0}:{f1}]",
    )
