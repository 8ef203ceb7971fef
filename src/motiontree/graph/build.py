"""Build a motion graph from raw BVH takes, after Kovar, Gleicher and Pighin ("Motion
Graphs", SIGGRAPH 2002): find frames whose poses are close, cut the takes there into clips,
join the clips by blended transitions and keep the largest strongly connected component.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians (degrees only in the spec and the
  summary). Heading 0 faces +Z; positive turns toward +X, the avatar's left.
- Take: one BVH file read in metres at the build's ``fps``. Build frames count frames at that
  rate; the spec written counts the file's own frames (``frames = [a, b]``).
- Candidate: frames ``(take A, i)`` and ``(take B, j)`` whose windows are a local minimum of the
  pose distance (``posedist``) below ``threshold_m``. It stands for two transitions, A at i to B
  at j and back: the window distance is symmetric.
- Cut: a build frame of a take where one clip ends (its end frame) and the next starts.
  Transition ``(A, i) -> (B, j)`` goes from the clip of A ending at cut ``i`` to the clip of B
  starting at cut ``j``. Cuts of one take lie at least ``min_clip_s`` apart and from the take's
  first and last frames, so every clip lasts at least that long.
- Edges: each clip to the next clip of its take (the take plays on), and the transitions, which
  the player blends over ``blend_s`` (``control.playback``: the new clip starts at the old
  clip's end pose on the ground, and the difference in root height and in every joint's
  rotation, the root's taken relative to its heading, fades out by slerp over the blend).
- Foot slide: feet are the joints whose median height is below ``foot_height_m``; a foot is
  planted in a frame when it is within ``contact_m`` of its lowest height. The slide of a run of
  frames is, for the foot that slides most, its horizontal travel between consecutive frames in
  which it is planted, metres.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from motiontree.errors import InputError
from motiontree.graph.model import MotionGraph, Problem
from motiontree.graph.posedist import (
    WindowFeatures,
    local_minima,
    pair_distances,
    window_features,
    window_weights,
)
from motiontree.graph.spec import ClipSpec, GraphSpec, Take, TransitionSpec, build_graph
from motiontree.motion.clip import Clip
from motiontree.motion.inertialize import Inertializer, angular_velocity
from motiontree.motion.quat import quat_about_axis, quat_conj, quat_mul
from motiontree.motion.skeleton import forward_kinematics


@dataclass(frozen=True)
class BuildConfig:
    """Every default of ``motiontree graph build``."""

    fps: float = 30.0  # every take is resampled to this rate
    scale: str | float = "auto"  # metres per BVH unit, or "auto" (from the performer's height)
    # Pose distance window; about a quarter second compares how the bodies move, not only
    # where the joints are (8 frames at 30 fps).
    window_s: float = 0.25
    # Window frames are taken at most this often (every 4th frame at 120 fps): frames closer in
    # time add cost, not information.
    window_hz: float = 30.0
    # Largest window distance (RMS over joints and window frames, metres) for a transition.
    # Walking frames of different CMU takes at the same gait phase are 0.01-0.03 m apart,
    # frames half a stride apart about 0.2 m; 0.06 m joins walks at matching phases, also
    # while one of them turns gently, which a graph needs to steer.
    threshold_m: float = 0.06
    # A cell of the distance matrix is a local minimum within this many frames each way.
    minima_radius_s: float = 0.1
    # Shortest clip; cuts of one take lie at least this far apart. About a step: long enough
    # for the planner's tree to look seconds ahead, short enough to change course every step.
    min_clip_s: float = 0.4
    blend_s: float = 0.2  # blend length of the transitions
    # Transitions whose blend slides a planted foot further than this are dropped.
    max_slide_m: float = 0.08
    foot_height_m: float = 0.2  # joints whose median height is below this are feet
    contact_m: float = 0.015  # a foot within this of its lowest height is planted
    # Automatic tags from the root's ground speed (m/s) and the clip's turn.
    idle_speed: float = 0.2  # a clip slower than this on average stays put: idle, stay
    stop_end_speed: float = 0.25  # ... a clip that moves and ends slower than this: stop
    edge_s: float = 0.2  # speeds at a clip's start and end are averaged over this long
    run_speed: float = 2.0  # faster than this on average: run (else walk)
    turn_tag_deg: float = 20.0  # turning further than this: turn, and left or right
    # The summary warns when no clip turns at least this far to one side.
    turn_warn_deg: float = 15.0
    histogram_bin_deg: float = 15.0


BUILD_DEFAULTS = BuildConfig()


@dataclass(frozen=True, eq=False)
class BuildTake:
    """One take of a build."""

    path: Path  # resolved
    name: str  # unique short name, used in clip names
    take: Take  # metres, at the build's fps
    first: int  # first usable build frame (1 after a converter's T-pose)
    positions: np.ndarray  # (F, J, 3) float64 world joint positions, metres

    @property
    def n_frames(self) -> int:
        return self.take.motion.n_frames

    def file_frame(self, k: int) -> int:
        """The file frame of build frame ``k``."""
        return round(k * self.take.file_fps / self.take.motion.fps)

    def build_frame(self, a: int) -> int:
        """The build frame the spec loader maps file frame ``a`` to."""
        return min(round(a * self.take.motion.fps / self.take.file_fps), self.n_frames - 1)

    def representable(self) -> np.ndarray:
        """``(F,)`` bool: build frames a spec can name exactly (all of them unless the take is
        upsampled)."""
        k = np.arange(self.n_frames)
        back = np.array([self.build_frame(self.file_frame(int(i))) for i in k])
        ok = back == k
        ok &= np.array([self.file_frame(int(i)) < self.take.file_frames for i in k])
        return ok


@dataclass(frozen=True)
class ClipPlan:
    """A clip to be: build frames ``start .. end - 1`` of take ``take``, end pose at ``end``."""

    take: int
    start: int
    end: int
    name: str
    tags: tuple[str, ...] = ()


@dataclass(frozen=True)
class EdgePlan:
    """An edge between clip plans: ``kind`` is ``"continue"`` (the take plays on) or
    ``"transition"`` (a cut to another place)."""

    source: int
    target: int
    kind: str
    distance_m: float = 0.0  # window distance at the cut (0 for a continuation)
    slide_m: float = 0.0  # foot slide over the blend (see the module glossary)


@dataclass(frozen=True, eq=False)
class GraphBuild:
    """What a build found and made; ``graph`` and ``spec`` hold the kept clips only."""

    config: BuildConfig
    takes: tuple[BuildTake, ...]
    scale: float  # metres per file unit
    scale_note: str  # how the scale was chosen
    frames_in: int  # build frames over all takes
    candidates: int  # local minima below the threshold
    clips: tuple[ClipPlan, ...]  # every clip cut, before pruning
    edges: tuple[EdgePlan, ...]  # every edge made, before pruning
    slide_dropped: int  # transitions left out for sliding a foot too far
    kept: np.ndarray  # (K,) int64 indices into ``clips`` of the largest SCC
    kept_clips: tuple[ClipPlan, ...]  # the clips written, in the spec's order
    kept_edges: tuple[EdgePlan, ...]  # the edges written, between ``kept_clips`` indices
    dropped: tuple[tuple[str, str], ...]  # (clip name, why) for every clip not kept
    unused_frames: int  # build frames no clip plays (short take ends, T-poses, last frames)
    graph: MotionGraph
    spec: GraphSpec
    problems: tuple[Problem, ...]  # validation of the kept graph (none when sound)
    timings_s: dict[str, float] = field(default_factory=dict)
    take_slide_m: float = 0.0  # median foot slide of the takes over runs as long as a blend


# ------------------------------------------------------------------------------- takes


def _skeleton_difference(
    names_a: Sequence[str], parents_a: np.ndarray, names_b: Sequence[str], parents_b: np.ndarray
) -> str:
    if len(names_a) != len(names_b):
        return f"{len(names_a)} joints, not {len(names_b)}"
    for j, (x, y) in enumerate(zip(names_a, names_b, strict=True)):
        if x != y:
            return f"joint {j} is {x!r}, not {y!r}"
    j = int(np.flatnonzero(np.asarray(parents_a) != np.asarray(parents_b))[0])

    def parent(p: int) -> str:
        return "no parent" if p < 0 else repr(names_a[p])

    mine, theirs = parent(int(parents_a[j])), parent(int(parents_b[j]))
    return f"joint {names_a[j]!r} hangs from {mine}, not {theirs}"


def read_takes(
    paths: Sequence[str | Path], config: BuildConfig = BUILD_DEFAULTS
) -> tuple[list[BuildTake], float, str]:
    """Read the takes at ``config.fps`` in metres; returns them, the scale (metres per file
    unit) and a note on how it was chosen.

    With ``scale = "auto"`` each take's unit is detected from the performer's height and the
    most common unit is used for all (they share a skeleton). Raises ``InputError`` for a file
    that cannot be read, no files, the same file twice, or a take whose skeleton (joint names
    and hierarchy) differs from the first take's: one line naming the file and the difference.
    """
    from motiontree.graph.spec import read_take
    from motiontree.motion import units

    if not paths:
        raise InputError("graph build needs at least one BVH take")
    raw: list[tuple[Path, str, Take]] = []
    seen: dict[Path, str] = {}
    for p in paths:
        shown = str(p)
        path = Path(p)
        if not path.is_file():
            raise InputError("no such BVH file", path=shown)
        resolved = path.resolve()
        if resolved in seen:
            raise InputError(f"the same take is given twice (also as {seen[resolved]})", shown)
        seen[resolved] = shown
        raw.append((resolved, shown, read_take(resolved, 1.0, config.fps)))
    _, ref_shown, ref = raw[0]
    ref_m = ref.motion
    for _, shown, take in raw[1:]:
        m = take.motion
        if list(m.joint_names) != list(ref_m.joint_names) or not np.array_equal(
            m.parents, ref_m.parents
        ):
            diff = _skeleton_difference(m.joint_names, m.parents, ref_m.joint_names, ref_m.parents)
            raise InputError(
                f"skeleton differs from the first take {ref_shown} ({diff}); all takes of one "
                "build must share a skeleton",
                path=shown,
            )
    if config.scale == "auto":
        guesses = [units.detect_units(t.motion) for _, _, t in raw]
        counts = Counter((g.name, g.scale) for g in guesses)
        (unit, scale), n = counts.most_common(1)[0]
        note = f"detected: {unit} ({scale:g} m per unit)"
        if n < len(guesses):
            note += f", the unit of {n} of {len(guesses)} takes"
    else:
        scale = float(config.scale)
        if not (math.isfinite(scale) and scale > 0.0):
            raise InputError(f"--scale must be 'auto' or a positive number, got {config.scale}")
        note = f"given: {scale:g} m per unit"

    takes: list[BuildTake] = []
    used: Counter[str] = Counter()
    for path, _, take in raw:
        metres = Take(take.motion.scaled(scale), take.file_frames, take.file_fps, take.tpose)
        stem = path.stem
        used[stem] += 1
        name = stem if used[stem] == 1 else f"{stem}_{used[stem]}"
        takes.append(
            BuildTake(
                path=path,
                name=name,
                take=metres,
                first=1 if take.tpose else 0,
                positions=metres.motion.world_positions(),
            )
        )
    return takes, scale, note


# -------------------------------------------------------------------------- candidates


@dataclass(frozen=True, eq=False)
class Candidates:
    """Candidate frame pairs, one row each way (see the module glossary), best first."""

    take_a: np.ndarray  # (n,) int64
    frame_a: np.ndarray  # (n,) int64 build frames
    take_b: np.ndarray  # (n,) int64
    frame_b: np.ndarray  # (n,) int64
    distance_m: np.ndarray  # (n,) float64
    pairs: int  # distinct candidates (a pair and its mirror count once)


def take_windows(takes: Sequence[BuildTake], config: BuildConfig) -> list[WindowFeatures]:
    """Each take's pose-distance windows (``posedist.window_features``)."""
    step = max(1, round(config.fps / config.window_hz))
    n_window = max(2, round(config.window_s * config.fps / step))
    w = window_weights(n_window, np.ones(takes[0].positions.shape[1]))
    return [window_features(t.positions, n_window, w, t.first, step) for t in takes]


