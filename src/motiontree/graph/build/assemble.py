"""Build a motion graph from raw BVH takes, after Kovar, Gleicher and Pighin ("Motion
Graphs", SIGGRAPH 2002): find frames whose poses are close, cut the takes there into clips,
join the clips by blended transitions and keep the largest strongly connected component.

Glossary (the steps' own terms are in ``takes``, ``candidates``, ``cutting``, ``footslide``):
- Clip plan: build frames ``start .. end - 1`` of one take, its end pose at ``end``.
- Edges: each clip to the next clip of its take (the take plays on), and the transitions, which
  the player blends over ``blend_s`` (see ``blending``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from motiontree.errors import InputError
from motiontree.graph.build.blending import blend_positions_many
from motiontree.graph.build.candidates import find_candidates, take_windows
from motiontree.graph.build.config import BUILD_DEFAULTS, BuildConfig
from motiontree.graph.build.cutting import cut_takes
from motiontree.graph.build.footslide import contact_heights, foot_joints, foot_slide
from motiontree.graph.build.tags import clip_tags
from motiontree.graph.build.takes import BuildTake, read_takes
from motiontree.graph.model import MotionGraph, Problem
from motiontree.graph.spec import ClipSpec, GraphSpec, Take, TransitionSpec, build_graph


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
    slide_m: float = 0.0  # foot slide over the blend, metres (see ``footslide``)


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


def graph_of_spec(spec: GraphSpec, takes: Sequence[BuildTake]) -> MotionGraph:
    """The graph ``spec`` describes, its clips cut from the build's ``takes`` already read
    (no file is read again)."""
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
    full_spec = _graph_spec(name, config, scale, takes, clips, edges, base, "<build>")
    full = graph_of_spec(full_spec, takes)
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
    graph = graph_of_spec(spec, takes)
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
