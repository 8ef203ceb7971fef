"""The motion graph: clips as nodes, feasible transitions as directed edges.

Glossary:
- ``C`` clips (nodes), indexed as in the graph's ``ClipSet``; ``E`` edges.
- Successor lists are CSR arrays: clip ``c``'s successors are
  ``succ[succ_offset[c]:succ_offset[c + 1]]`` (sorted, no repeats); edge ``e`` is the
  ``e``-th entry of ``succ``. ``blend_frames[e]`` is how many frames the control layer blends
  joint rotations over when it changes from the edge's source clip to its target clip.
- A boundary pose is a clip's skeleton at its first frame (in the clip's start frame: root
  over the origin facing +Z) or at its end frame (the frame after its last, expressed in the
  frame of the clip's ``end_pose``). Two clips join smoothly when the first's end boundary
  matches the second's start boundary. Joint positions are metres, velocities metres/second.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from motiontree.motion.clip import BodyMargins, Clip, ClipSet, clip_from_motion, to_world
from motiontree.motion.skeleton import Motion


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a graph or a graph spec.

    ``severity`` is ``"error"`` when no graph can be built as specified, ``"warning"`` when a
    graph can be built but will not play well (dead ends, unreachable clips, ...). ``where``
    names the spec file (or graph source), ``clips`` the clips concerned.
    """

    kind: str
    message: str
    severity: str = "error"
    where: str = ""
    clips: tuple[str, ...] = ()

    def __str__(self) -> str:
        where = f"{self.where}: " if self.where else ""
        return f"{self.severity}: {where}{self.message}"