def find_candidates(
    takes: Sequence[BuildTake],
    config: BuildConfig = BUILD_DEFAULTS,
    windows: Sequence[WindowFeatures] | None = None,
) -> Candidates:
    """Local minima of the pose distance below the threshold, over every pair of takes
    (a take with itself included, leaving out frames closer than a minimum clip)."""
    feats = take_windows(takes, config) if windows is None else windows
    radius = max(1, round(config.minima_radius_s * config.fps))
    min_gap = max(1, round(config.min_clip_s * config.fps))
    rows: list[tuple[np.ndarray, ...]] = []
    pairs = 0
    for a in range(len(takes)):
        for b in range(a, len(takes)):
            fa, fb = feats[a], feats[b]
            if len(fa.frame) == 0 or len(fb.frame) == 0:
                continue
            ia, ib, d = local_minima(
                fa, fb, config.threshold_m, radius, min_gap=min_gap if a == b else None
            )
            if a == b:
                # The matrix is symmetric: each candidate appears with its mirror already.
                pairs += int(np.sum(ia < ib))
                rows.append(
                    (np.full(len(ia), a), fa.frame[ia], np.full(len(ia), b), fb.frame[ib], d)
                )
            else:
                pairs += len(ia)
                rows.append(
                    (np.full(len(ia), a), fa.frame[ia], np.full(len(ia), b), fb.frame[ib], d)
                )
                rows.append(
                    (np.full(len(ia), b), fb.frame[ib], np.full(len(ia), a), fa.frame[ia], d)
                )
    if not rows:
        z = np.zeros(0, dtype=np.int64)
        return Candidates(z, z, z, z, np.zeros(0), 0)
    cols = [np.concatenate([r[k] for r in rows]) for k in range(5)]
    order = np.lexsort((cols[3], cols[2], cols[1], cols[0], cols[4]))
    ta, fa_, tb, fb_, dist = (c[order] for c in cols)
    return Candidates(
        ta.astype(np.int64),
        fa_.astype(np.int64),
        tb.astype(np.int64),
        fb_.astype(np.int64),
        dist.astype(np.float64),
        pairs,
    )


