"""Procedural locomotion on the built-in skeleton: paths, footstep plans, pelvis and leg IK.

Glossary:
- Axes: +Y up, ground y = 0; metres, seconds, radians. Heading 0 faces +Z and a positive
  heading change turns toward +X, which is the body's left. In a body's own ground frame
  ``x`` is lateral (+ to the left) and ``z`` is forward.
- Path: the ground pose ``(x, z, heading)`` of the body centre over time, sampled on a fine
  grid (``PATH_SUBSTEPS`` samples per frame). Feet, pelvis and gaze are placed relative to it.
- Foot pose: the ground pose ``(x, z, yaw)`` of a flat foot's ankle. Foot pitch is toe-up
  positive; a stance foot rolls about its heel while pitched up and about its ball while
  pitched down, so the point touching the ground does not move.
- Foot state ``(6,)``: ankle x, y, z (metres), yaw, pitch and toe bend (radians, toe up).
- Swing: a foot's flight from lifting off one stance to landing in the next, through a mid
  state; each half is a Hermite curve (quintic with zero end acceleration for the horizontal
  position, so the foot rises before it travels; cubic for the rest), C1 everywhere.
- Support signal ``sigma``: a sum of cos^2 bumps, one per swing, -1 while the right foot
  carries the body (the left swings), +1 for the left. In a steady walk it is ``-cos(phase)``.
- Phase: the gait phase, 0 at the middle of every left swing, pi at the middle of every
  right swing, linear in time in between.
- Stride: the numbers of one steady gait (``walk_stride``, ``jog_stride``): speed, cycle,
  swing fraction, foot placement, rockers. A jog's swings are longer than half its cycle, so
  both feet are off the ground between steps.
- Pivot: a planted foot may turn about its ball (``Stance.pivot``): the ball stays put, the
  heel travels round it.
- Boundary classes: STAND, WALK and JOG (right foot at mid-stance, left foot at mid-swing) and
  CROUCH. Every quantity a pose depends on is a function of the local geometry relative to
  the path, so a clip that ends in a class reproduces that class's pose exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from motiontree.motion.curves import smootherstep
from motiontree.motion.quat import (
    quat_about_axis,
    quat_conj,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_slerp,
)
from motiontree.motion.skeleton import Motion

PATH_SUBSTEPS = 16
LEFT, RIGHT = "Left", "Right"
SIDE_SIGN = {LEFT: 1.0, RIGHT: -1.0}


@dataclass(frozen=True)
class GaitConfig:
    """Every number of the procedural library: body sizes, timing and posture (SI units)."""

    fps: float = 30.0
    # Body (a 1.75 m adult; the skull top is ``top_margin_m`` above the Head end site).
    root_stand_m: float = 0.992
    hip_half_width_m: float = 0.09
    hip_drop_m: float = 0.05
    thigh_m: float = 0.44
    shin_m: float = 0.43
    ankle_height_m: float = 0.075
    heel_back_m: float = 0.055
    ball_height_m: float = 0.02
    ball_forward_m: float = 0.135
    toe_m: float = 0.06
    spine_m: tuple[float, float, float, float, float] = (0.09, 0.15, 0.23, 0.10, 0.07)
    clavicle_m: tuple[float, float, float] = (0.03, 0.18, 0.0)
    shoulder_m: tuple[float, float, float] = (0.15, 0.03, -0.01)
    upper_arm_m: float = 0.29
    forearm_m: float = 0.26
    hand_m: float = 0.16
    # Reach: a leg never stretches past this fraction of thigh + shin (knee keeps ~7 deg).
    reach_fraction: float = 0.997
    reach_softness_m: float = 0.006
    # Standing.
    stand_half_width_m: float = 0.095
    toe_out_rad: float = 0.10
    # Walking: one cycle, right mid-stance to right mid-stance.
    walk_speed_mps: float = 1.32
    walk_cycle_s: float = 1.1
    walk_swing_fraction: float = 0.4
    walk_half_width_m: float = 0.07
    walk_foot_forward_m: float = -0.085
    walk_root_low_m: float = 0.935
    walk_bob_m: float = 0.04
    walk_sway_m: float = 0.022
    walk_lift_m: float = 0.11
    heel_strike_rad: float = 0.30
    toe_off_rad: float = -0.9
    heel_rocker_s: float = 0.12
    toe_rocker_s: float = 0.26
    swing_mid_pitch_rad: float = 0.05
    swing_mid_speed_ratio: float = 1.5
    lift_hold_s: float = 0.015
    land_hold_s: float = 0.03
    lift_speed_mps: float = 0.9
    walk_twist_rad: float = 0.09
    walk_list_rad: float = 0.05
    walk_lean_rad: float = 0.07
    arm_swing_rad: float = 0.26
    # Jogging: one cycle, right mid-stance to right mid-stance, with a flight between steps.
    jog_speed_mps: float = 2.2
    jog_cycle_s: float = 0.7
    jog_swing_fraction: float = 0.6
    jog_half_width_m: float = 0.055
    jog_foot_forward_m: float = -0.05
    jog_root_low_m: float = 0.915
    jog_bob_m: float = -0.025  # lowest at mid-stance, highest in flight (a walk is the reverse)
    jog_lift_m: float = 0.13
    jog_sway_m: float = 0.012
    jog_heel_strike_rad: float = 0.15
    jog_toe_off_rad: float = -0.6
    jog_heel_rocker_s: float = 0.07
    jog_toe_rocker_s: float = 0.14
    jog_twist_rad: float = 0.12
    jog_lean_rad: float = 0.14
    jog_arm_swing_rad: float = 0.42
    jog_elbow_rad: float = 1.35
    # Crouching.
    crouch_root_m: float = 0.57
    crouch_foot_forward_m: float = 0.10
    crouch_tilt_rad: float = 0.45
    crouch_lean_rad: float = 1.00
    crouch_head_pitch_rad: float = 0.25
    crouch_speed_mps: float = 0.70
    crouch_cycle_s: float = 1.0
    crouch_bob_m: float = 0.015
    crouch_sway_m: float = 0.03
    crouch_lift_m: float = 0.09
    crouch_heel_strike_rad: float = 0.12
    crouch_toe_off_rad: float = -0.35
    crouch_arm_swing_rad: float = 0.15
    crouch_knee_out: float = 0.2
    # Posture shared by all modes.
    stand_tilt_rad: float = 0.04
    stand_lean_rad: float = 0.02
    arm_bias_rad: float = 0.05
    arm_abduct_rad: float = 0.12
    crouch_arm_bias_rad: float = 1.0
    crouch_arm_abduct_rad: float = 0.35
    elbow_rad: float = 0.15
    crouch_elbow_rad: float = 0.95
    elbow_swing_rad: float = 0.25
    spine_counter_twist: float = 1.6
    accel_lean_rad_per_mps2: float = 0.04
    turn_lean: float = 0.5  # fraction of the centripetal lean angle atan(v w / g)
    look_ahead_s: float = 0.35
    knee_out: float = 0.08
    top_margin_m: float = 0.12

    @property
    def frame_s(self) -> float:
        return 1.0 / self.fps

    @property
    def leg_m(self) -> float:
        return self.thigh_m + self.shin_m


# --- Skeleton ------------------------------------------------------------------------------


def skeleton_spec(cfg: GaitConfig) -> list[tuple[str, int, tuple[float, float, float]]]:
    """Joints ``(name, parent index, offset)`` depth first, BVH End Sites named ``<Parent>_End``."""
    spec: list[tuple[str, int, tuple[float, float, float]]] = []

    def add(name: str, parent: str | None, off: tuple[float, float, float]) -> None:
        idx = -1 if parent is None else [s[0] for s in spec].index(parent)
        spec.append((name, idx, tuple(round(float(v), 9) for v in off)))  # type: ignore[arg-type]

    add("Hips", None, (0.0, cfg.root_stand_m, 0.0))
    for side in (LEFT, RIGHT):
        s = SIDE_SIGN[side]
        add(f"{side}UpLeg", "Hips", (s * cfg.hip_half_width_m, -cfg.hip_drop_m, 0.0))
        add(f"{side}Leg", f"{side}UpLeg", (0.0, -cfg.thigh_m, 0.0))
        add(f"{side}Foot", f"{side}Leg", (0.0, -cfg.shin_m, 0.0))
        add(
            f"{side}ToeBase",
            f"{side}Foot",
            (0.0, cfg.ball_height_m - cfg.ankle_height_m, cfg.ball_forward_m),
        )
        add(f"{side}ToeBase_End", f"{side}ToeBase", (0.0, 0.0, cfg.toe_m))
    sp = cfg.spine_m
    add("Spine", "Hips", (0.0, sp[0], 0.0))
    add("Spine1", "Spine", (0.0, sp[1], -0.01))
    add("Neck", "Spine1", (0.0, sp[2], 0.0))
    add("Head", "Neck", (0.0, sp[3], 0.015))
    add("Head_End", "Head", (0.0, sp[4], 0.0))
    for side in (LEFT, RIGHT):
        s = SIDE_SIGN[side]
        c, sh = cfg.clavicle_m, cfg.shoulder_m
        add(f"{side}Shoulder", "Spine1", (s * c[0], c[1], c[2]))
        add(f"{side}Arm", f"{side}Shoulder", (s * sh[0], sh[1], sh[2]))
        add(f"{side}ForeArm", f"{side}Arm", (0.0, -cfg.upper_arm_m, 0.0))
        add(f"{side}Hand", f"{side}ForeArm", (0.0, -cfg.forearm_m, 0.0))
        add(f"{side}Hand_End", f"{side}Hand", (0.0, -cfg.hand_m, 0.0))
    return spec


ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")


def make_motion(
    cfg: GaitConfig, rotations: np.ndarray, root_positions: np.ndarray, name: str
) -> Motion:
    """A ``Motion`` on the built-in skeleton: local rotations ``(F, J, 4)``, root ``(F, 3)`` m."""
    spec = skeleton_spec(cfg)
    names = [s[0] for s in spec]
    offsets = np.array([s[2] for s in spec], dtype=np.float64)
    is_end = np.array([n.endswith("_End") for n in names], dtype=bool)
    channels: list[tuple[str, ...]] = [
        ROOT_CHANNELS if s[1] < 0 else (() if e else JOINT_CHANNELS)
        for s, e in zip(spec, is_end, strict=True)
    ]
    n = rotations.shape[0]
    trans = np.broadcast_to(offsets, (n,) + offsets.shape).copy()
    trans[:, 0] = root_positions
    return Motion(
        joint_names=names,
        parents=np.array([s[1] for s in spec], dtype=np.int64),
        offsets=offsets,
        channels=channels,
        fps=cfg.fps,
        rotations=rotations,
        translations=trans,
        is_end_site=is_end,
        name=name,
    )


# --- Small helpers -------------------------------------------------------------------------


def window(u: np.ndarray | float) -> np.ndarray:
    """``sin^2(pi u)`` on [0, 1], zero outside: a bump with zero value and slope at its ends."""
    u = np.asarray(u, dtype=np.float64)
    return np.where((u > 0.0) & (u < 1.0), np.sin(np.pi * u) ** 2, 0.0)


def smooth_min(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Log-sum-exp smooth minimum: never above ``min(a, b)``, within ``k ln 2`` of it."""
    m = np.minimum(a, b)
    return m - k * np.log(np.exp(-(a - m) / k) + np.exp(-(b - m) / k))


