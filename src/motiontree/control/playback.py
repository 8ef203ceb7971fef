"""Clip playback on the ground: clip-frame clock, interpolation, and blending at clip changes.

Glossary:
- Axes: +Y up, ground y = 0, metres, radians; heading 0 faces +Z, positive turns toward +X.
  A ground pose is ``(x, z, heading)``; a clip plays from its start pose (where its frame 0's
  root is), as ``pose_compose`` places it.
- Clip time ``tau``: frames since the clip's frame 0, a float in ``[0, F)`` for a clip of ``F``
  frames at the clip set's rate (30 fps). The render rate only decides where ``tau`` is
  sampled, so the clip timeline is the same at any render rate.
- Shown frame: ``floor(tau)``, the clip frame whose time has come; its collision box is the
  avatar's box for the render frame.
- Drawn pose: between frames ``i`` and ``i + 1`` the ground pose is interpolated linearly and
  joint rotations by slerp. In the last frame interval the pose moves on toward the frame
  after the last: the end pose on the ground, and the clip's last step of joint motion
  repeated once (the successor is not known yet).
- Root-relative rotation: the root's rotation with the ground heading taken out,
  ``yaw(-heading) * q_root``, so that blending never fights the heading of the ground pose.
- Blending at a clip change (inertialization, ``motiontree.motion.inertialize``): at the
  switch the offset between the pose shown (the old clip plus any offset still decaying, with
  its velocity) and the new clip's start frame (root height, root-relative rotation, every
  joint's local rotation, and their rates) is recorded; the drawn pose is the new clip plus
  that offset decayed to zero by Bollo's quintic over ``blend_frames`` clip frames. Neither the
  pose nor its velocity jumps, and clips whose boundary poses match give a near-zero offset.
  At a clip end the switch is the boundary (the old clip at ``tau = F``, the new one at its
  start frame), not the render frame that noticed it, so the drawn pose depends only on the
  timeline; a jump out of a clip before its end (``Playback.start(..., leave_at=tau)``) is
  taken at the clip time it leaves at. The ground pose needs no blending: the new clip
  starts where the old one is.
- Start frame: a clip may start at any of its frames ``s``; ``pose`` is then frame ``s``'s
  ground pose and the clip's origin (its frame 0 root, what ``pose`` holds afterwards) is
  placed so that frame ``s`` lands there. The clock then runs from ``tau = s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from motiontree.motion.clip import ClipSet, clip_origin_pose, pose_compose
from motiontree.motion.inertialize import Inertializer, angular_velocity
from motiontree.motion.quat import (
    quat_about_axis,
    quat_conj,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_slerp,
)


@dataclass(frozen=True)
class PoseSample:
    """The avatar at one instant, world frame."""

    ground: np.ndarray  # (3,) float64 (x, z, heading) of the root's ground point
    root_y: float  # root height, metres
    frame: int  # shown clip frame, floor(tau)
    joints: np.ndarray | None  # (J, 3) float64 world positions, metres; None when not drawn


@njit(cache=True)
def pose_positions(
    parents: np.ndarray, rotations: np.ndarray, translations: np.ndarray
) -> np.ndarray:
    """World joint positions ``(J, 3)`` of one pose: forward kinematics for a single frame.

    ``parents (J,)`` int64 (parents first), ``rotations (J, 4)`` local unit quaternions
    (w, x, y, z), ``translations (J, 3)`` local offsets, metres. The numpy oracle is
    ``motiontree.motion.skeleton.forward_kinematics`` on a batch of one frame.
    """
    n = parents.shape[0]
    pos = np.empty((n, 3))
    rot = np.empty((n, 4))
    for j in range(n):
        p = parents[j]
        lw, lx, ly, lz = rotations[j, 0], rotations[j, 1], rotations[j, 2], rotations[j, 3]
        tx, ty, tz = translations[j, 0], translations[j, 1], translations[j, 2]
        if p < 0:
            rot[j, 0], rot[j, 1], rot[j, 2], rot[j, 3] = lw, lx, ly, lz
            pos[j, 0], pos[j, 1], pos[j, 2] = tx, ty, tz
            continue
        w, x, y, z = rot[p, 0], rot[p, 1], rot[p, 2], rot[p, 3]
        # v' = v + w t + u x t with t = 2 u x v (unit quaternion rotation).
        cx = 2.0 * (y * tz - z * ty)
        cy = 2.0 * (z * tx - x * tz)
        cz = 2.0 * (x * ty - y * tx)
        pos[j, 0] = pos[p, 0] + tx + w * cx + (y * cz - z * cy)
        pos[j, 1] = pos[p, 1] + ty + w * cy + (z * cx - x * cz)
        pos[j, 2] = pos[p, 2] + tz + w * cz + (x * cy - y * cx)
        rot[j, 0] = w * lw - x * lx - y * ly - z * lz
        rot[j, 1] = w * lx + x * lw + y * lz - z * ly
        rot[j, 2] = w * ly - x * lz + y * lw + z * lx
        rot[j, 3] = w * lz + x * ly - y * lx + z * lw
    return pos


class _ClipTables:
    """Per-clip arrays playback reads every frame, precomputed once.

    Each table has one frame more than its clip: the frame after the last, where the
    successor starts. The ground track has it exactly (the end pose); rotations and the root
    height are extrapolated by one frame of the clip's own motion, which is what a successor
    with a matching boundary pose starts from.
    """

    def __init__(self, clipset: ClipSet) -> None:
        self.track: list[np.ndarray] = []  # (F + 1, 3): root track, then the end pose
        self.local: list[np.ndarray] = []  # (F + 1, J, 4): joint 0 root-relative
        self.root_y: list[np.ndarray] = []  # (F + 1,)
        self.trans: list[np.ndarray] = []  # (F + 1, J, 3)
        for clip in clipset.clips:
            self.track.append(np.vstack((clip.root_track, clip.end_pose[None])))
            rot = np.array(clip.rotations, dtype=np.float64)
            unyaw = quat_about_axis("Y", -clip.root_track[:, 2])
            rot[:, 0] = quat_mul(unyaw, rot[:, 0])
            y = np.asarray(clip.translations[:, 0, 1], dtype=np.float64)
            if len(rot) >= 2:
                step = quat_mul(quat_conj(rot[-2]), rot[-1])
                after = quat_normalize(quat_mul(rot[-1], step))
                y_after = 2.0 * y[-1] - y[-2]
            else:
                after, y_after = rot[-1], y[-1]
            self.local.append(np.concatenate((rot, after[None])))
            self.root_y.append(np.append(y, y_after))
            trans = np.asarray(clip.translations, dtype=np.float64)
            self.trans.append(np.concatenate((trans, trans[-1:])))
        self.parents = np.asarray(clipset.clips[0].parents, dtype=np.int64)


class Playback:
    """Plays one clip after another (see the module glossary).

    The caller decides what follows: ``advance`` reports how far past the clip's end the clock
    went, and ``start`` puts the next clip on at a ground pose and clip time.
    """

    def __init__(self, clipset: ClipSet, blend_frames: float = 6.0, draw_joints: bool = True):
        self.clipset = clipset
        self.blend_frames = float(blend_frames)
        self.draw_joints = draw_joints
        self._tab = _ClipTables(clipset)
        self._n_joints = self._tab.local[0].shape[1]
        self.clip = -1
        self.pose = np.zeros(3, dtype=np.float64)
        self.tau = 0.0
        self.start_frame = 0
        self.held = False
        self._inert = Inertializer.none(self._n_joints)
        self._switch_tau = 0.0

    @property
    def n_frames(self) -> int:
        """Frames of the clip playing."""
        return int(self.clipset.n_frames[self.clip])

    @property
    def end_pose(self) -> np.ndarray:
        """World ground pose ``(3,)`` where the playing clip ends (its successor's start)."""
        return pose_compose(self.pose, self.clipset.end_pose[self.clip])

    def start(
        self,
        clip: int,
        pose: np.ndarray,
        tau: float = 0.0,
        blend: bool = True,
        blend_frames: float | None = None,
        start_frame: int = 0,
        leave_at: float | None = None,
    ) -> None:
        """Play ``clip`` from its frame ``start_frame``, whose ground pose is ``pose (3,)``
        (world), already ``tau`` frames in.

        With ``blend`` and a clip already on, the switch is inertialized over ``blend_frames``
        clip frames (default: the length set at construction), from the old clip at clip time
        ``leave_at`` (None: its end, the boundary of a clip change; a jump out of a clip
        passes the clock it leaves at).
        """
        if blend_frames is not None:
            self.blend_frames = float(blend_frames)
        s = int(start_frame)
        if not 0 <= s < int(self.clipset.n_frames[clip]):
            raise ValueError(
                f"start frame {s} of clip {self.clipset.names[clip]!r} must lie in "
                f"[0, {int(self.clipset.n_frames[clip])})"
            )
        if blend and self.clip >= 0 and self.blend_frames > 0:
            end = float(self.n_frames)
            src_tau = end if leave_at is None else min(max(float(leave_at), 0.0), end)
            src_rot, src_w, src_y, src_vy = self._shown_motion(src_tau)
            dst_rot, dst_w, dst_y, dst_vy = self._clip_motion(int(clip), float(s))
            self._inert = Inertializer.transition(
                src_rot, src_w, dst_rot, dst_w, src_y, src_vy, dst_y, dst_vy,
                self.blend_frames / self.clipset.fps,
            )
        else:
            self._inert = Inertializer.none(self._n_joints)
        pose = np.array(pose, dtype=np.float64).reshape(3)
        self.clip = int(clip)
        self.pose = pose if s == 0 else clip_origin_pose(self.clipset, self.clip, s, pose)
        self.start_frame = s
        self._switch_tau = float(s)
        self.tau = float(s) + float(tau)
        self.held = False

    def advance(self, frames: float) -> float:
        """Move the clock ``frames`` clip frames on; returns how far past the end it went (>= 0
        means the clip is over and the caller must start the next one; negative: still playing).

        While held (``hold``), the clock does not move.
        """
        if self.held:
            return 0.0
        self.tau += frames
        return self.tau - self.n_frames

    def hold(self) -> None:
        """Freeze on the last frame (nothing feasible to play next)."""
        self.tau = float(self.n_frames - 1)
        self.held = True

    def sample(self) -> PoseSample:
        """The pose at the current clock (see the module glossary)."""
        tab = self._tab
        c = self.clip
        n = self.n_frames
        tau = min(max(self.tau, 0.0), float(n))
        i = min(int(math.floor(tau)), n - 1)
        a = tau - i
        track = tab.track[c]
        ground = pose_compose(self.pose, track[i] + (track[i + 1] - track[i]) * a)
        joints = None
        if self.draw_joints:
            rot, root_y = self._local_pose(c, tau, self._offset_at(tau))
            trans = _lerp_frames(tab.trans[c], i, a)
            trans[0] = (ground[0], root_y, ground[1])
            rot[0] = quat_mul(quat_about_axis("Y", ground[2]), rot[0])
            joints = pose_positions(tab.parents, rot, trans)
        else:
            root_y = float(_lerp_frames(tab.root_y[c], i, a))
            # Without joints only the height offset shows: not the joints' (a crowd's cost).
            t = self._since_switch_s(tau)
            if self._inert.active(t):
                root_y += self._inert.height_offset(max(t, 0.0))
        return PoseSample(ground=ground, root_y=float(root_y), frame=i, joints=joints)

    def shown_local_pose(self) -> tuple[np.ndarray, float]:
        """Local rotations ``(J, 4)`` (joint 0 root-relative) and root height (metres) drawn at
        the current clock, offset included."""
        tau = min(max(self.tau, 0.0), float(self.n_frames))
        return self._local_pose(self.clip, tau, self._offset_at(tau))

    def _since_switch_s(self, tau: float) -> float:
        return (tau - self._switch_tau) / self.clipset.fps

    def _offset_at(self, tau: float) -> tuple[np.ndarray, float] | None:
        """The inertialization offset at clip time ``tau`` (None: nothing left)."""
        t = self._since_switch_s(tau)
        if not self._inert.active(t):
            return None
        return self._inert.offset(max(t, 0.0))

    def _clip_motion(
        self, clip: int, tau: float
    ) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Clip ``clip`` at ``tau`` in ``[0, F]``: local rotations ``(J, 4)``, their angular
        velocities ``(J, 3)`` rad/s, root height (m) and its rate (m/s), no offset. The rates
        are over the frame interval ``tau`` lies in (the last one at ``tau = F``)."""
        tab = self._tab
        n = int(self.clipset.n_frames[clip])
        i = min(int(math.floor(tau)), n - 1)
        rot, y = self._local_pose(clip, tau, None)
        fps = self.clipset.fps
        w = angular_velocity(tab.local[clip][i], tab.local[clip][i + 1], 1.0 / fps)
        vy = float(tab.root_y[clip][i + 1] - tab.root_y[clip][i]) * fps
        return rot, w, y, vy

    def _shown_motion(self, tau: float) -> tuple[np.ndarray, np.ndarray, float, float]:
        """What is drawn at ``tau`` of the playing clip and how fast it moves: the clip's motion
        with the offset still decaying (rotation ``q_off * q``, rate ``w_off + R(q_off) w``)."""
        rot, w, y, vy = self._clip_motion(self.clip, tau)
        t = self._since_switch_s(tau)
        if not self._inert.active(t):
            return rot, w, y, vy
        t = max(t, 0.0)
        q_off, y_off = self._inert.offset(t)
        w_off, vy_off = self._inert.offset_rate(t)
        return quat_mul(q_off, rot), w_off + quat_rotate(q_off, w), y + y_off, vy + vy_off

    def _local_pose(
        self, clip: int, tau: float, offset: tuple[np.ndarray, float] | None
    ) -> tuple[np.ndarray, float]:
        """Local rotations ``(J, 4)`` (root-relative at 0) and root height at ``tau`` in
        ``[0, F]``, with ``offset`` (joint offsets ``(J, 4)``, height offset) applied."""
        tab = self._tab
        n = int(self.clipset.n_frames[clip])
        tau = min(max(tau, 0.0), float(n))
        i = min(int(math.floor(tau)), n - 1)
        a = tau - i
        frames = tab.local[clip]
        if a == 0.0:
            rot = frames[i]
        elif a == 1.0:
            rot = frames[i + 1]
        else:
            rot = quat_slerp(frames[i], frames[i + 1], a)
        y = float(_lerp_frames(tab.root_y[clip], i, a))
        if offset is not None:
            rot = quat_mul(offset[0], rot)
            y = y + offset[1]
        return np.array(rot), y


def _lerp_frames(values: np.ndarray, i: int, a: float) -> np.ndarray:
    """Per-frame ``values`` at ``i + a`` (``values`` has a row ``i + 1`` when ``a > 0``)."""
    if a == 0.0:
        return np.array(values[i], dtype=np.float64)
    return values[i] + (values[i + 1] - values[i]) * a