# ------------------------------------------------------------------------------ cutting


def cut_takes(
    takes: Sequence[BuildTake],
    candidates: Candidates,
    windows: Sequence[WindowFeatures],
    config: BuildConfig = BUILD_DEFAULTS,
) -> tuple[list[list[int]], list[tuple[int, int, int, int, float]]]:
    """Choose the cuts of every take and the transitions between them.

    The cuts are chosen among the candidates' frames, one at a time: next is the frame that
    matches most of the cuts already made (window distance below the threshold), then the one
    that takes part in most candidates, then the one matching them most closely; a cut must lie
    at least ``min_clip_s`` from the other cuts of its take and be a frame the spec can name
    (near a take's ends it may leave a piece too short for a clip, which the build leaves
    out). Matching the cuts made, rather than taking each candidate on its own, lines the cuts
    of all takes up at the same few poses (the same gait phases of a walk), so that most cuts
    join most others. Every pair of cuts whose windows match becomes a transition; cuts that
    join nothing are dropped again. Returns the sorted cuts of each take and the transitions
    ``(take a, cut i, take b, cut j, distance)``, both ways round.
    """
    min_len = max(1, round(config.min_clip_s * config.fps))
    row_of = [{int(f): r for r, f in enumerate(w.frame)} for w in windows]
    allowed = [t.representable() for t in takes]
    degree = Counter(zip(candidates.take_a.tolist(), candidates.frame_a.tolist(), strict=True))
    ends = [(t, k) for (t, k) in sorted(degree) if allowed[t][k] and k in row_of[t]]
    n = len(ends)
    if n == 0:
        return [[] for _ in takes], []
    e_take = np.array([t for t, _ in ends], dtype=np.int64)
    e_frame = np.array([k for _, k in ends], dtype=np.int64)
    e_row = np.array([row_of[t][k] for t, k in ends], dtype=np.int64)
    potential = np.array([degree[e] for e in ends], dtype=np.float64)
    score = np.zeros(n)
    closeness = np.zeros(n)  # summed (threshold - distance) to matching cuts: a tie-break
    free = np.ones(n, dtype=bool)
    chosen: list[int] = []

    def distances_to(e: int) -> np.ndarray:
        d = np.full(n, np.inf)
        t, r = int(e_take[e]), int(e_row[e])
        for u in range(len(takes)):
            sel = np.flatnonzero(e_take == u)
            if len(sel):
                d[sel] = pair_distances(windows[t], np.full(len(sel), r), windows[u], e_row[sel])
        return d

    dist_rows: list[np.ndarray] = []
    while free.any():
        cand = np.flatnonzero(free)
        e = int(cand[np.lexsort((closeness[cand], potential[cand], score[cand]))[-1]])
        chosen.append(e)
        d = distances_to(e)
        same = e_take == e_take[e]
        near = same & (np.abs(e_frame - e_frame[e]) < min_len)
        d[near] = np.inf
        free &= ~near
        match = d < config.threshold_m
        score += match
        closeness += np.where(match, config.threshold_m - d, 0.0)
        dist_rows.append(d)

    out: list[tuple[int, int, int, int, float]] = []
    chosen_arr = np.array(chosen, dtype=np.int64)
    for c, d in zip(chosen, dist_rows, strict=True):
        for o in chosen_arr[d[chosen_arr] < config.threshold_m]:
            out.append(
                (int(e_take[c]), int(e_frame[c]), int(e_take[o]), int(e_frame[o]), float(d[o]))
            )
    used = {(a, i) for a, i, _, _, _ in out} | {(b, j) for _, _, b, j, _ in out}
    cuts = [sorted(k for (t, k) in used if t == u) for u in range(len(takes))]
    return cuts, sorted(out)