@dataclass(frozen=True, eq=False)
class MotionGraph:
    """Clips and the transitions between them (see the module glossary)."""

    clipset: ClipSet
    succ_offset: np.ndarray  # (C + 1,) int64
    succ: np.ndarray  # (E,) int64
    blend_frames: np.ndarray | None = None  # (E,) int64, or None for no blending
    name: str = ""
    source: str = ""  # where the graph came from: a spec path or "builtin:NAME"
    # The blend of every edge is already in the target clip's frames (a segmented graph's baked
    # transitions): playback starts an edge's target without blending on top.
    baked: bool = False
    # How noticeable taking each edge is, metres of pose difference (a segmented graph's exits;
    # None: every edge alike). A planner may weigh it against staying on the motion playing.
    edge_cost: np.ndarray | None = None  # (E,) float64
    # The clip that plays on along the same motion after each clip (a segmented graph's
    # continuation edge), -1 where that motion ends; None for a graph of whole clips. A planner
    # may treat such a run of clips as one motion until the avatar comes near.
    continuation: np.ndarray | None = None  # (C,) int64
    pred_offset: np.ndarray = field(init=False, repr=False)  # (C + 1,) int64
    pred: np.ndarray = field(init=False, repr=False)  # (E,) int64, sorted per clip

    def __post_init__(self) -> None:
        n = self.clipset.n_clips
        off = np.asarray(self.succ_offset, dtype=np.int64)
        succ = np.asarray(self.succ, dtype=np.int64)
        if off.shape != (n + 1,) or off[0] != 0 or off[-1] != len(succ) or np.any(np.diff(off) < 0):
            raise ValueError(f"succ_offset must be ({n + 1},) non-decreasing from 0 to {len(succ)}")
        if len(succ) and (succ.min() < 0 or succ.max() >= n):
            raise ValueError(f"successor indices must lie in [0, {n})")
        if self.blend_frames is not None:
            blend = np.asarray(self.blend_frames, dtype=np.int64)
            if blend.shape != succ.shape:
                raise ValueError(f"blend_frames must have shape {succ.shape}, got {blend.shape}")
            object.__setattr__(self, "blend_frames", blend)
        if self.edge_cost is not None:
            cost = np.asarray(self.edge_cost, dtype=np.float64)
            if cost.shape != succ.shape or not np.all(np.isfinite(cost)) or np.any(cost < 0):
                raise ValueError(f"edge_cost must be {succ.shape} finite and >= 0")
            object.__setattr__(self, "edge_cost", cost)
        if self.continuation is not None:
            cont = np.asarray(self.continuation, dtype=np.int64)
            if cont.shape != (n,) or np.any(cont < -1) or np.any(cont >= n):
                raise ValueError(f"continuation must be ({n},) clip indices or -1")
            for c in np.flatnonzero(cont >= 0):
                if cont[c] not in succ[off[c]:off[c + 1]]:
                    raise ValueError(f"continuation of clip {c} is not one of its successors")
            # Each run c, cont[c], ... must end: no clip is reached twice along one.
            seen_in = np.full(n, -1, dtype=np.int64)
            for first in range(n):
                k = first
                while k >= 0 and seen_in[k] != first:
                    seen_in[k] = first
                    k = int(cont[k])
                if k >= 0:
                    raise ValueError(f"the continuation from clip {first} loops")
            object.__setattr__(self, "continuation", cont)
        object.__setattr__(self, "succ_offset", off)
        object.__setattr__(self, "succ", succ)
        src = np.repeat(np.arange(n, dtype=np.int64), np.diff(off))
        order = np.lexsort((src, succ))
        counts = np.bincount(succ, minlength=n)
        object.__setattr__(
            self, "pred_offset", np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
        )
        object.__setattr__(self, "pred", src[order])

    @staticmethod
    def from_edges(
        clipset: ClipSet,
        edges: Iterable[tuple[int, int]] | np.ndarray,
        blend_frames: Sequence[int] | np.ndarray | None = None,
        name: str = "",
        source: str = "",
        baked: bool = False,
        edge_cost: Sequence[float] | np.ndarray | None = None,
        continuation: Sequence[int] | np.ndarray | None = None,
    ) -> MotionGraph:
        """A graph from ``(source, target)`` clip index pairs ``(E, 2)``.

        Repeated edges collapse to one; where their ``blend_frames`` or ``edge_cost`` differ
        the largest wins.
        """
        arr = np.asarray(list(edges) if not isinstance(edges, np.ndarray) else edges, np.int64)
        arr = arr.reshape(-1, 2)
        n = clipset.n_clips
        if len(arr) and (arr.min() < 0 or arr.max() >= n):
            raise ValueError(f"edge clip indices must lie in [0, {n})")
        blend = None if blend_frames is None else np.asarray(blend_frames, np.int64).reshape(-1)
        if blend is not None and len(blend) != len(arr):
            raise ValueError(f"{len(arr)} edges but {len(blend)} blend lengths")
        key = arr[:, 0] * n + arr[:, 1]
        uniq, inverse = np.unique(key, return_inverse=True)
        if blend is not None:
            merged = np.zeros(len(uniq), dtype=np.int64)
            np.maximum.at(merged, inverse, blend)
            blend = merged
        cost = None if edge_cost is None else np.asarray(edge_cost, np.float64).reshape(-1)
        if cost is not None:
            if len(cost) != len(arr):
                raise ValueError(f"{len(arr)} edges but {len(cost)} edge costs")
            merged_cost = np.zeros(len(uniq), dtype=np.float64)
            np.maximum.at(merged_cost, inverse, cost)
            cost = merged_cost
        src, dst = uniq // n, uniq % n
        counts = np.bincount(src, minlength=n)
        return MotionGraph(
            clipset=clipset,
            succ_offset=np.concatenate(([0], np.cumsum(counts))).astype(np.int64),
            succ=dst.astype(np.int64),
            blend_frames=blend,
            name=name,
            source=source,
            baked=baked,
            edge_cost=cost,
            continuation=None if continuation is None else np.asarray(continuation, np.int64),
        )

    @property
    def n_clips(self) -> int:
        return self.clipset.n_clips

    @property
    def names(self) -> tuple[str, ...]:
        return self.clipset.names

    def n_edges(self) -> int:
        return int(len(self.succ))

    def successors(self, c: int) -> np.ndarray:
        """Clip indices ``(k,)`` int64 that may follow clip ``c``, ascending."""
        return self.succ[self.succ_offset[c] : self.succ_offset[c + 1]]

    def predecessors(self, c: int) -> np.ndarray:
        """Clip indices ``(k,)`` int64 that may precede clip ``c``, ascending."""
        return self.pred[self.pred_offset[c] : self.pred_offset[c + 1]]

    def edges(self) -> np.ndarray:
        """All edges as ``(E, 2)`` int64 ``(source, target)`` rows in CSR order."""
        src = np.repeat(np.arange(self.n_clips, dtype=np.int64), np.diff(self.succ_offset))
        return np.stack((src, self.succ), axis=1)

    def edge_blend_frames(self) -> np.ndarray:
        """Blend length per edge ``(E,)`` int64 (zeros when the graph records none)."""
        if self.blend_frames is None:
            return np.zeros(self.n_edges(), dtype=np.int64)
        return self.blend_frames

    def dead_ends(self) -> np.ndarray:
        """Indices ``(k,)`` int64 of clips without successors."""
        return np.flatnonzero(np.diff(self.succ_offset) == 0).astype(np.int64)

    def adjacency(self) -> csr_matrix:
        """The ``(C, C)`` sparse adjacency matrix (1 where an edge joins row to column)."""
        data = np.ones(self.n_edges(), dtype=np.int8)
        return csr_matrix((data, self.succ, self.succ_offset), shape=(self.n_clips, self.n_clips))

    def strong_components(self) -> tuple[int, np.ndarray]:
        """Number of strongly connected components and each clip's component label ``(C,)``."""
        n, labels = connected_components(self.adjacency(), directed=True, connection="strong")
        return int(n), labels.astype(np.int64)

    def largest_scc(self) -> np.ndarray:
        """Clip indices ``(k,)`` int64, ascending, of the largest strongly connected component.

        Ties go to the component holding the lowest clip index. A component of one clip counts
        even without a self-loop (then the pruned graph has a dead end; validation reports it).
        """
        _, labels = self.strong_components()
        sizes = np.bincount(labels)
        best = np.flatnonzero(sizes == sizes.max())
        first = [int(np.flatnonzero(labels == b)[0]) for b in best]
        label = best[int(np.argmin(first))]
        return np.flatnonzero(labels == label).astype(np.int64)

    def is_strongly_connected(self) -> bool:
        """True when every clip can reach every other clip (and itself) through edges."""
        n, _ = self.strong_components()
        return n == 1 and not (self.n_clips == 1 and self.n_edges() == 0)

    def subgraph(self, keep_clips: Sequence[int] | Sequence[str] | np.ndarray) -> MotionGraph:
        """The graph on the kept clips (indices or names; kept in their original order).

        Edges between kept clips stay, with their blend lengths; the clip set is repacked.
        """
        idx = np.asarray(
            [self.clipset.index(k) if isinstance(k, str) else int(k) for k in keep_clips],
            dtype=np.int64,
        )
        keep = np.unique(idx)
        if len(keep) == 0:
            raise ValueError("a subgraph needs at least one clip")
        if keep[0] < 0 or keep[-1] >= self.n_clips:
            raise ValueError(f"clip indices must lie in [0, {self.n_clips})")
        new_index = np.full(self.n_clips, -1, dtype=np.int64)
        new_index[keep] = np.arange(len(keep))
        e = self.edges()
        mask = (new_index[e[:, 0]] >= 0) & (new_index[e[:, 1]] >= 0)
        clipset = ClipSet.from_clips(
            [self.clipset.clips[i] for i in keep], BodyMargins(side_m=self.clipset.margin_xz)
        )
        blend = None if self.blend_frames is None else self.blend_frames[mask]
        cost = None if self.edge_cost is None else self.edge_cost[mask]
        cont = None
        if self.continuation is not None:
            old = self.continuation[keep]
            cont = np.where(old >= 0, new_index[np.maximum(old, 0)], -1)
        return MotionGraph.from_edges(
            clipset, new_index[e[mask]], blend, name=self.name, source=self.source,
            baked=self.baked, edge_cost=cost, continuation=cont,
        )

    def to_dot(self) -> str:
        """The graph in Graphviz DOT: one node per clip (name, duration), one arrow per edge.

        Edges with a blend are labelled with its length in frames.
        """
        lines = [f"digraph {_dot_quote(self.name or 'motion graph')} {{", "  node [shape=box];"]
        for clip in self.clipset.clips:
            label = _dot_quote(clip.name)[1:-1] + f"\\n{clip.duration_s:.2f} s"
            lines.append(f'  {_dot_quote(clip.name)} [label="{label}"];')
        blend = self.edge_blend_frames()
        for e, (a, b) in enumerate(self.edges()):
            attr = f' [label="{int(blend[e])}f"]' if blend[e] > 0 else ""
            lines.append(f"  {_dot_quote(self.names[a])} -> {_dot_quote(self.names[b])}{attr};")
        lines.append("}")
        return "\n".join(lines) + "\n"

    def to_networkx(self) -> Any:
        """A ``networkx.DiGraph`` with the clip names as nodes (needs networkx installed).

        Nodes carry ``index``, ``n_frames``, ``duration_s`` and ``tags``; edges ``blend_frames``.
        Raises ``ModuleNotFoundError`` when networkx is absent (it is not a dependency).
        """
        # networkx is optional (not a dependency).
        import networkx as nx

        g = nx.DiGraph(name=self.name)
        for c, clip in enumerate(self.clipset.clips):
            g.add_node(
                clip.name,
                index=c,
                n_frames=clip.n_frames,
                duration_s=clip.duration_s,
                tags=sorted(clip.tags),
            )
        blend = self.edge_blend_frames()
        for e, (a, b) in enumerate(self.edges()):
            g.add_edge(self.names[a], self.names[b], blend_frames=int(blend[e]))
        return g


