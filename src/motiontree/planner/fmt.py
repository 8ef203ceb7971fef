"""The feasible motion tree (FMT): a look-ahead tree of collision-free clip sequences.

Glossary:
- The root is the clip now playing, at the world pose where it started. A child is a
  successor clip (by the motion graph) placed where its parent ends. A node exists only if
  its clip is free of collision in every frame from its pose.
- Poses are ``(x, z, heading)`` in metres and radians, world frame, +Y up (ARCHITECTURE.md).
- Growth runs in the spare time of each frame (``grow(budget)``); when the root clip has
  played out, ``select_next()`` picks a child of the root, makes it the root and frees the
  other branches.
- Time (scenes with moving boxes or other avatars' timed boxes, a ``TimedWorld``): every node
  is tested at the world times its frames would be shown. ``set_root_time`` says when the
  root clip started; a node's clip starts when its parent's ends (``tend``, seconds along the
  path). Static worlds test exactly as before and ignore the clock.
- Memory: every array is allocated once at ``PlannerConfig.max_nodes``; ``BYTES_PER_NODE``
  bytes per node of capacity (node fields, heap entry and cut-off queue together).

The kernels doing the work are in ``kernels``; this class keeps the arrays and the budget.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from motiontree.errors import InputError
from motiontree.motion.spring import desired_trajectory, full_speed
from motiontree.planner import kernels as K
from motiontree.planner.budget import Budget, Deadline, TestBudget
from motiontree.planner.config import PlannerConfig
from motiontree.planner.stats import ChoiceStats
from motiontree.planner.strategies import Strategy, get_strategy
from motiontree.scene.collision import (
    CollisionWorld,
    clip_is_free,
    clipset_kernel_args,
)
from motiontree.scene.moving import MovingBoxes, path_boxes
from motiontree.scene.timed import TimedBoxes, TimedWorld, clip_is_free_at, feasible_at_numpy

# Root start times closer than this (seconds) are the same time: the tree keeps its nodes
# (``tend`` is float32: a minute into a run it is exact to a few microseconds).
ROOT_TIME_TOL_S = 1e-3

#: ``commit_filter(clip, pose, t_start_s)``: whether the crowd lets the avatar commit to
#: ``clip`` from ground pose ``pose (3,)`` starting at world time ``t_start_s``.
CommitFilter = Callable[[int, np.ndarray, float], bool]

if TYPE_CHECKING:
    from motiontree.graph import MotionGraph

_NODE_FIELDS: dict[str, tuple[tuple[int, ...], type]] = {
    "clip": ((), np.int32),
    "parent": ((), np.int32),
    "child": ((), np.int32),
    "sib": ((), np.int32),
    "depth": ((), np.int32),
    "flags": ((), np.uint8),
    "pose": ((3,), np.float32),
    "end": ((2,), np.float32),
    "logp": ((), np.float32),
    "hkey": ((), np.float32),
    "hnode": ((), np.int32),
    "defer": ((), np.int32),
    "tend": ((), np.float32),
}
BYTES_PER_NODE = sum(
    int(np.prod(shape, dtype=np.int64)) * np.dtype(dt).itemsize
    for shape, dt in _NODE_FIELDS.values()
)



class GrowStop(enum.StrEnum):
    """Why one ``grow`` call stopped; the values are what JSON and CSV output write."""

    BUDGET = "budget"  # the budget ran out
    EMPTY = "empty"  # nothing left to expand (every leaf is cut off)
    FULL = "full"  # the node capacity is reached


_REASONS = {K.R_BUDGET: GrowStop.BUDGET, K.R_EMPTY: GrowStop.EMPTY, K.R_FULL: GrowStop.FULL}


class SelectStatus(enum.Enum):
    """How ``select_next`` found the next clip."""

    OK = "ok"  # a child of the root
    FALLBACK = "fallback"  # no feasible child: a feasible idle/stop clip instead (a forced stop)
    HOLD = "hold"  # nothing feasible at all: hold the last pose and ask again next frame


@dataclass(frozen=True)
class GrowReport:
    """What one ``grow`` call did."""

    tests: int  # feasibility tests done
    nodes_added: int
    time_s: float  # by the budget's clock (0 for a test budget's clock-free run)
    overrun_s: float  # past the deadline; 0 for a test budget
    reason: GrowStop


@dataclass(frozen=True)
class RepairReport:
    """What one ``repair`` did: nodes looked at, tested again, and freed (pruned with their
    subtrees)."""

    visited: int
    rechecked: int
    freed: int


@dataclass(frozen=True)
class Selection:
    """The next clip to play and where."""

    clip: int
    pose: np.ndarray  # (3,) float64 world start pose
    status: SelectStatus
    tests: int  # tests done at selection time (expanding an unexpanded root, fallbacks)
    frame: int = 0  # clip frame to start at (``pose`` is that frame's ground pose)


@dataclass(frozen=True)
class TreeSnapshot:
    """The alive nodes in pre-order (the root first), for drawing and tests."""

    node: np.ndarray  # (n,) int32 slot indices
    clip: np.ndarray  # (n,) int32
    pose: np.ndarray  # (n, 3) float64
    end: np.ndarray  # (n, 2) float64 world (x, z) where each clip ends
    depth: np.ndarray  # (n,) int32 relative to the root
    parent: np.ndarray  # (n,) int32 index into these arrays, -1 for the root
    priority: np.ndarray  # (n,) float64 command-matching path priority
    growth_priority: np.ndarray  # (n,) float64 the strategy's own path priority
    expanded: np.ndarray  # (n,) bool
    on_best_branch: np.ndarray  # (n,) bool: the branch select_next would choose now

    @property
    def size(self) -> int:
        return int(self.node.shape[0])


def _branch_scores(tree: K.TreeArrays, prio: K.PrioArrays, timed: bool, max_depth: int,
                   safe_s: float, max_children: int, cont: np.ndarray | None = None,
                   keep_bonus: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``Planner.branch_scores`` of the tree stored in ``tree``; ``cont`` is the graph's
    continuation of each clip (-1: none), for ``keep_bonus``."""
    out_child = np.empty(max_children, dtype=np.int64)
    out_score = np.empty(max_children, dtype=np.float64)
    if not timed:
        m = K.branch_scores(tree, prio, max_depth, out_child, out_score)
        return out_child[:m], out_score[:m]
    out_reach = np.empty(max_children, dtype=np.float64)
    m = K.branch_reach(tree, out_child, out_score, out_reach)
    score, reach = out_score[:m], out_reach[:m]
    if m and np.isfinite(reach).any():
        # Proven free far enough ahead first: a choice whose open futures all lie near must
        # not win on a good-looking start.
        need = min(safe_s, float(reach.max()))
        score = np.where(reach >= need - 1e-6, score, -np.inf)
    if m and keep_bonus > 0.0 and cont is not None:
        # The motion playing goes on unless another is better by the bonus: near-equal
        # scores must not flip the avatar between starting and standing at every decision.
        going_on = cont[tree.clip[tree.meta[K.M_ROOT]]]
        if going_on >= 0:
            score = np.where(tree.clip[out_child[:m]] == going_on, score + keep_bonus, score)
    return out_child[:m], score


