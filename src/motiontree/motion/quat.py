"""Unit quaternions as numpy arrays.

Glossary:
- A quaternion is ``(..., 4)`` float64 in ``(w, x, y, z)`` order, unit length.
- ``quat_mul(a, b)`` is the rotation ``b`` followed by ``a`` (``a * b`` acting on vectors).
- Euler angles follow BVH: the channel order lists axes left to right and the rotation
  matrix is the product in that order, ``R = R_axis0 @ R_axis1 @ R_axis2`` (intrinsic).
- Angles are radians.
"""

from __future__ import annotations

import numpy as np

_AXES = {"X": 0, "Y": 1, "Z": 2}


def quat_identity(shape: tuple[int, ...] = ()) -> np.ndarray:
    """Identity quaternions of the given leading shape: ``shape + (4,)``."""
    q = np.zeros(shape + (4,), dtype=np.float64)
    q[..., 0] = 1.0
    return q


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Scale quaternions to unit length; a zero quaternion becomes the identity."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    out = np.where(n > 1e-12, q / np.where(n > 1e-12, n, 1.0), 0.0)
    zero = n[..., 0] <= 1e-12
    if np.any(zero):
        out[zero, 0] = 1.0
    return out


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first), broadcasting over leading axes."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion)."""
    out = q.copy()
    out[..., 1:] *= -1.0
    return out


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by quaternions ``q (..., 4)`` (broadcasting)."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of ``(..., 3)`` vectors, broadcasting, with the same products in the same
    order (so the same bits), without its axis bookkeeping: forward kinematics calls it on
    small arrays thousands of times."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def quat_from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions from unit axes ``(..., 3)`` and angles ``(...)`` in radians."""
    half = 0.5 * np.asarray(angle, dtype=np.float64)
    s = np.sin(half)[..., None]
    return np.concatenate((np.cos(half)[..., None], np.asarray(axis) * s), axis=-1)


def quat_about_axis(axis: str, angle: np.ndarray | float) -> np.ndarray:
    """Quaternions for rotations by ``angle (...)`` radians about the named axis 'X', 'Y' or 'Z'."""
    angle = np.asarray(angle, dtype=np.float64)
    q = np.zeros(angle.shape + (4,), dtype=np.float64)
    q[..., 0] = np.cos(0.5 * angle)
    q[..., 1 + _AXES[axis]] = np.sin(0.5 * angle)
    return q


def quat_from_euler(angles: np.ndarray, order: str) -> np.ndarray:
    """Quaternions from Euler angles ``(..., 3)`` in radians, listed in ``order`` (e.g. 'ZXY').

    The result is ``q_order[0] * q_order[1] * q_order[2]``, the BVH convention.
    """
    q = quat_about_axis(order[0], angles[..., 0])
    q = quat_mul(q, quat_about_axis(order[1], angles[..., 1]))
    return quat_mul(q, quat_about_axis(order[2], angles[..., 2]))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` from quaternions ``(..., 4)``."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3), dtype=np.float64)
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def quat_to_euler(q: np.ndarray, order: str) -> np.ndarray:
    """Euler angles ``(..., 3)`` in radians for ``order`` such that ``quat_from_euler`` inverts it.

    Uses the rotation matrix; at gimbal lock the third angle is set to zero.
    """
    m = quat_to_matrix(q)
    i, j, k = (_AXES[a] for a in order)
    # Sign of the permutation decides the signs in the closed form (Shoemake, Graphics Gems IV).
    parity = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    sy = np.clip(parity * m[..., i, k], -1.0, 1.0)
    b = np.arcsin(sy)
    a = np.arctan2(-parity * m[..., j, k], m[..., k, k])
    c = np.arctan2(-parity * m[..., i, j], m[..., i, i])
    lock = np.abs(sy) > 1.0 - 1e-9
    if np.any(lock):
        # Gimbal lock: fold the whole remaining rotation into the first angle.
        a_lock = np.arctan2(parity * m[..., k, j], m[..., j, j])
        a = np.where(lock, a_lock, a)
        c = np.where(lock, 0.0, c)
    return np.stack((a, b, c), axis=-1)


def quat_slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Spherical interpolation from ``a`` to ``b`` by ``t`` in [0, 1], on the shorter arc."""
    t = np.asarray(t, dtype=np.float64)
    dot = np.sum(a * b, axis=-1)
    b = np.where((dot < 0.0)[..., None], -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-8
    safe = np.where(small, 1.0, sin_theta)
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(small, t, np.sin(t * theta) / safe)
    return quat_normalize(wa[..., None] * a + wb[..., None] * b)


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """Heading (about +Y) of the rotated +Z axis, radians; 0 faces +Z, +pi/2 faces +X."""
    f = quat_rotate(q, np.array([0.0, 0.0, 1.0]))
    return np.arctan2(f[..., 0], f[..., 2])