def _dot_quote(text: str) -> str:
    """``text`` as a DOT double-quoted string."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


@dataclass(frozen=True, eq=False)
class Boundary:
    """A clip's start and end boundary poses (see the module glossary)."""

    joint_names: tuple[str, ...]
    parents: np.ndarray  # (J,) int64
    start_pos: np.ndarray  # (J, 3) float64, metres, clip start frame
    start_vel: np.ndarray  # (J, 3) float64, m/s, first frame to second
    end_pos: np.ndarray  # (J, 3) float64, metres, end-pose frame
    end_vel: np.ndarray  # (J, 3) float64, m/s, last frame to end frame

    def same_skeleton(self, other: Boundary) -> bool:
        return self.joint_names == other.joint_names and np.array_equal(self.parents, other.parents)


def end_frame_positions(motion: Motion, stop: int, heading_offset_rad: float = 0.0) -> np.ndarray:
    """Joint positions ``(J, 3)`` float64 at frame ``stop`` in that frame's own ground frame.

    That frame is the root's ground pose at ``stop``, i.e. the ``end_pose`` of any clip cut
    with ``clip_from_motion(motion, start, stop)``, so the result is the clip's end boundary.
    """
    # clip_from_motion needs a frame after the last one; repeating frame ``stop`` gives a
    # one-frame clip whose only frame is ``stop`` normalised exactly as the clip's end pose.
    pick = [stop, stop]
    single = replace(
        motion, rotations=motion.rotations[pick], translations=motion.translations[pick]
    )
    clip = clip_from_motion(single, 0, 1, "end", heading_offset_rad=heading_offset_rad)
    return clip.positions[0].astype(np.float64)


