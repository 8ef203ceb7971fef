"""Per-problem metrics of a headless run, computed from its trajectory and command log alone.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians inside (the ``*_deg`` results are
  degrees); heading 0 faces +Z, positive toward +X. A direction's heading is
  ``atan2(x, z)``.
- Trajectory: the columns of ``motiontree.control.TRAJECTORY_COLUMNS`` as ``(N,)`` arrays,
  one row per frame at times ``t`` (seconds, equally spaced). ``command_x``/``command_z`` is
  the held command in world space, the direction handed to the planner (zero: no key).
- Held: a frame where a key is held, i.e. the command log's record has keys or a non-zero
  command (without a log: a non-zero world command).
- Motion direction at frame ``k``: the root's ground displacement from frame ``k - h`` to
  ``k + h`` (clamped to the trajectory), ``h = round(motion_window_s / dt)``; centred over half
  a second by default so the side-to-side sway of single steps does not count. The avatar
  moves at ``k`` when that displacement over its time is at least ``moving_mps``.
- Command adherence: the mean over held, moving frames of the angle between the held command
  and the motion direction, degrees (0 = the avatar goes exactly where the key points).
- Command change: a held frame ``k`` whose command differs from frame ``k - 1``'s (no key
  there, or an angle above ``change_rad``); frame 0 counts when a key is held from the start.
  Only changes that ask for a turn count: the root heading at ``k`` is more than
  ``response_rad`` (30 degrees) away from the new command's heading. (A change the avatar
  already agrees with has nothing to respond to; the autopilot makes many of those when it
  swaps between two neighbouring keys while the avatar walks between their directions.)
- Response latency of a change at ``k``: ``t[j] - t[k]`` for the first frame ``j > k`` whose
  root heading is within ``response_rad`` of the command's heading, provided the command
  stayed the same (within ``change_rad``) on every frame from ``k`` to ``j``. A change
  superseded by the next one (or by the end of the run, or a released key) before the heading
  got there has no latency and only counts as unanswered. The run's latency is the median of
  the answered changes.
- Forced stop: a frame whose ``forced_stop`` flag is set (the planner found no feasible
  continuation and put an idle clip on); stops per minute divide their count by the run's
  simulated minutes.
- Collision frame: a frame whose avatar AABB overlaps an obstacle box with positive volume
  (open intervals on all three axes, touching is free); out of bounds: the AABB leaves the floor.
  Checked here from the rows, independently of the planner and the runner.
- Stalled: a held frame ``k`` at least ``stall_window_s`` into the run whose root lies within
  ``stall_radius_m`` of where it was ``stall_window_s`` earlier, a key held all that time: the
  avatar is stuck (circling, dithering at a corner, cycling clips in place), which no forced
  stop counts. ``stalled_s`` is how long, in seconds.
- Decision latency of a change at ``k``: ``t[j] - t[k]`` for the first transition ``j > k``
  (below: a new motion shows), the command unchanged from ``k`` to ``j`` as for the response
  latency. Motion matching's jumps inside one clip do not show in a trajectory's clip column,
  so its figure is an upper bound.
- Overshoot of a change at ``k``: how far the root goes on along its heading at ``k`` before
  the heading comes within ``response_rad`` of the command (metres, >= 0), answered changes only.
- Lateral offset of a change at ``k``: the largest distance of the root from the line through
  its position at ``k`` along the command's direction (the desired path), up to the frame
  given (metres); after a 90 degree change, how far sideways the avatar goes past the new line.
- Transition: a frame ``k >= 1`` whose clip starts a new motion: its base name differs from
  frame ``k - 1``'s, or it is a transition segment (``<`` in its name). Continuation segments
  of one clip are not transitions. Where the clip clock of each frame is known (the
  responsiveness experiment keeps it), a jump inside one clip is one too.
- Foot slide of a transition at ``k``: ``graph build``'s measure (``graph.build.footslide``,
  feet and contact heights found the same way over the graph's clips): the horizontal travel of
  the foot that slides most, between consecutive planted frames, over frames ``k - 1`` to
  ``k + slide_frames`` as shown (joint positions of the run), or recomputed from the clip frames
  as the player draws a clip change (``graph.build.blending``: the old clip's last frame, the
  new clip's first ``slide_frames + 1`` with the boundary offset fading out; in a baked graph,
  a graph in segments, the new clip's frames as they are, its blend being in them, and those of
  the segments that followed it in the run where it is shorter than the window). The
  recomputation holds for a switch at the old clip's end into the new clip's frame 0, what
  every clip-level planner does; a switch after the old clip played less than its length
  (motion matching's jumps, interrupts) is not measured that way.
- Crouch use: the fraction of frames playing a clip tagged ``crouch``.
- Time ratio: time to the goal over the optimal time, the ``.scen`` optimal path length in
  metres divided by the walking speed (``walk_speed``).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from motiontree.control.runner import trajectory_collisions

if TYPE_CHECKING:
    from motiontree.graph.build.takes import BuildTake
    from motiontree.motion.clip import ClipSet


@dataclass(frozen=True)
class MetricsConfig:
    """Every default of the per-problem metrics (see the module glossary)."""

    motion_window_s: float = 0.25  # half width of the window the motion direction spans
    moving_mps: float = 0.2  # slower than this is standing
    response_rad: float = math.radians(30.0)  # heading within this of the command: answered
    change_rad: float = math.radians(1.0)  # commands closer than this are the same command
    min_command: float = 1e-6  # shorter world commands are no command
    stall_window_s: float = 5.0  # a held key that moves the root less than
    stall_radius_m: float = 1.0  # this far in that long is a stall
    # Frames after a switch the foot slide is measured over: the playback's blend length
    # (ControlConfig.blend_frames), as graph build measures its transitions.
    slide_frames: int = 6


METRICS_DEFAULTS = MetricsConfig()


def _angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unsigned angles ``(N,)`` in radians between the rows of ``a (N, 2)`` and ``b (N, 2)``."""
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    return np.abs(np.arctan2(cross, dot))


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def frame_dt(trajectory: dict[str, np.ndarray]) -> float:
    """The frame interval of a trajectory in seconds (its median time step; 1/30 s if one row)."""
    t = np.asarray(trajectory["t"], dtype=np.float64)
    return float(np.median(np.diff(t))) if len(t) > 1 else 1.0 / 30.0


