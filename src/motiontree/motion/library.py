"""The built-in motion library: 47 clips synthesised procedurally (no capture data ships).

``CLIP_TABLE`` lists the 19 clips of ``builtin:default``; ``FULL_CLIP_TABLE`` adds
``EXTRA_CLIP_TABLE`` (jog, tight and pivot turns, sidesteps, backward walk) for
``builtin:full``. ``builtin_clips()`` and ``builtin_motions()`` give the 19, and with
``full=True`` all 43; ``SEGMENT_TURN_TABLE`` holds the four turns the built-in graphs in
segments add (``segment_turns=True``).

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians; heading 0 faces +Z and a positive
  heading change is a LEFT turn (+X is the body's left when facing +Z).
- Skeleton: 26 joints (21 with channels, 5 BVH End Sites named ``<Parent>_End``) of a 1.75 m
  adult at 30 fps; the rest pose stands facing +Z with the arms hanging.
- Boundary classes: ``STAND`` (still, feet under the hips, arms down), ``WALK`` (mid-gait at
  1.32 m/s: right foot at mid-stance, left foot passing it), ``JOG`` (the same phase of a
  2.2 m/s jog) and ``CROUCH`` (crouched still, skull top below 1.2 m). Each clip starts in
  one class and ends in one; the Motion of a clip has one frame more than the clip, and that
  frame is the pose every successor starts in.
- Motions are stored in their clip's start frame (root over the origin facing +Z at frame 0).
- Foot sliding: for each contiguous run of frames in which a foot's ball (``ToeBase``) is
  below ``CONTACT_HEIGHT_M``, the largest horizontal distance from where the run began. A
  pivot turns the foot about its ball, so its heel travels while its ball (and its slide)
  stays put.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

import numpy as np

from motiontree.motion.clip import Clip, clip_from_motion
from motiontree.motion.curves import smootherstep
from motiontree.motion.gait import (
    LEFT,
    RIGHT,
    SIDE_SIGN,
    Controls,
    FootPlan,
    GaitConfig,
    MidState,
    Path,
    Stance,
    Stride,
    jog_stride,
    make_motion,
    path_from_poses,
    path_from_rates,
    place_mid,
    posed_stance,
    skeleton_spec,
    synthesize,
    walk_mid_reference,
    walk_stance,
    walk_stride,
    window,
    yaw_rotate,
)
from motiontree.motion.quat import quat_about_axis, quat_identity, quat_mul, quat_rotate, quat_yaw
from motiontree.motion.skeleton import Motion

STAND, WALK, JOG, CROUCH = "STAND", "WALK", "JOG", "CROUCH"
DEFAULT_GAIT = GaitConfig()
CONTACT_HEIGHT_M = 0.03
# A sharp turn's planted foot turns on its ball only once its heel has been rising this
# long, and only by what the hips turn beyond TWIST_RAD from it (radians): a pivot with the
# heel down sweeps the heel round the ball, and the toes' sweep counts as foot slide.
PIVOT_HEEL_UP_S = 0.06
TWIST_RAD = float(np.deg2rad(36.0))
# A sharp turn's foot that is down as the turn starts rolls onto its ball to this pitch
# (radians, heel up about 5 cm) so that it can turn on it before it would push off.
RISE_PITCH_RAD = -0.4
# Where the sharp walking turns start and how (``_walk_turn``'s start s, turn s, slowing,
# cycles, slowing s): ``walk_*_90`` where the walk cycle starts (its defaults, the right foot
# at mid-stance), ``step_*_90`` a third of a cycle on (frame 11 of the walk's 33, the left foot
# flat), ``late_*_90`` 0.82 s on, as the right foot has landed (just after frame 22), in a
# clip of two cycles that brakes harder (60 % over 0.75 s) because the body would otherwise
# travel too far from the right foot before it lifts. Frames 11 and 22 are decision points of
# the walk cut into 0.2 s segments (``graph.segments``), so a walk can leave for each turn
# where, or just before, it starts.
STEP_TURN = (11 / 30, 0.45, 0.3, 1)
LATE_TURN = (0.82, 0.45, 0.6, 2, 0.75)
# ``quick_*_45``: 45 degrees from where the walk cycle starts, over 0.4 s (two thirds round
# 0.17-0.2 s in), slowing by 10 %: the turn a diagonal key asks for, done within the first step
# where the 30 degree walking turns spread theirs over the whole cycle (half round 0.55 s in).
QUICK_TURN = (0.0, 0.4, 0.1)


@dataclass(frozen=True)
class ClipInfo:
    """What the contract says about one clip: its boundary classes and tags."""

    name: str
    start: str
    end: str
    tags: tuple[str, ...]


CLIP_TABLE: tuple[ClipInfo, ...] = (
    ClipInfo("idle", STAND, STAND, ("idle", "stay")),
    ClipInfo("turn_left_90", STAND, STAND, ("turn", "stay")),
    ClipInfo("turn_right_90", STAND, STAND, ("turn", "stay")),
    ClipInfo("step_back", STAND, STAND, ("back",)),
    ClipInfo("walk_start", STAND, WALK, ("start", "walk")),
    ClipInfo("walk", WALK, WALK, ("walk",)),
    ClipInfo("walk_left_30", WALK, WALK, ("walk", "turn")),
    ClipInfo("walk_left_90", WALK, WALK, ("walk", "turn")),
    ClipInfo("walk_right_30", WALK, WALK, ("walk", "turn")),
    ClipInfo("walk_right_90", WALK, WALK, ("walk", "turn")),
    ClipInfo("walk_stop", WALK, STAND, ("stop",)),
    ClipInfo("crouch_down", STAND, CROUCH, ("crouch",)),
    ClipInfo("crouch_idle", CROUCH, CROUCH, ("crouch", "idle", "stay")),
    ClipInfo("crouch_walk", CROUCH, CROUCH, ("crouch", "walk")),
    ClipInfo("crouch_left", CROUCH, CROUCH, ("crouch", "walk", "turn")),
    ClipInfo("crouch_right", CROUCH, CROUCH, ("crouch", "walk", "turn")),
    ClipInfo("stand_up", CROUCH, STAND, ("crouch",)),
    ClipInfo("step_left_90", WALK, WALK, ("walk", "turn")),
    ClipInfo("step_right_90", WALK, WALK, ("walk", "turn")),
)
# The clips ``builtin:full`` adds to the 19 of ``builtin:default``.
EXTRA_CLIP_TABLE: tuple[ClipInfo, ...] = (
    ClipInfo("turn_left_45", STAND, STAND, ("turn", "stay")),
    ClipInfo("turn_right_45", STAND, STAND, ("turn", "stay")),
    ClipInfo("turn_left_180", STAND, STAND, ("turn", "stay")),
    ClipInfo("turn_right_180", STAND, STAND, ("turn", "stay")),
    ClipInfo("side_left", STAND, STAND, ("side",)),
    ClipInfo("side_right", STAND, STAND, ("side",)),
    ClipInfo("walk_back", STAND, STAND, ("back", "walk")),
    ClipInfo("walk_left_15", WALK, WALK, ("walk", "turn")),
    ClipInfo("walk_right_15", WALK, WALK, ("walk", "turn")),
    ClipInfo("walk_left_45", WALK, WALK, ("walk", "turn")),
    ClipInfo("walk_right_45", WALK, WALK, ("walk", "turn")),
    ClipInfo("pivot_left_90", WALK, WALK, ("walk", "turn", "pivot")),
    ClipInfo("pivot_right_90", WALK, WALK, ("walk", "turn", "pivot")),
    ClipInfo("pivot_left_135", WALK, WALK, ("walk", "turn", "pivot")),
    ClipInfo("pivot_right_135", WALK, WALK, ("walk", "turn", "pivot")),
    ClipInfo("pivot_left_180", WALK, WALK, ("walk", "turn", "pivot")),
    ClipInfo("pivot_right_180", WALK, WALK, ("walk", "turn", "pivot")),
    ClipInfo("jog_start", STAND, JOG, ("start", "jog")),
    ClipInfo("jog", JOG, JOG, ("jog",)),
    ClipInfo("jog_left_30", JOG, JOG, ("jog", "turn")),
    ClipInfo("jog_right_30", JOG, JOG, ("jog", "turn")),
    ClipInfo("jog_stop", JOG, STAND, ("stop",)),
    ClipInfo("walk_to_jog", WALK, JOG, ("walk", "jog")),
    ClipInfo("jog_to_walk", JOG, WALK, ("walk", "jog")),
)
FULL_CLIP_TABLE = CLIP_TABLE + EXTRA_CLIP_TABLE
# The turns the built-in graphs in segments add (``builtin:default-segments``,
# ``builtin:full-segments``):
# - ``late_*_90``: the sharp turns that start as the right foot lands, two cycles long. Only
#   a planner that decides inside clips enters them in time; on a clip graph they are a walk
#   and a turn in one clip, and the clip-level tree took them where the walk and then
#   ``walk_*_90`` did better.
# - ``quick_*_45``: 45 degrees within the first step (``QUICK_TURN``). A planner deciding
#   every 0.2 s turns through the key's 45 degrees with one and walks on; on the clip graphs
#   the experiments of the paper and the clip-level controllers (canned, mm) keep the 19 clips
#   they are measured on.
SEGMENT_TURN_TABLE: tuple[ClipInfo, ...] = (
    ClipInfo("late_left_90", WALK, WALK, ("walk", "turn")),
    ClipInfo("late_right_90", WALK, WALK, ("walk", "turn")),
    ClipInfo("quick_left_45", WALK, WALK, ("walk", "turn")),
    ClipInfo("quick_right_45", WALK, WALK, ("walk", "turn")),
)
CLIP_INFO = {c.name: c for c in FULL_CLIP_TABLE + SEGMENT_TURN_TABLE}


# --- Shared pieces -------------------------------------------------------------------------


def _frames(seconds: float, cfg: GaitConfig) -> int:
    return int(round(seconds * cfg.fps))


def _still_stance(
    cfg: GaitConfig,
    path: Path,
    side: str,
    ref_t: float,
    crouched: bool,
    t_on: float | None = None,
    t_off: float | None = None,
    **kw: float,
) -> Stance:
    """A STAND or CROUCH foot (relative to the path at ``ref_t``)."""
    forward = cfg.crouch_foot_forward_m if crouched else 0.0
    return posed_stance(cfg, path, side, ref_t, cfg.stand_half_width_m, forward, t_on, t_off, **kw)


def _still_plans(cfg: GaitConfig, path: Path, crouched: bool) -> dict[str, FootPlan]:
    return {s: FootPlan(s, [_still_stance(cfg, path, s, 0.0, crouched)]) for s in (LEFT, RIGHT)}


def _ends_bump(t: np.ndarray, end_s: float) -> np.ndarray:
    """``sin(2 pi u) sin^2(pi u)`` over the clip: a there-and-back wave, still at both ends."""
    u = t / end_s
    return np.sin(2 * np.pi * u) * window(u)


def _walk_boundary_swing(cfg: GaitConfig) -> float:
    return 0.5 * cfg.walk_swing_fraction * cfg.walk_cycle_s


def _left_walk_plans(
    cfg: GaitConfig, path: Path, n_cycles: int, stride: Stride | None = None
) -> dict[str, FootPlan]:
    """WALK -> WALK (or ``stride``'s class to itself) over ``n_cycles`` cycles along ``path``."""
    st = walk_stride(cfg) if stride is None else stride
    period = st.cycle_s
    end = n_cycles * period
    mid_v, mid_r = walk_mid_reference(cfg, st)
    half = st.boundary_half_s
    right = [
        walk_stance(cfg, path, RIGHT, k * period, first=k == 0, last=k == n_cycles, stride=st)
        for k in range(n_cycles + 1)
    ]
    left = [walk_stance(cfg, path, LEFT, (k + 0.5) * period, stride=st) for k in range(n_cycles)]
    return {
        LEFT: FootPlan(
            LEFT,
            left,
            lead=place_mid(path, 0.0, mid_v, mid_r),
            trail=place_mid(path, end, mid_v, mid_r),
            lead_swing=(-half, half),
            trail_swing=(end - half, end + half),
            lead_sway=st.sway_m,
            trail_sway=st.sway_m,
        ),
        RIGHT: FootPlan(RIGHT, right),
    }


def _left_plan(
    cfg: GaitConfig,
    path: Path,
    stances: list[Stance],
    lead: Stride | None = None,
    trail: Stride | None = None,
) -> FootPlan:
    """The left foot's plan, starting (``lead``) and ending (``trail``) in the half swing of
    that stride's class (WALK or JOG) where given."""
    plan = FootPlan(LEFT, stances)
    for st, at_end in ((lead, False), (trail, True)):
        if st is None:
            continue
        mid_v, mid_r = walk_mid_reference(cfg, st)
        half = st.boundary_half_s
        t = path.end_s if at_end else 0.0
        if at_end:
            plan.trail, plan.trail_swing, plan.trail_sway = (
                place_mid(path, t, mid_v, mid_r),
                (t - half, t + half),
                st.sway_m,
            )
        else:
            plan.lead, plan.lead_swing, plan.lead_sway = (
                place_mid(path, t, mid_v, mid_r),
                (t - half, t + half),
                st.sway_m,
            )
    return plan


def _blend(a: Stride, b: Stride, w: float) -> Stride:
    """The stride ``w`` of the way from ``a`` to ``b`` (every number linear; sway widths kept
    only when both have one)."""
    mix = {
        f: (1.0 - w) * getattr(a, f) + w * getattr(b, f)
        for f in a.__dataclass_fields__
        if f != "sway_width_s"
    }
    width = None
    if a.sway_width_s is not None and b.sway_width_s is not None:
        width = (1.0 - w) * a.sway_width_s + w * b.sway_width_s
    return Stride(**mix, sway_width_s=width)


def _stride_stance(
    cfg: GaitConfig,
    path: Path,
    side: str,
    t_on: float | None,
    t_off: float | None,
    land: Stride,
    leave: Stride,
    ref_t: float,
) -> Stance:
    """A stance placed by ``land``'s numbers at ``ref_t``, landing by ``land``'s rocker and
    leaving by ``leave``'s."""
    return posed_stance(
        cfg,
        path,
        side,
        ref_t,
        land.half_width_m,
        land.foot_forward_m,
        t_on,
        t_off,
        land_pitch=land.heel_strike_rad,
        off_pitch=leave.toe_off_rad,
        land_s=land.heel_rocker_s,
        off_s=leave.toe_rocker_s,
        lift_m=land.lift_m,
        sway_m=land.sway_m,
    )


# --- Clip builders (each returns the Motion with one extra frame) --------------------------


def _idle(cfg: GaitConfig) -> Motion:
    n = _frames(1.0, cfg)
    end = n * cfg.frame_s
    path = path_from_poses(n, cfg, lambda t: np.zeros((len(t), 3)))
    ctl = Controls(
        extra_sway=lambda t: 0.02 * _ends_bump(t, end),
        extra_height=lambda t: -0.008 * window(t / end),
        extra_lean=lambda t: 0.02 * window(t / end),
        extra_look=lambda t: -0.12 * _ends_bump(t, end),
        extra_arms=lambda t: 0.04 * window(t / end),
    )
    return synthesize(cfg, n, path, _still_plans(cfg, path, False), ctl, "idle")


def _turn_in_place(
    cfg: GaitConfig,
    sign: float,
    name: str,
    angle_rad: float = 0.5 * np.pi,
    seconds: float = 1.4,
    pivot: bool = False,
    onset_s: float = 0.08,
) -> Motion:
    """A turn on the spot by ``angle_rad`` in three steps, the foot on the turning side first.

    The step pattern is laid out for 1.4 s; a turn of ``seconds`` keeps it with the times
    scaled by ``seconds / 1.4``. The heading eases in by ``_beta24`` from the second frame,
    so the body turns from the start and the steps follow. With ``pivot`` the two planted
    feet of the middle of the turn (the other foot before its step, the lead foot opened out)
    turn on their balls with the body, so that no foot points further from the hips than a
    hip turns.
    """
    n = _frames(seconds, cfg)
    end = n * cfg.frame_s
    total = sign * angle_rad
    k = seconds / 1.4

    def pose(t: np.ndarray) -> np.ndarray:
        h = total * smootherstep((t - onset_s * k) / (1.12 * k))
        return np.stack((np.zeros_like(t), np.zeros_like(t), h), axis=-1)

    path = path_from_poses(n, cfg, pose)
    lead, other = (LEFT, RIGHT) if sign > 0 else (RIGHT, LEFT)
    # A quicker turn rolls its feet quicker too, so that no rocker starts before the clip.
    quick = min(k, 1.0)
    step = {
        "land_pitch": 0.06,
        "off_pitch": -0.25,
        "land_s": 0.1 * quick,
        "off_s": 0.15 * quick,
        "lift_m": 0.07,
        "sway_m": 0.035,
    }
    # The lead foot opens past the final heading first, then the other foot comes round to
    # its final place, and the lead foot closes in.
    s = SIDE_SIGN[lead]
    h1 = 0.6 * total
    off1 = np.array([s * (cfg.stand_half_width_m + 0.02), 0.0, -0.02])
    c1, s1 = np.cos(h1), np.sin(h1)
    open_pose = (
        off1[0] * c1 + off1[2] * s1,
        -off1[0] * s1 + off1[2] * c1,
        h1 + s * cfg.toe_out_rad + 0.1 * sign,
    )
    opened = Stance(open_pose, 0.50 * k, 0.97 * k, **step)  # type: ignore[arg-type]
    waiting = _still_stance(cfg, path, other, 0.0, False, t_off=0.55 * k, **step)
    if pivot:
        # Each foot turns from the body's heading at its landing to that at its lift.
        for_lead = path.at(np.array([0.50 * k, 0.97 * k]))[:, 2]
        yaw0 = float(for_lead[0]) + s * cfg.toe_out_rad
        ball = np.array([open_pose[0], 0.0, open_pose[1]]) + yaw_rotate(
            np.array([0.0, 0.0, cfg.ball_forward_m]), open_pose[2]
        )
        opened = replace(
            opened,
            pose=_ankle_behind(cfg, ball, yaw0),
            pivot=(0.5 * k + step["land_s"], 0.97 * k - step["off_s"], float(np.diff(for_lead)[0])),
        )
        turned = float(path.at(0.55 * k)[2])
        waiting = replace(waiting, pivot=(0.08 * k, 0.55 * k - step["off_s"], turned))
    plans = {
        lead: FootPlan(
            lead,
            [
                _still_stance(cfg, path, lead, 0.0, False, t_off=0.15 * k, **step),
                opened,
                _still_stance(cfg, path, lead, end, False, t_on=1.22 * k, **step),
            ],
        ),
        other: FootPlan(
            other,
            [waiting, _still_stance(cfg, path, other, end, False, t_on=0.92 * k, **step)],
        ),
    }
    ctl = Controls(gait=lambda t: 0.2 * window((t - 0.1 * k) / (1.2 * k)))
    return synthesize(cfg, n, path, plans, ctl, name)


def _two_steps(
    cfg: GaitConfig,
    path: Path,
    end: float,
    step: dict[str, float],
    *feet: tuple[str, float, float, float],
) -> dict[str, FootPlan]:
    """Plans where each foot of ``feet`` ``(foot, t_off, off_pitch, t_on)`` lifts once from
    standing and lands once at the end pose (``end`` seconds along ``path``), with the landing
    and lift shape ``step`` (keywords of ``_still_stance``)."""
    return {
        foot: FootPlan(
            foot,
            [
                _still_stance(cfg, path, foot, 0.0, False, t_off=t_off, off_pitch=pitch, **step),
                _still_stance(cfg, path, foot, end, False, t_on=t_on, **step),
            ],
        )
        for foot, t_off, pitch, t_on in feet
    }


def _step_back(cfg: GaitConfig) -> Motion:
    n = _frames(1.5, cfg)
    end = n * cfg.frame_s
    dist = 0.5

    def pose(t: np.ndarray) -> np.ndarray:
        z = -dist * smootherstep((t - 0.15) / 1.2)
        return np.stack((np.zeros_like(t), z, np.zeros_like(t)), axis=-1)

    path = path_from_poses(n, cfg, pose)
    step = {"land_pitch": -0.25, "land_s": 0.15, "lift_m": 0.07, "sway_m": 0.03, "off_s": 0.15}
    plans = _two_steps(cfg, path, end, step, (RIGHT, 0.25, -0.15, 0.68), (LEFT, 0.80, -0.35, 1.20))
    ctl = Controls(gait=lambda t: 0.3 * window((t - 0.1) / 1.3))
    return synthesize(cfg, n, path, plans, ctl, "step_back")


def _walk_start(cfg: GaitConfig) -> Motion:
    n = _frames(1.6, cfg)
    end = n * cfg.frame_s
    period = cfg.walk_cycle_s
    v = cfg.walk_speed_mps
    ramp = (0.05, end - 0.3 * period - 0.05)

    def speed(t: np.ndarray) -> np.ndarray:
        return v * smootherstep((t - ramp[0]) / ramp[1])

    path = path_from_rates(n, cfg, speed, lambda t: np.zeros_like(t))
    mid_v, mid_r = walk_mid_reference(cfg)
    half = _walk_boundary_swing(cfg)
    first_off = end - 1.2 * period
    left_walk = replace(walk_stance(cfg, path, LEFT, end - 0.5 * period), sway_m=0.03)
    plans = {
        LEFT: FootPlan(
            LEFT,
            [
                _still_stance(
                    cfg, path, LEFT, 0.0, False, t_off=first_off, off_pitch=-0.35, off_s=0.2
                ),
                left_walk,
            ],
            trail=place_mid(path, end, mid_v, mid_r),
            trail_swing=(end - half, end + half),
            trail_sway=cfg.walk_sway_m,
        ),
        RIGHT: FootPlan(
            RIGHT,
            [
                _still_stance(
                    cfg,
                    path,
                    RIGHT,
                    0.0,
                    False,
                    t_off=end - 0.7 * period,
                    off_pitch=cfg.toe_off_rad,
                    off_s=cfg.toe_rocker_s,
                ),
                walk_stance(cfg, path, RIGHT, end, last=True),
            ],
        ),
    }
    ctl = Controls(gait=lambda t: speed(t) / v)
    return synthesize(cfg, n, path, plans, ctl, "walk_start")


def _walk_stop(cfg: GaitConfig) -> Motion:
    n = _frames(1.3, cfg)
    end = n * cfg.frame_s
    period = cfg.walk_cycle_s
    v = cfg.walk_speed_mps
    stop_s = 0.95

    def speed(t: np.ndarray) -> np.ndarray:
        return v * (1.0 - smootherstep(t / stop_s))

    path = path_from_rates(n, cfg, speed, lambda t: np.zeros_like(t))
    mid_v, mid_r = walk_mid_reference(cfg)
    half = _walk_boundary_swing(cfg)
    land = {"land_s": 0.15, "lift_m": 0.07, "sway_m": 0.03}
    plans = {
        LEFT: FootPlan(
            LEFT,
            [
                _still_stance(
                    cfg,
                    path,
                    LEFT,
                    end,
                    False,
                    t_on=half,
                    land_pitch=0.8 * cfg.heel_strike_rad,
                    land_s=cfg.heel_rocker_s,
                )
            ],
            lead=place_mid(path, 0.0, mid_v, mid_r),
            lead_swing=(-half, half),
            lead_sway=cfg.walk_sway_m,
        ),
        RIGHT: FootPlan(
            RIGHT,
            [
                walk_stance(cfg, path, RIGHT, 0.0, first=True),
                _still_stance(
                    cfg, path, RIGHT, end, False, t_on=0.3 * period + 0.45, land_pitch=0.08, **land
                ),
            ],
        ),
    }
    ctl = Controls(gait=lambda t: speed(t) / v)
    return synthesize(cfg, n, path, plans, ctl, "walk_stop")


def _walk(
    cfg: GaitConfig, turn_rad: float, n_cycles: int, slow: float, name: str, jog: bool = False
) -> Motion:
    """WALK -> WALK (JOG -> JOG if ``jog``) turning by ``turn_rad`` (left positive); the turn
    rate is 0 at both ends."""
    st = jog_stride(cfg) if jog else walk_stride(cfg)
    period = st.cycle_s
    n = _frames(n_cycles * period, cfg)
    end = n * cfg.frame_s
    v = st.speed_mps

    def speed(t: np.ndarray) -> np.ndarray:
        return v * (1.0 - slow * window(t / end))

    def turn(t: np.ndarray) -> np.ndarray:
        return 2.0 * turn_rad / end * window(t / end)

    path = path_from_rates(n, cfg, speed, turn)
    if jog:
        ctl = Controls(gait=lambda t: np.ones_like(t), jog=lambda t: np.ones_like(t))
    else:
        ctl = Controls(gait=lambda t: np.ones_like(t))
    return synthesize(cfg, n, path, _left_walk_plans(cfg, path, n_cycles, st), ctl, name)


def _beta24(u: np.ndarray) -> np.ndarray:
    """``1 - (1 - u)^4 (1 + 4 u)`` on [0, 1] (0 before, 1 after): the regularised incomplete
    beta function I_u(2, 4), an ease whose rate ``20 u (1 - u)^3`` peaks a quarter of the way
    in, so two thirds of the way is reached at u = 0.4."""
    u = np.clip(u, 0.0, 1.0)
    return 1.0 - (1.0 - u) ** 4 * (1.0 + 4.0 * u)


def _on_ball(st: Stance, after: float, rad: float, by: float, walk: Stride) -> Stance:
    """``st`` turning by ``rad`` on its ball (unchanged for 0): the heel rises once ``after``
    has passed (or at the usual push-off, if that comes first), and the
    foot turns from ``PIVOT_HEEL_UP_S`` later until ``by`` (at least 0.1 s, and done 0.03 s
    before the lift)."""
    t_off = st.t_off
    if t_off is None or rad == 0.0:
        return st
    # A foot that has just landed rolls on from its heel to its ball half way through the
    # landing rocker.
    flat = after if st.t_on is None else max(after, st.t_on + 0.5 * walk.heel_rocker_s)
    natural = t_off - walk.toe_rocker_s
    if flat < natural:
        st = replace(st, rise=(flat, RISE_PITCH_RAD))
    p0 = min(flat, natural) + PIVOT_HEEL_UP_S
    p1 = max(p0 + 0.1, min(t_off - 0.03, by))
    return replace(st, pivot=(p0, p1, rad))


def _walk_turn(
    cfg: GaitConfig,
    turn_rad: float,
    name: str,
    start_s: float = 0.0,
    turn_s: float = 0.55,
    slow: float = 0.3,
    n_cycles: int = 1,
    slow_s: float | None = None,
) -> Motion:
    """WALK -> WALK over ``n_cycles`` cycles turning by ``turn_rad`` (left positive) from
    ``start_s``.

    The heading eases in by ``_beta24`` over ``turn_s`` seconds (two thirds of the turn
    0.4 ``turn_s`` after ``start_s``), and the walk slows by up to ``slow`` (a fraction) over
    ``slow_s`` seconds from ``start_s`` (None: to the clip's end); it walks straight before
    and after. Up to ``start_s`` the clip is the walk itself, so that a walk can leave for it
    at any of its decision points before the turn. The right foot is at mid-stance at 0 s and
    at every cycle's end, the left half a cycle later.

    Each foot that is down when the turn starts stays where the walk put it and turns on its
    ball (``_on_ball``): its heel rises from the turn's start (or half way through its landing
    rocker, if it has only just landed), and it turns by what keeps the hips within
    ``TWIST_RAD`` of it until it lifts (the 50 degrees a hip turns, less the toe-out and a
    margin). A foot that lands during the turn lands pointing half way between the hips'
    headings at its landing and its lift when they differ by at most twice ``TWIST_RAD``;
    otherwise ``TWIST_RAD`` round from the first, and then turns on its ball the same way by
    the rest.
    """
    walk = walk_stride(cfg)
    period = walk.cycle_s
    n = _frames(n_cycles * period, cfg)
    end = n * cfg.frame_s
    v = walk.speed_mps
    sign = float(np.sign(turn_rad))

    def heading(t: float) -> float:
        return float(turn_rad * _beta24(np.asarray((t - start_s) / turn_s)))

    def turn(t: np.ndarray) -> np.ndarray:
        u = np.clip((np.asarray(t) - start_s) / turn_s, 0.0, 1.0)
        return turn_rad * 20.0 * u * (1.0 - u) ** 3 / turn_s

    slow_s = end - start_s if slow_s is None else slow_s

    def speed(t: np.ndarray) -> np.ndarray:
        return v * (1.0 - slow * window((np.asarray(t) - start_s) / slow_s))

    path = path_from_rates(n, cfg, speed, turn)
    straight = path_from_rates(n, cfg, lambda t: v * np.ones_like(t), lambda t: np.zeros_like(t))
    toe = cfg.toe_out_rad
    half = walk.stance_half_s
    stances: dict[str, list[Stance]] = {LEFT: [], RIGHT: []}
    mids = [(RIGHT, k * period) for k in range(n_cycles + 1)]
    mids += [(LEFT, (k + 0.5) * period) for k in range(n_cycles)]
    for side, t_mid in sorted(mids, key=lambda m: m[1]):
        first, last = t_mid == 0.0, t_mid == n_cycles * period
        t_on, t_off = t_mid - half, t_mid + half
        if last:
            stances[side].append(walk_stance(cfg, path, side, t_mid, last=True))
        elif t_off <= start_s:
            stances[side].append(walk_stance(cfg, straight, side, t_mid, first=first))
        elif first or t_on <= start_s:
            # Down as the turn starts: it stays where the walk put it and turns on its ball.
            st = walk_stance(cfg, straight, side, t_mid, first=first)
            spare = abs(heading(t_off)) - TWIST_RAD
            stances[side].append(_on_ball(st, start_s, sign * max(spare, 0.0),
                                          start_s + 0.7 * turn_s, walk))
        else:
            # Lands during the turn: as far round as the hips allow, then on its ball.
            placed = walk_stance(cfg, path, side, t_mid)
            ball = np.array([placed.pose[0], 0.0, placed.pose[1]]) + yaw_rotate(
                np.array([0.0, 0.0, cfg.ball_forward_m]), placed.pose[2]
            )
            h_on, h_off = heading(t_on), heading(t_off)
            spare = abs(h_off - h_on) - 2.0 * TWIST_RAD
            yaw = h_on + sign * TWIST_RAD if spare > 0.0 else 0.5 * (h_on + h_off)
            foot = yaw + SIDE_SIGN[side] * toe
            st = replace(_pivot_stance(cfg, t_on, t_off, ball, foot, foot), sway_m=walk.sway_m,
                         pivot=None)
            stances[side].append(_on_ball(st, t_on, sign * max(spare, 0.0), start_s + 0.7 * turn_s,
                                          walk))
    plans = {
        LEFT: _left_plan(cfg, path, stances[LEFT], lead=walk, trail=walk),
        RIGHT: FootPlan(RIGHT, stances[RIGHT]),
    }
    ctl = Controls(gait=lambda t: np.ones_like(t))
    return synthesize(cfg, n, path, plans, ctl, name)


def _crouch_change(cfg: GaitConfig, down: bool) -> Motion:
    """STAND -> CROUCH (``down``) or back; the feet stay put while the hips move back or forward."""
    n = _frames(1.1, cfg)
    shift = cfg.crouch_foot_forward_m

    def amount(t: np.ndarray) -> np.ndarray:
        a = smootherstep((t - 0.05) / 0.95)
        return a if down else 1.0 - a

    def pose(t: np.ndarray) -> np.ndarray:
        a = smootherstep((t - 0.05) / 0.95)
        z = -shift * a if down else shift * a
        return np.stack((np.zeros_like(t), z, np.zeros_like(t)), axis=-1)

    path = path_from_poses(n, cfg, pose)
    plans = _still_plans(cfg, path, crouched=not down)
    # A little dip of the chest while the legs fold, as a body does to keep its balance.
    ctl = Controls(crouch=amount, extra_lean=lambda t: 0.12 * window((t - 0.05) / 0.95))
    return synthesize(cfg, n, path, plans, ctl, "crouch_down" if down else "stand_up")


def _crouch_idle(cfg: GaitConfig) -> Motion:
    n = _frames(1.0, cfg)
    end = n * cfg.frame_s
    path = path_from_poses(n, cfg, lambda t: np.zeros((len(t), 3)))
    ctl = Controls(
        crouch=lambda t: np.ones_like(t),
        extra_sway=lambda t: 0.015 * _ends_bump(t, end),
        extra_height=lambda t: -0.006 * window(t / end),
        extra_lean=lambda t: 0.015 * window(t / end),
        extra_look=lambda t: 0.15 * _ends_bump(t, end),
    )
    return synthesize(cfg, n, path, _still_plans(cfg, path, True), ctl, "crouch_idle")


def _crouch_walk(cfg: GaitConfig, turn_rad: float, name: str) -> Motion:
    """Four crouched steps (half, full, full, closing half) along an arc turning ``turn_rad``."""
    n = _frames(2.5, cfg)
    end = n * cfg.frame_s
    v = cfg.crouch_speed_mps

    def speed(t: np.ndarray) -> np.ndarray:
        return v * (smootherstep((t - 0.15) / 0.6) - smootherstep((t - 1.55) / 0.75))

    # Heading grows with distance travelled: the path is a circular arc.
    grid = np.linspace(0.0, end, 4001)
    dist = float(np.trapezoid(speed(grid), grid))

    def turn(t: np.ndarray) -> np.ndarray:
        return turn_rad * speed(t) / dist

    path = path_from_rates(n, cfg, speed, turn)
    step = {
        "land_pitch": cfg.crouch_heel_strike_rad,
        "off_pitch": cfg.crouch_toe_off_rad,
        "land_s": 0.12,
        "off_s": 0.2,
        "lift_m": cfg.crouch_lift_m,
        "sway_m": cfg.crouch_sway_m,
    }
    cw = 0.5 * cfg.crouch_cycle_s  # one step
    sw = cfg.walk_swing_fraction * cfg.crouch_cycle_s
    c0 = 0.45  # first (left) swing centre
    lifts = [c0 + k * cw - 0.5 * sw for k in range(4)]
    lands = [c0 + k * cw + 0.5 * sw for k in range(4)]
    plans = {
        LEFT: FootPlan(
            LEFT,
            [
                _still_stance(cfg, path, LEFT, 0.0, True, t_off=lifts[0], **step),
                _still_stance(
                    cfg,
                    path,
                    LEFT,
                    0.5 * (lands[0] + lifts[2]),
                    True,
                    t_on=lands[0],
                    t_off=lifts[2],
                    **step,
                ),
                _still_stance(cfg, path, LEFT, end, True, t_on=lands[2], **step),
            ],
        ),
        RIGHT: FootPlan(
            RIGHT,
            [
                _still_stance(cfg, path, RIGHT, 0.0, True, t_off=lifts[1], **step),
                _still_stance(
                    cfg,
                    path,
                    RIGHT,
                    0.5 * (lands[1] + lifts[3]),
                    True,
                    t_on=lands[1],
                    t_off=lifts[3],
                    **step,
                ),
                _still_stance(cfg, path, RIGHT, end, True, t_on=lands[3], **step),
            ],
        ),
    }
    ctl = Controls(crouch=lambda t: np.ones_like(t), gait=lambda t: speed(t) / v)
    return synthesize(cfg, n, path, plans, ctl, name)


def _sidestep(cfg: GaitConfig, sign: float, name: str) -> Motion:
    """STAND -> STAND one step sideways (left if ``sign`` > 0): the near foot opens, the far
    foot closes beside it; the legs never cross."""
    n = _frames(0.9, cfg)
    end = n * cfg.frame_s
    dist = 0.3

    def pose(t: np.ndarray) -> np.ndarray:
        x = sign * dist * smootherstep((t - 0.05) / 0.72)
        return np.stack((x, np.zeros_like(t), np.zeros_like(t)), axis=-1)

    path = path_from_poses(n, cfg, pose)
    near, far = (LEFT, RIGHT) if sign > 0 else (RIGHT, LEFT)
    step = {"land_pitch": -0.08, "land_s": 0.08, "lift_m": 0.06, "sway_m": 0.03, "off_s": 0.1}
    plans = _two_steps(cfg, path, end, step, (near, 0.1, -0.15, 0.38), (far, 0.44, -0.2, 0.76))
    ctl = Controls(gait=lambda t: 0.25 * window((t - 0.04) / 0.8))
    return synthesize(cfg, n, path, plans, ctl, name)


def _walk_back(cfg: GaitConfig) -> Motion:
    """STAND -> STAND: four steps backwards (right, left, right, left closing), 1 m in 1.9 s."""
    n = _frames(1.9, cfg)
    end = n * cfg.frame_s
    dist = 1.0

    def pose(t: np.ndarray) -> np.ndarray:
        z = -dist * smootherstep((t - 0.1) / 1.6)
        return np.stack((np.zeros_like(t), z, np.zeros_like(t)), axis=-1)

    path = path_from_poses(n, cfg, pose)
    # Backwards the toes land first and the heel leaves last.
    step = {
        "land_pitch": -0.25,
        "off_pitch": 0.15,
        "land_s": 0.12,
        "off_s": 0.12,
        "lift_m": 0.07,
        "sway_m": 0.03,
    }
    times = [(0.15, 0.5), (0.55, 0.9), (0.95, 1.3), (1.35, 1.68)]  # (lift, land) per step
    plans = {}
    for side, (first, second) in ((RIGHT, (0, 2)), (LEFT, (1, 3))):
        on, off = times[first][1], times[second][0]
        plans[side] = FootPlan(
            side,
            [
                _still_stance(cfg, path, side, 0.0, False, None, times[first][0], **step),
                _still_stance(cfg, path, side, 0.5 * (on + off), False, on, off, **step),
                _still_stance(cfg, path, side, end, False, times[second][1], None, **step),
            ],
        )
    ctl = Controls(gait=lambda t: 0.4 * window((t - 0.1) / 1.65))
    return synthesize(cfg, n, path, plans, ctl, "walk_back")


def _gait_change(cfg: GaitConfig, to_jog: bool) -> Motion:
    """WALK -> JOG (``to_jog``) or JOG -> WALK in one cycle: the speed, cadence and posture
    change over one right step while both feet land where the blended stride puts them."""
    walk, jog = walk_stride(cfg), jog_stride(cfg)
    a, b = (walk, jog) if to_jog else (jog, walk)
    n = _frames(0.5 * (a.cycle_s + b.cycle_s), cfg)
    end = n * cfg.frame_s

    def ramp(t: np.ndarray) -> np.ndarray:
        return smootherstep(t / end)

    def speed(t: np.ndarray) -> np.ndarray:
        return a.speed_mps + (b.speed_mps - a.speed_mps) * ramp(t)

    path = path_from_rates(n, cfg, speed, lambda t: np.zeros_like(t))
    mid = _blend(a, b, 0.5)
    l_on = 0.5 * a.swing_fraction * a.cycle_s
    l_off = end - 0.5 * b.swing_fraction * b.cycle_s
    left = _stride_stance(cfg, path, LEFT, l_on, l_off, mid, b, 0.5 * (l_on + l_off))
    left = replace(left, land_pitch=a.heel_strike_rad, land_s=a.heel_rocker_s)
    # The right foot leaves as the old gait's does and lands as the new gait's does.
    r_first = walk_stance(cfg, path, RIGHT, 0.0, first=True, stride=a)
    r_last = walk_stance(cfg, path, RIGHT, end, last=True, stride=b)
    plans = {
        LEFT: _left_plan(cfg, path, [left], lead=a, trail=b),
        RIGHT: FootPlan(
            RIGHT,
            [
                replace(r_first, off_pitch=mid.toe_off_rad),
                replace(r_last, lift_m=mid.lift_m, sway_m=mid.sway_m),
            ],
        ),
    }
    ctl = Controls(
        gait=lambda t: np.ones_like(t), jog=ramp if to_jog else (lambda t: 1.0 - ramp(t))
    )
    return synthesize(cfg, n, path, plans, ctl, "walk_to_jog" if to_jog else "jog_to_walk")


def _jog_start(cfg: GaitConfig) -> Motion:
    """STAND -> JOG in two steps (left, right) and the left's half swing."""
    jog = jog_stride(cfg)
    n = _frames(1.1, cfg)
    end = n * cfg.frame_s
    v = jog.speed_mps
    ramp = (0.05, end - 0.2)

    def speed(t: np.ndarray) -> np.ndarray:
        return v * smootherstep((t - ramp[0]) / ramp[1])

    path = path_from_rates(n, cfg, speed, lambda t: np.zeros_like(t))
    half_cycle = 0.5 * jog.cycle_s
    l_mid = end - half_cycle
    r_off = l_mid - jog.stance_half_s - 0.03  # just before the left lands
    plans = {
        LEFT: _left_plan(
            cfg,
            path,
            [
                _still_stance(cfg, path, LEFT, 0.0, False, t_off=0.3, off_pitch=-0.4, off_s=0.2),
                replace(walk_stance(cfg, path, LEFT, l_mid, stride=jog), lift_m=0.1),
            ],
            trail=jog,
        ),
        RIGHT: FootPlan(
            RIGHT,
            [
                _still_stance(
                    cfg,
                    path,
                    RIGHT,
                    0.0,
                    False,
                    t_off=r_off,
                    off_pitch=jog.toe_off_rad,
                    off_s=jog.toe_rocker_s + 0.06,
                ),
                walk_stance(cfg, path, RIGHT, end, last=True, stride=jog),
            ],
        ),
    }
    ctl = Controls(gait=lambda t: speed(t) / v, jog=lambda t: speed(t) / v)
    return synthesize(cfg, n, path, plans, ctl, "jog_start")


def _jog_stop(cfg: GaitConfig) -> Motion:
    """JOG -> STAND in three steps (right, left, right closing) after the left lands."""
    jog = jog_stride(cfg)
    n = _frames(1.4, cfg)
    end = n * cfg.frame_s
    v = jog.speed_mps
    stop_s = 0.95

    def speed(t: np.ndarray) -> np.ndarray:
        return v * (1.0 - smootherstep(t / stop_s))

    path = path_from_rates(n, cfg, speed, lambda t: np.zeros_like(t))
    brake = _blend(jog, walk_stride(cfg), 0.5)
    l1 = (0.5 * jog.swing_fraction * jog.cycle_s, 0.56)  # (land, lift) of each stance
    r1 = (0.62, 0.86)
    l_final, r_final = 0.95, 1.18
    land = {"land_s": 0.12, "lift_m": 0.07, "sway_m": 0.03}
    plans = {
        LEFT: _left_plan(
            cfg,
            path,
            [
                _stride_stance(cfg, path, LEFT, l1[0], l1[1], jog, brake, 0.5 * sum(l1)),
                _still_stance(cfg, path, LEFT, end, False, t_on=l_final, land_pitch=0.15, **land),
            ],
            lead=jog,
        ),
        RIGHT: FootPlan(
            RIGHT,
            [
                walk_stance(cfg, path, RIGHT, 0.0, first=True, stride=jog),
                _stride_stance(cfg, path, RIGHT, r1[0], r1[1], brake, brake, 0.5 * sum(r1)),
                _still_stance(cfg, path, RIGHT, end, False, t_on=r_final, land_pitch=0.08, **land),
            ],
        ),
    }
    ctl = Controls(gait=lambda t: speed(t) / v, jog=lambda t: speed(t) / v)
    return synthesize(cfg, n, path, plans, ctl, "jog_stop")


def _pivot_path(
    cfg: GaitConfig,
    n: int,
    turn_rad: float,
    span: tuple[float, float],
    radius_m: float,
    brake_s: float,
) -> Path:
    """A walk that brakes to a stop in ``brake_s``, turns by ``turn_rad`` over ``span``
    seconds and walks off again in ``brake_s``. While it turns the body circles a point
    ``radius_m`` to its left (so it moves backwards when it turns right)."""
    end = n * cfg.frame_s
    v = cfg.walk_speed_mps
    a, b = span

    def turn(t: np.ndarray) -> np.ndarray:
        return 2.0 * turn_rad / (b - a) * window((t - a) / (b - a))

    def speed(t: np.ndarray) -> np.ndarray:
        brake = 1.0 - smootherstep(t / brake_s)
        go = smootherstep((t - (end - brake_s)) / brake_s)
        return v * (brake + go) + radius_m * turn(t)

    return path_from_rates(n, cfg, speed, turn)


def _ankle_behind(cfg: GaitConfig, ball: np.ndarray, yaw: float) -> tuple[float, float, float]:
    """The flat foot pose ``(x, z, yaw)`` whose ball is at ``ball (3,)`` (world, metres)."""
    ankle = ball - yaw_rotate(np.array([0.0, 0.0, cfg.ball_forward_m]), yaw)
    return (float(ankle[0]), float(ankle[2]), float(yaw))


def _pivot_stance(
    cfg: GaitConfig,
    t_on: float,
    t_off: float,
    ball: np.ndarray,
    yaw_on: float,
    yaw_off: float,
) -> Stance:
    """A walking stance planted with its ball at ``ball (3,)`` (world, metres), turning about
    it from yaw ``yaw_on`` to ``yaw_off`` (rad) between the landing and the lift rockers."""
    return Stance(
        pose=_ankle_behind(cfg, ball, yaw_on),
        t_on=t_on,
        t_off=t_off,
        land_pitch=cfg.heel_strike_rad,
        off_pitch=cfg.toe_off_rad,
        land_s=cfg.heel_rocker_s,
        off_s=cfg.toe_rocker_s,
        lift_m=cfg.walk_lift_m,
        sway_m=cfg.walk_sway_m,
        pivot=(t_on + cfg.heel_rocker_s, t_off - cfg.toe_rocker_s, float(yaw_off - yaw_on)),
    )


def _beside(cfg: GaitConfig, path: Path, side: str, t: float) -> MidState:
    """A mid-swing state at time ``t`` beside the body on ``side``, moving with the path, so
    that the swing goes round with the body rather than straight across under it."""
    local = np.array([SIDE_SIGN[side] * 0.14, 0.0, 0.05])
    h = 1e-4
    at = [path.place(t + d, local) for d in (-h, 0.0, h)]
    value = np.zeros(6)
    value[:3] = at[1]
    value[1] = cfg.ankle_height_m + cfg.walk_lift_m
    value[3] = float(path.at(t)[2]) - SIDE_SIGN[side] * cfg.toe_out_rad
    value[4] = cfg.swing_mid_pitch_rad
    rate = np.zeros(6)
    rate[:3] = (at[2] - at[0]) / (2 * h)
    rate[1] = 0.0
    rate[3] = float(path.sample(path.turn, t))
    return MidState(t, value, rate)


def _pivot(cfg: GaitConfig, turn_rad: float, seconds: float, name: str) -> Motion:
    """WALK -> WALK turning by ``turn_rad`` (left positive) over a planted left foot.

    The left foot lands, the body slows and turns over it while the foot pivots on its ball,
    and the right foot steps round into the new direction. Turning left this is a spin turn
    (the body circles the foot, forwards); turning right a step turn (the hips swing back
    round the foot so that it stays on the body's left and the legs never cross).
    """
    n = _frames(seconds, cfg)
    end = n * cfg.frame_s
    walk = walk_stride(cfg)
    l_on = 0.5 * walk.swing_fraction * walk.cycle_s
    l_off = end - l_on
    span = (0.1, end - 0.15)
    path = _pivot_path(cfg, n, turn_rad, span, walk.half_width_m, 0.4)
    ball = path.place(0.5 * sum(span), np.array([walk.half_width_m, 0.0, 0.0]))
    h = path.at(np.array([l_on, l_off]))[:, 2] + cfg.toe_out_rad
    pivot = _pivot_stance(cfg, l_on, l_off, ball, h[0], h[1])
    r_off = walk.stance_half_s
    r_first = walk_stance(cfg, path, RIGHT, 0.0, first=True)
    r_last = walk_stance(cfg, path, RIGHT, end, last=True)
    plans = {
        LEFT: _left_plan(cfg, path, [pivot], lead=walk, trail=walk),
        # The right foot lands pointing its final way while the hips are still turning.
        RIGHT: FootPlan(
            RIGHT,
            [r_first, replace(r_last, t_on=end - 0.45)],
            mids={1: _beside(cfg, path, RIGHT, 0.5 * (r_off + end - 0.45))},
        ),
    }
    ctl = Controls(gait=lambda t: 1.0 - 0.5 * window(t / end))
    return synthesize(cfg, n, path, plans, ctl, name)


def build_motion(name: str, cfg: GaitConfig = DEFAULT_GAIT) -> Motion:
    """Synthesise the clip called ``name`` (see ``FULL_CLIP_TABLE``) with ``cfg``, in its
    start frame.

    The Motion has one frame more than the clip. ``KeyError`` for an unknown name.
    """
    deg = np.pi / 180.0
    builders = {
        "idle": lambda: _idle(cfg),
        "turn_left_90": lambda: _turn_in_place(cfg, 1.0, "turn_left_90", seconds=1.1, onset_s=0.03),
        "turn_right_90": lambda: _turn_in_place(
            cfg, -1.0, "turn_right_90", seconds=1.1, onset_s=0.03
        ),
        "step_back": lambda: _step_back(cfg),
        "walk_start": lambda: _walk_start(cfg),
        "walk": lambda: _walk(cfg, 0.0, 1, 0.0, "walk"),
        "walk_left_30": lambda: _walk(cfg, 30 * deg, 1, 0.05, "walk_left_30"),
        "walk_left_90": lambda: _walk_turn(cfg, 90 * deg, "walk_left_90"),
        "late_left_90": lambda: _walk_turn(cfg, 90 * deg, "late_left_90", *LATE_TURN),
        "late_right_90": lambda: _walk_turn(cfg, -90 * deg, "late_right_90", *LATE_TURN),
        "quick_left_45": lambda: _walk_turn(cfg, 45 * deg, "quick_left_45", *QUICK_TURN),
        "quick_right_45": lambda: _walk_turn(cfg, -45 * deg, "quick_right_45", *QUICK_TURN),
        "walk_right_30": lambda: _walk(cfg, -30 * deg, 1, 0.05, "walk_right_30"),
        "walk_right_90": lambda: _walk_turn(cfg, -90 * deg, "walk_right_90"),
        "walk_stop": lambda: _walk_stop(cfg),
        "step_left_90": lambda: _walk_turn(cfg, 90 * deg, "step_left_90", *STEP_TURN),
        "step_right_90": lambda: _walk_turn(cfg, -90 * deg, "step_right_90", *STEP_TURN),
        "crouch_down": lambda: _crouch_change(cfg, True),
        "crouch_idle": lambda: _crouch_idle(cfg),
        "crouch_walk": lambda: _crouch_walk(cfg, 0.0, "crouch_walk"),
        "crouch_left": lambda: _crouch_walk(cfg, 45 * deg, "crouch_left"),
        "crouch_right": lambda: _crouch_walk(cfg, -45 * deg, "crouch_right"),
        "stand_up": lambda: _crouch_change(cfg, False),
        "turn_left_45": lambda: _turn_in_place(cfg, 1.0, "turn_left_45", 45 * deg, 0.9),
        "turn_right_45": lambda: _turn_in_place(cfg, -1.0, "turn_right_45", 45 * deg, 0.9),
        "turn_left_180": lambda: _turn_in_place(cfg, 1.0, "turn_left_180", 180 * deg, 1.8, True),
        "turn_right_180": lambda: _turn_in_place(cfg, -1.0, "turn_right_180", 180 * deg, 1.8, True),
        "side_left": lambda: _sidestep(cfg, 1.0, "side_left"),
        "side_right": lambda: _sidestep(cfg, -1.0, "side_right"),
        "walk_back": lambda: _walk_back(cfg),
        "walk_left_15": lambda: _walk(cfg, 15 * deg, 1, 0.02, "walk_left_15"),
        "walk_right_15": lambda: _walk(cfg, -15 * deg, 1, 0.02, "walk_right_15"),
        "walk_left_45": lambda: _walk(cfg, 45 * deg, 1, 0.08, "walk_left_45"),
        "walk_right_45": lambda: _walk(cfg, -45 * deg, 1, 0.08, "walk_right_45"),
        "pivot_left_90": lambda: _pivot(cfg, 90 * deg, 1.2, "pivot_left_90"),
        "pivot_right_90": lambda: _pivot(cfg, -90 * deg, 1.2, "pivot_right_90"),
        "pivot_left_135": lambda: _pivot(cfg, 135 * deg, 1.3, "pivot_left_135"),
        "pivot_right_135": lambda: _pivot(cfg, -135 * deg, 1.3, "pivot_right_135"),
        "pivot_left_180": lambda: _pivot(cfg, 180 * deg, 1.4, "pivot_left_180"),
        "pivot_right_180": lambda: _pivot(cfg, -180 * deg, 1.4, "pivot_right_180"),
        "jog_start": lambda: _jog_start(cfg),
        "jog": lambda: _walk(cfg, 0.0, 1, 0.0, "jog", jog=True),
        "jog_left_30": lambda: _walk(cfg, 30 * deg, 1, 0.0, "jog_left_30", jog=True),
        "jog_right_30": lambda: _walk(cfg, -30 * deg, 1, 0.0, "jog_right_30", jog=True),
        "jog_stop": lambda: _jog_stop(cfg),
        "walk_to_jog": lambda: _gait_change(cfg, True),
        "jog_to_walk": lambda: _gait_change(cfg, False),
    }
    return to_start_frame(builders[name]())


def to_start_frame(motion: Motion) -> Motion:
    """The motion moved and turned so that its root is over the origin facing +Z at frame 0."""
    rot = motion.rotations.copy()
    trans = motion.translations.copy()
    h0 = float(quat_yaw(rot[0, 0]))
    undo = quat_about_axis("Y", np.full(len(rot), -h0))
    rot[:, 0] = quat_mul(undo, rot[:, 0])
    shifted = trans[:, 0] - np.array([trans[0, 0, 0], 0.0, trans[0, 0, 2]])
    trans[:, 0] = quat_rotate(undo, shifted)
    return replace(motion, rotations=rot, translations=trans)


# --- Public API ----------------------------------------------------------------------------


@cache
def _motion(name: str) -> Motion:
    m = build_motion(name)
    for arr in (m.rotations, m.translations, m.offsets, m.parents, m.is_end_site):
        arr.setflags(write=False)  # shared by every caller through the cache
    return m


def _table(full: bool, segment_turns: bool = False) -> tuple[ClipInfo, ...]:
    extra = SEGMENT_TURN_TABLE if segment_turns else ()
    return (FULL_CLIP_TABLE if full else CLIP_TABLE) + extra


def builtin_motions(full: bool = False, segment_turns: bool = False) -> dict[str, Motion]:
    """Every built-in clip as a ``Motion`` with one extra last frame (the successor's first).

    The 19 clips of ``CLIP_TABLE``, or with ``full`` every clip of ``FULL_CLIP_TABLE``; with
    ``segment_turns`` the ``SEGMENT_TURN_TABLE`` after them.
    Deterministic and cached; the dict is new on every call, the motions (read-only arrays)
    are shared.
    """
    return {c.name: _motion(c.name) for c in _table(full, segment_turns)}


@cache
def _clip(name: str) -> Clip:
    m = _motion(name)
    return clip_from_motion(m, 0, m.n_frames - 1, name, CLIP_INFO[name].tags, source="builtin")


def builtin_clips(full: bool = False, segment_turns: bool = False) -> list[Clip]:
    """The 19 built-in clips in ``CLIP_TABLE`` order, or with ``full`` all of
    ``FULL_CLIP_TABLE`` (the 19 first); with ``segment_turns`` the ``SEGMENT_TURN_TABLE``
    after them;
    cached and deterministic."""
    return [_clip(c.name) for c in _table(full, segment_turns)]


def builtin_skeleton() -> Motion:
    """The built-in skeleton as a one-frame motion in its rest pose (standing, arms down)."""
    spec = skeleton_spec(DEFAULT_GAIT)
    rot = quat_identity((1, len(spec)))
    root = np.array([[0.0, DEFAULT_GAIT.root_stand_m, 0.0]])
    return make_motion(DEFAULT_GAIT, rot, root, "builtin")


def boundary_class(name: str, which: str) -> str:
    """The boundary class (``STAND``, ``WALK``, ``JOG``, ``CROUCH``) a clip starts or ends in."""
    info = CLIP_INFO[name]
    return info.start if which == "start" else info.end


# --- Measurements --------------------------------------------------------------------------


def foot_slides(
    positions: np.ndarray,
    joint_names: tuple[str, ...] | list[str],
    height_m: float = CONTACT_HEIGHT_M,
) -> np.ndarray:
    """Horizontal travel (metres) of each foot contact, one value per contact run.

    ``positions``: ``(F, J, 3)`` joint positions, metres. A contact is a maximal run of frames
    in which a ``*ToeBase`` joint is below ``height_m``; its travel is the largest horizontal
    distance from the run's first frame. Returns ``(n_runs,)`` float64 (empty if none).
    """
    out: list[float] = []
    names = list(joint_names)
    for side in (LEFT, RIGHT):
        p = np.asarray(positions[:, names.index(f"{side}ToeBase")], dtype=np.float64)
        low = p[:, 1] < height_m
        start = None
        for f in range(len(p) + 1):
            if f < len(p) and low[f]:
                if start is None:
                    start = f
                continue
            if start is not None:
                run = p[start:f, [0, 2]]
                out.append(float(np.linalg.norm(run - run[0], axis=1).max()))
                start = None
    return np.array(out, dtype=np.float64)


@dataclass(frozen=True)
class ClipStats:
    """Measured numbers of one clip (metres, degrees)."""

    name: str
    frames: int
    duration_s: float
    displacement_m: tuple[float, float]
    turn_deg: float
    head_top_min_m: float
    head_top_max_m: float
    slide_max_m: float
    slide_mean_m: float
    contacts: int


def clip_stats(clip: Clip, cfg: GaitConfig = DEFAULT_GAIT) -> ClipStats:
    """Frames, duration, displacement, turn, skull-top height range and foot sliding of a clip."""
    head = clip.positions[:, clip.joint_names.index("Head_End"), 1].astype(np.float64)
    top = head + cfg.top_margin_m
    slides = foot_slides(clip.positions, clip.joint_names)
    return ClipStats(
        name=clip.name,
        frames=clip.n_frames,
        duration_s=clip.duration_s,
        displacement_m=(float(clip.end_pose[0]), float(clip.end_pose[1])),
        turn_deg=float(np.rad2deg(clip.end_pose[2])),
        head_top_min_m=float(top.min()),
        head_top_max_m=float(top.max()),
        slide_max_m=float(slides.max()) if len(slides) else 0.0,
        slide_mean_m=float(slides.mean()) if len(slides) else 0.0,
        contacts=len(slides),
    )