def to_local(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World points ``(..., 3)`` seen from ground pose ``(3,)`` (the inverse of ``to_world``)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    dx = points[..., 0] - pose[0]
    dz = points[..., 2] - pose[1]
    out = np.empty_like(points, dtype=np.float64)
    out[..., 0] = dx * c - dz * s
    out[..., 1] = points[..., 1]
    out[..., 2] = dx * s + dz * c
    return out


def boundary_of(clip: Clip, end_pos: np.ndarray) -> Boundary:
    """The boundary poses of ``clip`` given its end-frame joints ``end_pos (J, 3)`` (metres,
    end-pose frame, as from ``end_frame_positions``)."""
    pos = clip.positions.astype(np.float64)
    end_pos = np.asarray(end_pos, dtype=np.float64)
    end_in_start = to_world(end_pos, clip.end_pose)
    second = pos[1] if clip.n_frames > 1 else end_in_start
    return Boundary(
        joint_names=clip.joint_names,
        parents=clip.parents,
        start_pos=pos[0],
        start_vel=(second - pos[0]) * clip.fps,
        end_pos=end_pos,
        end_vel=(end_pos - to_local(pos[-1], clip.end_pose)) * clip.fps,
    )


def boundary_from_motion(
    motion: Motion, start: int, stop: int, clip: Clip, heading_offset_rad: float = 0.0
) -> Boundary:
    """The boundary poses of ``clip``, cut as frames ``[start, stop)`` of ``motion``."""
    del start  # the start boundary is the clip's own first frame
    return boundary_of(clip, end_frame_positions(motion, stop, heading_offset_rad))


def boundary_distances(
    boundaries: Sequence[Boundary], velocity_weight_s: float = 0.0
) -> np.ndarray:
    """Pose distance ``(C, C)`` float64, metres, from each clip's end to each clip's start.

    Entry ``[a, b]`` is the mean over joints of the distance between clip ``a``'s end boundary
    and clip ``b``'s start boundary (both root-aligned on the ground), plus
    ``velocity_weight_s`` times the mean joint velocity difference (m/s). Pairs on different
    skeletons are ``inf``: their joints cannot be compared.
    """
    n = len(boundaries)
    out = np.full((n, n), np.inf)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, b in enumerate(boundaries):
        groups.setdefault((b.joint_names, tuple(np.asarray(b.parents).tolist())), []).append(i)
    for idx in groups.values():
        ix = np.asarray(idx)
        end = np.stack([boundaries[i].end_pos for i in idx])
        start = np.stack([boundaries[i].start_pos for i in idx])
        d = np.linalg.norm(end[:, None] - start[None, :], axis=-1).mean(axis=-1)
        if velocity_weight_s > 0.0:
            ev = np.stack([boundaries[i].end_vel for i in idx])
            sv = np.stack([boundaries[i].start_vel for i in idx])
            d = d + velocity_weight_s * np.linalg.norm(ev[:, None] - sv[None, :], axis=-1).mean(-1)
        out[np.ix_(ix, ix)] = d
    return out
