"""Decision points inside clips: a motion graph cut into short segments.

Glossary:
- Source graph: any ``MotionGraph`` (the built-in one, one built from takes). Its clips last
  1-2.5 s, and a planner over it can change course only where a clip ends.
- Segment: frames ``[f0, f1)`` of a source clip stored as a clip of its own
  (``motion.segment.segment_clip``). A clip of ``F`` frames is cut into
  ``n = ceil(F / max_frames)`` nearly equal segments (cuts at ``round(k F / n)``), with
  ``max_frames = floor(max_segment_s * fps)``. Segments of one clip follow each other by
  *continuation* edges, so a decision can be taken at every segment end.
- Shared start: a clip whose first frames are another clip's (the built-in turns walk as
  the walk does until they turn) is cut where that clip is over the frames they share, and
  into nearly equal segments after (``shared_cuts``); otherwise a clip twice the walk's length
  would be cut every 6 frames where the walk is cut every 5.5, and a walk could not leave
  for it at the decision points before it turns.
- Clip-end edges: each source edge ``a -> b`` joins ``a``'s last segment to ``b``'s first.
  When the source graph blends that edge (takes whose boundaries differ), the target is a
  transition segment with the blend baked in instead.
- Exit: at the end of a segment that is not its clip's last (the avatar at source frame
  ``s`` of clip ``a``) the avatar may leave for frame ``g`` of another clip ``c`` when their
  poses match: the mean joint distance, each frame seen from its own root ground pose, plus
  ``velocity_weight_s`` times the mean joint velocity difference, at most ``exit_threshold_m``.
  The target is a *transition segment*, frames ``[g, k)`` of ``c`` up to its next cut ``k``
  with the pose offset faded out and planted feet held (``motion.segment.baked_transition``);
  an exit whose transition still slides a planted foot further than ``max_slide_m``
  (``transition_slide``) is left out for the next closest start frame of that clip (up to
  ``exit_tries``) or the next best target clip. It is followed by what
  follows ``c``'s regular segment ending at ``k``. Every frame the avatar shows is thus a frame
  of some segment, blends included, and the collision test checks exactly those frames.
- Decision gap: the duration of a segment (regular or transition); the longest is reported
  as ``SegmentedGraph.max_gap_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from motiontree.graph.model import MotionGraph, to_local
from motiontree.motion.clip import BodyMargins, Clip, ClipSet, to_world
from motiontree.motion.footlock import FOOTLOCK_DEFAULTS, planted_travel
from motiontree.motion.segment import baked_transition, baked_transition_frames, segment_clip
from motiontree.motion.skeleton import forward_kinematics

__all__ = [
    "SEGMENT_DEFAULTS",
    "SegmentConfig",
    "SegmentedGraph",
    "cut_points",
    "planted_heights",
    "segment_graph",
    "shared_cuts",
    "shared_prefixes",
    "transition_slide",
    "with_decision_points",
]


@dataclass(frozen=True)
class SegmentConfig:
    """How a graph is cut into segments and where the avatar may leave a clip."""

    max_segment_s: float = 0.2  # regular segments are at most this long (decision points)
    max_gap_s: float = 0.25  # transition segments too: their start may move off a cut
    min_transition_s: float = 0.1  # a blend shorter than this would pop
    exit_threshold_m: float = 0.05  # pose distance of an exit, metres (see the glossary)
    velocity_weight_s: float = 0.05  # seconds; joint velocity difference weight (m/s)
    max_exits: int = 8  # exits kept per decision point, best first, one per target clip
    # Exits whose planted feet still slide further than this (after foot locking, over the
    # transition and the frame after it, ``transition_slide``) are left out. At 2 cm the
    # trajectory tree on builtin:open took 18 s to a goal it reached in 6 s: exits into the
    # stops and standing turns that settle on a point were gone.
    max_slide_m: float = 0.03
    # Start frames tried per target clip, closest first, for an exit within that slide.
    exit_tries: int = 4
    # What an exit costs on top of its pose distance, metres (``MotionGraph.edge_cost``): a
    # switch shows, however well the poses match, and a planner should not flip between near
    # equal motions at every decision point.
    exit_cost_m: float = 0.02


SEGMENT_DEFAULTS = SegmentConfig()


def cut_points(n_frames: int, max_frames: int) -> np.ndarray:
    """Cuts ``(n + 1,)`` int64 from 0 to ``n_frames`` into ``n = ceil(n_frames / max_frames)``
    nearly equal segments of at most ``max_frames`` frames (both at least 1)."""
    if n_frames < 1 or max_frames < 1:
        raise ValueError(f"need n_frames >= 1 and max_frames >= 1, got {n_frames}, {max_frames}")
    n = math.ceil(n_frames / max_frames)
    return np.round(np.arange(n + 1) * (n_frames / n)).astype(np.int64)


def shared_prefixes(clips: list[Clip], tol_m: float = 1e-3) -> np.ndarray:
    """``(C, C)`` int64: how many leading frames clips ``a`` and ``b`` share (every joint
    within ``tol_m`` metres, each in its clip frame); 0 on the diagonal."""
    n = len(clips)
    out = np.zeros((n, n), dtype=np.int64)
    if n < 2:
        return out
    shapes = {c.positions.shape[1] for c in clips}
    first = np.stack([c.positions[0].astype(np.float64) for c in clips]) if len(shapes) == 1 \
        else None
    for a in range(n):
        for b in range(a + 1, n):
            pa, pb = clips[a].positions, clips[b].positions
            if pa.shape[1] != pb.shape[1]:
                continue
            if first is not None and np.abs(first[a] - first[b]).max() > tol_m:
                continue
            m = min(len(pa), len(pb))
            far = np.abs(pa[:m].astype(np.float64) - pb[:m]).max(axis=(1, 2)) > tol_m
            out[a, b] = out[b, a] = int(np.argmax(far)) if far.any() else m
    return out


def shared_cuts(n_frames: np.ndarray, prefixes: np.ndarray, max_frames: int) -> list[np.ndarray]:
    """Cuts of each clip (see the glossary): ``cut_points``, unless a clip shares its start
    with a shorter clip (or one as long, earlier in the list) whose cuts within the shared
    frames its own cuts miss; then those cuts, and nearly equal segments from the last of
    them to the clip's end. The other clip is the one sharing the most frames (ties: the
    lower index)."""
    plain = [cut_points(int(n), max_frames) for n in n_frames]
    idx = np.arange(len(plain))
    out = []
    for c, own in enumerate(plain):
        cuts = own
        base = (n_frames < n_frames[c]) | ((n_frames == n_frames[c]) & (idx < c))
        shared = np.where(base, prefixes[c], 0)
        p = int(np.argmax(shared))
        d = min(int(shared[p]), int(n_frames[c]) - 1)
        theirs = plain[p][(plain[p] > 0) & (plain[p] <= d)] if d > 0 else plain[p][:0]
        if len(theirs) and not np.isin(theirs, own).all():
            last = int(theirs[-1])
            rest = last + cut_points(int(n_frames[c]) - last, max_frames)
            cuts = np.concatenate(([0], theirs, rest[1:])).astype(np.int64)
        out.append(cuts)
    return out


@dataclass(frozen=True, eq=False)
class SegmentedGraph:
    """A source graph cut into segments (see the module glossary).

    ``graph`` is an ordinary ``MotionGraph`` over the segments, so every planner runs on it
    unchanged. Per segment ``i``: ``source_clip[i]`` (index in the source graph),
    ``first_frame[i]`` and ``stop_frame[i]`` (the source frames it plays) and
    ``transition[i]`` (True for a baked transition segment). Per edge ``e`` of ``graph``:
    ``kind[e]`` is ``"continue"``, ``"clip_end"`` or ``"exit"``, and ``cost[e]`` the pose
    distance of exits (0 elsewhere).
    """

    graph: MotionGraph
    source: MotionGraph
    config: SegmentConfig
    source_clip: np.ndarray  # (S,) int64
    first_frame: np.ndarray  # (S,) int64
    stop_frame: np.ndarray  # (S,) int64
    transition: np.ndarray  # (S,) bool
    kind: tuple[str, ...]  # (E,)
    cost: np.ndarray  # (E,) float64, metres

    @property
    def max_gap_s(self) -> float:
        """The longest segment, seconds: no decision point is further from the next."""
        return float(self.graph.clipset.n_frames.max() / self.graph.clipset.fps)

    def counts(self) -> dict[str, int]:
        """Segments (regular and transition) and edges of each kind."""
        out = {
            "segments": int((~self.transition).sum()),
            "transition_segments": int(self.transition.sum()),
        }
        for k in ("continue", "clip_end", "exit"):
            out[f"{k}_edges"] = sum(1 for x in self.kind if x == k)
        return out


def planted_heights(clipset: ClipSet, contact_m: float = 0.015) -> tuple[np.ndarray, np.ndarray]:
    """Foot joints ``(k,)`` int64 of a clip set (median height over all its frames below
    ``FOOTLOCK_DEFAULTS.foot_height_m``) and the height ``(k,)`` metres below which each counts
    as planted: its 2nd percentile height plus ``contact_m`` (as ``graph build`` measures)."""
    y = np.concatenate([c.positions[:, :, 1] for c in clipset.clips]).astype(np.float64)
    feet = np.flatnonzero(np.median(y, axis=0) < FOOTLOCK_DEFAULTS.foot_height_m)
    return feet.astype(np.int64), np.percentile(y[:, feet], 2.0, axis=0) + contact_m


def transition_slide(
    baked: Clip, target: Clip, stop: int, feet: np.ndarray, contact_y: np.ndarray
) -> float:
    """Foot slide (metres, ``motion.footlock.planted_travel``) of a baked transition into
    ``target`` that ends at target frame ``stop``: its frames and the one after them (the
    target's frame ``stop`` placed at its end pose, when the target has one)."""
    pos = baked.positions.astype(np.float64)
    if stop < target.n_frames:
        after = to_world(
            to_local(target.positions[stop].astype(np.float64), target.root_track[stop]),
            baked.end_pose,
        )
        pos = np.concatenate((pos, after[None]))
    return planted_travel(pos, feet, contact_y)


def _local_frames(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions ``(F, J, 3)`` of every frame seen from its own root ground pose, and
    joint velocities ``(F, J, 3)`` m/s in the same frame (the last one repeats)."""
    pos = clip.positions.astype(np.float64)
    n = pos.shape[0]
    local = np.empty_like(pos)
    vel = np.zeros_like(pos)
    for f in range(n):
        local[f] = to_local(pos[f], clip.root_track[f])
        if f + 1 < n:
            vel[f] = (to_local(pos[f + 1], clip.root_track[f]) - local[f]) * clip.fps
        elif f > 0:
            vel[f] = vel[f - 1]
    return local, vel


def _pose_distance(
    a_pos: np.ndarray, a_vel: np.ndarray, b_pos: np.ndarray, b_vel: np.ndarray, vw: float
) -> np.ndarray:
    """Distances ``(N,)`` of one pose ``(J, 3)`` to poses ``(N, J, 3)`` (module glossary)."""
    d = np.linalg.norm(b_pos - a_pos[None], axis=-1).mean(axis=-1)
    if vw > 0.0:
        d = d + vw * np.linalg.norm(b_vel - a_vel[None], axis=-1).mean(axis=-1)
    return d


def segment_graph(graph: MotionGraph, config: SegmentConfig = SEGMENT_DEFAULTS) -> SegmentedGraph:
    """Cut ``graph`` into segments with exits between them (see the module glossary).

    ``ValueError`` when the configuration cannot give decision points that close together
    (``max_segment_s`` below one frame, or ``max_gap_s`` below ``max_segment_s``).
    """
    cs = graph.clipset
    fps = cs.fps
    max_frames = int(math.floor(config.max_segment_s * fps + 1e-9))
    max_gap = int(math.floor(config.max_gap_s * fps + 1e-9))
    min_trans = max(1, int(math.ceil(config.min_transition_s * fps - 1e-9)))
    if max_frames < 1 or max_gap < max_frames:
        raise ValueError(
            f"segments of at most {config.max_segment_s} s and gaps of {config.max_gap_s} s "
            f"cannot be cut at {fps:g} fps"
        )
    margins = BodyMargins(side_m=cs.margin_xz)
    clips: list[Clip] = []
    src_clip: list[int] = []
    first: list[int] = []
    stop: list[int] = []
    trans: list[bool] = []
    cuts = shared_cuts(cs.n_frames, shared_prefixes(list(cs.clips)), max_frames)
    seg_index: list[np.ndarray] = []  # per source clip: segment index of each regular segment
    for c, clip in enumerate(cs.clips):
        ids = []
        for k in range(len(cuts[c]) - 1):
            f0, f1 = int(cuts[c][k]), int(cuts[c][k + 1])
            tags = sorted(clip.tags) if k == 0 else sorted(clip.tags - {"stop"})
            ids.append(len(clips))
            clips.append(segment_clip(clip, f0, f1, f"{clip.name}@{f0}", tags, margins))
            src_clip.append(c)
            first.append(f0)
            stop.append(f1)
            trans.append(False)
        seg_index.append(np.array(ids, dtype=np.int64))

    edges: list[tuple[int, int]] = []
    kinds: list[str] = []
    costs: list[float] = []
    # Successors of each regular segment, filled below; a transition segment ending at cut k
    # of clip c gets the successors of c's regular segment ending there.
    succ_of: dict[int, list[tuple[int, str, float]]] = {int(s): [] for s in range(len(clips))}

    def bake(
        source: Clip, s_frame: int, c: int, g: int, k_end: int,
        frames: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Clip:
        target = cs.clips[c]
        tags = sorted(target.tags - {"stop"}) if g > 0 else sorted(target.tags)
        return baked_transition(
            source, s_frame, target, g, k_end, f"{target.name}@{g}<{source.name}@{s_frame}",
            tags, margins, frames=frames,
        )

    def add_transition(c: int, g: int, k_end: int, baked: Clip) -> int:
        idx = len(clips)
        clips.append(baked)
        src_clip.append(c)
        first.append(g)
        stop.append(k_end)
        trans.append(True)
        return idx

    for chain in seg_index:
        for k in range(len(chain) - 1):
            succ_of[int(chain[k])].append((int(chain[k + 1]), "continue", 0.0))

    # Clip-end edges.
    blend = graph.edge_blend_frames()
    for e, (a, b) in enumerate(graph.edges()):
        last = int(seg_index[a][-1])
        first_b = int(seg_index[b][0])
        if blend[e] > 0:
            k_end = int(cuts[b][1])
            t = add_transition(
                int(b), 0, k_end, bake(cs.clips[a], int(cs.n_frames[a]), int(b), 0, k_end)
            )
            succ_of[t] = []
            succ_of[last].append((t, "clip_end", 0.0))
        else:
            succ_of[last].append((first_b, "clip_end", 0.0))

    # Exits at inner decision points.
    feet, contact_y = planted_heights(cs)
    parents = np.asarray(cs.clips[0].parents, dtype=np.int64)
    local = [_local_frames(clip) for clip in cs.clips]
    for a in range(cs.n_clips):
        for k in range(1, len(cuts[a]) - 1):
            s_frame = int(cuts[a][k])
            here = int(seg_index[a][k - 1])
            best: list[tuple[float, int, list[tuple[float, int, int]]]] = []
            for c in range(cs.n_clips):
                if c == a or cs.clips[c].joint_names != cs.clips[a].joint_names:
                    continue
                cc = cuts[c]
                # Start frames whose next cut lies min_trans .. max_gap frames on.
                starts = []
                ends = []
                for g in range(int(cs.n_frames[c])):
                    nxt = cc[np.searchsorted(cc, g + min_trans)] if g + min_trans <= cc[-1] else -1
                    if nxt > 0 and nxt - g <= max_gap:
                        starts.append(g)
                        ends.append(int(nxt))
                if not starts:
                    continue
                g_arr = np.array(starts)
                d = _pose_distance(
                    local[a][0][s_frame], local[a][1][s_frame],
                    local[c][0][g_arr], local[c][1][g_arr], config.velocity_weight_s,
                )
                order = np.argsort(d, kind="stable")[: config.exit_tries]
                tries = [
                    (float(d[i]), int(g_arr[i]), ends[i])
                    for i in order
                    if d[i] <= config.exit_threshold_m
                ]
                if tries:
                    best.append((tries[0][0], c, tries))
            best.sort(key=lambda b: (b[0], b[1]))
            kept = 0
            for _, c, tries in best:
                if kept == config.max_exits:
                    break
                # The closest start frame of this clip whose transition does not slide.
                for dist, g, k_end in tries:
                    # The slide from the frames alone: a clip is made only for an exit kept.
                    frames = baked_transition_frames(cs.clips[a], s_frame, cs.clips[c], g, k_end)
                    shown = k_end - g + (1 if k_end < cs.n_frames[c] else 0)
                    pos, _ = forward_kinematics(parents, frames[0][:shown], frames[1][:shown])
                    if planted_travel(pos, feet, contact_y) <= config.max_slide_m:
                        baked = bake(cs.clips[a], s_frame, c, g, k_end, frames)
                        t = add_transition(c, g, k_end, baked)
                        succ_of[t] = []
                        succ_of[here].append((t, "exit", dist))
                        kept += 1
                        break

    # Transition segments continue like the regular segment that ends where they end.
    regular_ending: dict[tuple[int, int], int] = {}
    for i in range(len(clips)):
        if not trans[i]:
            regular_ending[(src_clip[i], stop[i])] = i
    for i in range(len(clips)):
        if trans[i]:
            twin = regular_ending[(src_clip[i], stop[i])]
            succ_of[i] = list(succ_of[twin])

    for i in range(len(clips)):
        for j, kind, cost in succ_of[i]:
            edges.append((i, j))
            kinds.append(kind)
            costs.append(cost)
    clipset = ClipSet.from_clips(clips, margins)
    order = np.lexsort((np.array([j for _, j in edges]), np.array([i for i, _ in edges])))
    arr = np.array(edges, dtype=np.int64)[order]
    kind_arr = np.array(kinds)[order]
    cost_arr = np.array(costs, dtype=np.float64)[order]
    cont = np.full(len(clips), -1, dtype=np.int64)
    for i in range(len(clips)):
        for j, kind, _ in succ_of[i]:
            if kind == "continue":
                cont[i] = j
    seg_graph = MotionGraph.from_edges(
        clipset,
        arr,
        name=f"{graph.name or 'graph'} in segments",
        source=f"{graph.source or graph.name}",
        baked=True,
        edge_cost=np.where(kind_arr == "exit", cost_arr + config.exit_cost_m, 0.0),
        continuation=cont,
    )
    edge_info = {
        (int(i), int(j)): (kinds[int(o)], costs[int(o)])
        for o, (i, j) in zip(order, arr, strict=True)
    }
    keep: np.ndarray = np.arange(len(clips))
    if not seg_graph.is_strongly_connected():
        # A clip whose every entry is a blended clip-end edge keeps its unblended first
        # segment only as a place to start from; like every graph, keep the part that can be
        # played on and on.
        keep = seg_graph.largest_scc()
        seg_graph = seg_graph.subgraph(keep)
    info = [edge_info[(int(keep[a]), int(keep[b]))] for a, b in seg_graph.edges()]
    return SegmentedGraph(
        graph=seg_graph,
        source=graph,
        config=config,
        source_clip=np.array(src_clip, dtype=np.int64)[keep],
        first_frame=np.array(first, dtype=np.int64)[keep],
        stop_frame=np.array(stop, dtype=np.int64)[keep],
        transition=np.array(trans, dtype=bool)[keep],
        kind=tuple(k for k, _ in info),
        cost=np.array([c for _, c in info], dtype=np.float64),
    )


def with_decision_points(graph: MotionGraph) -> MotionGraph:
    """``graph`` itself when it has decision points already (a ``continuation``), else it cut
    into segments with the default configuration: the built-in graphs' own ``-segments``
    forms, a user's graph once per graph object (a few seconds for 40 clips)."""
    if graph.continuation is not None:
        return graph
    src = graph.source
    if src.startswith("builtin:") and not src.endswith("-segments"):
        from motiontree.graph.builtin import builtin_graph

        return builtin_graph(src.removeprefix("builtin:") + "-segments")
    return _segmented(graph)


@lru_cache(maxsize=8)
def _segmented(graph: MotionGraph) -> MotionGraph:
    seg = segment_graph(graph).graph
    return replace(seg, source=f"{graph.source or graph.name} in segments")