def yaw_rotate(vec: np.ndarray, heading: np.ndarray | float) -> np.ndarray:
    """Ground-frame vectors ``(..., 3)`` turned by ``heading`` about +Y (the path's frame)."""
    c, s = np.cos(heading), np.sin(heading)
    out = np.array(vec, dtype=np.float64, copy=True)
    out[..., 0] = vec[..., 0] * c + vec[..., 2] * s
    out[..., 2] = -vec[..., 0] * s + vec[..., 2] * c
    return out


def pitch_quat(up_rad: np.ndarray) -> np.ndarray:
    """Rotation about +X that tips +Z up by ``up_rad`` (toe up for feet, nose up for heads)."""
    return quat_about_axis("X", -np.asarray(up_rad, dtype=np.float64))


def quat_from_frame(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` of rotation matrices whose columns are the unit axes ``x, y, z``."""
    m = np.stack((x, y, z), axis=-1)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    q = np.empty(m.shape[:-2] + (4,), dtype=np.float64)
    # Shepperd's method: divide by the largest of the four candidate denominators.
    cand = np.stack((tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]), axis=-1)
    pick = np.argmax(cand, axis=-1)
    s0 = np.sqrt(np.maximum(1.0 + tr, 1e-12)) * 2.0
    s1 = np.sqrt(np.maximum(1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2], 1e-12)) * 2.0
    s2 = np.sqrt(np.maximum(1.0 + m[..., 1, 1] - m[..., 0, 0] - m[..., 2, 2], 1e-12)) * 2.0
    s3 = np.sqrt(np.maximum(1.0 + m[..., 2, 2] - m[..., 0, 0] - m[..., 1, 1], 1e-12)) * 2.0
    q0 = np.stack(
        (
            0.25 * s0,
            (m[..., 2, 1] - m[..., 1, 2]) / s0,
            (m[..., 0, 2] - m[..., 2, 0]) / s0,
            (m[..., 1, 0] - m[..., 0, 1]) / s0,
        ),
        axis=-1,
    )
    q1 = np.stack(
        (
            (m[..., 2, 1] - m[..., 1, 2]) / s1,
            0.25 * s1,
            (m[..., 0, 1] + m[..., 1, 0]) / s1,
            (m[..., 0, 2] + m[..., 2, 0]) / s1,
        ),
        axis=-1,
    )
    q2 = np.stack(
        (
            (m[..., 0, 2] - m[..., 2, 0]) / s2,
            (m[..., 0, 1] + m[..., 1, 0]) / s2,
            0.25 * s2,
            (m[..., 1, 2] + m[..., 2, 1]) / s2,
        ),
        axis=-1,
    )
    q3 = np.stack(
        (
            (m[..., 1, 0] - m[..., 0, 1]) / s3,
            (m[..., 0, 2] + m[..., 2, 0]) / s3,
            (m[..., 1, 2] + m[..., 2, 1]) / s3,
            0.25 * s3,
        ),
        axis=-1,
    )
    for k, qk in enumerate((q0, q1, q2, q3)):
        sel = pick == k
        q[sel] = qk[sel]
    q = quat_normalize(q)
    return np.where(q[..., :1] < 0.0, -q, q)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# --- Path ----------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Path:
    """The body centre's ground pose on a fine time grid (see the module glossary)."""

    t: np.ndarray  # (S,) float64 seconds, uniform, t[0] = 0, t[-1] = clip end
    pose: np.ndarray  # (S, 3) float64 (x, z, heading)
    speed: np.ndarray  # (S,) float64 m/s along the heading (negative walks backwards)
    turn: np.ndarray  # (S,) float64 rad/s
    accel: np.ndarray  # (S,) float64 m/s^2, rate of ``speed``

    @property
    def end_s(self) -> float:
        return float(self.t[-1])

    def at(self, t: np.ndarray | float) -> np.ndarray:
        """Poses ``(..., 3)`` at times ``t``, linear between samples (exact on samples)."""
        t = np.asarray(t, dtype=np.float64)
        return np.stack([np.interp(t, self.t, self.pose[:, k]) for k in range(3)], axis=-1)

    def sample(self, arr: np.ndarray, t: np.ndarray | float) -> np.ndarray:
        return np.interp(np.asarray(t, dtype=np.float64), self.t, arr)

    def place(self, t: float, local: np.ndarray) -> np.ndarray:
        """World point ``(3,)`` of the path-frame point ``local (3,)`` at time ``t``."""
        p = self.at(t)
        return yaw_rotate(np.asarray(local, dtype=np.float64), p[2]) + np.array([p[0], 0.0, p[1]])


@dataclass(frozen=True)
class Stride:
    """One steady gait: speed (m/s), cycle (s), swing fraction of the cycle, foot placement
    (m, path frame at mid-stance), swing lift and sway (m), rocker pitches (rad) and times (s).

    ``sway_width_s`` None gives each swing's support bump its default width (2.5 swings);
    a gait whose swings are longer than 0.4 cycles sets it to one cycle, so that the bumps
    still sum to a sinusoid.
    """

    speed_mps: float
    cycle_s: float
    swing_fraction: float
    half_width_m: float
    foot_forward_m: float
    lift_m: float
    sway_m: float
    heel_strike_rad: float
    toe_off_rad: float
    heel_rocker_s: float
    toe_rocker_s: float
    sway_width_s: float | None = None

    @property
    def stance_half_s(self) -> float:
        """Half the time a foot is planted in one cycle."""
        return 0.5 * (1.0 - self.swing_fraction) * self.cycle_s

    @property
    def boundary_half_s(self) -> float:
        """Half the length of the boundary swing's support bump (a fifth of a cycle or less)."""
        return 0.5 * min(self.swing_fraction, 0.4) * self.cycle_s


def walk_stride(cfg: GaitConfig) -> Stride:
    return Stride(
        speed_mps=cfg.walk_speed_mps,
        cycle_s=cfg.walk_cycle_s,
        swing_fraction=cfg.walk_swing_fraction,
        half_width_m=cfg.walk_half_width_m,
        foot_forward_m=cfg.walk_foot_forward_m,
        lift_m=cfg.walk_lift_m,
        sway_m=cfg.walk_sway_m,
        heel_strike_rad=cfg.heel_strike_rad,
        toe_off_rad=cfg.toe_off_rad,
        heel_rocker_s=cfg.heel_rocker_s,
        toe_rocker_s=cfg.toe_rocker_s,
    )


def jog_stride(cfg: GaitConfig) -> Stride:
    return Stride(
        speed_mps=cfg.jog_speed_mps,
        cycle_s=cfg.jog_cycle_s,
        swing_fraction=cfg.jog_swing_fraction,
        half_width_m=cfg.jog_half_width_m,
        foot_forward_m=cfg.jog_foot_forward_m,
        lift_m=cfg.jog_lift_m,
        sway_m=cfg.jog_sway_m,
        heel_strike_rad=cfg.jog_heel_strike_rad,
        toe_off_rad=cfg.jog_toe_off_rad,
        heel_rocker_s=cfg.jog_heel_rocker_s,
        toe_rocker_s=cfg.jog_toe_rocker_s,
        sway_width_s=cfg.jog_cycle_s,
    )


def _grid(n_frames: int, cfg: GaitConfig) -> np.ndarray:
    return np.arange(n_frames * PATH_SUBSTEPS + 1, dtype=np.float64) * (cfg.frame_s / PATH_SUBSTEPS)


def path_from_rates(
    n_frames: int,
    cfg: GaitConfig,
    speed: Callable[[np.ndarray], np.ndarray],
    turn: Callable[[np.ndarray], np.ndarray],
) -> Path:
    """Integrate speed (m/s) and turn rate (rad/s) from the origin facing +Z (trapezoid rule)."""
    t = _grid(n_frames, cfg)
    v = np.asarray(speed(t), dtype=np.float64) * np.ones_like(t)
    w = np.asarray(turn(t), dtype=np.float64) * np.ones_like(t)
    dt = t[1] - t[0]
    h = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)))
    vx, vz = v * np.sin(h), v * np.cos(h)
    x = np.concatenate(([0.0], np.cumsum(0.5 * (vx[1:] + vx[:-1]) * dt)))
    z = np.concatenate(([0.0], np.cumsum(0.5 * (vz[1:] + vz[:-1]) * dt)))
    # Central differences of the speed curve itself, so a boundary where the curve is flat
    # gets no one-sided difference error (that would tilt the spine by ~1e-5 rad there).
    eps = 1e-6
    accel = (np.asarray(speed(t + eps)) - np.asarray(speed(t - eps))) / (2 * eps) * np.ones_like(t)
    return Path(t=t, pose=np.stack((x, z, h), axis=-1), speed=v, turn=w, accel=accel)


def path_from_poses(
    n_frames: int, cfg: GaitConfig, pose: Callable[[np.ndarray], np.ndarray]
) -> Path:
    """A path in closed form, ``pose(t) -> (S, 3)`` with ``pose(0) = 0``; rates by differences."""
    t = _grid(n_frames, cfg)
    p = np.asarray(pose(t), dtype=np.float64)
    d = np.gradient(p, t, axis=0)
    speed = d[:, 0] * np.sin(p[:, 2]) + d[:, 1] * np.cos(p[:, 2])
    return Path(t=t, pose=p, speed=speed, turn=d[:, 2], accel=np.gradient(speed, t))


# --- Feet ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Stance:
    """A foot on the ground: flat pose ``(x, z, yaw)``, with the rocker it lands and leaves by.

    ``t_on`` None means planted before the clip; ``t_off`` None means still planted at its end.
    ``land_pitch`` > 0 lands heel first, < 0 toe first; ``off_pitch`` < 0 leaves over the toe.
    ``lift_m``, ``sway_m`` describe the swing that lands into this stance. ``pivot``
    ``(t0, t1, rad)`` turns the flat foot about its ball by ``rad`` between ``t0`` and ``t1``
    (a smootherstep); ``pose`` is then the foot before the pivot. ``rise`` ``(t0, pitch)``
    lifts the heel early: from ``t0`` the foot rolls onto its ball, to ``pitch`` (< 0) over
    ``off_s``, and stands there until the leaving rocker takes it on to ``off_pitch`` (a foot
    that turns on its ball well before it would push off).
    """

    pose: tuple[float, float, float]
    t_on: float | None
    t_off: float | None
    land_pitch: float = 0.0
    off_pitch: float = 0.0
    land_s: float = 0.12
    off_s: float = 0.26
    lift_m: float = 0.1
    sway_m: float = 0.0
    sway_width_s: float | None = None
    pivot: tuple[float, float, float] | None = None
    rise: tuple[float, float] | None = None


@dataclass(frozen=True)
class MidState:
    """A swinging foot's state ``(6,)`` and rate ``(6,)`` at time ``t`` (world frame)."""

    t: float
    value: np.ndarray
    rate: np.ndarray


@dataclass
class FootPlan:
    """One foot through a clip: stances in time order, with optional boundary half-swings.

    ``lead`` is the mid-swing state the clip starts in (the foot then lands in
    ``stances[0]``); ``trail`` the one it ends in (after leaving ``stances[-1]``).
    ``lead_swing`` / ``trail_swing`` are those swings' full (start, end) times, for the
    support bumps, with ``lead_sway`` / ``trail_sway`` their amplitudes.
    """

    side: str
    stances: list[Stance]
    lead: MidState | None = None
    trail: MidState | None = None
    lead_swing: tuple[float, float] | None = None
    trail_swing: tuple[float, float] | None = None
    lead_sway: float = 0.0
    trail_sway: float = 0.0
    mids: dict[int, MidState] = field(default_factory=dict)  # swing into stance i -> mid


def stance_pitch(st: Stance, t: np.ndarray) -> np.ndarray:
    """Foot pitch ``(T,)`` during a stance: ease off the landing rocker, ease into the lift."""
    out = np.zeros_like(t)
    if st.t_on is not None and st.land_pitch != 0.0:
        u = (t - st.t_on) / st.land_s
        ease = 0.5 * (1.0 + np.cos(np.pi * np.clip(u, 0.0, 1.0)))
        out += np.where(u < 1.0, st.land_pitch * ease, 0.0)
    leave = st.off_pitch
    if st.rise is not None:
        t0, held = st.rise
        u = (t - t0) / st.off_s
        out += held * 0.5 * (1.0 - np.cos(np.pi * np.clip(u, 0.0, 1.0)))
        leave -= held
    if st.t_off is not None and leave != 0.0:
        u = (t - (st.t_off - st.off_s)) / st.off_s
        ease = 0.5 * (1.0 - np.cos(np.pi * np.clip(u, 0.0, 1.0)))
        out += np.where(u > 0.0, leave * ease, 0.0)
    return out


def stance_state(cfg: GaitConfig, st: Stance, t: np.ndarray) -> np.ndarray:
    """Foot states ``(T, 6)`` of a stance foot rolling about its heel or ball."""
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    pitch = stance_pitch(st, t)
    x, z, yaw = st.pose
    heel = np.array([0.0, -cfg.ankle_height_m, -cfg.heel_back_m])
    ball = np.array([0.0, cfg.ball_height_m - cfg.ankle_height_m, cfg.ball_forward_m])
    pivot = np.where((pitch >= 0.0)[:, None], heel, ball)  # (T, 3) foot-frame contact point
    flat_ankle = np.array([x, cfg.ankle_height_m, z])
    yaw_t = np.full(len(t), yaw)
    if st.pivot is not None:
        # The ball stays where it was before the pivot while the foot turns about it.
        p0, p1, rad = st.pivot
        yaw_t = yaw + rad * smootherstep((t - p0) / (p1 - p0))
        ball_xz = np.array([x, 0.0, z]) + yaw_rotate(np.array([0.0, 0.0, cfg.ball_forward_m]), yaw)
        reach = np.stack((np.zeros(len(t)), np.zeros(len(t)), np.full(len(t), cfg.ball_forward_m)))
        flat_ankle = ball_xz - yaw_rotate(reach.T, yaw_t)
        flat_ankle[:, 1] = cfg.ankle_height_m
    yq = quat_about_axis("Y", yaw_t)
    contact = flat_ankle + quat_rotate(yq, pivot)
    ankle = contact - quat_rotate(quat_mul(yq, pitch_quat(pitch)), pivot)
    toe = np.maximum(-pitch, 0.0)  # the toes stay flat on the ground while the heel is up
    return np.concatenate((ankle, yaw_t[:, None], pitch[:, None], toe[:, None]), axis=1)


def _state_rate(fn: Callable[[np.ndarray], np.ndarray], t: float, side: int) -> np.ndarray:
    """One-sided derivative of a state function at ``t`` (side -1: from the left)."""
    h = 1e-5
    a = fn(np.array([t + side * h]))[0]
    b = fn(np.array([t]))[0]
    return (a - b) / (side * h)


def _hermite(
    t: np.ndarray,
    t0: float,
    p0: np.ndarray,
    v0: np.ndarray,
    t1: float,
    p1: np.ndarray,
    v1: np.ndarray,
    hold0: float = 0.0,
    hold1: float = 0.0,
) -> np.ndarray:
    """Hermite curve ``(T, 6)``: quintic (zero end acceleration) for x, z and pitch, else cubic.

    x, z and pitch stay at their end values for ``hold0`` seconds after ``t0`` and ``hold1``
    before ``t1`` (a foot rises before it travels and comes down onto its spot); their end
    rates must then be zero.
    """
    d = t1 - t0
    s = np.clip((t - t0) / d, 0.0, 1.0)[:, None]
    s2, s3 = s * s, s * s * s
    c00, c10, c01, c11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    out = c00 * p0 + c10 * d * v0 + c01 * p1 + c11 * d * v1
    dq = d - hold0 - hold1
    s = np.clip((t - t0 - hold0) / dq, 0.0, 1.0)[:, None]
    s2, s3 = s * s, s * s * s
    s4, s5 = s3 * s, s3 * s2
    q00 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    q10 = s - 6 * s3 + 8 * s4 - 3 * s5
    q01 = 10 * s3 - 15 * s4 + 6 * s5
    q11 = -4 * s3 + 7 * s4 - 3 * s5
    quintic = q00 * p0 + q10 * dq * v0 + q01 * p1 + q11 * dq * v1
    out[:, [0, 2, 4]] = quintic[:, [0, 2, 4]]
    return out


def default_mid(
    cfg: GaitConfig, start: np.ndarray, t0: float, end: np.ndarray, t1: float, lift_m: float
) -> MidState:
    """The mid-swing state between lift-off state ``start`` and landing state ``end``."""
    d = t1 - t0
    value = 0.5 * (start + end)
    value[1] = cfg.ankle_height_m + lift_m
    value[4] = cfg.swing_mid_pitch_rad
    value[5] = 0.0
    rate = (end - start) / d
    rate[[0, 2]] *= cfg.swing_mid_speed_ratio
    rate[1] = 0.0
    rate[5] = 0.0
    rate[4] = (end[4] - start[4]) / d
    return MidState(0.5 * (t0 + t1), value, rate)


def foot_states(cfg: GaitConfig, plan: FootPlan, t: np.ndarray) -> np.ndarray:
    """Foot states ``(T, 6)`` at times ``t`` following ``plan``."""
    out = np.full((len(t), 6), np.nan)
    st = plan.stances
    for s in st:
        lo = -np.inf if s.t_on is None else s.t_on
        hi = np.inf if s.t_off is None else s.t_off
        m = (t >= lo) & (t <= hi)
        if np.any(m):
            out[m] = stance_state(cfg, s, t[m])

    def fn(s: Stance) -> Callable[[np.ndarray], np.ndarray]:
        return lambda tt: stance_state(cfg, s, tt)

    segments: list[tuple[float, np.ndarray, np.ndarray, MidState, float, np.ndarray, np.ndarray]]
    segments = []
    if plan.lead is not None:
        s0 = st[0]
        assert s0.t_on is not None
        p1 = stance_state(cfg, s0, np.array([s0.t_on]))[0]
        segments.append(
            (
                plan.lead.t,
                plan.lead.value,
                plan.lead.rate,
                plan.lead,
                s0.t_on,
                p1,
                _state_rate(fn(s0), s0.t_on, +1),
            )
        )
    for i in range(len(st) - 1):
        a, b = st[i], st[i + 1]
        assert a.t_off is not None and b.t_on is not None and a.t_off < b.t_on
        p0 = stance_state(cfg, a, np.array([a.t_off]))[0]
        v0 = _state_rate(fn(a), a.t_off, -1)
        p1 = stance_state(cfg, b, np.array([b.t_on]))[0]
        v1 = _state_rate(fn(b), b.t_on, +1)
        mid = plan.mids.get(i + 1) or default_mid(cfg, p0, a.t_off, p1, b.t_on, b.lift_m)
        segments.append((a.t_off, p0, v0, mid, b.t_on, p1, v1))
    if plan.trail is not None:
        a = st[-1]
        assert a.t_off is not None
        p0 = stance_state(cfg, a, np.array([a.t_off]))[0]
        segments.append(
            (
                a.t_off,
                p0,
                _state_rate(fn(a), a.t_off, -1),
                plan.trail,
                plan.trail.t,
                plan.trail.value,
                plan.trail.rate,
            )
        )
    hold0, hold1 = cfg.lift_hold_s, cfg.land_hold_s
    for t0, p0, v0, mid, t1, p1, v1 in segments:
        if mid is not plan.lead:
            # Leaving the ground: rise at once rather than glide off the toes.
            v0 = v0.copy()
            v0[1] = max(v0[1], cfg.lift_speed_mps)
        if mid is plan.lead:
            second = (t >= t0) & (t <= t1)
            out[second] = _hermite(t[second], t0, p0, v0, t1, p1, v1, 0.0, hold1)
            continue
        if mid is plan.trail:
            first = (t >= t0) & (t <= t1)
            out[first] = _hermite(t[first], t0, p0, v0, t1, p1, v1, hold0, 0.0)
            continue
        first = (t >= t0) & (t < mid.t)
        second = (t >= mid.t) & (t <= t1)
        if np.any(first):
            out[first] = _hermite(t[first], t0, p0, v0, mid.t, mid.value, mid.rate, hold0, 0.0)
        if np.any(second):
            out[second] = _hermite(t[second], mid.t, mid.value, mid.rate, t1, p1, v1, 0.0, hold1)
    if np.isnan(out).any():
        raise ValueError(f"{plan.side} foot plan leaves times uncovered")
    return out


def swings(plan: FootPlan) -> list[tuple[float, float, float, float | None, bool]]:
    """The plan's swings: ``(start, end, sway m, bump width s or None, crosses a boundary)``."""
    out: list[tuple[float, float, float, float | None, bool]] = []
    if plan.lead_swing is not None:
        out.append((*plan.lead_swing, plan.lead_sway, None, True))
    for a, b in zip(plan.stances[:-1], plan.stances[1:], strict=True):
        assert a.t_off is not None and b.t_on is not None
        out.append((a.t_off, b.t_on, b.sway_m, b.sway_width_s, False))
    if plan.trail_swing is not None:
        out.append((*plan.trail_swing, plan.trail_sway, None, True))
    return out


def support_signals(
    plans: dict[str, FootPlan], t: np.ndarray, end_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Unit support signal ``sigma (T,)`` and lateral sway ``(T,)`` metres from all swings.

    Each swing adds a cos^2 bump 2.5 swing-durations wide (which sums to a sinusoid in a
    steady walk), pointing away from the swinging foot. Bumps of swings inside the clip are
    narrowed to end within ``[0, end_s]`` so that the clip's boundary poses stay exact.
    """
    sigma = np.zeros_like(t)
    sway = np.zeros_like(t)
    for side, plan in plans.items():
        sign = -SIDE_SIGN[side]  # a swinging left foot puts the weight on the right
        for t0, t1, amp, width, boundary in swings(plan):
            c = 0.5 * (t0 + t1)
            w = 2.5 * (t1 - t0) if width is None else width
            if not boundary:
                w = min(w, 2.0 * c, 2.0 * (end_s - c))
            u = (t - c) / w
            bump = np.where(np.abs(u) < 0.5, np.cos(np.pi * u) ** 2, 0.0)
            sigma += sign * bump
            sway += sign * amp * bump
    return sigma, sway


def gait_phase(plans: dict[str, FootPlan], t: np.ndarray) -> np.ndarray:
    """Gait phase ``(T,)`` radians through the swing centres (left 0, right pi, mod 2 pi)."""
    centres = sorted(
        (0.5 * (a + b), side) for side, p in plans.items() for a, b, _, _, _ in swings(p)
    )
    if not centres:
        return np.zeros_like(t)
    phases = [0.0 if centres[0][1] == LEFT else np.pi]
    for (_, prev), (_, cur) in zip(centres[:-1], centres[1:], strict=True):
        if prev == cur:
            raise ValueError("swings must alternate between the feet")
        phases.append(phases[-1] + np.pi)
    tc = np.array([c for c, _ in centres])
    ph = np.array(phases)
    if len(tc) == 1:
        return np.full_like(t, ph[0])
    # Linear in between, extended past the ends with the neighbouring slope.
    out = np.interp(t, tc, ph)
    lo_slope = (ph[1] - ph[0]) / (tc[1] - tc[0])
    hi_slope = (ph[-1] - ph[-2]) / (tc[-1] - tc[-2])
    out = np.where(t < tc[0], ph[0] + (t - tc[0]) * lo_slope, out)
    return np.where(t > tc[-1], ph[-1] + (t - tc[-1]) * hi_slope, out)


# --- Signals and pose assembly -------------------------------------------------------------


@dataclass
class Controls:
    """Per-clip control curves, each ``f(t) -> (T,)``; all zero where not given.

    ``crouch`` 0 standing .. 1 crouched; ``gait`` 0 still .. 1 full walking oscillation
    (arm swing, pelvis twist, bob); ``jog`` 0 walking .. 1 jogging posture (lower pelvis,
    inverted bob, more lean, bent elbows, bigger arm swing). The ``extra_*`` curves add idle
    life (metres, radians).
    """

    crouch: Callable[[np.ndarray], np.ndarray] = lambda t: np.zeros_like(t)
    gait: Callable[[np.ndarray], np.ndarray] = lambda t: np.zeros_like(t)
    jog: Callable[[np.ndarray], np.ndarray] = lambda t: np.zeros_like(t)
    extra_sway: Callable[[np.ndarray], np.ndarray] = lambda t: np.zeros_like(t)
    extra_height: Callable[[np.ndarray], np.ndarray] = lambda t: np.zeros_like(t)
    extra_lean: Callable[[np.ndarray], np.ndarray] = lambda t: np.zeros_like(t)
    extra_look: Callable[[np.ndarray], np.ndarray] = lambda t: np.zeros_like(t)
    extra_arms: Callable[[np.ndarray], np.ndarray] = lambda t: np.zeros_like(t)


def _lerp(a: float | np.ndarray, b: float | np.ndarray, w: np.ndarray) -> np.ndarray:
    return a + (b - a) * w


def _joint_map(cfg: GaitConfig) -> dict[str, int]:
    return {name: i for i, (name, _, _) in enumerate(skeleton_spec(cfg))}


def solve_leg(
    hip: np.ndarray, ankle: np.ndarray, pole: np.ndarray, a: float, b: float, max_reach: float
) -> tuple[np.ndarray, np.ndarray]:
    """Two-bone analytic IK: world rotations ``(F, 4)`` of thigh and shin.

    ``hip``, ``ankle`` ``(F, 3)`` metres; ``pole (F, 3)`` the direction the knee points to.
    The bones rest along -Y with the knee hinge about local +X (the knee bends forward).
    """
    d_vec = ankle - hip
    d = np.linalg.norm(d_vec, axis=-1)
    d_c = np.clip(d, abs(a - b) + 1e-4, max_reach)
    u = d_vec / d[:, None]
    w = pole - np.sum(pole * u, axis=-1, keepdims=True) * u
    w = _unit(w)
    cos_a = np.clip((a * a + d_c * d_c - b * b) / (2.0 * a * d_c), -1.0, 1.0)
    knee = hip + a * (cos_a[:, None] * u + np.sqrt(1.0 - cos_a * cos_a)[:, None] * w)
    foot = hip + d_c[:, None] * u
    y_thigh = _unit(hip - knee)
    y_shin = _unit(knee - foot)
    x_axis = _unit(np.cross(y_thigh, w))
    q_thigh = quat_from_frame(x_axis, y_thigh, np.cross(x_axis, y_thigh))
    q_shin = quat_from_frame(x_axis, y_shin, np.cross(x_axis, y_shin))
    return q_thigh, q_shin


def synthesize(
    cfg: GaitConfig,
    n_frames: int,
    path: Path,
    plans: dict[str, FootPlan],
    controls: Controls,
    name: str,
) -> Motion:
    """Build the motion: ``n_frames + 1`` frames (the last is the successor's first)."""
    jm = _joint_map(cfg)
    spec = skeleton_spec(cfg)
    t = np.arange(n_frames + 1, dtype=np.float64) * cfg.frame_s
    nf = len(t)
    pose = path.at(t)
    heading = pose[:, 2]
    speed = path.sample(path.speed, t)
    turn = path.sample(path.turn, t)
    accel = path.sample(path.accel, t)
    c = np.clip(controls.crouch(t), 0.0, 1.0)
    g = np.clip(controls.gait(t), 0.0, 1.0)
    j = np.clip(controls.jog(t), 0.0, 1.0)
    sigma, sway = support_signals(plans, t, float(t[-1]))
    phase = gait_phase(plans, t)
    sway = sway + controls.extra_sway(t)

    # Pelvis: over the path, swaying toward the support foot, bobbing with single support.
    # Jogging numbers enter as ``_lerp(walk, jog, j)``, which is the walking number exactly
    # where ``j`` is 0.
    root_low = _lerp(cfg.walk_root_low_m, cfg.jog_root_low_m, j)
    base = (1.0 - c) * _lerp(cfg.root_stand_m, root_low, g) + c * cfg.crouch_root_m
    bob = g * _lerp(_lerp(cfg.walk_bob_m, cfg.jog_bob_m, j), cfg.crouch_bob_m, c)
    height = base + bob * sigma**2 + controls.extra_height(t)
    twist_amp = _lerp(cfg.walk_twist_rad, cfg.jog_twist_rad, j)
    twist = -g * _lerp(twist_amp, 0.3 * twist_amp, c) * np.sin(phase)
    lst = _lerp(cfg.walk_list_rad, 0.5 * cfg.walk_list_rad, c) * sigma * np.maximum(g, 0.3)
    lean_turn = -cfg.turn_lean * np.arctan(speed * turn / 9.81)
    tilt = _lerp(cfg.stand_tilt_rad, cfg.crouch_tilt_rad, c)
    q_root = quat_mul(
        quat_about_axis("Y", heading + twist),
        quat_mul(quat_about_axis("X", tilt), quat_about_axis("Z", lst + lean_turn)),
    )
    lateral = yaw_rotate(np.stack((sway, np.zeros(nf), np.zeros(nf)), axis=-1), heading)
    root = np.stack((pose[:, 0], np.zeros(nf), pose[:, 1]), axis=-1) + lateral

    feet = {side: foot_states(cfg, plans[side], t) for side in (LEFT, RIGHT)}
    off = {side: np.array(spec[jm[f"{side}UpLeg"]][2]) for side in (LEFT, RIGHT)}
    max_reach = cfg.reach_fraction * cfg.leg_m
    # Lower the pelvis where a leg could not reach its foot (log-sum-exp keeps it smooth).
    h_ok = height.copy()
    for side in (LEFT, RIGHT):
        hip0 = root + quat_rotate(q_root, off[side])
        ankle = feet[side][:, :3]
        horiz2 = (hip0[:, 0] - ankle[:, 0]) ** 2 + (hip0[:, 2] - ankle[:, 2]) ** 2
        reach_h = ankle[:, 1] - hip0[:, 1] + np.sqrt(np.maximum(max_reach**2 - horiz2, 1e-6))
        h_ok = smooth_min(h_ok, reach_h, cfg.reach_softness_m)
    root[:, 1] = h_ok

    rot = np.zeros((nf, len(spec), 4))
    rot[..., 0] = 1.0
    rot[:, 0] = q_root
    fwd = yaw_rotate(np.tile([0.0, 0.0, 1.0], (nf, 1)), heading + twist)
    for side in (LEFT, RIGHT):
        s = SIDE_SIGN[side]
        hip = root + quat_rotate(q_root, off[side])
        st = feet[side]
        foot_fwd = yaw_rotate(np.tile([0.0, 0.0, 1.0], (nf, 1)), st[:, 3])
        side_dir = yaw_rotate(np.tile([s, 0.0, 0.0], (nf, 1)), heading)
        knee_out = _lerp(cfg.knee_out, cfg.crouch_knee_out, c)[:, None]
        pole = _unit(foot_fwd + fwd + knee_out * side_dir)
        q_thigh, q_shin = solve_leg(hip, st[:, :3], pole, cfg.thigh_m, cfg.shin_m, max_reach)
        q_foot = quat_mul(quat_about_axis("Y", st[:, 3]), pitch_quat(st[:, 4]))
        rot[:, jm[f"{side}UpLeg"]] = quat_mul(quat_conj(q_root), q_thigh)
        rot[:, jm[f"{side}Leg"]] = quat_mul(quat_conj(q_thigh), q_shin)
        rot[:, jm[f"{side}Foot"]] = quat_mul(quat_conj(q_shin), q_foot)
        rot[:, jm[f"{side}ToeBase"]] = pitch_quat(st[:, 5])

    # Spine: lean forward by mode and acceleration, counter-rotate the shoulders, level them.
    lean = (
        (1.0 - c) * _lerp(cfg.stand_lean_rad, _lerp(cfg.walk_lean_rad, cfg.jog_lean_rad, j), g)
        + c * cfg.crouch_lean_rad
        + cfg.accel_lean_rad_per_mps2 * accel
        + controls.extra_lean(t)
    )
    spine_pitch = 0.5 * (lean - tilt)
    spine_yaw = -0.5 * cfg.spine_counter_twist * twist
    spine_roll = -0.5 * lst
    q_sp = quat_mul(
        quat_about_axis("Y", spine_yaw),
        quat_mul(quat_about_axis("X", spine_pitch), quat_about_axis("Z", spine_roll)),
    )
    rot[:, jm["Spine"]] = q_sp
    rot[:, jm["Spine1"]] = q_sp
    chest = quat_mul(q_root, quat_mul(q_sp, q_sp))
    look = heading + cfg.look_ahead_s * turn + controls.extra_look(t)
    head_pitch = c * cfg.crouch_head_pitch_rad
    q_head = quat_mul(quat_about_axis("Y", look), quat_about_axis("X", head_pitch))
    q_neck = quat_slerp(chest, q_head, 0.45)
    rot[:, jm["Neck"]] = quat_mul(quat_conj(chest), q_neck)
    rot[:, jm["Head"]] = quat_mul(quat_conj(q_neck), q_head)

    # Arms swing against the legs: the left arm is forward when the right leg is.
    arm_amp = _lerp(cfg.arm_swing_rad, cfg.jog_arm_swing_rad, j)
    swing_amp = g * _lerp(arm_amp, cfg.crouch_arm_swing_rad, c)
    bias = _lerp(cfg.arm_bias_rad, cfg.crouch_arm_bias_rad, c) + controls.extra_arms(t)
    abduct = _lerp(cfg.arm_abduct_rad, cfg.crouch_arm_abduct_rad, c)
    elbow0 = _lerp(_lerp(cfg.elbow_rad, cfg.jog_elbow_rad, j * g), cfg.crouch_elbow_rad, c)
    for side in (LEFT, RIGHT):
        s = SIDE_SIGN[side]
        osc = -s * np.sin(phase)  # +1 when this arm is furthest forward
        flex = bias + swing_amp * osc
        elbow = elbow0 + g * cfg.elbow_swing_rad * 0.5 * (1.0 + osc)
        q_arm = quat_mul(quat_about_axis("Z", s * abduct), quat_about_axis("X", -flex))
        # The shoulder girdle follows a little, then the upper arm turns in so the elbow bends
        # forward beside the body.
        q_clav = quat_about_axis("Y", -s * 0.15 * swing_amp * osc)
        rot[:, jm[f"{side}Shoulder"]] = q_clav
        rot[:, jm[f"{side}Arm"]] = quat_mul(q_arm, quat_about_axis("Y", -s * 0.25))
        rot[:, jm[f"{side}ForeArm"]] = quat_about_axis("X", -elbow)
        rot[:, jm[f"{side}Hand"]] = quat_about_axis("X", -0.1 - 0.1 * c)
    return make_motion(cfg, rot, root, name)


def walk_mid_reference(
    cfg: GaitConfig, stride: Stride | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The WALK (or ``stride``'s) class's left mid-swing state in the path frame: ``(6,)`` value
    and ``(6,)`` rate.

    Taken from the default mid state of a steady straight walk, so that a straight walk built
    with it is the same as one built without.
    """
    st = walk_stride(cfg) if stride is None else stride
    period = st.cycle_s
    n = int(round(2 * period * cfg.fps)) + 2
    path = path_from_rates(
        n, cfg, lambda t: np.full_like(t, st.speed_mps), lambda t: np.zeros_like(t)
    )
    tb = period
    before = walk_stance(cfg, path, LEFT, tb - 0.5 * period, stride=st)
    after = walk_stance(cfg, path, LEFT, tb + 0.5 * period, stride=st)
    p0 = stance_state(cfg, before, np.array([before.t_off]))[0]
    p1 = stance_state(cfg, after, np.array([after.t_on]))[0]
    assert before.t_off is not None and after.t_on is not None
    mid = default_mid(cfg, p0, before.t_off, p1, after.t_on, after.lift_m)
    p = path.at(tb)
    value = mid.value.copy()
    rel = value[:3] - np.array([p[0], 0.0, p[1]])
    value[:3] = yaw_rotate(rel, -p[2])
    value[3] -= p[2]
    rate = mid.rate.copy()
    rate[:3] = yaw_rotate(rate[:3], -p[2])
    return value, rate


def walk_stance(
    cfg: GaitConfig,
    path: Path,
    side: str,
    t_mid: float,
    first: bool = False,
    last: bool = False,
    ref_t: float | None = None,
    stride: Stride | None = None,
) -> Stance:
    """The walking (or ``stride``'s) stance of ``side`` centred at ``t_mid``, placed relative
    to the path there.

    ``first``: planted before the clip; ``last``: still planted at its end. ``ref_t`` places
    the foot relative to the path at another time (a stop's final stance).
    """
    st = walk_stride(cfg) if stride is None else stride
    half = st.stance_half_s
    s = SIDE_SIGN[side]
    p = path.at(t_mid if ref_t is None else ref_t)
    local = np.array([s * st.half_width_m, 0.0, st.foot_forward_m])
    world = yaw_rotate(local, p[2])
    return Stance(
        pose=(float(p[0] + world[0]), float(p[1] + world[2]), float(p[2] + s * cfg.toe_out_rad)),
        t_on=None if first else t_mid - half,
        t_off=None if last else t_mid + half,
        land_pitch=st.heel_strike_rad,
        off_pitch=st.toe_off_rad,
        land_s=st.heel_rocker_s,
        off_s=st.toe_rocker_s,
        lift_m=st.lift_m,
        sway_m=st.sway_m,
        sway_width_s=st.sway_width_s,
    )


def place_mid(path: Path, t: float, value: np.ndarray, rate: np.ndarray) -> MidState:
    """A path-frame mid state placed in the world at time ``t``."""
    p = path.at(t)
    v = value.copy()
    v[:3] = yaw_rotate(value[:3], p[2]) + np.array([p[0], 0.0, p[1]])
    v[3] += p[2]
    r = rate.copy()
    r[:3] = yaw_rotate(rate[:3], p[2])
    return MidState(t, v, r)


def posed_stance(
    cfg: GaitConfig,
    path: Path,
    side: str,
    ref_t: float,
    half_width_m: float,
    forward_m: float,
    t_on: float | None,
    t_off: float | None,
    yaw_extra: float = 0.0,
    **kw: float,
) -> Stance:
    """A stance placed at ``(side * half_width, forward)`` in the path frame at ``ref_t``."""
    s = SIDE_SIGN[side]
    p = path.at(ref_t)
    world = yaw_rotate(np.array([s * half_width_m, 0.0, forward_m]), p[2])
    pose = (
        float(p[0] + world[0]),
        float(p[1] + world[2]),
        float(p[2] + s * cfg.toe_out_rad + yaw_extra),
    )
    return Stance(pose=pose, t_on=t_on, t_off=t_off, **kw)  # type: ignore[arg-type]
