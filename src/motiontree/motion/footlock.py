"""Foot locking: planted feet held still through a transition by two-bone inverse kinematics.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds; quaternions ``(w, x, y, z)`` as in
  ``motion.quat``. Positions and rotations are global (world or clip frame) unless called
  local; local ones are what ``forward_kinematics`` takes.
- Leg: a chain ``(hip, knee, ankle)`` of joint indices, each the parent of the next. The ankle
  is a low joint (median height below ``foot_height_m``) whose parent is not low; the *foot*
  is the ankle and every joint below it (ball, toes, end sites).
- Contact (per leg and frame): with hysteresis, a foot enters contact when one of its joints
  is within ``contact_on_m`` of that joint's lowest height in the clip and moves slower than
  ``speed_on_mps`` across the ground; it stays in contact while one of its joints is within
  ``contact_off_m`` and slower than ``speed_off_mps``.
- Lock: while a foot is in contact, its *anchor* (the foot joint lowest at the moment) keeps
  its ground position (x, z); its height and the foot's global rotation stay the animation's.
  The fix-up is a horizontal *correction* of the whole foot (every foot joint moves by it),
  reached by turning hip and knee (``two_bone_ik``) with the ankle's local rotation set so the
  foot keeps its global rotation. When the anchor changes (heel to ball), the new anchor is
  held where it is, so nothing jumps. When contact ends the correction fades out over
  ``release_s`` (smoothstep).
- Transition window: frames ``0 .. n - 1`` of a baked transition and the frame after them
  (index ``n``), which belongs to the motion that follows and is never changed (but for the
  root shift below). A lock still held in the window's last frame would have to let go while
  the foot is planted; instead the root is shifted across the ground by
  ``s(k) = s_end smoothstep(k / n)`` (zero at frame 0, where the transition leaves the source
  pose), with ``s_end`` the least-squares shift that makes those locks' corrections vanish
  where they end (frame ``n``, or ``n - 1`` for a foot that lifts in the frame after): the
  body catches up with the planted foot, and the transition's end pose moves with it (at most
  ``max_root_shift_m``). What is left fades out over the last ``release_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motiontree.motion.curves import smoothstep
from motiontree.motion.quat import quat_conj, quat_mul, quat_normalize, quat_rotate
from motiontree.motion.skeleton import forward_kinematics

__all__ = [
    "FOOTLOCK_DEFAULTS",
    "FootLockConfig",
    "Legs",
    "foot_contacts",
    "leg_chains",
    "lock_feet",
    "planted_travel",
    "release_frames",
    "two_bone_ik",
]

_TINY = 1e-12


@dataclass(frozen=True)
class FootLockConfig:
    """Every default of contact detection and foot locking."""

    foot_height_m: float = 0.2  # joints whose median height is below this are foot joints
    contact_on_m: float = 0.025  # a foot joint this close to its lowest height may plant
    contact_off_m: float = 0.04  # ... and one this close keeps the foot planted
    # Ground speed of a foot joint: a planted ball or heel moves under 0.1 m/s, a swinging
    # foot 2-5 m/s; landing and lift-off pass through the band between the two thresholds.
    speed_on_mps: float = 0.4
    speed_off_mps: float = 0.8
    release_s: float = 0.067  # a lock fades out over this long (2 frames at 30 fps)
    max_root_shift_m: float = 0.1  # the root moves at most this far to meet planted feet


FOOTLOCK_DEFAULTS = FootLockConfig()


@dataclass(frozen=True, eq=False)
class Legs:
    """The legs of a skeleton: ``chains (L, 3)`` int64 hip, knee, ankle; ``feet`` the foot
    joints of each leg (ankle first), as tuples of joint indices."""

    chains: np.ndarray
    feet: tuple[tuple[int, ...], ...]

    @property
    def n_legs(self) -> int:
        return int(self.chains.shape[0])


def leg_chains(
    parents: np.ndarray, positions: np.ndarray, config: FootLockConfig = FOOTLOCK_DEFAULTS
) -> Legs:
    """The legs (see the module glossary) of the skeleton ``parents (J,)`` int64, found from
    joint heights ``positions (F, J, 3)`` metres: ankles are low joints whose parent is not
    low, with a knee and a hip above them that are not the root. No legs: ``chains (0, 3)``."""
    parents = np.asarray(parents, dtype=np.int64)
    low = np.median(np.asarray(positions, dtype=np.float64)[:, :, 1], axis=0) < config.foot_height_m
    chains: list[tuple[int, int, int]] = []
    feet: list[tuple[int, ...]] = []
    for a in range(len(parents)):
        k = int(parents[a])
        if not low[a] or k < 0 or low[k]:
            continue
        h = int(parents[k])
        if h <= 0:
            continue
        chains.append((h, k, a))
        below = [a]
        for j in range(a + 1, len(parents)):
            if int(parents[j]) in below:
                below.append(j)
        feet.append(tuple(below))
    return Legs(np.array(chains, dtype=np.int64).reshape(-1, 3), tuple(feet))


def foot_contacts(
    positions: np.ndarray, legs: Legs, fps: float, config: FootLockConfig = FOOTLOCK_DEFAULTS
) -> np.ndarray:
    """Contact ``(F, L)`` bool of each leg in each frame of ``positions (F, J, 3)`` metres at
    ``fps`` (module glossary: height and ground speed thresholds with hysteresis). Speeds are
    over the interval to the next frame (the last frame repeats the one before)."""
    p = np.asarray(positions, dtype=np.float64)
    n = p.shape[0]
    out = np.zeros((n, legs.n_legs), dtype=bool)
    for leg, foot in enumerate(legs.feet):
        q = p[:, list(foot)]  # (F, k, 3)
        height = q[:, :, 1] - q[:, :, 1].min(axis=0, keepdims=True)
        if n >= 2:
            step = np.hypot(*(q[1:, :, [0, 2]] - q[:-1, :, [0, 2]]).transpose(2, 0, 1)) * fps
            speed = np.concatenate((step, step[-1:]))
        else:
            speed = np.zeros_like(height)
        plant = np.any((height < config.contact_on_m) & (speed < config.speed_on_mps), axis=1)
        keep = np.any((height < config.contact_off_m) & (speed < config.speed_off_mps), axis=1)
        on = False
        for f in range(n):
            on = bool(keep[f]) if on else bool(plant[f])
            out[f, leg] = on
    return out


def release_frames(config: FootLockConfig, fps: float) -> int:
    """Frames a lock takes to fade out at ``fps`` (at least 1)."""
    return max(1, math.floor(config.release_s * fps + 0.5))


def _turn_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Shortest rotations ``(..., 4)`` taking directions ``u (..., 3)`` to ``v (..., 3)``
    (half-way quaternion; opposite directions turn about an axis perpendicular to ``u``)."""
    u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), _TINY)
    v = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), _TINY)
    w = 1.0 + np.sum(u * v, axis=-1, keepdims=True)
    axis = np.cross(u, v)
    opposite = w[..., 0] < 1e-12
    if np.any(opposite):
        uo = u[opposite]
        side = np.where(np.abs(uo[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        perp = np.cross(uo, side)
        axis[opposite] = perp / np.linalg.norm(perp, axis=-1, keepdims=True)
        w[opposite] = 0.0
    return quat_normalize(np.concatenate((w, axis), axis=-1))


def two_bone_ik(
    hip: np.ndarray,
    knee: np.ndarray,
    ankle: np.ndarray,
    target: np.ndarray,
    pole: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Knee and ankle positions reaching ``target`` with the hip fixed, and the rotations that
    move the thigh and the shin there.

    ``hip``, ``knee``, ``ankle``, ``target``: ``(..., 3)`` metres. The bones keep their lengths
    exactly; the new knee lies in the plane through hip, target and the old knee, on the old
    knee's side of the hip-target line, so a knee never flips (``pole (..., 3)``, a point the
    knee bends toward, is used where the leg is straight along that line). A target out of
    reach gives a straight leg pointing at it; one closer than the bones allow, the folded leg
    pointing at it. Returns ``knee', ankle' (..., 3)`` and global rotations ``(..., 4)``:
    ``thigh_turn`` (old thigh direction to the new) and ``shin_turn`` (the old shin, once turned
    by ``thigh_turn``, to the new), both applied on the left of the joints' global rotations.
    """
    hip = np.asarray(hip, dtype=np.float64)
    knee = np.asarray(knee, dtype=np.float64)
    ankle = np.asarray(ankle, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    l1 = np.linalg.norm(knee - hip, axis=-1, keepdims=True)
    l2 = np.linalg.norm(ankle - knee, axis=-1, keepdims=True)
    to = target - hip
    d = np.linalg.norm(to, axis=-1, keepdims=True)
    # Along the hip-target line; the old leg's direction where the target is on the hip.
    u = np.where(d > _TINY, to / np.maximum(d, _TINY), ankle - hip)
    u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), _TINY)
    d = np.clip(d, np.abs(l1 - l2), l1 + l2)
    bend = knee - hip
    side = bend - np.sum(bend * u, axis=-1, keepdims=True) * u
    if pole is not None:
        pb = np.asarray(pole, dtype=np.float64) - hip
        pole_side = pb - np.sum(pb * u, axis=-1, keepdims=True) * u
        weak = np.linalg.norm(side, axis=-1, keepdims=True) < 1e-9 * np.maximum(l1, _TINY)
        side = np.where(weak, pole_side, side)
    norm = np.linalg.norm(side, axis=-1, keepdims=True)
    if np.any(norm < _TINY):
        # No bend direction at all: any perpendicular of u.
        alt = np.cross(u, np.where(np.abs(u[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]))
        side = np.where(norm < _TINY, alt, side)
        norm = np.linalg.norm(side, axis=-1, keepdims=True)
    v = side / norm
    cos_a = np.clip((l1 * l1 + d * d - l2 * l2) / np.maximum(2.0 * l1 * d, _TINY), -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a * cos_a)
    new_knee = hip + l1 * (cos_a * u + sin_a * v)
    shin = hip + d * u - new_knee
    new_ankle = new_knee + l2 * shin / np.maximum(np.linalg.norm(shin, axis=-1, keepdims=True),
                                                  _TINY)
    thigh_turn = _turn_between(knee - hip, new_knee - hip)
    shin_turn = _turn_between(quat_rotate(thigh_turn, ankle - knee), new_ankle - new_knee)
    return new_knee, new_ankle, thigh_turn, shin_turn


def _ik_frames(
    parents: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    grot: np.ndarray,
    chain: np.ndarray,
    frames: np.ndarray,
    ankle_target: np.ndarray,
) -> None:
    """Turn hip and knee of ``chain`` in ``frames (m,)`` so the ankle reaches
    ``ankle_target (m, 3)``, the foot keeping its global rotation (in place on ``rot``).
    ``pos``, ``grot``: global positions and rotations of every frame before the fix-up (the
    legs hang from the pelvis apart, so one leg's fix-up leaves the other's unchanged)."""
    h, k, a = (int(x) for x in chain)
    _, _, thigh_turn, shin_turn = two_bone_ik(
        pos[frames, h], pos[frames, k], pos[frames, a], ankle_target
    )
    g_hip = quat_mul(thigh_turn, grot[frames, h])
    g_knee = quat_mul(shin_turn, quat_mul(thigh_turn, grot[frames, k]))
    p_hip = int(parents[h])
    rot[frames, h] = quat_normalize(quat_mul(quat_conj(grot[frames, p_hip]), g_hip))
    rot[frames, k] = quat_normalize(quat_mul(quat_conj(g_hip), g_knee))
    rot[frames, a] = quat_normalize(quat_mul(quat_conj(g_knee), grot[frames, a]))


def _corrections(
    pos: np.ndarray, foot: tuple[int, ...], contact: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """Per frame ``0 .. n`` of a window: the lock's horizontal correction ``(n + 1, 2)``,
    whether it holds ``(n + 1,)`` bool, and the frame its last lock started (-1: none)."""
    corr = np.zeros((n + 1, 2))
    held = np.zeros(n + 1, dtype=bool)
    idx = list(foot)
    anchor = -1
    lock_xz = np.zeros(2)
    started = -1
    for k in range(n + 1):
        if not contact[k]:
            anchor = -1
            continue
        low = idx[int(np.argmin(pos[k, idx, 1]))]
        if anchor < 0:
            lock_xz = pos[k, low, [0, 2]].copy()
            started = k
        elif low != anchor:
            # Heel to ball: hold the new anchor where the corrected foot had it.
            lock_xz = pos[k - 1, low, [0, 2]] + corr[k - 1]
        anchor = low
        corr[k] = lock_xz - pos[k, low, [0, 2]]
        held[k] = True
    return corr, held, started


def lock_feet(
    parents: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray,
    legs: Legs,
    contact: np.ndarray,
    fps: float,
    config: FootLockConfig = FOOTLOCK_DEFAULTS,
    floor_y: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hold the planted feet of a transition window still (see the module glossary).

    ``rotations (n + 1, J, 4)`` local quaternions and ``translations (n + 1, J, 3)`` metres:
    the window's frames and the frame after them, the root placed on its ground track;
    ``contact (n + 1, L)`` bool per leg of ``legs`` (the planted feet of the window: a foot
    planted where the window starts, or once it lands inside it, until it lifts). With
    ``floor_y (J,)`` (each joint's lowest height, metres) a foot counts as planted only in
    frames where one of its joints is within ``contact_off_m`` of it as shown: a foot the
    transition still brings down is held from where it touches. Returns new
    local rotations and translations (frame 0 and the frame after keep their pose; only the
    root's ground position and the legs' hip, knee and ankle rotations change) and the root
    shift ``(n + 1, 2)`` (x, z metres) that was applied.
    """
    rot = np.array(rotations, dtype=np.float64)
    trans = np.array(translations, dtype=np.float64)
    n = rot.shape[0] - 1
    shift = np.zeros((n + 1, 2))
    if n < 1 or legs.n_legs == 0:
        return rot, trans, shift
    parents = np.asarray(parents, dtype=np.int64)
    pos, grot = forward_kinematics(parents, rot, trans)
    contact = np.array(contact, dtype=bool)
    if floor_y is not None:
        for leg, foot in enumerate(legs.feet):
            f = list(foot)
            low = np.any(pos[:, f, 1] - np.asarray(floor_y)[f][None] < config.contact_off_m, axis=1)
            contact[:, leg] &= low
    ramp = smoothstep(np.arange(n + 1) / n)
    # Pass 1: which locks last to the window's end, and what they would still need there.
    need = []
    weights = []
    for leg, foot in enumerate(legs.feet):
        corr, held, started = _corrections(pos, foot, contact[:, leg], n)
        if held[n - 1]:
            last = n if held[n] else n - 1
            need.append(corr[last])
            weights.append(ramp[last] - ramp[started])
    if need:
        w = np.array(weights)
        s_end = (w[:, None] * np.array(need)).sum(axis=0) / max(float(np.sum(w * w)), _TINY)
        size = float(np.hypot(*s_end))
        if size > config.max_root_shift_m:
            s_end *= config.max_root_shift_m / size
        shift = ramp[:, None] * s_end[None, :]
        trans[:, 0, 0] += shift[:, 0]
        trans[:, 0, 2] += shift[:, 1]
        pos[:, :, 0] += shift[:, None, 0]
        pos[:, :, 2] += shift[:, None, 1]
    # Pass 2: the fix-up, fading out after each lock and before the window's end.
    release = release_frames(config, fps)
    k_all = np.arange(n + 1)
    end_fade = 1.0 - smoothstep((k_all - (n - release - 1)) / (release + 1))
    for leg, foot in enumerate(legs.feet):
        corr, held, _ = _corrections(pos, foot, contact[:, leg], n)
        # After a lock ends, its last correction fades out over the release time.
        last = np.maximum.accumulate(np.where(held, k_all, -1))
        since = k_all - last
        weight = np.where(last >= 0, 1.0 - smoothstep(since / (release + 1)), 0.0)
        fix = corr[np.maximum(last, 0)]
        weight = np.minimum(weight, end_fade)
        weight[n] = 0.0
        frames = np.flatnonzero((weight > 0.0) & (np.hypot(fix[:, 0], fix[:, 1]) > 1e-9))
        if len(frames) == 0:
            continue
        ankle = legs.chains[leg, 2]
        target = pos[frames, ankle].copy()
        target[:, 0] += weight[frames] * fix[frames, 0]
        target[:, 2] += weight[frames] * fix[frames, 1]
        _ik_frames(parents, rot, pos, grot, legs.chains[leg], frames, target)
    return rot, trans, shift


def planted_travel(positions: np.ndarray, feet: np.ndarray, contact_y: np.ndarray) -> float:
    """Slide (metres) of the frames ``positions (n, J, 3)``: for the foot joint that slides
    most, its horizontal travel between consecutive frames in which it is below its height
    ``contact_y (k,)`` metres in both (``feet (k,)`` int64 joint indices)."""
    if len(feet) == 0 or len(positions) < 2:
        return 0.0
    p = np.asarray(positions, dtype=np.float64)[:, feet]
    planted = p[..., 1] < contact_y[None, :]
    both = planted[1:] & planted[:-1]
    step = np.hypot(*(p[1:, :, [0, 2]] - p[:-1, :, [0, 2]]).transpose(2, 0, 1))
    return float(np.max(np.sum(step * both, axis=0)))