def held_mask(trajectory: dict[str, np.ndarray], commands: Sequence[Any] | None = None,
              config: MetricsConfig = METRICS_DEFAULTS) -> np.ndarray:
    """``(N,)`` bool: frames with a key held (see the glossary).

    ``commands``: the run's ``CommandRecord`` list, one per frame (``None``: use the world
    command of the trajectory).
    """
    cmd = np.stack((trajectory["command_x"], trajectory["command_z"]), axis=1).astype(float)
    nonzero = np.hypot(cmd[:, 0], cmd[:, 1]) >= config.min_command
    if commands is None:
        return nonzero
    n = len(cmd)
    if len(commands) < n:
        raise ValueError(f"{len(commands)} command records for {n} trajectory rows")
    keys = np.array([bool(r.keys) or math.hypot(*r.command) >= config.min_command
                     for r in commands[:n]], dtype=bool)
    # A key held in a camera whose world direction is zero is no command for the planner.
    return keys & nonzero


def motion_directions(trajectory: dict[str, np.ndarray],
                      config: MetricsConfig = METRICS_DEFAULTS) -> tuple[np.ndarray, np.ndarray]:
    """Motion direction ``(N, 2)`` (unnormalised ground displacement, metres) and speed ``(N,)``
    (m/s) per frame over the centred window of the glossary."""
    x = np.asarray(trajectory["root_x"], dtype=np.float64)
    z = np.asarray(trajectory["root_z"], dtype=np.float64)
    t = np.asarray(trajectory["t"], dtype=np.float64)
    n = len(t)
    if n < 2:
        return np.zeros((n, 2)), np.zeros(n)
    h = max(1, int(round(config.motion_window_s / frame_dt(trajectory))))
    k = np.arange(n)
    lo, hi = np.maximum(k - h, 0), np.minimum(k + h, n - 1)
    d = np.stack((x[hi] - x[lo], z[hi] - z[lo]), axis=1)
    span = t[hi] - t[lo]
    speed = np.where(span > 0, np.hypot(d[:, 0], d[:, 1]) / np.where(span > 0, span, 1.0), 0.0)
    return d, speed


def command_adherence(trajectory: dict[str, np.ndarray], held: np.ndarray | None = None,
                      config: MetricsConfig = METRICS_DEFAULTS) -> tuple[float, int]:
    """Mean angle in degrees between the held command and the motion direction over held,
    moving frames, and how many frames that is (``nan`` and 0 when there are none)."""
    cmd = np.stack((trajectory["command_x"], trajectory["command_z"]), axis=1).astype(float)
    if held is None:
        held = held_mask(trajectory, None, config)
    d, speed = motion_directions(trajectory, config)
    use = held & (speed >= config.moving_mps)
    if not use.any():
        return math.nan, 0
    ang = _angle_between(cmd[use], d[use])
    return float(np.degrees(ang.mean())), int(use.sum())


