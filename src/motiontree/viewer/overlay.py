"""The tree overlay: what the feasible motion tree holds, drawn over the level.

Glossary:
- Input: a ``TreeSnapshot`` (``Planner.snapshot()``): nodes in pre-order, each with its clip,
  world start pose ``(x, z, heading)``, end point ``(x, z)``, depth, parent, command-matching
  path priority and whether it is on the branch the planner would choose now. Core axes
  (+Y up, metres); drawing goes through ``coords.to_panda``.
- Points: every node's end point (the future root position after its clip) as a small flat
  diamond on the floor, coloured by priority on a log scale from dark blue (unlikely) to
  yellow-orange (what the command asks for). At most ``max_points`` (the highest priorities).
- Best branch: its points larger and green, joined by a green path from the avatar's next
  start along the most likely chain of clips.
- Ghosts: sampled frames of clips in the tree as faint see-through figures: the last frame of
  the best chain's clips (and their middle frames), then of the highest-priority other nodes,
  at most ``max_ghosts`` figures.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from panda3d.core import NodePath

from motiontree.motion.clip import to_world
from motiontree.viewer.config import VIEWER_DEFAULTS, ViewerConfig
from motiontree.viewer.coords import to_panda
from motiontree.viewer.geometry import make_mesh, translucent

# Priority colour ramp, low to high.
_RAMP = np.array([
    (0.16, 0.18, 0.55),
    (0.10, 0.52, 0.85),
    (0.20, 0.85, 0.80),
    (1.00, 0.90, 0.25),
    (1.00, 0.45, 0.10),
])


def priority_colours(priority: np.ndarray) -> np.ndarray:
    """RGB ``(n, 3)`` for path priorities ``(n,)`` in (0, 1], on a log scale over the set."""
    p = np.maximum(np.asarray(priority, dtype=np.float64), 1e-30)
    lp = np.log(p)
    if len(lp) == 0:
        return np.zeros((0, 3))
    lo, hi = float(np.percentile(lp, 2.0)), float(np.max(lp))
    u = np.clip((lp - lo) / (hi - lo), 0.0, 1.0) if hi - lo > 1e-9 else np.ones_like(lp)
    x = u * (len(_RAMP) - 1)
    i = np.minimum(x.astype(np.int64), len(_RAMP) - 2)
    a = (x - i)[:, None]
    return _RAMP[i] * (1.0 - a) + _RAMP[i + 1] * a


def best_chain(snap: Any) -> np.ndarray:
    """Indices into the snapshot along the most likely path of the best branch: its child of
    the root, then at each step the child with the highest priority."""
    n = snap.size
    if n <= 1:
        return np.zeros(0, dtype=np.int64)
    first = np.flatnonzero(snap.on_best_branch & (snap.depth == 1))
    if len(first) == 0:
        return np.zeros(0, dtype=np.int64)
    chain = [int(first[0])]
    parent = snap.parent
    while len(chain) <= n:
        kids = np.flatnonzero(parent == chain[-1])
        if len(kids) == 0:
            break
        chain.append(int(kids[np.argmax(snap.priority[kids])]))
    return np.array(chain, dtype=np.int64)


def _diamonds(xz: np.ndarray, size: float, lift: float) -> tuple[np.ndarray, np.ndarray]:
    """Flat diamonds around core ground points ``(n, 2)``: Panda vertices and triangles."""
    n = len(xz)
    centre = to_panda(np.column_stack((xz[:, 0], np.full(n, lift), xz[:, 1])))
    off = np.array([[size, 0, 0], [0, size, 0], [-size, 0, 0], [0, -size, 0]])
    v = (centre[:, None, :] + off[None]).reshape(-1, 3)
    t = (np.arange(n)[:, None] * 4 + np.array([0, 1, 2, 0, 2, 3])).reshape(-1, 3)
    return v, t


def _ribbon(points: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """A flat strip along Panda points ``(m, 3)`` (on the floor): vertices and triangles."""
    d = np.diff(points, axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1), 1e-9)[:, None]
    side = np.column_stack((-d[:, 1], d[:, 0], np.zeros(len(d)))) * (0.5 * width)
    a, b = points[:-1], points[1:]
    v = np.stack((a - side, a + side, b + side, b - side), axis=1).reshape(-1, 3)
    t = (np.arange(len(d))[:, None] * 4 + np.array([0, 1, 2, 0, 2, 3])).reshape(-1, 3)
    return v, t


def _prisms(a: np.ndarray, b: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Thin square prisms from ``a (n, 3)`` to ``b (n, 3)`` (Panda axes): vertices, triangles
    of the four sides (drawn two-sided)."""
    axis = b - a
    unit = axis / np.maximum(np.linalg.norm(axis, axis=1), 1e-9)[:, None]
    s1 = np.cross(unit, (0.0, 0.0, 1.0))
    weak = np.linalg.norm(s1, axis=1) < 1e-3
    s1[weak] = (1.0, 0.0, 0.0)
    s1 /= np.linalg.norm(s1, axis=1)[:, None]
    s2 = np.cross(unit, s1)
    h = 0.5 * width
    ring = np.stack((s1 + s2, s1 - s2, -s1 - s2, -s1 + s2), axis=1) * h  # (n, 4, 3)
    v = np.concatenate((a[:, None] + ring, b[:, None] + ring), axis=1)  # (n, 8, 3)
    quad = []
    for k in range(4):
        k2 = (k + 1) % 4
        quad += [k, k2, 4 + k2, k, 4 + k2, 4 + k]
    t = np.arange(len(a))[:, None] * 8 + np.array(quad)
    return v.reshape(-1, 3), t.reshape(-1, 3)


