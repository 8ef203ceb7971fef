"""The built-in motion library: 17 clips synthesised procedurally (no capture data ships).

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians; heading 0 faces +Z and a positive
  heading change is a LEFT turn (+X is the body's left when facing +Z).
- Skeleton: 26 joints (21 with channels, 5 BVH End Sites named ``<Parent>_End``) of a 1.75 m
  adult at 30 fps; the rest pose stands facing +Z with the arms hanging.
- Boundary classes: ``STAND`` (still, feet under the hips, arms down), ``WALK`` (mid-gait at
  1.32 m/s: right foot at mid-stance, left foot passing it) and ``CROUCH`` (crouched still,
  skull top below 1.2 m). Each clip starts in one class and ends in one; the Motion of a clip
  has one frame more than the clip, and that frame is the pose every successor starts in.
- Motions are stored in their clip's start frame (root over the origin facing +Z at frame 0).
- Foot sliding: for each contiguous run of frames in which a foot's ball (``ToeBase``) is
  below ``CONTACT_HEIGHT_M``, the largest horizontal distance from where the run began.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

import numpy as np

from motiontree.motion.clip import Clip, clip_from_motion
from motiontree.motion.curves import smootherstep as smoothstep
from motiontree.motion.gait import (
    LEFT,
    RIGHT,
    SIDE_SIGN,
    Controls,
    FootPlan,
    GaitConfig,
    Path,
    Stance,
    make_motion,
    path_from_poses,
    path_from_rates,
    place_mid,
    posed_stance,
    skeleton_spec,
    synthesize,
    walk_mid_reference,
    walk_stance,
    window,
)
from motiontree.motion.quat import quat_about_axis, quat_identity, quat_mul, quat_rotate, quat_yaw
from motiontree.motion.skeleton import Motion

STAND, WALK, CROUCH = "STAND", "WALK", "CROUCH"
DEFAULT_GAIT = GaitConfig()
CONTACT_HEIGHT_M = 0.03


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
)
CLIP_INFO = {c.name: c for c in CLIP_TABLE}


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


def _left_walk_plans(cfg: GaitConfig, path: Path, n_cycles: int) -> dict[str, FootPlan]:
    """WALK -> WALK over ``n_cycles`` gait cycles along ``path``."""
    period = cfg.walk_cycle_s
    end = n_cycles * period
    mid_v, mid_r = walk_mid_reference(cfg)
    half = _walk_boundary_swing(cfg)
    right = [
        walk_stance(cfg, path, RIGHT, k * period, first=k == 0, last=k == n_cycles)
        for k in range(n_cycles + 1)
    ]
    left = [walk_stance(cfg, path, LEFT, (k + 0.5) * period) for k in range(n_cycles)]
    return {
        LEFT: FootPlan(
            LEFT,
            left,
            lead=place_mid(path, 0.0, mid_v, mid_r),
            trail=place_mid(path, end, mid_v, mid_r),
            lead_swing=(-half, half),
            trail_swing=(end - half, end + half),
            lead_sway=cfg.walk_sway_m,
            trail_sway=cfg.walk_sway_m,
        ),
        RIGHT: FootPlan(RIGHT, right),
    }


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


def _turn_in_place(cfg: GaitConfig, sign: float, name: str) -> Motion:
    """A 90 degree turn on the spot in three steps, the foot on the turning side first."""
    n = _frames(1.4, cfg)
    end = n * cfg.frame_s
    total = sign * 0.5 * np.pi

    def pose(t: np.ndarray) -> np.ndarray:
        h = total * smoothstep((t - 0.08) / 1.12)
        return np.stack((np.zeros_like(t), np.zeros_like(t), h), axis=-1)

    path = path_from_poses(n, cfg, pose)
    lead, other = (LEFT, RIGHT) if sign > 0 else (RIGHT, LEFT)
    step = {
        "land_pitch": 0.06,
        "off_pitch": -0.25,
        "land_s": 0.1,
        "off_s": 0.15,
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
    plans = {
        lead: FootPlan(
            lead,
            [
                _still_stance(cfg, path, lead, 0.0, False, t_off=0.15, **step),
                Stance(open_pose, 0.50, 0.97, **step),  # type: ignore[arg-type]
                _still_stance(cfg, path, lead, end, False, t_on=1.22, **step),
            ],
        ),
        other: FootPlan(
            other,
            [
                _still_stance(cfg, path, other, 0.0, False, t_off=0.55, **step),
                _still_stance(cfg, path, other, end, False, t_on=0.92, **step),
            ],
        ),
    }
    ctl = Controls(gait=lambda t: 0.2 * window((t - 0.1) / 1.2))
    return synthesize(cfg, n, path, plans, ctl, name)


def _step_back(cfg: GaitConfig) -> Motion:
    n = _frames(1.5, cfg)
    end = n * cfg.frame_s
    dist = 0.5

    def pose(t: np.ndarray) -> np.ndarray:
        z = -dist * smoothstep((t - 0.15) / 1.2)
        return np.stack((np.zeros_like(t), z, np.zeros_like(t)), axis=-1)

    path = path_from_poses(n, cfg, pose)
    step = {"land_pitch": -0.25, "land_s": 0.15, "lift_m": 0.07, "sway_m": 0.03, "off_s": 0.15}
    plans = {
        RIGHT: FootPlan(
            RIGHT,
            [
                _still_stance(cfg, path, RIGHT, 0.0, False, t_off=0.25, off_pitch=-0.15, **step),
                _still_stance(cfg, path, RIGHT, end, False, t_on=0.68, **step),
            ],
        ),
        LEFT: FootPlan(
            LEFT,
            [
                _still_stance(cfg, path, LEFT, 0.0, False, t_off=0.80, off_pitch=-0.35, **step),
                _still_stance(cfg, path, LEFT, end, False, t_on=1.20, **step),
            ],
        ),
    }
    ctl = Controls(gait=lambda t: 0.3 * window((t - 0.1) / 1.3))
    return synthesize(cfg, n, path, plans, ctl, "step_back")


def _walk_start(cfg: GaitConfig) -> Motion:
    n = _frames(1.6, cfg)
    end = n * cfg.frame_s
    period = cfg.walk_cycle_s
    v = cfg.walk_speed_mps
    ramp = (0.05, end - 0.3 * period - 0.05)

    def speed(t: np.ndarray) -> np.ndarray:
        return v * smoothstep((t - ramp[0]) / ramp[1])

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
        return v * (1.0 - smoothstep(t / stop_s))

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


def _walk(cfg: GaitConfig, turn_rad: float, n_cycles: int, slow: float, name: str) -> Motion:
    """WALK -> WALK turning by ``turn_rad`` (left positive); the turn rate is 0 at both ends."""
    period = cfg.walk_cycle_s
    n = _frames(n_cycles * period, cfg)
    end = n * cfg.frame_s
    v = cfg.walk_speed_mps

    def speed(t: np.ndarray) -> np.ndarray:
        return v * (1.0 - slow * window(t / end))

    def turn(t: np.ndarray) -> np.ndarray:
        return 2.0 * turn_rad / end * window(t / end)

    path = path_from_rates(n, cfg, speed, turn)
    ctl = Controls(gait=lambda t: np.ones_like(t))
    return synthesize(cfg, n, path, _left_walk_plans(cfg, path, n_cycles), ctl, name)


def _crouch_change(cfg: GaitConfig, down: bool) -> Motion:
    """STAND -> CROUCH (``down``) or back; the feet stay put while the hips move back or forward."""
    n = _frames(1.1, cfg)
    shift = cfg.crouch_foot_forward_m

    def amount(t: np.ndarray) -> np.ndarray:
        a = smoothstep((t - 0.05) / 0.95)
        return a if down else 1.0 - a

    def pose(t: np.ndarray) -> np.ndarray:
        a = smoothstep((t - 0.05) / 0.95)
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
        return v * (smoothstep((t - 0.15) / 0.6) - smoothstep((t - 1.55) / 0.75))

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


def build_motion(name: str, cfg: GaitConfig = DEFAULT_GAIT) -> Motion:
    """Synthesise the clip called ``name`` (see ``CLIP_TABLE``) with ``cfg``, in its start frame.

    The Motion has one frame more than the clip. ``KeyError`` for an unknown name.
    """
    deg = np.pi / 180.0
    builders = {
        "idle": lambda: _idle(cfg),
        "turn_left_90": lambda: _turn_in_place(cfg, 1.0, "turn_left_90"),
        "turn_right_90": lambda: _turn_in_place(cfg, -1.0, "turn_right_90"),
        "step_back": lambda: _step_back(cfg),
        "walk_start": lambda: _walk_start(cfg),
        "walk": lambda: _walk(cfg, 0.0, 1, 0.0, "walk"),
        "walk_left_30": lambda: _walk(cfg, 30 * deg, 1, 0.05, "walk_left_30"),
        "walk_left_90": lambda: _walk(cfg, 90 * deg, 2, 0.12, "walk_left_90"),
        "walk_right_30": lambda: _walk(cfg, -30 * deg, 1, 0.05, "walk_right_30"),
        "walk_right_90": lambda: _walk(cfg, -90 * deg, 2, 0.12, "walk_right_90"),
        "walk_stop": lambda: _walk_stop(cfg),
        "crouch_down": lambda: _crouch_change(cfg, True),
        "crouch_idle": lambda: _crouch_idle(cfg),
        "crouch_walk": lambda: _crouch_walk(cfg, 0.0, "crouch_walk"),
        "crouch_left": lambda: _crouch_walk(cfg, 45 * deg, "crouch_left"),
        "crouch_right": lambda: _crouch_walk(cfg, -45 * deg, "crouch_right"),
        "stand_up": lambda: _crouch_change(cfg, False),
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
def _motions() -> tuple[tuple[str, Motion], ...]:
    out = []
    for c in CLIP_TABLE:
        m = build_motion(c.name)
        for arr in (m.rotations, m.translations, m.offsets, m.parents, m.is_end_site):
            arr.setflags(write=False)  # shared by every caller through the cache
        out.append((c.name, m))
    return tuple(out)


def builtin_motions() -> dict[str, Motion]:
    """Every built-in clip as a ``Motion`` with one extra last frame (the successor's first).

    Deterministic and cached; the dict is new on every call, the motions (read-only arrays)
    are shared.
    """
    return dict(_motions())


@cache
def _clips() -> tuple[Clip, ...]:
    motions = dict(_motions())
    return tuple(
        clip_from_motion(
            motions[c.name], 0, motions[c.name].n_frames - 1, c.name, c.tags, source="builtin"
        )
        for c in CLIP_TABLE
    )


def builtin_clips() -> list[Clip]:
    """The 17 built-in clips in ``CLIP_TABLE`` order (cached; deterministic)."""
    return list(_clips())


def builtin_skeleton() -> Motion:
    """The built-in skeleton as a one-frame motion in its rest pose (standing, arms down)."""
    spec = skeleton_spec(DEFAULT_GAIT)
    rot = quat_identity((1, len(spec)))
    root = np.array([[0.0, DEFAULT_GAIT.root_stand_m, 0.0]])
    return make_motion(DEFAULT_GAIT, rot, root, "builtin")


def boundary_class(name: str, which: str) -> str:
    """The boundary class (``STAND``, ``WALK``, ``CROUCH``) a clip starts or ends in."""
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