@dataclass(frozen=True)
class Latencies:
    """Response latencies of a run and what goes with them (see the glossary)."""

    change_frames: np.ndarray  # (M,) int64 frames where the command changed
    latency_s: np.ndarray  # (M,) float64 seconds, nan where unanswered (turn latency)
    # (M,) float64 seconds until the played motion changed, nan where it did not in time.
    decision_s: np.ndarray | None = None
    overshoot_m: np.ndarray | None = None  # (M,) float64 metres, nan where unanswered

    @property
    def changes(self) -> int:
        return int(len(self.change_frames))

    @property
    def answered(self) -> int:
        return int(np.count_nonzero(np.isfinite(self.latency_s)))

    @property
    def median_s(self) -> float:
        return _finite_median(self.latency_s)

    @property
    def decision_median_s(self) -> float:
        return _finite_median(self.decision_s)

    @property
    def overshoot_median_m(self) -> float:
        return _finite_median(self.overshoot_m)


def _finite_median(v: np.ndarray | None) -> float:
    if v is None:
        return math.nan
    ok = v[np.isfinite(v)]
    return float(np.median(ok)) if len(ok) else math.nan


def base_motion(name: str) -> str:
    """The clip a (segment) clip name plays: ``walk@12`` and ``walk@6<idle@3`` are ``walk``."""
    return name.split("<", 1)[0].split("@", 1)[0]


def _ground(trajectory: dict[str, np.ndarray], k: int, stop: int) -> np.ndarray:
    """Root ground positions ``(n, 2)`` (x, z) of frames ``k`` to ``stop - 1``, relative to
    frame ``k``'s."""
    xz = np.stack((np.asarray(trajectory["root_x"][k:stop], dtype=np.float64),
                   np.asarray(trajectory["root_z"][k:stop], dtype=np.float64)), axis=1)
    return xz - xz[0]


def overshoot_along(trajectory: dict[str, np.ndarray], k: int, stop: int) -> float:
    """How far (metres, >= 0) the root goes along its heading at frame ``k`` over frames ``k`` to
    ``stop - 1``."""
    h = float(trajectory["heading"][k])
    along = _ground(trajectory, k, max(stop, k + 1)) @ np.array([math.sin(h), math.cos(h)])
    return float(max(0.0, along.max()))


def lateral_offset(trajectory: dict[str, np.ndarray], k: int, stop: int,
                   direction: Sequence[float]) -> float:
    """The largest distance (metres) of the root from the line through its frame-``k`` position
    along world ``direction (2,)`` (x, z), over frames ``k`` to ``stop - 1``; 0 for no direction."""
    d = np.asarray(direction, dtype=np.float64).reshape(2)
    n = math.hypot(d[0], d[1])
    if n == 0.0:
        return 0.0
    rel = _ground(trajectory, k, max(stop, k + 1))
    return float(np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max() / n)


def response_latencies(trajectory: dict[str, np.ndarray], held: np.ndarray | None = None,
                       config: MetricsConfig = METRICS_DEFAULTS) -> Latencies:
    """Every command change of a run, its response (turn) and decision latencies and its
    overshoot (see the glossary)."""
    t = np.asarray(trajectory["t"], dtype=np.float64)
    heading = np.asarray(trajectory["heading"], dtype=np.float64)
    cmd = np.stack((trajectory["command_x"], trajectory["command_z"]), axis=1).astype(float)
    if held is None:
        held = held_mask(trajectory, None, config)
    n = len(t)
    if n == 0:
        return Latencies(np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), np.zeros(0))
    same_as_prev = np.zeros(n, dtype=bool)
    if n > 1:
        both = held[1:] & held[:-1]
        ang = _angle_between(cmd[1:], cmd[:-1])
        same_as_prev[1:] = both & (ang <= config.change_rad)
    cmd_heading = np.arctan2(cmd[:, 0], cmd[:, 1])
    off = np.abs(_wrap(heading - cmd_heading)) > config.response_rad
    changes = np.flatnonzero(held & ~same_as_prev & off)
    lat = np.full(len(changes), math.nan)
    dec = np.full(len(changes), math.nan)
    over = np.full(len(changes), math.nan)
    switches = transition_frames(trajectory["clip"])
    for i, k in enumerate(changes.tolist()):
        # The command lasts while each next frame holds the same command.
        end = k + 1
        while end < n and same_as_prev[end]:
            end += 1
        err = np.abs(_wrap(heading[k:end] - cmd_heading[k]))
        hit = np.flatnonzero(err <= config.response_rad)
        if len(hit):
            lat[i] = t[k + int(hit[0])] - t[k]
            over[i] = overshoot_along(trajectory, k, k + int(hit[0]) + 1)
        j = switches[np.searchsorted(switches, k, side="right"):]
        if len(j) and j[0] < end:
            dec[i] = t[j[0]] - t[k]
    return Latencies(changes.astype(np.int64), lat, dec, over)


