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
- Crouch use: the fraction of frames playing a clip tagged ``crouch``.
- Time ratio: time to the goal over the optimal time, the ``.scen`` optimal path length in
  metres divided by the walking speed (``walk_speed``).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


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
    """Response latencies of a run (see the glossary)."""

    change_frames: np.ndarray  # (M,) int64 frames where the command changed
    latency_s: np.ndarray  # (M,) float64 seconds, nan where unanswered

    @property
    def changes(self) -> int:
        return int(len(self.change_frames))

    @property
    def answered(self) -> int:
        return int(np.count_nonzero(np.isfinite(self.latency_s)))

    @property
    def median_s(self) -> float:
        ok = self.latency_s[np.isfinite(self.latency_s)]
        return float(np.median(ok)) if len(ok) else math.nan


def response_latencies(trajectory: dict[str, np.ndarray], held: np.ndarray | None = None,
                       config: MetricsConfig = METRICS_DEFAULTS) -> Latencies:
    """Every command change of a run and its response latency (see the glossary)."""
    t = np.asarray(trajectory["t"], dtype=np.float64)
    heading = np.asarray(trajectory["heading"], dtype=np.float64)
    cmd = np.stack((trajectory["command_x"], trajectory["command_z"]), axis=1).astype(float)
    if held is None:
        held = held_mask(trajectory, None, config)
    n = len(t)
    if n == 0:
        return Latencies(np.zeros(0, dtype=np.int64), np.zeros(0))
    same_as_prev = np.zeros(n, dtype=bool)
    if n > 1:
        both = held[1:] & held[:-1]
        ang = _angle_between(cmd[1:], cmd[:-1])
        same_as_prev[1:] = both & (ang <= config.change_rad)
    cmd_heading = np.arctan2(cmd[:, 0], cmd[:, 1])
    off = np.abs(_wrap(heading - cmd_heading)) > config.response_rad
    changes = np.flatnonzero(held & ~same_as_prev & off)
    lat = np.full(len(changes), math.nan)
    for i, k in enumerate(changes.tolist()):
        # The command lasts while each next frame holds the same command.
        end = k + 1
        while end < n and same_as_prev[end]:
            end += 1
        err = np.abs(_wrap(heading[k:end] - cmd_heading[k]))
        hit = np.flatnonzero(err <= config.response_rad)
        if len(hit):
            lat[i] = t[k + int(hit[0])] - t[k]
    return Latencies(changes.astype(np.int64), lat)


def collision_frames(trajectory: dict[str, np.ndarray], boxes: np.ndarray,
                     bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(N,)`` bool frames whose avatar AABB overlaps an obstacle, and ``(N,)`` bool frames
    whose AABB leaves the floor ``bounds (4,) = (minx, minz, maxx, maxz)``.

    ``boxes (B, 6)`` metres. Overlap uses open intervals: touching faces are free.
    """
    lo = np.stack([trajectory[f"aabb_min_{a}"] for a in "xyz"], axis=1).astype(np.float64)
    hi = np.stack([trajectory[f"aabb_max_{a}"] for a in "xyz"], axis=1).astype(np.float64)
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    hit = np.zeros(len(lo), dtype=bool)
    if len(b):
        # Chunks keep the (rows, boxes, 3) comparison to a few million entries.
        rows = max(1, 1_000_000 // len(b))
        for r in range(0, len(lo), rows):
            a0, a1 = lo[r : r + rows, None, :], hi[r : r + rows, None, :]
            inter = (a0 < b[None, :, 3:]) & (b[None, :, :3] < a1)
            hit[r : r + rows] = np.any(np.all(inter, axis=2), axis=1)
    bd = np.asarray(bounds, dtype=np.float64).reshape(4)
    out = (lo[:, 0] < bd[0]) | (lo[:, 2] < bd[1]) | (hi[:, 0] > bd[2]) | (hi[:, 2] > bd[3])
    return hit, out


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
) -> dict[str, Any]:
    """Every metric of one run as a flat dict (keys as the columns of ``results.csv``).

    ``goal``: ``(x, z, radius)``; ``optimal_m``: the optimal path length in metres.
    """
    n = len(trajectory["t"])
    sim_s = float(trajectory["t"][-1]) if n else 0.0
    held = held_mask(trajectory, commands, config)
    reached_t = time_to_goal(trajectory, goal)
    optimal_s = optimal_m / walk_speed_mps if walk_speed_mps > 0 else math.nan
    ratio = reached_t / optimal_s if reached_t is not None and optimal_s > 0 else math.nan
    stops = int(np.sum(trajectory["forced_stop"])) if n else 0
    hit, out = collision_frames(trajectory, boxes, bounds)
    adherence, adherence_n = command_adherence(trajectory, held, config)
    lat = response_latencies(trajectory, held, config)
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
        "command_changes": lat.changes,
        "changes_answered": lat.answered,
        "crouch_frac": crouch_fraction(trajectory, crouch_clips),
        "stalled_s": stalled_seconds(trajectory, held, config),
    }