def _merge(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One mesh from several ``(vertices, triangles, colours)``: triangles renumbered."""
    offsets = np.cumsum([0] + [len(v) for v, _, _ in parts[:-1]])
    v = np.concatenate([p[0] for p in parts])
    t = np.concatenate([p[1] + o for p, o in zip(parts, offsets, strict=True)])
    c = np.concatenate([p[2] for p in parts])
    return v, t, c


class TreeOverlay:
    """Draws a ``TreeSnapshot`` under ``root`` (see the module glossary)."""

    def __init__(self, parent: NodePath, clipset: Any, config: ViewerConfig = VIEWER_DEFAULTS):
        self.config = config
        self.clipset = clipset
        self.root = parent.attachNewNode("tree_overlay")
        self.root.setLightOff()
        self.root.setTwoSided(True)
        self._parts: list[NodePath] = []
        self.n_points = 0
        self.n_best = 0
        self.n_ghosts = 0
        parents = np.asarray(clipset.clips[0].parents, dtype=np.int64)
        self._bones = np.flatnonzero(parents >= 0)
        self._bone_parents = parents[self._bones]

    @property
    def visible(self) -> bool:
        return not self.root.isHidden()

    def set_visible(self, on: bool) -> None:
        if on:
            self.root.show()
        else:
            self.root.hide()

    def clear(self) -> None:
        for p in self._parts:
            p.removeNode()
        self._parts = []
        self.n_points = self.n_best = self.n_ghosts = 0

    def update(self, snap: Any) -> None:
        """Replace the drawing with ``snap`` (a ``TreeSnapshot``), ghosts included."""
        self._draw([snap], self.config.max_points, ghosts=True)

    def update_many(self, snaps: list[Any], max_points: int) -> None:
        """Replace the drawing with the points and best branches of several trees (at most
        ``max_points`` points of each; no ghosts), in one mesh per layer."""
        self._draw(snaps, max_points, ghosts=False)

    def _draw(self, snaps: list[Any], max_points: int, ghosts: bool) -> None:
        self.clear()
        cfg = self.config
        lift = cfg.overlay_lift_m
        layers: list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = [[], [], [], []]
        for snap in snaps:
            if snap is None or snap.size == 0:
                continue
            chain = best_chain(snap)
            # Points: all but the root, the highest priorities first when there are too many.
            idx = np.arange(1, snap.size)
            if len(idx) > max_points:
                keep = np.argpartition(-snap.priority[idx], max_points - 1)[:max_points]
                idx = np.sort(idx[keep])
            # The chosen branch's points are drawn a little larger; the chain through it is
            # green.
            best = snap.on_best_branch[idx]
            colours = priority_colours(snap.priority[idx])
            for sel, size, sort in ((~best, cfg.point_size_m, 0),
                                    (best, cfg.point_size_m * 1.3, 1)):
                if not sel.any():
                    continue
                v, t = _diamonds(snap.end[idx[sel]], size, lift * (1 + sort))
                rgb = np.repeat(colours[sel], 4, axis=0)
                col = np.column_stack((rgb, np.full(len(rgb), cfg.point_alpha)))
                layers[sort].append((v, t, col))
            self.n_points += len(idx)
            self.n_best += int(best.sum())
            if len(chain):
                start = snap.pose[chain[0], :2]
                xz = np.vstack((start[None], snap.end[chain]))
                pts = to_panda(np.column_stack((xz[:, 0], np.full(len(xz), 2.0 * lift),
                                                xz[:, 1])))
                v, t = _ribbon(pts, cfg.path_width_m)
                layers[2].append((v, t, np.tile(cfg.best_colour, (len(v), 1))))
                dv, dtri = _diamonds(snap.end[chain], cfg.best_point_size_m, 2.5 * lift)
                layers[3].append((dv, dtri, np.tile(cfg.best_colour, (len(dv), 1))))
            if ghosts:
                self._draw_ghosts(snap, chain)
        names = ("tree_points", "tree_points", "best_path", "best_chain")
        for sort, parts in enumerate(layers):
            if parts:
                v, t, col = _merge(parts)
                self._add(make_mesh(names[sort], v, t, colours=col, dynamic=True), sort)

    def _ghost_frames(self, snap: Any, chain: np.ndarray) -> list[tuple[int, int, bool]]:
        """(node, clip frame, on the best chain) of the figures to draw, best chain first."""
        cfg = self.config
        out: list[tuple[int, int, bool]] = []
        nf = self.clipset.n_frames
        for i in chain:
            f = int(nf[snap.clip[i]])
            out.append((int(i), f // 2, True))
            out.append((int(i), f - 1, True))
        on_chain = np.zeros(snap.size, dtype=bool)
        on_chain[chain] = True
        on_chain[0] = True
        rest = np.flatnonzero(~on_chain)
        room = cfg.max_ghosts - len(out)
        if room > 0 and len(rest):
            # Spread the others over the tree: the likeliest nodes of each depth (ties to the
            # earlier node), then the likeliest of those. Only the few kept are sorted; a tree
            # has tens of thousands of nodes and this runs every few frames.
            per_depth = max(1, room // 3)
            picked: list[int] = []
            depths = snap.depth[rest]
            for d in np.unique(depths):
                at = rest[depths == d]
                if len(at) > per_depth:
                    p = snap.priority[at]
                    cut = np.partition(p, len(p) - per_depth)[len(p) - per_depth]
                    at = at[p >= cut]
                at = at[np.argsort(-snap.priority[at], kind="stable")][:per_depth]
                picked.extend(at.tolist())
            picked = sorted(picked, key=lambda k: -snap.priority[k])[:room]
            out.extend((k, int(nf[snap.clip[k]]) - 1, False) for k in picked)
        return out[: cfg.max_ghosts]

    def _draw_ghosts(self, snap: Any, chain: np.ndarray) -> None:
        cfg = self.config
        frames = self._ghost_frames(snap, chain)
        if not frames:
            return
        a_all, b_all, col_all = [], [], []
        for node, f, is_best in frames:
            clip = self.clipset.clips[int(snap.clip[node])]
            joints = to_panda(to_world(clip.positions[f].astype(np.float64), snap.pose[node]))
            a_all.append(joints[self._bone_parents])
            b_all.append(joints[self._bones])
            col_all.append(cfg.ghost_best_colour if is_best else cfg.ghost_colour)
        a = np.concatenate(a_all)
        b = np.concatenate(b_all)
        v, t = _prisms(a, b, cfg.ghost_bone_width_m)
        per = 8 * len(self._bones)
        col = np.repeat(np.array(col_all, dtype=np.float64), per, axis=0)
        self._add(make_mesh("ghosts", v, t, colours=col, dynamic=True), 4)
        self.n_ghosts = len(frames)

    def _add(self, node: Any, sort: int) -> None:
        self._parts.append(translucent(self.root.attachNewNode(node), 10 + sort))