# --- Foot slide per transition ----------------------------------------------------------------


@dataclass(frozen=True)
class FootContacts:
    """The joints foot slide watches and the heights below which each counts as planted."""

    feet: np.ndarray  # (k,) int64 joint indices
    contact_y: np.ndarray  # (k,) float64 metres


@dataclass(frozen=True)
class _Frames:
    """Joint positions standing in for a take where ``graph.build.footslide`` reads one."""

    positions: np.ndarray  # (F, J, 3) float64, metres
    first: int = 0


def foot_contacts(clipset: ClipSet) -> FootContacts:
    """Feet and contact heights over every frame of the clip set's clips, found as ``graph
    build`` finds them over its takes (``foot_joints``, ``contact_heights``)."""
    from motiontree.graph.build.footslide import contact_heights, foot_joints

    takes = cast("list[BuildTake]", [_Frames(np.asarray(c.positions, dtype=np.float64))
                                     for c in clipset.clips])
    feet = foot_joints(takes)
    return FootContacts(feet, np.asarray(contact_heights(takes, feet), dtype=np.float64))


def transition_frames(clips: Sequence[str] | np.ndarray, clip_time: np.ndarray | None = None,
                      hold: np.ndarray | None = None, n_frames: dict[str, int] | None = None,
                      advance: float = 1.0) -> np.ndarray:
    """Frames ``(M,)`` int64 where a transition shows (see the glossary).

    With ``clip_time (N,)`` (each frame's clip time in clip frames, ``FrameState.clip_time``),
    ``hold (N,)`` bool and ``n_frames`` (frames per clip name) a jump inside one clip counts too:
    a frame of the same clip whose clock did not move on by ``advance`` clip frames (nor wrap
    round from the clip's end to its start), outside holds.
    """
    names = [str(c) for c in clips]
    out = []
    for k in range(1, len(names)):
        if names[k] != names[k - 1]:
            if base_motion(names[k]) != base_motion(names[k - 1]) or "<" in names[k]:
                out.append(k)
            continue
        if clip_time is None or (hold is not None and (hold[k] or hold[k - 1])):
            continue
        expected = float(clip_time[k - 1]) + advance
        if abs(float(clip_time[k]) - expected) <= 0.5:
            continue
        size = (n_frames or {}).get(names[k])
        if size is not None and abs(float(clip_time[k]) - (expected - size)) <= 0.5:
            continue
        out.append(k)
    return np.array(out, dtype=np.int64)


def shown_slides(joints: np.ndarray, frames: np.ndarray, contacts: FootContacts,
                 config: MetricsConfig = METRICS_DEFAULTS) -> np.ndarray:
    """Foot slide ``(M,)`` metres of the transitions at ``frames (M,)`` from the joint positions
    shown, ``joints (N, J, 3)`` float64 world metres, one row per trajectory frame."""
    from motiontree.graph.build.footslide import foot_slide

    out = np.empty(len(frames))
    for i, k in enumerate(np.asarray(frames, dtype=np.int64).tolist()):
        p = joints[max(k - 1, 0): k + config.slide_frames + 1]
        out[i] = foot_slide(p, contacts.feet, contacts.contact_y)
    return out


