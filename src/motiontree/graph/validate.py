"""Validation of motion graphs and graph specs: every problem, each with a clear message.

Glossary:
- A ``Problem`` is an ``"error"`` when no graph can be built as specified (unknown clip,
  bad frame range, unreadable BVH file, repeated clip name) and a ``"warning"`` when a graph
  can be built but will not play well: a clip with no successors (the avatar stops there),
  clips outside the largest strongly connected component (the planner can get stuck in, or
  never reach, them), a blend longer than a clip it joins, clips on different skeletons.
- Frame counts are at the graph's fps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motiontree.errors import InputError
from motiontree.graph.builtin import builtin_graph
from motiontree.graph.model import MotionGraph, Problem
from motiontree.graph.spec import build_graph, parse_spec


def _names(names: list[str]) -> str:
    return ", ".join(repr(n) for n in names)


def graph_problems(graph: MotionGraph, where: str | None = None) -> list[Problem]:
    """The structural problems of a built graph (all warnings), in a fixed order."""
    where = graph.source if where is None else where
    out: list[Problem] = []
    names = graph.names

    def warn(kind: str, message: str, clips: list[str]) -> None:
        out.append(Problem(kind, message, "warning", where, tuple(clips)))

    for c in graph.dead_ends():
        warn(
            "dead-end",
            f"clip {names[c]!r} is a dead end: no transition leaves it",
            [names[c]],
        )
    scc = graph.largest_scc()
    outside = sorted(set(range(graph.n_clips)) - set(scc.tolist()))
    if outside:
        lost = [names[c] for c in outside]
        warn(
            "not-strongly-connected",
            f"{len(lost)} of {graph.n_clips} clips are not in the largest strongly connected "
            f"component (the avatar cannot both reach them and come back): {_names(lost)}",
            lost,
        )

    blend = graph.edge_blend_frames()
    n_frames = graph.clipset.n_frames
    for e, (a, b) in enumerate(graph.edges()):
        shorter = a if n_frames[a] < n_frames[b] else b
        if blend[e] > n_frames[shorter]:
            warn(
                "blend-too-long",
                f"transition {names[a]!r} -> {names[b]!r} blends over {blend[e]} frames, longer "
                f"than clip {names[shorter]!r} ({n_frames[shorter]} frames)",
                [names[a], names[b]],
            )

    groups: dict[tuple[object, ...], list[str]] = {}
    for clip in graph.clipset.clips:
        key: tuple[object, ...] = (clip.joint_names, tuple(np.asarray(clip.parents).tolist()))
        groups.setdefault(key, []).append(clip.name)
    if len(groups) > 1:
        ranked = sorted(groups.items(), key=lambda kv: -len(kv[1]))
        (ref_key, ref), others = ranked[0], ranked[1:]
        for key_b, members in others:
            warn(
                "skeleton-mismatch",
                f"clips {_names(members)} use a different skeleton from "
                f"{_names(ref[:3])}{', ...' if len(ref) > 3 else ''} "
                f"({_skeleton_difference(key_b, ref_key)}): transitions between them cannot blend",
                members,
            )
    return out


def _skeleton_difference(a: tuple[object, ...], b: tuple[object, ...]) -> str:
    """How skeleton ``a`` (joint names, parents) differs from ``b``, in a few words."""
    names_a, parents_a = a
    names_b, parents_b = b
    assert isinstance(names_a, tuple) and isinstance(names_b, tuple)
    if len(names_a) != len(names_b):
        return f"{len(names_a)} joints, not {len(names_b)}"
    for j, (x, y) in enumerate(zip(names_a, names_b, strict=True)):
        if x != y:
            return f"joint {j} is {x!r}, not {y!r}"
    return "same joints, different hierarchy"


def check_spec(spec: str | Path) -> tuple[MotionGraph | None, list[Problem]]:
    """The graph named by ``spec`` (``builtin:NAME`` or a spec path) and all its problems.

    The graph is ``None`` when it cannot be built; structural checks run only on a graph
    whose spec had no errors (a graph with clips missing would report misleading dead ends).
    """
    text = str(spec)
    try:
        if text.startswith("builtin:"):
            graph: MotionGraph | None = builtin_graph(text.removeprefix("builtin:"))
            problems: list[Problem] = []
        else:
            graph, problems = build_graph(parse_spec(spec))
    except InputError as exc:
        return None, [Problem("spec", str(exc))]
    if graph is not None and not any(p.severity == "error" for p in problems):
        problems = problems + graph_problems(graph)
    return graph, problems


def validate_graph(graph_or_spec: MotionGraph | str | Path) -> list[Problem]:
    """Every problem of a graph, or of the graph a spec (path or ``builtin:NAME``) describes.

    An empty list means the graph is fine. Never raises for bad input: a spec that cannot
    be read gives one ``"spec"`` problem carrying the one-line message.
    """
    if isinstance(graph_or_spec, MotionGraph):
        return graph_problems(graph_or_spec)
    return check_spec(graph_or_spec)[1]