def _best_of(nodes: np.ndarray, scores: np.ndarray) -> int:
    """``Planner.best_child`` from the root's children and their scores."""
    if not len(nodes):
        return -1
    if not np.isfinite(scores).any():
        # Every branch is a proven dead end: the first (the successor listed first).
        return int(nodes[0])
    return int(nodes[int(np.argmax(scores))])


@dataclass(frozen=True, eq=False)
class TreeCopy:
    """A tree's storage and what its priorities read, as ``Planner.tree_copy`` took them:
    ``snapshot()`` reads only these, so it may run on another thread (its kernels let go of
    Python's lock) while the planner grows on."""

    tree: K.TreeArrays
    prio: K.PrioArrays
    timed: bool
    max_depth: int
    safe_s: float
    max_children: int
    cont: np.ndarray | None = None
    keep_bonus: float = 0.0

    @property
    def size(self) -> int:
        """Alive nodes, the root included."""
        return int(self.tree.meta[K.M_ALIVE])

    def snapshot(self) -> TreeSnapshot:
        """Copies of the alive nodes' data in pre-order (allocates; not for the hot path)."""
        a = self.tree
        root = int(a.meta[K.M_ROOT])
        cap = a.clip.shape[0]
        prio = np.zeros(cap, dtype=np.float64)
        order = np.empty(self.size, dtype=np.int64)
        m = K.command_priorities(a, self.prio, prio, order)
        order = order[:m]
        pos = np.full(cap, -1, dtype=np.int64)
        pos[order] = np.arange(m)
        parent_slots = a.parent[order]
        parent_idx = np.where(parent_slots >= 0, pos[np.maximum(parent_slots, 0)], -1)
        depth = a.depth[order] - a.depth[root]
        best_branch = np.zeros(m, dtype=bool)
        chosen = _best_of(*_branch_scores(a, self.prio, self.timed, self.max_depth,
                                          self.safe_s, self.max_children, self.cont,
                                          self.keep_bonus))
        if chosen >= 0:
            best = pos[chosen]
            # Pre-order: a subtree is the run of nodes after it until depth returns to its own.
            after = np.flatnonzero(depth[best + 1 :] <= depth[best])
            end_i = best + 1 + int(after[0]) if len(after) else m
            best_branch[best:end_i] = True
        return TreeSnapshot(
            node=order.astype(np.int32),
            clip=a.clip[order].copy(),
            pose=a.pose[order].astype(np.float64),
            end=a.end[order].astype(np.float64),
            depth=depth.astype(np.int32),
            parent=parent_idx.astype(np.int32),
            priority=prio[order],
            growth_priority=np.exp(a.logp[order].astype(np.float64) - float(a.logp[root])),
            expanded=(a.flags[order] & K.EXPANDED) > 0,
            on_best_branch=best_branch,
        )