def clip_slides(trajectory: dict[str, np.ndarray], clipset: ClipSet, contacts: FootContacts,
                cache: dict[tuple[str, ...], float] | None = None,
                config: MetricsConfig = METRICS_DEFAULTS, baked: bool = False) -> np.ndarray:
    """Foot slide ``(M,)`` metres of every transition of ``transition_frames``, recomputed from
    the clip frames (see the glossary); nan for a switch after the old clip played less than
    its length. ``cache`` keeps the slide of each (old, new) clip pair between calls.
    ``baked``: the clips are a baked graph's (``MotionGraph.baked``, a graph in segments), whose
    transition segments hold the blend already and are played as they are: the new clip's
    frames follow the old one's last frame unchanged, with nothing blended again."""
    from motiontree.graph.build.blending import blend_positions
    from motiontree.graph.build.footslide import foot_slide
    from motiontree.motion.clip import pose_compose, to_world

    clips = [str(c) for c in trajectory["clip"]]
    frames = transition_frames(clips)
    index = {n: i for i, n in enumerate(clipset.names)}
    played = clipset.fps * frame_dt(trajectory)  # clip frames per trajectory frame
    cache = {} if cache is None else cache
    out = np.full(len(frames), math.nan)
    for i, k in enumerate(frames.tolist()):
        a, b = clips[k - 1], clips[k]
        ia, ib = index.get(a), index.get(b)
        if ia is None or ib is None:
            continue
        start = k - 1
        while start > 0 and clips[start - 1] == a:
            start -= 1
        # Shown for less than its length (a clip frame of slack for the carried remainder):
        # left early or entered late, which the clip frames alone cannot redraw.
        if (k - start) * played < int(clipset.n_frames[ia]) - 1.5:
            continue
        ca = clipset.clips[ia]
        if baked:
            # The new segment and, while the window is longer, the ones that followed it.
            after = [ib]
            have = int(clipset.n_frames[ib])
            j = k
            while have < config.slide_frames + 1:
                while j < len(clips) and clips[j] == clipset.names[after[-1]]:
                    j += 1
                if j >= len(clips) or clips[j] not in index:
                    break
                after.append(index[clips[j]])
                have += int(clipset.n_frames[after[-1]])
            key: tuple[str, ...] = (a, *(str(clipset.names[c]) for c in after))
            if key not in cache:
                parts = [ca.positions[-1:].astype(np.float64)]
                pose = np.asarray(ca.end_pose, dtype=np.float64)
                for c in after:
                    parts.append(to_world(clipset.clips[c].positions.astype(np.float64), pose))
                    pose = pose_compose(pose, np.asarray(clipset.clips[c].end_pose))
                p = np.concatenate(parts)[: config.slide_frames + 2]
                cache[key] = foot_slide(p, contacts.feet, contacts.contact_y)
        else:
            key = (a, b)
            if key not in cache:
                p = blend_positions(ca, clipset.clips[ib], config.slide_frames)
                cache[key] = foot_slide(p, contacts.feet, contacts.contact_y)
        out[i] = cache[key]
    return out


def time_to_goal(trajectory: dict[str, np.ndarray], goal: Sequence[float]) -> float | None:
    """Time (seconds) of the first frame whose root is inside the goal circle ``(x, z, r)``
    (rim included), or ``None``."""
    d = np.hypot(np.asarray(trajectory["root_x"]) - goal[0],
                 np.asarray(trajectory["root_z"]) - goal[1])
    inside = np.flatnonzero(d <= goal[2])
    return float(trajectory["t"][inside[0]]) if len(inside) else None


def crouch_fraction(trajectory: dict[str, np.ndarray], crouch_clips: Collection[str]) -> float:
    """Fraction of frames playing one of ``crouch_clips`` (clip names); 0 for no frames."""
    clips = trajectory["clip"]
    if len(clips) == 0:
        return 0.0
    crouch = set(crouch_clips)
    return float(np.mean([c in crouch for c in clips]))


def crouch_clip_names(clipset: Any) -> frozenset[str]:
    """Names of the clips tagged ``crouch`` in a clip set."""
    return frozenset(c.name for c in clipset.clips if "crouch" in c.tags)


def walk_speed(clipset: Any) -> tuple[float, str]:
    """The graph's walking speed in m/s and the clip it is taken from.

    The walk clip is the fastest clip tagged ``walk`` and none of ``turn``, ``crouch``,
    ``start``, ``stop``, ``back``; without one, the fastest clip that turns less than 5
    degrees. Speed is the clip's ground displacement over its duration.
    """
    ep = np.asarray(clipset.end_pose, dtype=np.float64)
    dur = np.asarray(clipset.n_frames, dtype=np.float64) / float(clipset.fps)
    speed = np.hypot(ep[:, 0], ep[:, 1]) / dur
    excluded = {"turn", "crouch", "start", "stop", "back"}
    cands = [i for i, c in enumerate(clipset.clips) if "walk" in c.tags and not c.tags & excluded]
    if not cands:
        cands = [i for i in range(len(speed)) if abs(ep[i, 2]) < math.radians(5.0)]
    if not cands:
        cands = list(range(len(speed)))
    best = max(cands, key=lambda i: (speed[i], -i))
    return float(speed[best]), str(clipset.names[best])