# -------------------------------------------------------------------------------- tags


def clip_tags(clip: Clip, config: BuildConfig = BUILD_DEFAULTS) -> tuple[str, ...]:
    """Tags from the clip's root motion: ``idle``+``stay`` (stays put), ``stop`` (moves, then
    comes to rest), ``walk`` or ``run`` (by mean ground speed), ``turn`` with ``left`` or
    ``right`` (turns further than ``turn_tag_deg``)."""
    track = np.vstack((clip.root_track, clip.end_pose[None]))
    step = np.hypot(*np.diff(track[:, :2], axis=0).T) * clip.fps  # (F,) m/s
    mean = float(step.mean())
    edge = max(1, min(len(step), round(config.edge_s * clip.fps)))
    start, end = float(step[:edge].mean()), float(step[-edge:].mean())
    tags: list[str] = []
    if mean < config.idle_speed:
        tags += ["idle", "stay"]
    elif end < config.stop_end_speed and start > end:
        tags.append("stop")
    elif mean >= config.run_speed:
        tags.append("run")
    else:
        tags.append("walk")
    turn = math.degrees(clip.turn_rad)
    if abs(turn) >= config.turn_tag_deg:
        tags += ["turn", "left" if turn > 0 else "right"]
    return tuple(tags)


# ------------------------------------------------------------------------- foot slide


def foot_joints(takes: Sequence[BuildTake], config: BuildConfig = BUILD_DEFAULTS) -> np.ndarray:
    """Indices ``(k,)`` of the joints whose median height over all takes is below
    ``foot_height_m``."""
    y = np.concatenate([t.positions[t.first :, :, 1] for t in takes])
    return np.flatnonzero(np.median(y, axis=0) < config.foot_height_m).astype(np.int64)


def contact_heights(
    takes: Sequence[BuildTake], feet: np.ndarray, config: BuildConfig = BUILD_DEFAULTS
) -> np.ndarray:
    """Height ``(k,)`` metres below which each foot joint counts as planted."""
    y = np.concatenate([t.positions[t.first :, :, 1][:, feet] for t in takes])
    return np.percentile(y, 2.0, axis=0) + config.contact_m


def foot_slide(positions: np.ndarray, feet: np.ndarray, contact_y: np.ndarray) -> float:
    """Slide (metres) of the frames ``positions (n, J, 3)``: the horizontal travel of the foot
    that slides most, between consecutive frames where it is planted in both."""
    if len(feet) == 0 or len(positions) < 2:
        return 0.0
    p = positions[:, feet]
    planted = p[..., 1] < contact_y[None, :]
    both = planted[1:] & planted[:-1]
    step = np.hypot(*(p[1:, :, [0, 2]] - p[:-1, :, [0, 2]]).transpose(2, 0, 1))
    return float(np.max(np.sum(step * both, axis=0)))


def _root_relative(clip: Clip) -> np.ndarray:
    """Local rotations ``(F, J, 4)`` with the root's heading taken out."""
    rot = np.array(clip.rotations, dtype=np.float64)
    rot[:, 0] = quat_mul(quat_about_axis("Y", -clip.root_track[:, 2]), rot[:, 0])
    return rot


