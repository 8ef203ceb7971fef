"""A plain-Python feasible motion tree: the readable oracle of ``fmt.Planner`` and its kernels.

Glossary:
- Poses are ``(x, z, heading)`` in metres and radians, world frame, +Y up, heading 0 facing
  +Z (ARCHITECTURE.md). A node is a dict in ``nodes[slot]``; ``children`` is a list.
- Storage mirrors the planner's, so that the two can be compared value for value: poses, ends,
  base and log path priorities are float32 (``np.float32`` scalars), the arithmetic is float64
  where the kernels compute in float64 and float32 where they subtract two float32 values.
- Slots: a node's index. Freed slots go on a last-in first-out free list and are reused before
  new ones; the planner does the same, so both number their nodes alike.
- The queue of leaves to expand is a binary max-heap of ``(float32 key, slot)`` entries with
  lazy deletion, with the kernel's tie rule (a pushed entry stops below a parent with an
  equal key; a sifted-down entry stops above children with equal keys, and of two equal
  children the left one rises). Breadth-first keys (minus the depth) tie all the time, and
  which of the tied leaves grows first is part of what the planner does, so the reference
  keeps that rule rather than assuming distinct keys.

Only test budgets (``grow(tests)``) exist here: no clock, no resumable refresh (a refresh
always completes before growth, as the planner's does under a test budget). Collision tests
go through the brute-force numpy oracle ``feasible_batch_numpy``. Not for the hot path: it
is slow on purpose, one dict per node.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
from typing import Any

import numpy as np

from motiontree.planner.config import PlannerConfig
from motiontree.planner.stats import ChoiceStats
from motiontree.planner.strategies import (
    BASE_DEPTH,
    BASE_HYBRID,
    BASE_STATISTICS,
    Strategy,
    get_strategy,
)
from motiontree.scene.collision import CollisionWorld, feasible_batch_numpy

F32 = np.float32

# The C library's single-precision cosine and sine: what the compiled kernel calls for a
# float32 argument (numpy's own float32 versions differ in the last bit now and then).
_LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
_LIBM.cosf.restype = _LIBM.sinf.restype = ctypes.c_float
_LIBM.cosf.argtypes = _LIBM.sinf.argtypes = [ctypes.c_float]


def _cos_sin_f32(h: np.float32) -> tuple[float, float]:
    return float(_LIBM.cosf(h)), float(_LIBM.sinf(h))


class ReferenceTree:
    """The feasible motion tree of ``fmt.Planner`` (same arguments), written plainly.

    ``graph`` is a ``MotionGraph`` (its ``clipset``, ``succ_offset`` and ``succ``), ``world``
    the scene's ``CollisionWorld``; ``strategy`` a number 0-4 or a name; the statistics
    strategies (3, 4) need ``stats``.
    """

    def __init__(
        self,
        graph: Any,
        world: CollisionWorld,
        config: PlannerConfig | None = None,
        strategy: int | str | Strategy = 1,
        stats: ChoiceStats | None = None,
    ) -> None:
        self.config = config or PlannerConfig()
        self.strategy = get_strategy(strategy)
        self.graph = graph
        self.clipset = graph.clipset
        self.world = world
        cs = self.clipset
        self.succ = [
            [int(s) for s in graph.succ[graph.succ_offset[c] : graph.succ_offset[c + 1]]]
            for c in range(cs.n_clips)
        ]
        self.clip_dur = [float(n) / cs.fps for n in cs.n_frames]
        speed = np.hypot(cs.end_pose[:, 0], cs.end_pose[:, 1]) * cs.fps / cs.n_frames
        moving = speed[speed > 0.2]
        self.progress_ref = float(np.median(moving)) if len(moving) else 0.5
        if stats is not None:
            st = stats.for_clips(cs.names)
            self.cell_p, self.trans_p = st.tables()
            self.stat_shape = (int(st.shape[0]), int(st.shape[1]))
            self.stat_origin = (float(st.origin[0]), float(st.origin[1]))
            self.stat_cell = float(st.cell_m)
        else:
            self.cell_p = np.zeros((1, cs.n_clips), dtype=np.float32)
            self.trans_p = np.full((cs.n_clips, cs.n_clips), 1.0 / cs.n_clips, dtype=np.float32)
            self.stat_shape = (0, 0)
            self.stat_origin = (0.0, 0.0)
            self.stat_cell = 1.0
        self.fallback = [
            int(c)
            for c in dict.fromkeys(
                int(c) for tag in ("idle", "stay", "stop") for c in cs.tagged(tag)
            )
        ]
        self.command = (0.0, 0.0)
        self.stay = True
        self.nodes: dict[int, dict[str, Any]] = {}
        self.root = -1
        self.free: list[int] = []  # freed slots, the last freed reused first
        self.next_slot = 0
        self.heap: list[tuple[np.float32, int]] = []
        self.defer: list[int] = []  # leaves at the depth cut-off
        self.refresh_pending = False

    # -- commands ------------------------------------------------------------------------

    def reset(self, clip: int, pose: np.ndarray) -> None:
        """A new tree: ``clip`` playing from world ``pose (3,)`` float64 (must be free)."""
        pose = np.asarray(pose, dtype=np.float64)
        if not self.is_free(clip, pose):
            raise ValueError("the root clip collides")
        self.nodes = {}
        self.free = []
        self.next_slot = 0
        self.heap = []
        self.defer = []
        end = self._compose(pose, self.clipset.end_pose[clip])
        k = self._new_node(clip, -1, 0, pose, end[:2])
        self.root = k
        self.refresh_pending = self.strategy.refresh
        self._queue(k)

    def set_command(self, u_world: np.ndarray) -> None:
        """The world direction ``(2,)`` wanted; shorter than ``min_command`` means "stay"."""
        u = (float(u_world[0]), float(u_world[1]))
        stay = bool(np.hypot(u[0], u[1]) < self.config.min_command)
        if (u, stay) != (self.command, self.stay):
            self.command, self.stay = u, stay
            self.refresh_pending = self.strategy.refresh

    def grow(self, max_tests: int) -> tuple[int, int, str]:
        """Expand the best leaves until ``max_tests`` tests are done (never splitting an
        expansion): ``(tests, nodes added, "budget" | "empty" | "full")``."""
        if self.refresh_pending:
            self._refresh()
        tests = added = 0
        while tests < max_tests:
            if not self.heap:
                return tests, added, "empty"
            key, k = self._pop()
            node = self.nodes.get(k)
            if node is None or node["expanded"] or node["deferred"]:
                continue
            if key != F32(self._key(k)):
                continue  # an entry of an earlier occupant of this slot
            if self._rel_depth(k) >= self.config.max_depth:
                self._queue(k)
                continue
            if len(self.nodes) + len(self.succ[node["clip"]]) > self.config.max_nodes:
                self._push(F32(self._key(k)), k)
                return tests, added, "full"
            t, a = self._expand(k)
            tests += t
            added += a
        return tests, added, "budget"

    def select_next(self) -> tuple[int, np.ndarray, str]:
        """``(clip, start pose (3,) float64, status)`` of the next clip, re-rooting there;
        status ``"ok"``, ``"fallback"`` or ``"hold"`` as ``SelectStatus``."""
        root = self.nodes[self.root]
        if not root["expanded"]:
            need = len(self.succ[root["clip"]])
            if len(self.nodes) + need <= self.config.max_nodes:
                self._expand(self.root)
        scores = self.branch_scores()
        if scores:
            best = max(scores, key=lambda kv: kv[1])[0]  # the first of equal scores
            node = self.nodes[best]
            pose = np.array(node["pose"], dtype=np.float64)
            self._reroot(best)
            return node["clip"], pose, "ok"
        pose = self.root_end_pose()
        for c in self.fallback:
            if self.is_free(c, pose):
                self.reset(c, pose)
                return c, pose, "fallback"
        return root["clip"], np.array(root["pose"], dtype=np.float64), "hold"

    # -- reading -------------------------------------------------------------------------

    def preorder(self, top: int | None = None) -> list[int]:
        """Slots of the subtree of ``top`` (the root by default), parents before children."""
        out: list[int] = []
        stack = [self.root if top is None else top]
        while stack:
            k = stack.pop()
            out.append(k)
            stack.extend(reversed(self.nodes[k]["children"]))
        return out

    def command_priority(self, k: int) -> float:
        """Product of command-matching base priorities from the root down to ``k``."""
        p = 1.0
        path = []
        while k != self.root:
            path.append(k)
            k = self.nodes[k]["parent"]
        for n in reversed(path):
            p = p * self._cmd_base(n)
        return p

    def branch_scores(self) -> list[tuple[int, float]]:
        """``(child slot, score)`` for each child of the root, in child order (``fmt``'s
        ``select_next``: best or summed path priority per depth, weighted by depth)."""
        w = self.config.depth_weight
        best_only = self.config.selection == "best"
        out = []
        for c in self.nodes[self.root]["children"]:
            total = 0.0
            best: dict[int, float] = {}
            lp = {0: 1.0}
            open_leaf = False
            for n in self.preorder(c):
                d = self._rel_depth(n)
                if not self.nodes[n]["expanded"]:
                    open_leaf = True
                lp[d] = lp[d - 1] * self._cmd_base(n)
                if best_only:
                    best[d] = max(best.get(d, 0.0), lp[d])
                else:
                    total += w ** (d - 1) * lp[d]
            if best_only:
                for d in range(1, self.config.max_depth + 2):
                    total += w ** (d - 1) * best.get(d, 0.0)
            if not open_leaf:
                total *= 1e-6
            out.append((c, total))
        return out

    def root_end_pose(self) -> np.ndarray:
        root = self.nodes[self.root]
        pose = np.array(root["pose"], dtype=np.float64)
        return self._compose(pose, self.clipset.end_pose[root["clip"]])

    def is_free(self, clip: int, pose: np.ndarray) -> bool:
        return bool(self._free([clip], pose)[0])

    # -- internals -----------------------------------------------------------------------

    def _free(self, clips: list[int], pose: np.ndarray) -> np.ndarray:
        poses = np.tile(np.asarray(pose, dtype=np.float64), (len(clips), 1))
        return feasible_batch_numpy(
            self.world.boxes, self.world.bounds, self.clipset, np.array(clips), poses
        )

    @staticmethod
    def _compose(pose: np.ndarray, delta: np.ndarray) -> np.ndarray:
        c, s = np.cos(pose[2]), np.sin(pose[2])
        return np.array(
            [
                pose[0] + delta[0] * c + delta[1] * s,
                pose[1] - delta[0] * s + delta[1] * c,
                pose[2] + delta[2],
            ]
        )

    def _new_node(self, clip: int, parent: int, depth: int, pose: Any, end: Any) -> int:
        if self.free:
            k = self.free.pop()
        else:
            k = self.next_slot
            self.next_slot += 1
        self.nodes[k] = {
            "clip": clip,
            "parent": parent,
            "children": [],
            "depth": depth,
            "pose": tuple(F32(v) for v in pose),
            "end": tuple(F32(v) for v in end),
            "base": F32(1.0),
            "logp": F32(0.0),
            "expanded": False,
            "deferred": False,
        }
        return k

    def _rel_depth(self, k: int) -> int:
        return self.nodes[k]["depth"] - self.nodes[self.root]["depth"]

    def _cmd_base(self, k: int) -> float:
        c = self.config
        node = self.nodes[k]
        root = self.nodes[self.root]
        ex, ez = float(node["end"][0]), float(node["end"][1])
        lo, hi = c.g_lo, c.g_hi
        if self.stay:
            dx = ex - float(root["end"][0])
            dz = ez - float(root["end"][1])
            d = math.sqrt(dx * dx + dz * dz) / c.stay_scale_m
            return lo + (hi - lo) * math.exp(-d * d)
        vx = ex - float(root["pose"][0])
        vz = ez - float(root["pose"][1])
        nv = math.sqrt(vx * vx + vz * vz)
        ux, uz = self.command
        nu = math.sqrt(ux * ux + uz * uz)
        cos_a = (vx * ux + vz * uz) / (nv * nu) if nv > 1e-9 and nu > 1e-12 else 0.0
        g = lo + (hi - lo) * (0.5 * (1.0 + cos_a)) ** c.g_power
        w = c.progress_weight
        if w <= 0.0 or nu <= 1e-12:
            return g
        # The clip's own travel, float32 minus float32 as the kernel stores both ends.
        rx = float(node["end"][0] - node["pose"][0])
        rz = float(node["end"][1] - node["pose"][1])
        prog = (rx * ux + rz * uz) / (nu * self.progress_ref * self.clip_dur[node["clip"]])
        prog = min(max(prog, 0.0), 1.0)
        return g * (1.0 - w + w * prog)

    def _stat_base(self, k: int) -> float:
        node = self.nodes[k]
        c = node["clip"]
        pt = float(self.trans_p[self.nodes[node["parent"]]["clip"], c])
        ix = int(math.floor((float(node["pose"][0]) - self.stat_origin[0]) / self.stat_cell))
        iz = int(math.floor((float(node["pose"][1]) - self.stat_origin[1]) / self.stat_cell))
        prob = pt
        if 0 <= ix < self.stat_shape[0] and 0 <= iz < self.stat_shape[1]:
            pc = float(self.cell_p[ix * self.stat_shape[1] + iz, c])
            if pc > 0.0:
                prob = 0.5 * (pc + pt)
        return self.config.g_lo + (self.config.g_hi - self.config.g_lo) * prob

    def _base(self, k: int) -> float:
        base = self.strategy.base
        if base == BASE_STATISTICS:
            return self._stat_base(k)
        cm = self._cmd_base(k)
        if base == BASE_HYBRID:
            w = self.config.hybrid_weight
            return w * cm + (1.0 - w) * self._stat_base(k)
        return cm

    def _key(self, k: int) -> float:
        node = self.nodes[k]
        if self.strategy.base == BASE_DEPTH:
            return -float(node["depth"])
        return float(node["logp"])

    def _set_priority(self, k: int) -> None:
        node = self.nodes[k]
        b = self._base(k)
        node["base"] = F32(b)
        # A base of 0 (progress_weight 1 and a clip that makes no progress) is a log of
        # minus infinity, as in the kernel: such a leaf grows last.
        log_b = math.log(b) if b > 0.0 else -math.inf
        node["logp"] = F32(float(self.nodes[node["parent"]]["logp"]) + log_b)

    def _expand(self, leaf: int) -> tuple[int, int]:
        node = self.nodes[leaf]
        c = node["clip"]
        # The kernel reads the leaf's heading as the float32 it is stored as, so it turns the
        # clip's end offset by a single-precision cosine and sine.
        cs, sn = _cos_sin_f32(node["pose"][2])
        dx, dz, dh = (float(v) for v in self.clipset.end_pose[c])
        px = float(node["pose"][0]) + dx * cs + dz * sn
        pz = float(node["pose"][1]) - dx * sn + dz * cs
        ph = float(node["pose"][2]) + dh
        ph -= 2.0 * math.pi * math.floor((ph + math.pi) / (2.0 * math.pi))
        succ = self.succ[c]
        feasible = self._free(succ, np.array([px, pz, ph])) if succ else np.zeros(0, bool)
        added = 0
        # Successors are tried last to first and each new child goes first in the list, so
        # the children end up in successor order (and their slots in the reverse order).
        for s, ok in reversed(list(zip(succ, feasible, strict=True))):
            if not ok:
                continue
            ex, ez = (float(v) for v in self.clipset.end_pose[s][:2])
            end = (
                px + ex * math.cos(ph) + ez * math.sin(ph),
                pz - ex * math.sin(ph) + ez * math.cos(ph),
            )
            k = self._new_node(s, leaf, node["depth"] + 1, (px, pz, ph), end)
            node["children"].insert(0, k)
            self._set_priority(k)
            self._queue(k)
            added += 1
        node["expanded"] = True
        return len(succ), added

    def _queue(self, k: int) -> None:
        node = self.nodes[k]
        if self._rel_depth(k) >= self.config.max_depth:
            if not node["deferred"]:
                node["deferred"] = True
                self.defer.append(k)
            return
        if not self._push(F32(self._key(k)), k):
            self._rebuild_queue()
            self._push(F32(self._key(k)), k)

    def _rebuild_queue(self) -> None:
        """Drop stale entries: every alive unexpanded leaf again, in slot order."""
        self.heap = []
        self.defer = []
        for node in self.nodes.values():
            node["deferred"] = False
        for k in sorted(self.nodes):
            if not self.nodes[k]["expanded"]:
                if self._rel_depth(k) >= self.config.max_depth:
                    self.nodes[k]["deferred"] = True
                    self.defer.append(k)
                else:
                    self._push(F32(self._key(k)), k)

    def _refresh(self) -> None:
        """New base and path priorities for every node with the current command; the queue
        becomes every open leaf (in pre-order), heapified."""
        self.refresh_pending = False
        root = self.nodes[self.root]
        root["base"], root["logp"] = F32(1.0), F32(0.0)
        self.heap = []
        self.defer = []
        for k in self.preorder():
            node = self.nodes[k]
            if k != self.root:
                self._set_priority(k)
            node["deferred"] = False
            if not node["expanded"]:
                if self._rel_depth(k) >= self.config.max_depth:
                    node["deferred"] = True
                    self.defer.append(k)
                else:
                    self.heap.append((F32(self._key(k)), k))
        for i in range(len(self.heap) // 2 - 1, -1, -1):
            self._sift_down(i, self.heap[i])

    def _free_subtree(self, top: int) -> None:
        """Free ``top`` and its subtree, children before parents, first child first."""
        for c in list(self.nodes[top]["children"]):
            self._free_subtree(c)
        del self.nodes[top]
        self.free.append(top)

    def _reroot(self, new_root: int) -> None:
        old = self.root
        for c in self.nodes[old]["children"]:
            if c != new_root:
                self._free_subtree(c)
        self.nodes[old]["children"] = []
        self._free_subtree(old)
        self.nodes[new_root]["parent"] = -1
        self.root = new_root
        self.refresh_pending = self.strategy.refresh
        # Leaves at the old cut-off are one level shallower now.
        pending, self.defer = self.defer, []
        for k in pending:
            node = self.nodes.get(k)
            if node is not None and node["deferred"] and not node["expanded"]:
                node["deferred"] = False
                self._queue(k)

    # -- the heap (the kernel's tie rule; see the module docstring) -----------------------

    def _push(self, key: np.float32, k: int) -> bool:
        if len(self.heap) >= self.config.max_nodes:
            return False
        self.heap.append((key, k))
        i = len(self.heap) - 1
        while i > 0:
            p = (i - 1) // 2
            if self.heap[p][0] >= key:
                break
            self.heap[i] = self.heap[p]
            i = p
        self.heap[i] = (key, k)
        return True

    def _pop(self) -> tuple[np.float32, int]:
        top = self.heap[0]
        last = self.heap.pop()
        if self.heap:
            self._sift_down(0, last)
        return top

    def _sift_down(self, i: int, entry: tuple[np.float32, int]) -> None:
        n = len(self.heap)
        while True:
            c = 2 * i + 1
            if c >= n:
                break
            if c + 1 < n and self.heap[c + 1][0] > self.heap[c][0]:
                c += 1
            if self.heap[c][0] <= entry[0]:
                break
            self.heap[i] = self.heap[c]
            i = c
        self.heap[i] = entry