class Planner:
    """Grows and reads a feasible motion tree over a motion graph in a scene.

    ``graph`` is a ``motiontree.graph.MotionGraph`` (its ``clipset`` and successor lists),
    ``world`` the scene's ``CollisionWorld``, or a ``TimedWorld`` when boxes move (then nodes
    are tested at their times, see the module glossary). ``strategy`` is a number 0-4 or a name from
    ``STRATEGIES``; the statistics strategies (3, 4) need ``stats``.
    """

    _a: dict[str, np.ndarray]  # node field name -> (max_nodes, ...) array, see _NODE_FIELDS

    def __init__(
        self,
        graph: MotionGraph,
        world: CollisionWorld | TimedWorld,
        config: PlannerConfig | None = None,
        strategy: int | str | Strategy = 1,
        stats: ChoiceStats | None = None,
        name: str | None = None,
    ) -> None:
        self.config = config or PlannerConfig()
        self.strategy = get_strategy(strategy)
        self._name = name
        self.graph = graph
        self.clipset = graph.clipset
        timed_world = world if isinstance(world, TimedWorld) else TimedWorld(world)
        self.world = timed_world.world
        self.timed_world = timed_world
        cs = self.clipset
        if self.strategy.needs_stats and stats is None:
            raise InputError(
                f"strategy {self.strategy.number} ({self.strategy.name}) needs a statistics file"
            )
        self._succ_offset = np.ascontiguousarray(graph.succ_offset, dtype=np.int64)
        self._succ = np.ascontiguousarray(graph.succ, dtype=np.int64)
        # The most children a node can have: the size of the selection buffers.
        self._max_children = min(
            self.config.max_nodes, max(1, int(np.diff(self._succ_offset).max(initial=1)))
        )
        self._end_pose = np.ascontiguousarray(cs.end_pose, dtype=np.float64)
        self._clip_dur = cs.n_frames.astype(np.float64) / cs.fps
        self._clip_args = clipset_kernel_args(cs)
        self._world_args, self._moving_args, self._timed_args = timed_world.kernel_args()
        self._scratch = timed_world.new_scratch()
        self._tpar = np.zeros(K.N_TPAR, dtype=np.float64)
        self._tpar[K.T_FPS] = float(cs.fps)
        # Timed once given a TimedWorld (even an empty one: a crowd's boxes come and go).
        self._timed = isinstance(world, TimedWorld)
        #: Optional crowd rule consulted by ``select_next`` (see ``CommitFilter``).
        self.commit_filter: CommitFilter | None = None
        n = self.config.max_nodes
        self._a = {
            name: np.zeros((n, *shape), dtype=dt) for name, (shape, dt) in _NODE_FIELDS.items()
        }
        self.meta = np.zeros(K.N_META, dtype=np.int64)
        self.fpar = np.zeros(K.N_FPAR, dtype=np.float64)
        c = self.config
        self.fpar[K.P_LO], self.fpar[K.P_HI], self.fpar[K.P_POW] = c.g_lo, c.g_hi, c.g_power
        self.fpar[K.P_STAY_SCALE] = c.stay_scale_m
        self.fpar[K.P_HYBRID_W] = c.hybrid_weight
        self.fpar[K.P_DEPTH_W] = c.depth_weight
        self.fpar[K.P_STAY] = 1.0
        self.fpar[K.P_PROGRESS_W] = c.progress_weight
        self.fpar[K.P_PROGRESS_REF] = self._progress_ref(cs)
        self.fpar[K.P_SELECT_BEST] = 1.0 if c.selection == "best" else 0.0
        self.meta[K.M_STRATEGY] = self.strategy.base
        self.meta[K.M_MAXDEPTH] = c.max_depth
        if self.strategy.timed:
            if not (np.isfinite(c.horizon_s) and c.horizon_s > 0.0):
                raise ValueError(f"a timed strategy needs a horizon above 0 s, got {c.horizon_s}")
            self.fpar[K.P_HORIZON_S] = c.horizon_s
        self.fpar[K.P_TRAJ_DT] = c.trajectory_step_s
        self.fpar[K.P_TRAJ_INV_VAR] = 1.0 / c.trajectory_sigma_m**2
        self.fpar[K.P_TRAJ_HEAD_W] = c.trajectory_heading_weight
        self.fpar[K.P_TRAJ_NOMINAL_S] = c.trajectory_nominal_s
        self.fpar[K.P_TIME_REWARD] = c.time_reward_per_s
        self.fpar[K.P_TRAJ_DECAY_S] = c.trajectory_decay_s
        self.fpar[K.P_TRAJ_PROGRESS] = c.trajectory_progress_per_m
        if self.strategy.timed:
            self.fpar[K.P_FINE_S] = c.fine_s
        # Fine edges: the graph's costed edges (a segmented graph's exits).
        self._succ_fine = (
            np.zeros(len(self._succ), dtype=np.uint8)
            if graph.edge_cost is None
            else (graph.edge_cost > 0.0).astype(np.uint8)
        )
        self._speed = c.speed_mps if c.speed_mps is not None else full_speed(cs)
        if self.strategy.timed:
            self.fpar[K.P_TRAJ_RATE] = (
                c.time_reward_per_s + c.trajectory_progress_per_m * self.fpar[K.P_PROGRESS_REF]
            )
        # Where a clip's root is heading as it ends (clip frame, m/s): the velocity the desired
        # trajectory starts from when that clip is the root.
        last = np.array([clip.root_track[-1] for clip in cs.clips])
        self._end_vel = (cs.end_pose[:, :2] - last[:, :2]) * cs.fps
        n_traj = int(np.ceil(c.horizon_s / c.trajectory_step_s)) + 2 if self.strategy.timed else 1
        self._traj = np.zeros((n_traj, 3), dtype=np.float64)
        self._traj_times = np.arange(n_traj) * c.trajectory_step_s
        self._clip_turn = np.ascontiguousarray(cs.end_pose[:, 2], dtype=np.float64)
        # The cost of switching into a clip: the largest edge cost into it (exact for segmented
        # graphs, where every edge into a transition segment is the same exit).
        # Runs of clips playing one motion (a segmented graph's continuations): coarse nodes.
        n_clips = cs.n_clips
        cont = (
            np.full(n_clips, -1, dtype=np.int64)
            if graph.continuation is None
            else np.ascontiguousarray(graph.continuation, dtype=np.int64)
        )
        # Tree repair (a world that moves) re-tests a node by its first clip alone, so a world
        # that moves grows fine nodes only.
        self._coarse = bool(
            self.strategy.timed and c.coarse and graph.continuation is not None
            and not self._timed
        )
        self._cont = cont
        self._keep_bonus = c.keep_bonus if self.strategy.timed else 0.0
        # Crouching costs where standing would do as well (a player who lets go of the keys
        # expects the avatar to stand, not to squat).
        crouch = np.zeros(n_clips, dtype=np.float64)
        crouch[cs.tagged("crouch")] = 1.0
        self._clip_effort = crouch * c.crouch_cost_per_s * self._clip_dur
        self._chain_last, sums = _runs(
            cont, self._clip_dur,
            np.stack((self._clip_dur, self._clip_turn, self._clip_effort), axis=1),
            c.coarse_max_s,
        )
        self._chain_dur, self._chain_turn, self._chain_effort = (
            np.ascontiguousarray(sums[:, i]) for i in range(3)
        )
        self.meta[K.M_COARSE] = 1 if self._coarse else 0
        if self._coarse:
            # Exits grow from every fine node: fine nodes exist only near the root.
            self.fpar[K.P_FINE_S] = 0.0
        self._clip_cost = np.zeros(cs.n_clips, dtype=np.float64)
        if graph.edge_cost is not None:
            np.maximum.at(self._clip_cost, self._succ, graph.edge_cost * c.switch_cost_per_m)
        if stats is not None:
            st = stats.for_clips(cs.names)
            cell_p, trans_p = st.tables()
            self._stat_shape = np.ascontiguousarray(st.shape, dtype=np.int64)
            self.fpar[K.P_STAT_OX], self.fpar[K.P_STAT_OZ] = st.origin
            self.fpar[K.P_STAT_CELL] = st.cell_m
        else:
            cell_p = np.zeros((1, cs.n_clips), dtype=np.float32)
            trans_p = np.full((cs.n_clips, cs.n_clips), 1.0 / cs.n_clips, dtype=np.float32)
            self._stat_shape = np.zeros(2, dtype=np.int64)
            self.fpar[K.P_STAT_CELL] = 1.0
        self._cell_p = np.ascontiguousarray(cell_p)
        self._trans_p = np.ascontiguousarray(trans_p)
        self._counts = np.zeros(2, dtype=np.int64)
        # The kernels' argument bundles (see the kernels module glossary).
        self._tree = K.TreeArrays(meta=self.meta, **self._a)
        self._prio = K.PrioArrays(
            self.fpar, self._stat_shape, self._cell_p, self._trans_p, self._clip_dur,
            self._traj, self._clip_turn, self._clip_cost, self._chain_dur, self._chain_turn,
            self._clip_effort, self._chain_effort,
        )
        self._graph = K.GraphArrays(
            self._succ_offset, self._succ, self._end_pose, self._succ_fine, self._cont,
            self._chain_last,
        )
        self._coll: K.CollisionArrays | K.TimedCollisionArrays
        if self._timed:
            self._coll = K.TimedCollisionArrays(
                self._clip_args, self._world_args, self._scratch, self._moving_args,
                self._timed_args, self._tpar,
            )
        else:
            self._coll = K.CollisionArrays(self._clip_args, self._world_args, self._scratch)
        # Where the refresh of all priorities (types 1, 4) stands: [cursor, nodes visited].
        self._walk = np.array([K.WALK_DONE, 0], dtype=np.int64)
        self._rate_visits_per_s = 5e6  # first guess; measured as refreshes run
        self._rate_tests_per_s = 1e6  # first guess; measured as growth runs
        self._fallback = self._fallback_clips()
        self._started = False

    # -- state ---------------------------------------------------------------------------

    @property
    def name(self) -> str:
        """The name given, else ``fmt`` and the strategy number (``fmt1``)."""
        return self._name or f"fmt{self.strategy.number}"

    @property
    def size(self) -> int:
        """Alive nodes in the tree, the root included."""
        return int(self.meta[K.M_ALIVE])

    @property
    def root(self) -> int:
        return int(self.meta[K.M_ROOT])

    @property
    def root_clip(self) -> int:
        return int(self._a["clip"][self.root])

    @property
    def root_pose(self) -> np.ndarray:
        return self._a["pose"][self.root].astype(np.float64)

    @property
    def root_end_pose(self) -> np.ndarray:
        """World pose ``(3,)`` where the root clip ends (a child's start pose)."""
        return self._compose(self.root_pose, self._end_pose[self.root_clip])

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """The node arrays by field name (read-only use: tests and the overlay)."""
        return self._a

    # -- commands ------------------------------------------------------------------------

    @property
    def timed(self) -> bool:
        """Whether nodes are tested at their times (moving or timed boxes exist)."""
        return self._timed

    @property
    def root_start_s(self) -> float:
        """World time (seconds) at which the root clip started (0 until told otherwise)."""
        r = self.root
        return float(self._tpar[K.T_ORIGIN] + self._a["tend"][r]
                     - self._clip_dur[self._a["clip"][r]])

    @property
    def time_origin_s(self) -> float:
        """World time (seconds) at which ``tend`` is 0: node ``k``'s children start at
        ``time_origin_s + tend[k]``."""
        return float(self._tpar[K.T_ORIGIN])

    @property
    def root_end_s(self) -> float:
        """World time (seconds) at which the root clip ends: when its children start."""
        return float(self._tpar[K.T_ORIGIN] + self._a["tend"][self.root])

    def reset(self, clip: int, pose: np.ndarray, t_s: float | None = None) -> None:
        """Drop the tree; the root is ``clip`` playing from world ``pose (3,)``, started at world
        time ``t_s`` seconds (default: where the old root ends, 0 for the first tree).

        ``ValueError`` if that clip collides from that pose (at that time).
        """
        pose = np.asarray(pose, dtype=np.float64)
        if t_s is None:
            t_s = self.root_end_s if self._started else 0.0
        if not self.is_free(clip, pose, t_s):
            raise ValueError(
                f"clip {self.clipset.names[clip]!r} collides from pose "
                f"({pose[0]:.2f}, {pose[1]:.2f}, {np.degrees(pose[2]):.0f} deg)"
            )
        a = self._a
        self.meta[[K.M_ROOT, K.M_HEAP, K.M_ALIVE, K.M_HWM, K.M_DEFER]] = 0
        self.meta[K.M_FREE] = -1
        k = K.alloc_node(self.meta, a["sib"])
        a["clip"][k] = clip
        a["parent"][k] = -1
        a["child"][k] = -1
        a["sib"][k] = -1
        a["depth"][k] = 0
        a["flags"][k] = K.ALIVE
        a["pose"][k] = pose
        a["end"][k] = self._compose(pose, self._end_pose[clip])[:2]
        a["logp"][k] = 0.0
        a["tend"][k] = self._clip_dur[clip]
        self._tpar[K.T_ORIGIN] = float(t_s) - float(a["tend"][k]) + self._clip_dur[clip]
        self._root_moved()
        K._queue(
            k, self.meta, a["flags"], a["depth"], a["logp"], a["hkey"], a["hnode"], a["defer"],
            a["tend"], self.fpar,
        )
        self._started = True

    def set_command(self, u_world: np.ndarray) -> None:
        """The player's wish as a world direction ``(2,)`` (x, z); its length does not matter,
        a zero vector means "stay". Strategies that re-sort do so at the next ``grow``."""
        u = np.asarray(u_world, dtype=np.float64)
        stay = 1.0 if float(np.hypot(u[0], u[1])) < self.config.min_command else 0.0
        new = (float(u[0]), float(u[1]), stay)
        old = (self.fpar[K.P_UX], self.fpar[K.P_UZ], self.fpar[K.P_STAY])
        if new != old:
            self.fpar[K.P_UX], self.fpar[K.P_UZ], self.fpar[K.P_STAY] = new
            if self._started:
                self._set_desired()
            self._restart_refresh()

    def set_root_time(self, t_s: float) -> None:
        """The world time (seconds) at which the root clip started, as the frame loop played
        it. In a timed world a root that started later than the tree assumed (the avatar held
        its pose) loses its children: they were tested at times that have passed."""
        shift = float(t_s) - self.root_start_s
        self._tpar[K.T_ORIGIN] += shift
        if self.timed and abs(shift) > ROOT_TIME_TOL_S:
            self._drop_children()

    def set_timed(self, timed: TimedBoxes) -> None:
        """Replace the timed boxes (other avatars' commitments). Nodes are not re-checked: call
        ``repair`` with what changed (``motiontree.crowd`` does). ``ValueError`` for a planner
        made with a static ``CollisionWorld``."""
        if not self._timed:
            raise ValueError("a planner over a static CollisionWorld has no timed boxes; "
                             "give it a TimedWorld")
        tw = self.timed_world.with_timed(timed)
        self.timed_world = tw
        self._timed_args = timed.kernel_args()
        need = 1 + 2 * self.world.n_boxes + tw.moving.n_boxes + timed.n_boxes
        if self._scratch.shape[0] < need:
            self._scratch = np.zeros(max(need, 2 * self._scratch.shape[0]), dtype=np.int64)
        assert isinstance(self._coll, K.TimedCollisionArrays)
        self._coll = self._coll._replace(timed=self._timed_args, scratch=self._scratch)

    def repair(self, change_boxes: np.ndarray, t_lo_s: float = -np.inf,
               t_hi_s: float = np.inf) -> RepairReport:
        """Re-check the nodes that boxes ``change_boxes (K, 6)`` (metres) present over world
        times ``[t_lo_s, t_hi_s]`` can touch, against the world as it is now, and prune the
        ones hit with their subtrees (``kernels.repair``). Call after ``set_timed`` or
        ``set_moving``; boxes that went away need no repair (the tree only misses nodes)."""
        self._require_started()
        if not self._timed:
            raise ValueError("a planner over a static CollisionWorld has nothing to repair")
        boxes = np.ascontiguousarray(change_boxes, dtype=np.float64).reshape(-1, 6)
        counts = np.zeros(3, dtype=np.int64)
        K.repair(self._tree, self._coll, boxes, float(t_lo_s), float(t_hi_s), self._clip_dur,
                 counts)
        return RepairReport(int(counts[K.C_VISITED]), int(counts[K.C_RECHECKED]),
                            int(counts[K.C_FREED]))

    def set_moving(self, moving: MovingBoxes) -> RepairReport:
        """Replace the moving boxes (a schedule set or changed) and repair the tree against
        every new path, at all times. ``ValueError`` for invalid paths or a static planner."""
        if not self._timed:
            raise ValueError("a planner over a static CollisionWorld has no moving boxes; "
                             "give it a TimedWorld")
        tw = TimedWorld(self.world, moving, self.timed_world.timed)
        self.timed_world = tw
        self._moving_args = tw.kernel_args()[1]
        need = 1 + 2 * self.world.n_boxes + moving.n_boxes + tw.timed.n_boxes
        if self._scratch.shape[0] < need:
            self._scratch = np.zeros(max(need, 2 * self._scratch.shape[0]), dtype=np.int64)
        assert isinstance(self._coll, K.TimedCollisionArrays)
        self._coll = self._coll._replace(moving=self._moving_args, scratch=self._scratch)
        return self.repair(path_boxes(moving) if moving.n_boxes else np.zeros((0, 6)))

    def grow(self, budget: Budget) -> GrowReport:
        """Grow the tree within ``budget``; see ``budget`` for the two kinds."""
        self._require_started()
        self._counts[:] = 0
        if isinstance(budget, TestBudget):
            K.refresh_step(self._tree, self._prio, self._walk, self.config.max_nodes + 1)
            reason = self._grow_tests(budget.tests)
            return GrowReport(
                int(self._counts[0]), int(self._counts[1]), 0.0, 0.0, _REASONS[reason]
            )
        if not isinstance(budget, Deadline):
            raise TypeError(f"not a budget: {budget!r}")
        clock = budget.clock
        t0 = clock()
        deadline = t0 + budget.seconds
        reason = K.R_BUDGET
        now = self._refresh_until(clock, t0, deadline)
        while now < deadline:
            step_s = min(deadline - now, self.config.chunk_s)
            chunk = max(1, int(self._rate_tests_per_s * step_s))
            before = int(self._counts[0])
            reason = self._grow_tests(chunk, 8 * chunk + 64)
            after = clock()
            done = int(self._counts[0]) - before
            if after > now and done > 0:
                # Smoothed so that one slow chunk (a cache miss, another process) does not
                # make the next chunk overshoot.
                self._rate_tests_per_s = 0.7 * self._rate_tests_per_s + 0.3 * done / (after - now)
            now = after
            if reason != K.R_BUDGET:
                break
        return GrowReport(
            int(self._counts[0]),
            int(self._counts[1]),
            now - t0,
            max(0.0, now - deadline),
            _REASONS[reason],
        )

    def select_next(self, force_clip: int | None = None) -> Selection:
        """Choose the clip to play when the root clip has ended, and re-root there.

        The root's children are scored by the weighted sum of command-matching priorities
        over their subtrees (``PlannerConfig.depth_weight``), with the current command. An
        unexpanded root is expanded first, whatever the budget. ``force_clip`` replays a
        recorded choice: that child if the tree has it, else a new tree from that clip.
        """
        self._require_started()
        tests = 0
        a = self._a
        r = self.root
        if not a["flags"][r] & K.EXPANDED or a["flags"][r] & K.PARTIAL:
            tests += self._expand_root()
        best = -1
        if force_clip is not None:
            c = a["child"][r]
            while c >= 0:
                if a["clip"][c] == force_clip:
                    best = int(c)
                    break
                c = a["sib"][c]
            if best < 0:
                pose = self.root_end_pose
                tests += 1
                if self.is_free(force_clip, pose):
                    self.reset(force_clip, pose)
                    return Selection(force_clip, pose, SelectStatus.OK, tests)
        elif self.commit_filter is not None:
            best = self._best_committable()
        else:
            best = self.best_child()
        if best >= 0:
            clip = int(a["clip"][best])
            pose = a["pose"][best].astype(np.float64)
            K.reroot(best, self._tree, self.fpar)
            if self._coarse:
                K.refine_near(self._tree, self._prio, self._graph, self.config.refine_s)
            self._root_moved()
            return Selection(clip, pose, SelectStatus.OK, tests)
        pose = self.root_end_pose
        t_end = self.root_end_s
        for c in self._fallback:
            tests += 1
            if self.is_free(int(c), pose) and (
                self.commit_filter is None or self.commit_filter(int(c), pose, t_end)
            ):
                self.reset(int(c), pose)
                return Selection(int(c), pose, SelectStatus.FALLBACK, tests)
        return Selection(self.root_clip, self.root_pose, SelectStatus.HOLD, tests)

    # -- reading the tree ----------------------------------------------------------------

    def branch_scores(self) -> tuple[np.ndarray, np.ndarray]:
        """Children of the root ``(m,)`` int and their selection scores ``(m,)`` float64.

        Timed strategies score a child by the best open leaf below it, and a child whose open
        leaves do not reach ``safe_s`` ahead (or as far as any child's do) scores ``-inf``."""
        return _branch_scores(self._tree, self._prio, self.strategy.timed,
                              self.config.max_depth, self.config.safe_s, self._max_children,
                              self._cont, self._keep_bonus)

    def best_child(self) -> int:
        """The child of the root ``select_next`` would choose now; -1 when there is none."""
        return _best_of(*self.branch_scores())

    def snapshot(self) -> TreeSnapshot:
        """Copies of the alive nodes' data in pre-order (allocates; not for the hot path)."""
        return self._tree_view(self._tree, self._prio).snapshot()

    def tree_copy(self) -> TreeCopy:
        """The tree as it is now, copied (about 4 MB at 65,536 nodes, a plain copy of its
        arrays): ``tree_copy().snapshot()`` equals ``snapshot()`` now, and can be computed
        later or on another thread while this planner goes on."""
        tree = K.TreeArrays(*(np.array(x, copy=True) for x in self._tree))
        # The desired trajectory and the priority parameters change with the command.
        prio = self._prio._replace(fpar=self._prio.fpar.copy(), traj=self._prio.traj.copy())
        return self._tree_view(tree, prio)

    def _tree_view(self, tree: K.TreeArrays, prio: K.PrioArrays) -> TreeCopy:
        self._require_started()
        return TreeCopy(tree, prio, self.strategy.timed, self.config.max_depth,
                        self.config.safe_s, self._max_children, self._cont, self._keep_bonus)

    def is_free(self, clip: int, pose: np.ndarray, t_s: float | None = None) -> bool:
        """Whether ``clip`` played from world ``pose (3,)`` is collision-free (one test), in a
        timed world started at ``t_s`` seconds (default: when the root clip ends)."""
        x, z, h = (float(v) for v in pose[:3])
        coll = self._coll
        if t_s is None:
            t_s = self.root_end_s if self._started else 0.0
        if not isinstance(coll, K.TimedCollisionArrays):
            return bool(clip_is_free(int(clip), x, z, h, coll.clips, coll.world, coll.scratch))
        return bool(clip_is_free_at(int(clip), x, z, h, float(t_s), float(self._tpar[K.T_FPS]),
                                    coll.clips, coll.world, coll.moving, coll.timed,
                                    coll.scratch))

    # -- internals -----------------------------------------------------------------------

    def _best_committable(self) -> int:
        """The best-scoring child of the root that ``commit_filter`` accepts; -1 when none."""
        assert self.commit_filter is not None
        nodes, scores = self.branch_scores()
        if not len(nodes):
            return -1
        a = self._a
        t_start = self.root_end_s
        order = np.argsort(-scores, kind="stable") if np.isfinite(scores).any() else range(
            len(nodes))
        for i in order:
            k = int(nodes[i])
            if self.commit_filter(int(a["clip"][k]), a["pose"][k].astype(np.float64), t_start):
                return k
        return -1

    def _drop_children(self) -> None:
        """Free every branch of the root; the root is a leaf waiting to be expanded again."""
        a = self._a
        r = self.root
        c = int(a["child"][r])
        while c >= 0:
            nxt = int(a["sib"][c])
            K.free_subtree(c, self.meta, a["parent"], a["child"], a["sib"], a["flags"])
            c = nxt
        a["child"][r] = -1
        a["flags"][r] = K.ALIVE
        self.meta[K.M_HEAP] = 0
        self.meta[K.M_DEFER] = 0
        self._restart_refresh()
        K._queue(
            r, self.meta, a["flags"], a["depth"], a["logp"], a["hkey"], a["hnode"], a["defer"],
            a["tend"], self.fpar,
        )

    def _require_started(self) -> None:
        if not self._started:
            raise RuntimeError("call Planner.reset(clip, pose) before growing the tree")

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

    def _root_moved(self) -> None:
        a = self._a
        r = self.root
        self.fpar[K.P_ROOT_SX], self.fpar[K.P_ROOT_SZ] = a["pose"][r, :2]
        self.fpar[K.P_ROOT_EX], self.fpar[K.P_ROOT_EZ] = a["end"][r]
        self._set_desired()
        self._restart_refresh()

    def _set_desired(self) -> None:
        """The desired trajectory of timed strategies, from where the root clip ends, moving as
        it ends, toward the command (``motion.spring.desired_trajectory``)."""
        if not self.strategy.timed:
            return
        a = self._a
        r = self.root
        c = int(a["clip"][r])
        start = a["pose"][r].astype(np.float64)
        end = self._compose(start, self._end_pose[c])
        h = float(start[2])
        vx, vz = self._end_vel[c]
        vel = np.array([vx * np.cos(h) + vz * np.sin(h), -vx * np.sin(h) + vz * np.cos(h)])
        u = np.array([self.fpar[K.P_UX], self.fpar[K.P_UZ]])
        if self.fpar[K.P_STAY] > 0.5:
            u = np.zeros(2)
        pos, facing = desired_trajectory(
            end[:2], vel, float(end[2]), u, self._speed, times=self._traj_times
        )
        self._traj[:, :2] = pos
        self._traj[:, 2] = facing
        self.fpar[K.P_TRAJ_T0] = float(a["tend"][r])

    def _restart_refresh(self) -> None:
        if self.strategy.refresh:
            self._walk[0] = K.WALK_START

    def _refresh_until(self, clock, now: float, deadline: float) -> float:  # noqa: ANN001
        """Advance a pending priority refresh in clock-checked chunks; returns the time it
        stopped (growth may only start once the refresh is complete)."""
        while self._walk[0] != K.WALK_DONE and now < deadline:
            step_s = min(deadline - now, self.config.chunk_s)
            chunk = max(1, int(self._rate_visits_per_s * step_s))
            before = int(self._walk[1])
            K.refresh_step(self._tree, self._prio, self._walk, chunk)
            after = clock()
            done = int(self._walk[1]) - before
            if after > now and done > 0:
                self._rate_visits_per_s = 0.7 * self._rate_visits_per_s + 0.3 * done / (after - now)
            now = after
        return now

    def _grow_tests(self, max_tests: int, max_pops: int = 1 << 62) -> int:
        return int(
            K.grow(
                max_tests, max_pops, self._tree, self._prio, self._graph, self._coll, self._counts
            )
        )

    def _expand_root(self) -> int:
        a = self._a
        r = self.root
        c = int(a["clip"][r])
        need = int(self._succ_offset[c + 1] - self._succ_offset[c])
        if self.size + need > self.config.max_nodes:
            return 0
        tests, _ = K.expand(r, self._tree, self._prio, self._graph, self._coll)
        return int(tests)

    @staticmethod
    def _progress_ref(clipset) -> float:  # noqa: ANN001
        """Speed along the command that counts as full progress: the median ground speed of
        the clips that move at all (0.5 m/s when none does)."""
        speed = (
            np.hypot(clipset.end_pose[:, 0], clipset.end_pose[:, 1])
            * clipset.fps
            / clipset.n_frames
        )
        moving = speed[speed > 0.2]
        return float(np.median(moving)) if len(moving) else 0.5

    def _fallback_clips(self) -> np.ndarray:
        """Clips to try when the root has no feasible child: staying ones first, then stops."""
        cs = self.clipset
        order = []
        for tag in ("idle", "stay", "stop"):
            for c in cs.tagged(tag):
                if int(c) not in order:
                    order.append(int(c))
        return np.array(order, dtype=np.int64)


