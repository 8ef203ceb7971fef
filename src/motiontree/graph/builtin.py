"""The built-in motion graphs, made from the built-in procedural motion library.

Glossary:
- Every built-in clip starts and ends in one of a few shared boundary poses (standing,
  mid-gait walking, crouching). A clip may follow another when the first's end boundary is
  the second's start boundary, so built-in transitions need no blending.
- ``builtin:default`` joins each of the 19 clips of ``library.CLIP_TABLE`` to every clip
  (itself included) whose start boundary matches its end boundary, found by boundary pose
  distance (metres, mean over joints).
- ``builtin:full`` does the same over every clip of ``library.FULL_CLIP_TABLE``: the 19
  first, then the jog, tight turns, pivots, sidesteps and backward walk (and the JOG class).
- ``builtin:default-segments`` and ``builtin:full-segments``: those graphs with the four
  ``library.SEGMENT_TURN_TABLE`` turns (which only a planner deciding inside clips enters in
  time), cut into decision points at most 0.25 s apart (``graph.segments``; built on first
  use, about 10 and 22 s of processor time here).
- Every built-in graph is built once per version of the code and kept on disk
  (``graph.cache``); later processes read it in a fraction of a second.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np

from motiontree.errors import InputError
from motiontree.graph.cache import cached_graph
from motiontree.graph.model import Boundary, MotionGraph, boundary_distances, boundary_from_motion
from motiontree.graph.segments import segment_graph
from motiontree.graph.spec import DEFAULTS
from motiontree.motion.clip import ClipSet

BUILTIN_GRAPHS = ("default", "full", "default-segments", "full-segments")


@cache
def builtin_boundaries(full: bool = False, segment_turns: bool = False) -> tuple[Boundary, ...]:
    """Boundary poses of the built-in clips, in ``builtin_clips(full, segment_turns)`` order."""
    # The procedural library (about 0.1 s to import) loads only when a built-in graph is built.
    from motiontree.motion import library

    motions = library.builtin_motions(full, segment_turns)
    return tuple(
        boundary_from_motion(motions[c.name], 0, motions[c.name].n_frames - 1, c)
        for c in library.builtin_clips(full, segment_turns)
    )


@cache
def builtin_graph(name: str = "default") -> MotionGraph:
    """The built-in graph called ``name`` (see ``BUILTIN_GRAPHS``); ``InputError`` if unknown."""
    if name not in BUILTIN_GRAPHS:
        raise InputError(
            f"unknown built-in graph {name!r}; built-in graphs are: "
            + ", ".join(f"builtin:{g}" for g in BUILTIN_GRAPHS)
        )
    return cached_graph(name, lambda: _build(name))


def _build(name: str) -> MotionGraph:
    """Build the built-in graph ``name`` (a known one)."""
    if name.endswith("-segments"):
        base = name.removesuffix("-segments")
        seg = segment_graph(segment_source(base)).graph
        return replace(seg, name=f"built-in {base} graph in segments", source=f"builtin:{name}")
    return _clip_graph(name)


def segment_source(name: str = "default") -> MotionGraph:
    """The clip graph ``builtin:NAME-segments`` cuts (``NAME`` is ``default`` or ``full``):
    ``builtin:NAME`` with the turns of ``library.SEGMENT_TURN_TABLE`` after its clips."""
    return _clip_graph(name, segment_turns=True)


def _clip_graph(name: str, segment_turns: bool = False) -> MotionGraph:
    """The clip graph ``default`` or ``full``, with ``library.SEGMENT_TURN_TABLE`` if
    ``segment_turns``: an edge wherever one clip's end boundary pose is another's start pose."""
    # The procedural library (about 0.1 s to import) loads only when a built-in graph is built.
    from motiontree.motion import library

    full = name == "full"
    clipset = ClipSet.from_clips(library.builtin_clips(full, segment_turns))
    dist = boundary_distances(builtin_boundaries(full, segment_turns))
    edges = np.argwhere(dist < DEFAULTS.builtin_match_m)
    return MotionGraph.from_edges(
        clipset, edges, name=f"built-in {name} graph", source=f"builtin:{name}"
    )