def stalled_seconds(trajectory: dict[str, np.ndarray], held: np.ndarray,
                    config: MetricsConfig = METRICS_DEFAULTS) -> float:
    """Seconds of stalled frames (see the module glossary)."""
    n = len(trajectory["t"])
    if n < 2:
        return 0.0
    dt = frame_dt(trajectory)
    w = int(round(config.stall_window_s / dt))
    if w < 1 or n <= w:
        return 0.0
    x = trajectory["root_x"]
    z = trajectory["root_z"]
    near = np.hypot(x[w:] - x[:-w], z[w:] - z[:-w]) < config.stall_radius_m
    # Held on every frame of the window: a run of held frames at least w + 1 long ends here.
    run = np.zeros(n, dtype=np.int64)
    for k in range(n):
        run[k] = (run[k - 1] + 1 if k else 1) if held[k] else 0
    return float(np.sum(near & (run[w:] > w)) * dt)


def problem_metrics(
    trajectory: dict[str, np.ndarray],
    commands: Sequence[Any] | None,
    *,
    goal: Sequence[float],
    boxes: np.ndarray,
    bounds: np.ndarray,
    optimal_m: float,
    walk_speed_mps: float,
    crouch_clips: Collection[str],
    config: MetricsConfig = METRICS_DEFAULTS,
    clipset: ClipSet | None = None,
    contacts: FootContacts | None = None,
    slide_cache: dict[tuple[str, ...], float] | None = None,
    baked: bool = False,
) -> dict[str, Any]:
    """Every metric of one run as a flat dict (keys as the columns of ``results.csv``).

    ``goal``: ``(x, z, radius)``; ``optimal_m``: the optimal path length in metres.
    ``clipset`` (with its ``contacts``, found when not given, and a ``slide_cache`` kept
    between runs): the run's clips, for the foot slide per transition (nan without);
    ``baked``: they are a baked graph's (``clip_slides``).
    """
    n = len(trajectory["t"])
    sim_s = float(trajectory["t"][-1]) if n else 0.0
    held = held_mask(trajectory, commands, config)
    reached_t = time_to_goal(trajectory, goal)
    optimal_s = optimal_m / walk_speed_mps if walk_speed_mps > 0 else math.nan
    ratio = reached_t / optimal_s if reached_t is not None and optimal_s > 0 else math.nan
    stops = int(np.sum(trajectory["forced_stop"])) if n else 0
    hit, out = trajectory_collisions(trajectory, boxes, bounds)
    adherence, adherence_n = command_adherence(trajectory, held, config)
    lat = response_latencies(trajectory, held, config)
    slides = np.zeros(0)
    if clipset is not None:
        feet = contacts if contacts is not None else foot_contacts(clipset)
        slides = clip_slides(trajectory, clipset, feet, slide_cache, config, baked)
        slides = 100.0 * slides[np.isfinite(slides)]
    return {
        "reached": reached_t is not None,
        "time_to_goal_s": reached_t if reached_t is not None else math.nan,
        "optimal_time_s": optimal_s,
        "time_ratio": ratio,
        "sim_s": sim_s,
        "forced_stops": stops,
        "stops_per_min": stops / (sim_s / 60.0) if sim_s > 0 else 0.0,
        "hold_frames": int(np.sum(trajectory["hold"])) if n else 0,
        "collision_frames": int(hit.sum()),
        "out_of_bounds_frames": int(out.sum()),
        "adherence_deg": adherence,
        "adherence_frames": adherence_n,
        "latency_median_s": lat.median_s,
        "decision_median_s": lat.decision_median_s,
        "overshoot_median_m": lat.overshoot_median_m,
        "slide_cm": float(slides.mean()) if len(slides) else math.nan,
        "slide_max_cm": float(slides.max()) if len(slides) else math.nan,
        "slide_transitions": int(len(slides)),
        "command_changes": lat.changes,
        "changes_answered": lat.answered,
        "crouch_frac": crouch_fraction(trajectory, crouch_clips),
        "stalled_s": stalled_seconds(trajectory, held, config),
    }