def _runs(
    cont: np.ndarray, clip_dur: np.ndarray, values: np.ndarray, max_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """For every clip ``c``: the last clip ``(C,)`` of its run ``c, cont[c], ...`` (``cont``
    (C,) int64, -1 where a motion ends; it must not loop; ``clip_dur`` (C,) seconds), and the
    sums ``(C, V)`` of ``values (C, V)`` over the run. A run ends where its motion ends, or
    earlier at a fixed point of that motion: every ``max_s`` seconds counted back from its end,
    so that a long take is not one node, and the rest of a run is a run of its own with the
    same last clip."""
    n = len(cont)
    # Seconds from each clip's end to its motion's end, continuations first.
    after = np.full(n, -1.0)
    for c in range(n):
        path = []
        k = c
        while k >= 0 and after[k] < 0.0:
            path.append(k)
            k = int(cont[k])
        rest = 0.0 if k < 0 else after[k] + float(clip_dur[k])
        for j in reversed(path):
            after[j] = rest if cont[j] >= 0 else 0.0
            rest = after[j] + float(clip_dur[j])
    block = np.floor(after / max_s + 1e-9)
    last = np.arange(n, dtype=np.int64)
    total = np.asarray(values, dtype=np.float64).copy()
    for c in range(n):
        k = c
        while cont[k] >= 0 and block[int(cont[k])] == block[c]:
            k = int(cont[k])
            total[c] += values[k]
        last[c] = k
    return last, total


def surviving_nodes_numpy(
    planner: Planner, boxes: np.ndarray, bounds: np.ndarray, moving: MovingBoxes,
    timed: TimedBoxes,
) -> np.ndarray:
    """The oracle of ``Planner.repair``: the slots ``(n,)`` of the tree's alive nodes that a
    tree tested from scratch in the world ``boxes (B, 6)``, ``bounds (4,)``, ``moving``,
    ``timed`` would keep: the root, and every node whose parent is kept and whose clip is free
    at its start time by ``feasible_at_numpy`` (no broad phase, no change window)."""
    snap = planner.snapshot()
    a = planner.arrays
    origin = planner.time_origin_s
    keep = np.zeros(snap.size, dtype=bool)
    for i in range(snap.size):  # pre-order: parents before children
        p = int(snap.parent[i])
        if p < 0:
            keep[i] = True
            continue
        if not keep[p]:
            continue
        t0 = origin + float(a["tend"][snap.node[p]])
        keep[i] = bool(feasible_at_numpy(boxes, bounds, moving, timed, planner.clipset,
                                         snap.clip[i : i + 1].astype(np.int64),
                                         snap.pose[i : i + 1], t0)[0])
    return np.sort(snap.node[keep])
