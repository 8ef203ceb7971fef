"""Inertialization: hide a switch between two motions by decaying their offset to zero.

Glossary:
- Quaternions are ``(w, x, y, z)``, unit, as in ``motiontree.motion.quat``. A joint's offset
  is applied on the left: the shown rotation is ``q_off * q_new``.
- Rotation vector (``quat_log``): axis times angle, radians, the angle in ``[0, pi]``.
- Angular velocity ``(3,)`` rad/s in the same frame as the offset (the joint's parent frame):
  ``q(t + dt) ~= exp(w dt) * q(t)``.
- At a switch at time 0, the source (what was shown: the old motion plus any offset still
  decaying) and the destination (the new motion) differ by ``x0 = src - dst`` with rate
  ``v0 = src' - dst'``; for rotations ``x0 = log(q_src * conj(q_dst))`` and
  ``v0 = w_src - R(q_off) w_dst``. The shown motion is ``dst + x(t)``: at ``t = 0`` it is the
  source pose moving at the source's rate, so neither the pose nor its velocity jumps.
- Decay: D. Bollo's quintic ("Inertialization: High-Performance Animation Transitions in
  Gears of War", GDC 2018), per component, over the blend time ``t1``::

      if v0 points away from zero, v0 := 0;   t1 := min(t1, -5 x0 / v0) when v0 < 0
      a0 = (-8 v0 t1 - 20 x0) / t1^2
      A = -(a0 t1^2 + 6 v0 t1 + 12 x0) / (2 t1^5)
      B = (3 a0 t1^2 + 16 v0 t1 + 30 x0) / (2 t1^4)
      C = -(3 a0 t1^2 + 12 v0 t1 + 20 x0) / (2 t1^3)
      x(t) = A t^5 + B t^4 + C t^3 + a0/2 t^2 + v0 t + x0  for t < t1, else 0

  It reaches zero with zero velocity and acceleration at ``t1`` and never crosses zero, so the
  offset's magnitude falls monotonically. The clamp of ``v0`` is the one place the velocity is
  not carried over: an offset that would first grow is held instead (Bollo's rule).
  Rotations decay each component of the rotation vector, so the rotation's angle falls
  monotonically as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motiontree.motion.quat import quat_conj, quat_mul, quat_rotate

_TINY = 1e-12


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(..., 3)`` radians of unit quaternions ``(..., 4)`` (the short way
    round: ``q`` and ``-q`` give the same vector)."""
    q = np.asarray(q, dtype=np.float64)
    q = np.where(q[..., :1] < 0.0, -q, q)
    xyz = q[..., 1:]
    s = np.linalg.norm(xyz, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    # angle / s -> 2 as s -> 0 (w -> 1).
    scale = np.where(s > _TINY, angle / np.maximum(s, _TINY), 2.0)
    return xyz * scale


def quat_exp(r: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` of rotation vectors ``(..., 3)`` radians."""
    r = np.asarray(r, dtype=np.float64)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(a/2) / a -> 1/2 as a -> 0.
    k = np.where(angle > _TINY, np.sin(half) / np.maximum(angle, _TINY), 0.5)
    return np.concatenate((np.cos(half), r * k), axis=-1)


def angular_velocity(q0: np.ndarray, q1: np.ndarray, dt_s: float) -> np.ndarray:
    """Angular velocity ``(..., 3)`` rad/s turning ``q0`` into ``q1`` in ``dt_s`` seconds
    (``q1 = exp(w dt) * q0``)."""
    return quat_log(quat_mul(q1, quat_conj(q0))) / dt_s


def quintic_decay(
    x0: np.ndarray | float, v0: np.ndarray | float, t1_s: float, t_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Offset and its rate ``t_s`` seconds after a switch with offset ``x0`` and rate ``v0``,
    decayed to zero by ``t1_s`` (Bollo's quintic, see the module glossary). Arrays broadcast;
    ``t1_s <= 0`` means no blend (the offset is zero at once)."""
    x0 = np.asarray(x0, dtype=np.float64)
    v0 = np.asarray(v0, dtype=np.float64)
    shape = np.broadcast(x0, v0).shape
    if t1_s <= 0.0 or t_s >= t1_s:
        return np.zeros(shape), np.zeros(shape)
    sign = np.where(x0 < 0.0, -1.0, 1.0)
    x = np.abs(x0)
    v = np.minimum(sign * v0, 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t1 = np.where(v < 0.0, np.minimum(t1_s, -5.0 * x / np.where(v < 0.0, v, -1.0)), t1_s)
    # An offset of zero (or one the clamp ends at once) is gone: nothing to decay.
    gone = t1 <= _TINY
    t1 = np.maximum(t1, _TINY)
    a0 = (-8.0 * v * t1 - 20.0 * x) / (t1 * t1)
    a = -(a0 * t1 * t1 + 6.0 * v * t1 + 12.0 * x) / (2.0 * t1**5)
    b = (3.0 * a0 * t1 * t1 + 16.0 * v * t1 + 30.0 * x) / (2.0 * t1**4)
    c = -(3.0 * a0 * t1 * t1 + 12.0 * v * t1 + 20.0 * x) / (2.0 * t1**3)
    t = np.minimum(float(t_s), t1)
    pos = ((((a * t + b) * t + c) * t + 0.5 * a0) * t + v) * t + x
    rate = (((5.0 * a * t + 4.0 * b) * t + 3.0 * c) * t + a0) * t + v
    done = (t_s >= t1) | gone
    pos = np.where(done, 0.0, pos) * sign
    rate = np.where(done, 0.0, rate) * sign
    return pos, rate


@dataclass(frozen=True)
class Inertializer:
    """The offsets recorded at one switch (see the module glossary); ``offset`` reads them at
    any time after it. ``none(J)`` is the state with nothing to hide."""

    rot_x0: np.ndarray  # (J, 3) float64 rotation-vector offsets, radians
    rot_v0: np.ndarray  # (J, 3) float64 their rates, rad/s
    y_x0: float  # root height offset, metres
    y_v0: float  # its rate, m/s
    blend_s: float  # seconds until the offsets are gone

    @staticmethod
    def none(n_joints: int) -> Inertializer:
        z = np.zeros((n_joints, 3))
        return Inertializer(z, z.copy(), 0.0, 0.0, 0.0)

    @staticmethod
    def transition(
        src_rot: np.ndarray,
        src_avel: np.ndarray,
        dst_rot: np.ndarray,
        dst_avel: np.ndarray,
        src_y: float,
        src_vy: float,
        dst_y: float,
        dst_vy: float,
        blend_s: float,
    ) -> Inertializer:
        """The offsets at a switch from the source to the destination.

        ``src_rot``, ``dst_rot``: ``(J, 4)`` local joint rotations; ``src_avel``, ``dst_avel``:
        ``(J, 3)`` angular velocities, rad/s; ``*_y`` root heights, metres, and ``*_vy`` their
        rates, m/s; ``blend_s`` the blend time, seconds.
        """
        q_off = quat_mul(src_rot, quat_conj(dst_rot))
        x0 = quat_log(q_off)
        v0 = np.asarray(src_avel, dtype=np.float64) - quat_rotate(q_off, dst_avel)
        return Inertializer(x0, v0, float(src_y - dst_y), float(src_vy - dst_vy), float(blend_s))

    def active(self, t_s: float) -> bool:
        """Whether any offset is left ``t_s`` seconds after the switch."""
        return t_s < self.blend_s

    def offset(self, t_s: float) -> tuple[np.ndarray, float]:
        """Joint offsets ``(J, 4)`` and the root height offset (metres) ``t_s`` seconds after
        the switch; the shown pose is ``q_off * q_new`` and ``y_new + y_off``."""
        r, _ = quintic_decay(self.rot_x0, self.rot_v0, self.blend_s, t_s)
        y, _ = quintic_decay(self.y_x0, self.y_v0, self.blend_s, t_s)
        return quat_exp(r), float(y)

    def height_offset(self, t_s: float) -> float:
        """The root height offset alone (metres), as ``offset`` gives it: for playback that
        draws no joints."""
        y, _ = quintic_decay(self.y_x0, self.y_v0, self.blend_s, t_s)
        return float(y)

    def offset_rate(self, t_s: float) -> tuple[np.ndarray, float]:
        """Rates ``(J, 3)`` rad/s of the rotation-vector offsets and of the height offset (m/s)
        ``t_s`` seconds after the switch."""
        _, dr = quintic_decay(self.rot_x0, self.rot_v0, self.blend_s, t_s)
        _, dy = quintic_decay(self.y_x0, self.y_v0, self.blend_s, t_s)
        return dr, float(dy)