def _blend_pose(a: Clip, b: Clip, blend_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations ``(n, J, 4)`` and translations ``(n, J, 3)`` of ``b``'s first
    ``n = blend_frames + 1`` frames as drawn after ``a`` (see ``blend_positions``)."""
    n = min(blend_frames + 1, b.n_frames)
    ra = _root_relative(a)
    ya = np.asarray(a.translations[:, 0, 1], dtype=np.float64)
    if a.n_frames >= 2:
        after = quat_mul(ra[-1], quat_mul(quat_conj(ra[-2]), ra[-1]))
        y_after = 2.0 * ya[-1] - ya[-2]
    else:
        after, y_after = ra[-1], ya[-1]
    rb_all = _root_relative(b)
    rb = rb_all[:n]
    yb_all = np.asarray(b.translations[:, 0, 1], dtype=np.float64)
    yb = yb_all[:n]
    # The playback's inertialization (motion.inertialize): rates over a's last frame interval
    # (to the frame after) and over b's first.
    fps = float(b.fps)
    src_w = angular_velocity(ra[-1], after, 1.0 / fps)
    k1 = 1 if b.n_frames >= 2 else 0
    dst_w = angular_velocity(rb_all[0], rb_all[k1], 1.0 / fps)
    ins = (
        Inertializer.transition(after, src_w, rb[0], dst_w, y_after, (y_after - ya[-1]) * fps,
                                yb[0], (yb_all[k1] - yb[0]) * fps, blend_frames / fps)
        if blend_frames > 0 else Inertializer.none(rb.shape[1])
    )
    rot = np.empty_like(rb)
    y = np.empty(n)
    for k in range(n):
        if ins.active(k / fps):
            q_off, y_off = ins.offset(k / fps)
            rot[k], y[k] = quat_mul(q_off, rb[k]), yb[k] + y_off
        else:
            rot[k], y[k] = rb[k], yb[k]
    # b's ground track placed at a's end pose.
    ex, ez, eh = a.end_pose
    tx, tz, th = b.root_track[:n, 0], b.root_track[:n, 1], b.root_track[:n, 2]
    c, s = math.cos(eh), math.sin(eh)
    gx, gz, gh = ex + tx * c + tz * s, ez - tx * s + tz * c, eh + th
    rot[:, 0] = quat_mul(quat_about_axis("Y", gh), rot[:, 0])
    trans = np.array(b.translations[:n], dtype=np.float64)
    trans[:, 0, 0], trans[:, 0, 1], trans[:, 0, 2] = gx, y, gz
    return rot, trans


def blend_positions(a: Clip, b: Clip, blend_frames: int) -> np.ndarray:
    """Joint positions ``(blend_frames + 2, J, 3)`` float64, metres, in ``a``'s start frame, as
    the player draws them where ``b`` follows ``a``: ``a``'s last frame, then ``b``'s frames
    ``0 .. blend_frames`` with the boundary offset fading out (``control.playback``: ``b``
    starts at ``a``'s end pose; the offset is taken from ``a`` extrapolated one frame past its
    end, to ``b``'s first frame, in root height and in every joint's rotation, the root's
    relative to its heading, with their rates; it decays by ``motion.inertialize``'s quintic
    over ``blend_frames`` frames).
    """
    return blend_positions_many([(a, b)], blend_frames)[0]


def blend_positions_many(pairs: Sequence[tuple[Clip, Clip]], blend_frames: int) -> list[np.ndarray]:
    """``blend_positions`` of many clip pairs, with one forward kinematics pass for all."""
    if not pairs:
        return []
    poses = [_blend_pose(a, b, blend_frames) for a, b in pairs]
    rot = np.concatenate([r for r, _ in poses])
    trans = np.concatenate([t for _, t in poses])
    pos, _ = forward_kinematics(pairs[0][1].parents, rot, trans)
    out = []
    k = 0
    for (a, _), (r, _) in zip(pairs, poses, strict=True):
        out.append(np.concatenate((a.positions[-1:].astype(np.float64), pos[k : k + len(r)])))
        k += len(r)
    return out


# ------------------------------------------------------------------------------ build


def _file_frames(take: BuildTake, start: int, end: int) -> tuple[int, int]:
    return take.file_frame(start), take.file_frame(end)


def _clip_name(take: BuildTake, start: int, end: int) -> str:
    a, b = _file_frames(take, start, end)
    return f"{take.name}:{a}-{b}"


def _graph_spec(
    name: str,
    config: BuildConfig,
    scale: float,
    takes: Sequence[BuildTake],
    clips: Sequence[ClipPlan],
    edges: Sequence[EdgePlan],
    base_dir: Path,
    path: str,
) -> GraphSpec:
    """The spec of ``clips`` joined by ``edges`` (file paths as given by ``takes``)."""
    clip_specs = []
    for n, c in enumerate(clips):
        take = takes[c.take]
        clip_specs.append(
            ClipSpec(
                number=n + 1,
                name=c.name,
                file=str(take.path),
                frames=_file_frames(take, c.start, c.end),
                tags=c.tags,
            )
        )
    trans = [
        TransitionSpec(
            n + 1,
            (clips[e.source].name,),
            (clips[e.target].name,),
            0.0 if e.kind == "continue" else None,
        )
        for n, e in enumerate(edges)
    ]
    return GraphSpec(
        path=path,
        base_dir=base_dir,
        name=name,
        fps=config.fps,
        scale=scale,
        blend_s=config.blend_s,
        clips=tuple(clip_specs),
        transitions=tuple(trans),
        auto=False,
        threshold_m=config.threshold_m,
        velocity_weight_s=0.0,
    )


def _graph_of(spec: GraphSpec, takes: Sequence[BuildTake]) -> MotionGraph:
    by_path = {t.path: t.take for t in takes}

    def read(path: Path, scale: str | float, fps: float) -> Take:
        del scale, fps  # the takes are already read at the build's scale and rate
        return by_path[Path(path).resolve()]

    graph, problems = build_graph(spec, read=read)
    errors = [p for p in problems if p.severity == "error"]
    if errors or graph is None:
        # The builder wrote every range itself, so this is a bug, not bad input.
        raise RuntimeError(f"built spec does not load: {errors[0] if errors else 'no clips'}")
    return graph


def _reach(n: int, edges: Sequence[tuple[int, int]], sources: Sequence[int]) -> set[int]:
    nxt: list[list[int]] = [[] for _ in range(n)]
    for a, b in edges:
        nxt[a].append(b)
    seen = set(sources)
    todo = list(sources)
    while todo:
        for b in nxt[todo.pop()]:
            if b not in seen:
                seen.add(b)
                todo.append(b)
    return seen


def build_from_takes(
    paths: Sequence[str | Path],
    config: BuildConfig = BUILD_DEFAULTS,
    name: str = "",
) -> GraphBuild:
    """Build a motion graph from BVH takes (see the module glossary).

    Raises ``InputError`` for unreadable takes, takes on different skeletons, bad settings,
    when no clip at all can be cut (too little motion for ``min_clip_s``), or when no
    transition below the threshold joins the clips into a loop.
    """
    from motiontree.graph.validate import graph_problems

    if not (config.fps > 0 and config.threshold_m > 0 and config.min_clip_s > 0):
        raise InputError("--fps, --threshold and --min-clip-s must be positive")
    if config.blend_s < 0 or config.blend_s > config.min_clip_s:
        raise InputError(
            f"--blend-s must lie between 0 and --min-clip-s ({config.min_clip_s:g} s): a blend "
            "longer than a clip would outlast it"
        )
    t0 = time.perf_counter()
    takes, scale, note = read_takes(paths, config)
    t_read = time.perf_counter()
    windows = take_windows(takes, config)
    cands = find_candidates(takes, config, windows)
    t_dist = time.perf_counter()
    cuts, transitions = cut_takes(takes, cands, windows, config)

    # Clips between consecutive cuts; a take's ends count as cuts.
    min_len = max(1, round(config.min_clip_s * config.fps))
    allowed = [t.representable() for t in takes]
    clips: list[ClipPlan] = []
    starts: dict[tuple[int, int], int] = {}
    ends: dict[tuple[int, int], int] = {}
    for t, take in enumerate(takes):
        ok = allowed[t]
        last = take.n_frames - 1
        while last > take.first and not ok[last]:
            last -= 1
        bounds = [take.first, *cuts[t], last]
        for s, e in zip(bounds[:-1], bounds[1:], strict=True):
            if e - s < min_len:
                continue
            starts[(t, s)] = len(clips)
            ends[(t, e)] = len(clips)
            clips.append(ClipPlan(t, s, e, _clip_name(take, s, e)))
    unused = sum(t.n_frames for t in takes) - sum(c.end - c.start for c in clips)

    edges: list[EdgePlan] = []
    for (t, k), c in ends.items():
        if (t, k) in starts:
            edges.append(EdgePlan(c, starts[(t, k)], "continue"))
    for a, i, b, j, d in transitions:
        if (a, i) in ends and (b, j) in starts:
            edges.append(EdgePlan(ends[(a, i)], starts[(b, j)], "transition", d))
    if not clips:
        raise InputError(f"no clip of at least {config.min_clip_s:g} s could be cut from the takes")

    # Tags and foot slide need the clips themselves: build the whole graph once.
    base = Path.cwd()
    full = _graph_of(_graph_spec(name, config, scale, takes, clips, edges, base, "<build>"), takes)
    clips = [replace(c, tags=clip_tags(full.clipset.clips[n], config)) for n, c in enumerate(clips)]
    feet = foot_joints(takes, config)
    contact = contact_heights(takes, feet, config)
    blend_frames = round(config.blend_s * config.fps)
    jumps = [e for e in edges if e.kind == "transition"]
    drawn = blend_positions_many(
        [(full.clipset.clips[e.source], full.clipset.clips[e.target]) for e in jumps],
        blend_frames,
    )
    slide = {id(e): foot_slide(p, feet, contact) for e, p in zip(jumps, drawn, strict=True)}
    edges = [replace(e, slide_m=slide[id(e)]) if id(e) in slide else e for e in edges]
    dropped_slide = sum(e.slide_m > config.max_slide_m for e in edges)
    edges = [e for e in edges if e.slide_m <= config.max_slide_m]
    runs = []
    for take in takes:
        p = take.positions[take.first :]
        for s in range(0, len(p) - blend_frames - 1, max(1, blend_frames)):
            runs.append(foot_slide(p[s : s + blend_frames + 2], feet, contact))
    take_slide = float(np.median(runs)) if runs else 0.0

    # Keep the largest strongly connected component.
    pairs = [(e.source, e.target) for e in edges]
    pruned = MotionGraph.from_edges(full.clipset, np.array(pairs, dtype=np.int64).reshape(-1, 2))
    keep = pruned.largest_scc()
    kept_set = set(keep.tolist())
    fwd = _reach(len(clips), pairs, list(kept_set))
    back = _reach(len(clips), [(b, a) for a, b in pairs], list(kept_set))
    dropped = []
    for c in range(len(clips)):
        if c in kept_set:
            continue
        if c in fwd and c not in back:
            why = "no way back (they lead only to dead ends, such as the end of a take)"
        elif c in back and c not in fwd:
            why = "no way in (nothing leads to them, such as the start of a take)"
        else:
            why = "cut off (a separate group, no way to or from the rest)"
        dropped.append((clips[c].name, why))
    if not any(e.source in kept_set and e.target in kept_set for e in edges):
        raise InputError(
            f"no transition joins the clips into a loop ({cands.pairs} candidate transitions "
            f"below --threshold {config.threshold_m:g} m): the avatar would stop at the end of "
            "its first clip; try a larger --threshold, a shorter --min-clip-s or more takes"
        )
    new_index = {int(c): n for n, c in enumerate(keep)}
    kept_clips = [clips[int(c)] for c in keep]
    kept_edges = [
        replace(e, source=new_index[e.source], target=new_index[e.target])
        for e in edges
        if e.source in new_index and e.target in new_index
    ]
    spec = _graph_spec(name, config, scale, takes, kept_clips, kept_edges, base, "<build>")
    graph = _graph_of(spec, takes)
    problems = tuple(graph_problems(graph, where="<build>"))
    t_end = time.perf_counter()
    return GraphBuild(
        config=config,
        takes=tuple(takes),
        scale=scale,
        scale_note=note,
        frames_in=sum(t.n_frames for t in takes),
        candidates=cands.pairs,
        clips=tuple(clips),
        edges=tuple(edges),
        slide_dropped=dropped_slide,
        kept=keep,
        kept_clips=tuple(kept_clips),
        kept_edges=tuple(kept_edges),
        dropped=tuple(dropped),
        unused_frames=unused,
        graph=graph,
        spec=spec,
        problems=problems,
        timings_s={
            "read": t_read - t0,
            "distance": t_dist - t_read,
            "total": t_end - t0,
        },
        take_slide_m=take_slide,
    )


# ------------------------------------------------------------------------------ output


def _toml_str(text: str) -> str:
    out = text.replace("\\", "\\\\").replace('"', '\\"')
    return '"' + "".join(c if c.isprintable() else f"\\u{ord(c):04x}" for c in out) + '"'


def _fmt(x: float) -> str:
    return repr(float(x))


def spec_text(build: GraphBuild, out: Path) -> str:
    """The graph spec TOML of ``build`` for a file at ``out`` (take paths relative to it)."""
    out_dir = out.resolve().parent
    cfg = build.config
    g = build.graph
    n_trans = sum(t.blend_s is None for t in build.spec.transitions)
    lines = [
        f"# Motion graph built by 'motiontree graph build' from {len(build.takes)} take(s):",
        f"# {g.n_clips} clips, {n_trans} blended transitions, and the continuations of each take.",
        "# Clip names are <take>:<first frame>-<end frame> (file frames). Tags were set from",
        '# each clip\'s speed and turn; edit them freely (e.g. tags = ["crouch", "walk"]).',
        "# A clip may be renamed if its transitions are renamed with it.",
        "",
        "[graph]",
        f"name = {_toml_str(build.spec.name or out.stem)}",
        f"fps = {_fmt(cfg.fps)}",
        f"scale = {_fmt(build.scale)}  # {build.scale_note}",
        f"blend_s = {_fmt(cfg.blend_s)}",
    ]
    for cs in build.spec.clips:
        assert cs.file is not None and cs.frames is not None
        try:
            rel = os.path.relpath(cs.file, out_dir)
        except ValueError:  # another drive on Windows
            rel = cs.file
        lines += [
            "",
            "[[clip]]",
            f"name = {_toml_str(cs.name)}",
            f"file = {_toml_str(Path(rel).as_posix())}",
            f"frames = [{cs.frames[0]}, {cs.frames[1]}]",
            "tags = [" + ", ".join(_toml_str(t) for t in cs.tags or ()) + "]",
        ]
    for ts, e in zip(build.spec.transitions, build.kept_edges, strict=True):
        lines += ["", "[[transition]]"]
        if e.kind == "continue":
            lines.append("# the take plays on")
        else:
            lines.append(
                f"# pose distance {e.distance_m:.3f} m, foot slide over the blend "
                f"{100 * e.slide_m:.1f} cm"
            )
        lines += [f"from = {_toml_str(ts.sources[0])}", f"to = {_toml_str(ts.targets[0])}"]
        if ts.blend_s is not None:
            lines.append(f"blend_s = {_fmt(ts.blend_s)}")
    return "\n".join(lines) + "\n"


def write_spec(build: GraphBuild, out: str | Path, force: bool = False) -> Path:
    """Write the spec of ``build`` to ``out`` and check that it loads as built.

    An existing ``out`` is kept unless ``force``. The text goes to a temporary file beside
    ``out`` first, is loaded back and compared, then moved into place, so a failed write never
    leaves a half-written spec. Raises ``InputError`` when the file cannot be written.
    """
    from motiontree.graph.spec import parse_spec

    out = Path(out)
    if out.exists() and not force:
        raise InputError("exists; pass --force to overwrite it", path=str(out))
    if out.exists() and out.is_dir():
        raise InputError("is a folder, not a file", path=str(out))
    text = spec_text(build, out)
    parent = out.resolve().parent
    if not parent.is_dir():
        raise InputError("the folder to write into does not exist", path=str(out))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".graph-build-", suffix=".toml", dir=parent)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", path=str(out)) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        spec = parse_spec(tmp)
        loaded = _graph_of(replace(spec, path=str(out)), build.takes)
        if loaded.names != build.graph.names or loaded.n_edges() != build.graph.n_edges():
            raise RuntimeError("the written spec does not load as the graph built")
        os.replace(tmp, out)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", path=str(out)) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


def turn_histogram(
    graph: MotionGraph, bin_deg: float = BUILD_DEFAULTS.histogram_bin_deg
) -> list[tuple[float, float, int]]:
    """Clips per bin of their turn: ``(low_deg, high_deg, count)`` over bins of ``bin_deg``
    from the sharpest right turn to the sharpest left turn (positive is left)."""
    turns = np.degrees(graph.clipset.end_pose[:, 2])
    lo = math.floor(turns.min() / bin_deg - 0.5) + 0.5
    hi = math.ceil(turns.max() / bin_deg - 0.5) + 0.5
    edges = np.arange(lo, hi + 1e-9, 1.0) * bin_deg
    if len(edges) < 2:
        edges = np.array([lo, lo + 1.0]) * bin_deg
    counts, _ = np.histogram(turns, bins=edges)
    return [
        (float(a), float(b), int(n)) for a, b, n in zip(edges[:-1], edges[1:], counts, strict=True)
    ]


def build_warnings(build: GraphBuild) -> list[str]:
    """What the user should know about the graph built: missing turn directions, no clip to
    stop or stand on, validation warnings."""
    cfg = build.config
    g = build.graph
    out = []
    turns = np.degrees(g.clipset.end_pose[:, 2])
    if not np.any(turns >= cfg.turn_warn_deg):
        out.append(
            f"no clip turns left by {cfg.turn_warn_deg:g} degrees or more: the graph cannot "
            "serve a 'left' command well; add takes that turn left"
        )
    if not np.any(turns <= -cfg.turn_warn_deg):
        out.append(
            f"no clip turns right by {cfg.turn_warn_deg:g} degrees or more: the graph cannot "
            "serve a 'right' command well; add takes that turn right"
        )
    if not any({"idle", "stay", "stop"} & c.tags for c in g.clipset.clips):
        out.append(
            "no clip stays put or stops (tags idle, stay, stop): the avatar cannot come to "
            "rest, and the planner has no clip to fall back on when every branch is blocked"
        )
    out += [p.message for p in build.problems]
    return out


def summary_lines(build: GraphBuild) -> list[str]:
    """The build's summary for people, one line each (the CLI prints them)."""
    cfg = build.config
    g = build.graph
    kept_frames = int(np.sum(g.clipset.n_frames))
    kept_edges = build.kept_edges
    trans = [e for e in kept_edges if e.kind == "transition"]
    lines = [
        f"takes: {len(build.takes)}, {build.frames_in} frames at {cfg.fps:g} fps "
        f"({build.frames_in / cfg.fps:.1f} s); scale {build.scale_note}",
        f"pose distance: {build.candidates} candidate transitions (local minima below "
        f"{cfg.threshold_m:g} m) in {build.timings_s.get('distance', 0.0):.2f} s",
        f"cut: {len(build.clips)} clips of at least {cfg.min_clip_s:g} s, "
        f"{sum(e.kind == 'transition' for e in build.edges)} transitions kept after cutting"
        + (
            f" ({build.slide_dropped} more left out: a foot slid over {100 * cfg.max_slide_m:g} cm)"
            if build.slide_dropped
            else ""
        ),
        f"kept (largest strongly connected component): {g.n_clips} clips, {len(trans)} "
        f"transitions + {len(kept_edges) - len(trans)} continuations, "
        f"{kept_frames / cfg.fps:.1f} s of motion "
        f"({100 * kept_frames / max(1, build.frames_in):.0f}% of the frames in)",
    ]
    if trans:
        slides = np.array([e.slide_m for e in trans]) * 100
        lines.append(
            f"foot slide over a blend of {cfg.blend_s:g} s: median {np.median(slides):.1f} cm, "
            f"max {slides.max():.1f} cm (the takes themselves: median "
            f"{100 * build.take_slide_m:.1f} cm over as many frames)"
        )
    by_reason: dict[str, list[str]] = {}
    for clip, why in build.dropped:
        by_reason.setdefault(why, []).append(clip)
    for why, clips in sorted(by_reason.items(), key=lambda kv: -len(kv[1])):
        shown = ", ".join(clips[:4]) + (f" and {len(clips) - 4} more" if len(clips) > 4 else "")
        lines.append(f"dropped {len(clips)} clip(s), {why}: {shown}")
    used = Counter(build.takes[build.clips[int(c)].take].name for c in build.kept)
    lost = [t.name for t in build.takes if t.name not in used]
    if lost:
        lines.append("takes with no clip kept: " + ", ".join(lost))
    tags = Counter(t for c in g.clipset.clips for t in c.tags)
    lines.append("tags: " + ", ".join(f"{t} {n}" for t, n in sorted(tags.items())))
    lines.append("turn per clip (degrees, + is left):")
    hist = turn_histogram(g, cfg.histogram_bin_deg)
    top = max(n for _, _, n in hist) or 1
    for lo, hi, n in hist:
        bar = "#" * max(1 if n else 0, round(30 * n / top))
        lines.append(f"  {lo:+6.0f} .. {hi:+6.0f}  {n:3d} {bar}")
    lines.append(f"built in {build.timings_s.get('total', 0.0):.2f} s")
    lines += [f"warning: {w}" for w in build_warnings(build)]
    return lines
