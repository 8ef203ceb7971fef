"""Compiled kernels of the feasible motion tree: growth, refresh, selection, re-rooting.

Node storage is a structure of arrays; a node is an index into them (see ``tree.NodeArrays``).
Glossary of the arrays the kernels share (``N`` = capacity):

- ``clip (N,) int32``; ``parent (N,) int32`` (-1 at the root); ``child (N,) int32`` first child;
  ``sib (N,) int32`` next sibling (also the link of the free list while a slot is free);
  ``depth (N,) int32`` absolute generation (relative depth = ``depth[k] - depth[root]``);
  ``flags (N,) uint8`` ALIVE | EXPANDED | DEFERRED | PARTIAL (expanded without its fine
  edges: a node ending beyond ``P_FINE_S`` gets its continuations only, and the rest once
  re-rooting brings it within that horizon) | COARSE (see below);
  ``pose (N, 3) float32`` world start pose (x, z, heading) of the node's clip;
  ``end (N, 2) float32`` world (x, z) where the clip ends, so the paper's accumulated
  displacement from the root is ``v_k = end[k] - pose[root, :2]``;
  ``logp (N,) float32`` log of the path priority, the sum of ``log base`` of the nodes from
  the root, where ``base`` is a node's base priority (in (0, 1], except trajectory matching's,
  which carries a time reward): a log never underflows on long runs, and the order of
  products along shared prefixes is the order of these sums; ``tend (N,) float32`` seconds
  from the tree's reset to where the node's clip ends (the root's end is when the next
  decision falls).
- Coarse nodes (``M_COARSE``, graphs with a ``continuation``, e.g. a segmented graph): a
  coarse node of clip ``c`` stands for the run ``c, cont[c], cont[cont[c]], ...`` to where
  that motion ends, or to its next fixed point (every ``PlannerConfig.coarse_max_s`` counted
  back from the end: ``chain_last``), tested segment by segment in one go (each segment
  counts as one test), with ``end`` and ``tend`` where the run ends and the successors of
  its last segment as children. Near the root (``refine``) a coarse node is split into its first
  segment, now a fine node whose exits are still to grow (PARTIAL), and a coarse node for the
  rest that takes over its children; every pose is the one the run was tested at, so the
  split costs no test. Look-ahead thus costs one node per motion, and decision points (exits)
  exist where the avatar can reach them soon.
- Heap ``hkey (N,) float32``, ``hnode (N,) int32``: a binary max-heap of leaves to expand.
  Entries are deleted lazily: one is stale when its node is dead, expanded, or its key no
  longer equals the node's key.
- ``defer (N,) int32``: leaves at the cut-off (a depth, or with ``P_HORIZON_S`` a time below
  the root's end), re-queued when re-rooting lifts them.
- ``meta (N_META,) int64``: see the ``M_*`` indices. ``fpar (N_FPAR,) float64``: see ``P_*``
  (``FPAR_LAYOUT`` lists them in order).

The public kernels take four named bundles (NamedTuples numba compiles field access of, so
argument lists stay short and fields are read by name, never by position): ``TreeArrays``
(the node arrays, heap and cut-off queue), ``PrioArrays`` (what a node's priority is made
of), ``GraphArrays`` (successor lists and clip end poses) and ``CollisionArrays`` (the
collision query's ``ClipArrays``, ``WorldArrays`` and scratch buffer), or in a world where
things move ``TimedCollisionArrays`` (the same, the time-aware query's ``MovingArrays`` and
``TimedArrays``, and ``tpar``).

Time: ``tpar (N_TPAR,) float64`` (see ``T_*``). With ``TimedCollisionArrays`` a child of node
``p`` is tested as started at world time ``tpar[T_ORIGIN] + tend[p]`` seconds: ``T_ORIGIN`` is
the world time at which ``tend`` is 0, so the root starts at
``T_ORIGIN + tend[root] - its clip's duration``. ``timed_part`` tells the bundles apart by
type when the kernels compile (None for ``CollisionArrays``), so in a static world ``expand``
runs the static query's code alone, as fast as before time mattered, and in a timed one it
calls ``child_is_free_at``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from motiontree.planner.strategies import (
    BASE_DEPTH,
    BASE_HYBRID,
    BASE_STATISTICS,
    BASE_TRAJECTORY,
)
from motiontree.scene.collision import (
    BROAD_PAD_M,
    ClipArrays,
    WorldArrays,
    clip_is_free,
    placed_extent,
)
from motiontree.scene.timed import MovingArrays, TimedArrays, clip_is_free_at

ALIVE = np.uint8(1)
EXPANDED = np.uint8(2)
DEFERRED = np.uint8(4)
PARTIAL = np.uint8(8)
COARSE = np.uint8(16)

# meta indices
M_ROOT = 0
M_HEAP = 1  # heap size
M_FREE = 2  # head of the free list, -1 when empty
M_ALIVE = 3
M_HWM = 4  # slots [0, hwm) have been used at least once
M_DEFER = 5  # entries in defer
M_STRATEGY = 6  # BASE_* code of the strategy
M_MAXDEPTH = 7
M_COARSE = 8  # 1: children are coarse nodes (see the glossary), else 0
META_LAYOUT = (
    M_ROOT, M_HEAP, M_FREE, M_ALIVE, M_HWM, M_DEFER, M_STRATEGY, M_MAXDEPTH, M_COARSE
)
N_META = len(META_LAYOUT)

# fpar indices
P_UX = 0  # the command (world x, z); its length does not matter
P_UZ = 1
P_STAY = 2  # 1.0 when the command is zero
P_LO = 3  # g_lo, g_hi, g_power of PlannerConfig
P_HI = 4
P_POW = 5
P_STAY_SCALE = 6  # metres
P_HYBRID_W = 7
P_ROOT_SX = 8  # root start x, z
P_ROOT_SZ = 9
P_ROOT_EX = 10  # root end x, z
P_ROOT_EZ = 11
P_DEPTH_W = 12
P_STAT_OX = 13  # statistics grid origin and cell
P_STAT_OZ = 14
P_STAT_CELL = 15
P_PROGRESS_W = 16  # weight of a clip's own progress along the command
P_PROGRESS_REF = 17  # speed along the command that counts as full progress, m/s
P_SELECT_BEST = 18  # 1.0: score a branch by its best node per depth, 0.0: by all nodes
P_HORIZON_S = 19  # > 0: cut off nodes ending this many seconds below the root's end
P_TRAJ_T0 = 20  # tend of the root when the desired trajectory was set (its time 0)
P_TRAJ_DT = 21  # seconds between rows of the desired trajectory
P_TRAJ_INV_VAR = 22  # 1 / sigma^2, 1 / m^2
P_TRAJ_HEAD_W = 23
P_TRAJ_NOMINAL_S = 24
P_TIME_REWARD = 25  # log priority a path gains per second it reaches
P_TRAJ_DECAY_S = 26  # the trajectory error T seconds ahead weighs exp(-T / this)
P_FINE_S = 27  # > 0: fine edges (exits) only from nodes ending this close to the root's end
P_TRAJ_PROGRESS = 28  # log priority per metre a node goes along the command (no decay)
P_TRAJ_RATE = 29  # the most log priority a path can gain per second (heap keys)
FPAR_LAYOUT = (
    P_UX,
    P_UZ,
    P_STAY,
    P_LO,
    P_HI,
    P_POW,
    P_STAY_SCALE,
    P_HYBRID_W,
    P_ROOT_SX,
    P_ROOT_SZ,
    P_ROOT_EX,
    P_ROOT_EZ,
    P_DEPTH_W,
    P_STAT_OX,
    P_STAT_OZ,
    P_STAT_CELL,
    P_PROGRESS_W,
    P_PROGRESS_REF,
    P_SELECT_BEST,
    P_HORIZON_S,
    P_TRAJ_T0,
    P_TRAJ_DT,
    P_TRAJ_INV_VAR,
    P_TRAJ_HEAD_W,
    P_TRAJ_NOMINAL_S,
    P_TIME_REWARD,
    P_TRAJ_DECAY_S,
    P_FINE_S,
    P_TRAJ_PROGRESS,
    P_TRAJ_RATE,
)
N_FPAR = len(FPAR_LAYOUT)

# tpar indices: the tree's clock for the time-aware collision test
T_ORIGIN = 0  # world time (seconds) at which tend is 0
T_FPS = 1  # frames per second of the clip set
TPAR_LAYOUT = (T_ORIGIN, T_FPS)
N_TPAR = len(TPAR_LAYOUT)

# grow() stop reasons
R_BUDGET = 0
R_EMPTY = 1  # nothing left to expand (all leaves at the cut-off or dead ends)
R_FULL = 2  # capacity reached


class TreeArrays(NamedTuple):
    """The tree's storage (``N`` = capacity; see the module glossary for each field)."""

    meta: np.ndarray  # (N_META,) int64
    clip: np.ndarray  # (N,) int32
    parent: np.ndarray  # (N,) int32
    child: np.ndarray  # (N,) int32
    sib: np.ndarray  # (N,) int32
    depth: np.ndarray  # (N,) int32
    flags: np.ndarray  # (N,) uint8
    pose: np.ndarray  # (N, 3) float32, metres and radians
    end: np.ndarray  # (N, 2) float32, metres
    logp: np.ndarray  # (N,) float32
    hkey: np.ndarray  # (N,) float32
    hnode: np.ndarray  # (N,) int32
    defer: np.ndarray  # (N,) int32
    tend: np.ndarray  # (N,) float32, seconds


class PrioArrays(NamedTuple):
    """What a node's base priority is made of."""

    fpar: np.ndarray  # (N_FPAR,) float64, see P_*
    stat_shape: np.ndarray  # (2,) int64 statistics grid (nx, nz)
    cell_p: np.ndarray  # (nx nz, C) float32 P(clip | cell)
    trans_p: np.ndarray  # (C, C) float32 P(clip | previous clip)
    clip_dur: np.ndarray  # (C,) float64 seconds
    traj: np.ndarray  # (T, 3) float64 desired (x, z, heading) every P_TRAJ_DT from P_TRAJ_T0
    clip_turn: np.ndarray  # (C,) float64 heading change over each clip, radians
    clip_cost: np.ndarray  # (C,) float64 log priority it costs to switch into each clip
    chain_dur: np.ndarray  # (C,) float64 seconds of the run from each clip (coarse nodes)
    chain_turn: np.ndarray  # (C,) float64 heading change over that run, radians
    clip_effort: np.ndarray  # (C,) float64 log priority playing each clip costs (crouching)
    chain_effort: np.ndarray  # (C,) float64 the same over the run from each clip


class GraphArrays(NamedTuple):
    """The motion graph as the kernels read it."""

    succ_offset: np.ndarray  # (C + 1,) int64
    succ: np.ndarray  # (E,) int64 successor clips, clip c's at succ_offset[c]:succ_offset[c + 1]
    end_pose: np.ndarray  # (C, 3) float64 (dx, dz, dheading) in the clip frame
    succ_fine: np.ndarray  # (E,) uint8 1 for a fine edge (an exit), grown near the root only
    cont: np.ndarray  # (C,) int64 the clip continuing each clip's motion, -1 where it ends
    chain_last: np.ndarray  # (C,) int64 the last clip of the run from each clip


class CollisionArrays(NamedTuple):
    """The collision query's arguments after the pose (see ``clip_is_free``)."""

    clips: ClipArrays
    world: WorldArrays
    scratch: np.ndarray  # (1 + 2 B,) int64


class TimedCollisionArrays(NamedTuple):
    """The time-aware query's arguments (see ``clip_is_free_at``) and the tree's clock."""

    clips: ClipArrays
    world: WorldArrays
    scratch: np.ndarray  # (1 + 2 B + M + N,) int64 (``TimedWorld.new_scratch``)
    moving: MovingArrays
    timed: TimedArrays
    tpar: np.ndarray  # (N_TPAR,) float64, see T_*


def timed_part(coll):  # noqa: ANN001, ANN201
    """``(moving, timed, tpar)`` of a ``TimedCollisionArrays``, None for a
    ``CollisionArrays``: what ``child_is_free_at`` needs beyond the static query's arrays."""
    if isinstance(coll, TimedCollisionArrays):
        return coll.moving, coll.timed, coll.tpar
    return None


def child_is_free_at(s, px, pz, ph, t_parent_end, timed, clips, world, scratch) -> bool:  # noqa: ANN001
    """Whether clip ``s`` from ground pose ``(px, pz, ph)`` (metres, radians), started as its
    parent ends, ``t_parent_end`` (the parent's ``tend``) seconds after ``tpar[T_ORIGIN]``, is
    free of static, moving and timed boxes: the tree's collision test in a world where things
    move. ``timed`` is ``timed_part`` of the bundle, ``clips``, ``world`` and ``scratch`` its
    fields. ``expand`` calls it only when ``timed`` is not None; with None (a static world) it
    is never called (and would say True), so a static world runs the static query's code as
    it did before time mattered."""
    if timed is None:
        return True
    moving, tboxes, tpar = timed
    return bool(clip_is_free_at(s, px, pz, ph, tpar[T_ORIGIN] + t_parent_end, tpar[T_FPS],
                                clips, world, moving, tboxes, scratch))


@overload(timed_part, inline="always")
def _timed_part_overload(coll):  # noqa: ANN001, ANN202
    if getattr(coll, "instance_class", None) is TimedCollisionArrays:
        return lambda coll: (coll.moving, coll.timed, coll.tpar)
    return lambda coll: None


@overload(child_is_free_at)
def _child_is_free_at_overload(s, px, pz, ph, t_parent_end, timed, clips, world, scratch):  # noqa: ANN001, ANN202
    from numba.core import types

    if isinstance(timed, types.NoneType):
        return lambda s, px, pz, ph, t_parent_end, timed, clips, world, scratch: True

    def impl(s, px, pz, ph, t_parent_end, timed, clips, world, scratch):  # noqa: ANN001, ANN202
        moving, tboxes, tpar = timed
        return clip_is_free_at(s, px, pz, ph, tpar[T_ORIGIN] + t_parent_end, tpar[T_FPS],
                               clips, world, moving, tboxes, scratch)

    return impl


@njit(cache=True, nogil=True, inline="always")
def _cmd_base(k, clip, pose, end, clip_dur, fpar) -> float:
    lo = fpar[P_LO]
    hi = fpar[P_HI]
    if fpar[P_STAY] > 0.5:
        dx = end[k, 0] - fpar[P_ROOT_EX]
        dz = end[k, 1] - fpar[P_ROOT_EZ]
        d = math.sqrt(dx * dx + dz * dz) / fpar[P_STAY_SCALE]
        return lo + (hi - lo) * math.exp(-d * d)
    vx = end[k, 0] - fpar[P_ROOT_SX]
    vz = end[k, 1] - fpar[P_ROOT_SZ]
    nv = math.sqrt(vx * vx + vz * vz)
    ux = fpar[P_UX]
    uz = fpar[P_UZ]
    nu = math.sqrt(ux * ux + uz * uz)
    cos_a = 0.0
    if nv > 1e-9 and nu > 1e-12:
        cos_a = (vx * ux + vz * uz) / (nv * nu)
    g = lo + (hi - lo) * (0.5 * (1.0 + cos_a)) ** fpar[P_POW]
    w = fpar[P_PROGRESS_W]
    if w <= 0.0 or nu <= 1e-12:
        return g
    # v_k alone cannot tell a clip that stops from one that walks on once the root has moved
    # along the command; weigh in how far this clip itself goes along the command.
    rx = end[k, 0] - pose[k, 0]
    rz = end[k, 1] - pose[k, 1]
    prog = (rx * ux + rz * uz) / (nu * fpar[P_PROGRESS_REF] * clip_dur[clip[k]])
    prog = min(max(prog, 0.0), 1.0)
    return g * (1.0 - w + w * prog)


@njit(cache=True, nogil=True, inline="always")
def _stat_base(k, clip, parent, pose, fpar, stat_shape, cell_p, trans_p) -> float:
    c = clip[k]
    p = parent[k]
    pt = trans_p[clip[p], c] if p >= 0 else 1.0 / trans_p.shape[1]
    ix = int(math.floor((pose[k, 0] - fpar[P_STAT_OX]) / fpar[P_STAT_CELL]))
    iz = int(math.floor((pose[k, 1] - fpar[P_STAT_OZ]) / fpar[P_STAT_CELL]))
    prob = pt
    if 0 <= ix < stat_shape[0] and 0 <= iz < stat_shape[1]:
        row = ix * stat_shape[1] + iz
        pc = cell_p[row, c]
        if pc > 0.0:
            prob = 0.5 * (pc + pt)
    lo = fpar[P_LO]
    hi = fpar[P_HI]
    return lo + (hi - lo) * prob


@njit(cache=True, nogil=True, inline="always")
def _traj_base(k, pose, end, tend, fpar, traj, turn, dur, cost, effort) -> float:
    """``exp(time reward - error - effort - switch cost)`` of node ``k`` against the desired
    trajectory (see ``PlannerConfig``), the table's rows interpolated at the node's end time;
    ``turn``, ``dur``, ``cost`` and ``effort`` are the node's heading change, duration, switch
    cost and the cost of its motion itself when no key is held (crouching)."""
    t_ahead = tend[k] - fpar[P_TRAJ_T0]
    u = t_ahead / fpar[P_TRAJ_DT]
    last = traj.shape[0] - 1
    if u <= 0.0:
        i = 0
        a = 0.0
    elif u >= last:
        i = last - 1 if last > 0 else 0
        a = 1.0 if last > 0 else 0.0
    else:
        i = int(u)
        a = u - i
    j = i + 1 if last > 0 else 0
    dx = traj[i, 0] + (traj[j, 0] - traj[i, 0]) * a
    dz = traj[i, 1] + (traj[j, 1] - traj[i, 1]) * a
    dh = traj[i, 2] + (traj[j, 2] - traj[i, 2]) * a
    ex = end[k, 0] - dx
    ez = end[k, 1] - dz
    h = pose[k, 2] + turn
    # Pseudo-Huber in the distance: quadratic within sigma, linear beyond, so that paths far
    # behind (an avatar held up by obstacles) are still told apart by how far behind.
    err = 2.0 * (math.sqrt(1.0 + (ex * ex + ez * ez) * fpar[P_TRAJ_INV_VAR]) - 1.0)
    err += fpar[P_TRAJ_HEAD_W] * (1.0 - math.cos(h - dh))
    # The near future is what the player sees answer the key; further out the path only has to
    # exist (be free) and roughly agree, so the error fades and the time reward takes over.
    err *= math.exp(-max(t_ahead, 0.0) / fpar[P_TRAJ_DECAY_S])
    x = fpar[P_TIME_REWARD] * dur - err * dur / fpar[P_TRAJ_NOMINAL_S]
    if fpar[P_STAY] > 0.5:
        x -= effort  # with no key held, standing does what crouching would
    w = fpar[P_TRAJ_PROGRESS]
    if w > 0.0 and fpar[P_STAY] < 0.5:
        # Where a blocked way forward needs a detour (a step back, a crouch), the error has
        # faded by the time the detour pays: how far the path gets along the key does not.
        ux = fpar[P_UX]
        uz = fpar[P_UZ]
        nu = math.sqrt(ux * ux + uz * uz)
        if nu > 1e-12:
            # Up to the graph's usual moving speed: getting through counts, hurrying does not
            # (how fast is the desired trajectory's business).
            along = ((end[k, 0] - pose[k, 0]) * ux + (end[k, 1] - pose[k, 1]) * uz) / nu
            x += w * min(along, fpar[P_PROGRESS_REF] * dur)
    # Paths are compared over the same time: a node reaching past the horizon counts for the
    # part of it within, or putting a detour off would look better than taking it now.
    horizon = fpar[P_HORIZON_S]
    if horizon > 0.0 and dur > 0.0:
        within = (fpar[P_TRAJ_T0] + horizon - (tend[k] - dur)) / dur
        x *= min(max(within, 0.0), 1.0)
    x -= cost
    # Bounded so that log(base) stays finite in float32 far off the desired path.
    return math.exp(min(max(x, -60.0), 60.0))


@njit(cache=True, nogil=True)
def node_base(
    k, meta, clip, parent, flags, pose, end, tend, fpar, stat_shape, cell_p, trans_p, clip_dur,
    traj, clip_turn, clip_cost, chain_dur, chain_turn, clip_effort, chain_effort,
) -> float:
    """Base priority of node ``k`` under the strategy in ``meta[M_STRATEGY]`` (BASE_* codes).

    The arrays are the ``TreeArrays`` and ``PrioArrays`` fields of those names: helpers on the
    hot path take arrays, not bundles, since every field read from a bundle is a reference
    count taken and dropped (about a sixth of the growth rate when done per node)."""
    s = meta[M_STRATEGY]
    if s == BASE_TRAJECTORY:
        c = clip[k]
        if flags[k] & COARSE:
            return _traj_base(k, pose, end, tend, fpar, traj, chain_turn[c], chain_dur[c],
                              clip_cost[c], chain_effort[c])
        return _traj_base(k, pose, end, tend, fpar, traj, clip_turn[c], clip_dur[c],
                          clip_cost[c], clip_effort[c])
    if s == BASE_STATISTICS:
        return _stat_base(k, clip, parent, pose, fpar, stat_shape, cell_p, trans_p)
    cm = _cmd_base(k, clip, pose, end, clip_dur, fpar)
    if s == BASE_HYBRID:
        w = fpar[P_HYBRID_W]
        return w * cm + (1.0 - w) * _stat_base(
            k, clip, parent, pose, fpar, stat_shape, cell_p, trans_p
        )
    return cm  # breadth-first keeps command matching for display and selection


@njit(cache=True, nogil=True, inline="always")
def node_key(k, meta, depth, logp, tend, fpar) -> float:
    """Heap key of node ``k``: minus its depth for breadth-first, else its log path priority;
    for trajectory matching plus the most the rest of the horizon could add to it
    (``P_TRAJ_RATE`` per second), so that a short path, such as an exit just found, competes
    with deep ones on what it may still become (an A* bound: the path keeps its place only
    while its errors do not show it worse)."""
    s = meta[M_STRATEGY]
    if s == BASE_DEPTH:
        return -float(depth[k])
    if s == BASE_TRAJECTORY:
        left = fpar[P_TRAJ_T0] + fpar[P_HORIZON_S] - tend[k]
        if left > 0.0:
            return float(logp[k]) + fpar[P_TRAJ_RATE] * left
    return float(logp[k])


@njit(cache=True, nogil=True)
def heap_push(meta, hkey, hnode, key, node) -> bool:
    """Push; False when the heap is full (the caller compacts and retries)."""
    i = meta[M_HEAP]
    if i >= hkey.shape[0]:
        return False
    meta[M_HEAP] = i + 1
    while i > 0:
        p = (i - 1) >> 1
        if hkey[p] >= key:
            break
        hkey[i] = hkey[p]
        hnode[i] = hnode[p]
        i = p
    hkey[i] = key
    hnode[i] = node
    return True


@njit(cache=True, nogil=True, inline="always")
def _sift_down(hkey, hnode, i, n, key, node) -> None:
    """Place ``(key, node)`` at slot ``i`` of the ``n``-entry heap, moving larger children up."""
    while True:
        c = 2 * i + 1
        if c >= n:
            break
        if c + 1 < n and hkey[c + 1] > hkey[c]:
            c += 1
        if hkey[c] <= key:
            break
        hkey[i] = hkey[c]
        hnode[i] = hnode[c]
        i = c
    hkey[i] = key
    hnode[i] = node


@njit(cache=True, nogil=True)
def heap_pop(meta, hkey, hnode) -> tuple[int, float]:
    """Pop the entry with the largest key: ``(node, key)``, node -1 when empty."""
    n = meta[M_HEAP]
    if n == 0:
        return -1, 0.0
    top = hnode[0]
    top_key = float(hkey[0])
    n -= 1
    meta[M_HEAP] = n
    if n > 0:
        _sift_down(hkey, hnode, 0, n, hkey[n], hnode[n])
    return top, top_key


@njit(cache=True, nogil=True, inline="always")
def at_cutoff(k, meta, depth, tend, fpar) -> bool:
    """Whether node ``k`` lies at the cut-off: its clip ends ``P_HORIZON_S`` seconds or more
    after the root's (timed strategies), else it is ``M_MAXDEPTH`` levels below the root."""
    r = meta[M_ROOT]
    horizon = fpar[P_HORIZON_S]
    if horizon > 0.0:
        return tend[k] - tend[r] >= horizon
    return depth[k] - depth[r] >= meta[M_MAXDEPTH]


@njit(cache=True, nogil=True, inline="always")
def within_fine(k, meta, tend, fpar) -> bool:
    """Whether node ``k`` ends close enough to the root's end to grow its fine edges."""
    fine = fpar[P_FINE_S]
    return fine <= 0.0 or tend[k] - tend[meta[M_ROOT]] < fine


@njit(cache=True, nogil=True, inline="always")
def growable(k, meta, flags, tend, fpar) -> bool:
    """An alive node with successors still to test: unexpanded, or partial and near enough."""
    f = flags[k]
    if f & ALIVE == 0:
        return False
    if f & EXPANDED == 0:
        return True
    return f & PARTIAL != 0 and within_fine(k, meta, tend, fpar)


@njit(cache=True, nogil=True)
def _queue(k, meta, flags, depth, logp, hkey, hnode, defer, tend, fpar) -> None:
    """Put leaf ``k`` in the heap, or in ``defer`` when it sits at the cut-off."""
    if at_cutoff(k, meta, depth, tend, fpar):
        if flags[k] & DEFERRED == 0:
            flags[k] |= DEFERRED
            defer[meta[M_DEFER]] = k
            meta[M_DEFER] += 1
        return
    if not heap_push(meta, hkey, hnode, node_key(k, meta, depth, logp, tend, fpar), k):
        _rebuild_queue(meta, flags, depth, logp, hkey, hnode, defer, tend, fpar)
        heap_push(meta, hkey, hnode, node_key(k, meta, depth, logp, tend, fpar), k)


@njit(cache=True, nogil=True)
def _rebuild_queue(meta, flags, depth, logp, hkey, hnode, defer, tend, fpar) -> None:
    """Drop stale heap and defer entries: re-queue every alive unexpanded leaf (O(used slots))."""
    meta[M_HEAP] = 0
    meta[M_DEFER] = 0
    for k in range(meta[M_HWM]):
        flags[k] &= ~DEFERRED
    for k in range(meta[M_HWM]):
        if growable(k, meta, flags, tend, fpar):
            if at_cutoff(k, meta, depth, tend, fpar):
                flags[k] |= DEFERRED
                defer[meta[M_DEFER]] = k
                meta[M_DEFER] += 1
            else:
                heap_push(meta, hkey, hnode, node_key(k, meta, depth, logp, tend, fpar), k)


@njit(cache=True, nogil=True)
def alloc_node(meta, sib) -> int:
    """A free slot (from the free list, else the next never-used one); counts it alive."""
    k = meta[M_FREE]
    if k >= 0:
        meta[M_FREE] = sib[k]
    else:
        k = meta[M_HWM]
        meta[M_HWM] = k + 1
    meta[M_ALIVE] += 1
    return k


@njit(cache=True, nogil=True)
def free_subtree(r, meta, parent, child, sib, flags) -> int:
    """Free node ``r`` and everything below it, post-order, in time proportional to their count.

    ``r`` must already be unlinked from its parent's child list (or be the old root). Returns
    the number of nodes freed.
    """
    freed = 0
    n = np.int64(r)
    done = False
    while not done:
        while child[n] >= 0:
            n = np.int64(child[n])
        # n is a leaf: the subtree root itself (last), or the first child of its parent.
        p = np.int64(parent[n])
        s = np.int64(sib[n])
        done = n == r
        if not done:
            child[p] = s
        flags[n] = 0
        sib[n] = meta[M_FREE]
        meta[M_FREE] = n
        freed += 1
        n = s if s >= 0 else p
    meta[M_ALIVE] -= freed
    return freed


@njit(cache=True, nogil=True, inline="always")
def next_preorder(n, r, parent, child, sib) -> int:
    """The node after ``n`` in a pre-order walk of the subtree of ``r``; -1 when done."""
    if child[n] >= 0:
        return child[n]
    while n != r and sib[n] < 0:
        n = parent[n]
    if n == r:
        return -1
    return sib[n]


@njit(cache=True, nogil=True, inline="always")
def _step(x, z, h, c, end_pose) -> tuple[float, float, float]:
    """The world pose ``(x, z, heading)`` where clip ``c`` played from ``(x, z, h)`` ends, in
    float32 precision: a node's pose is stored in float32 and played from there, so that is
    the pose to test (a clip found free against a touching wall could overlap it by the
    rounding otherwise)."""
    cs = math.cos(h)
    sn = math.sin(h)
    dx = end_pose[c, 0]
    dz = end_pose[c, 1]
    px = x + dx * cs + dz * sn
    pz = z - dx * sn + dz * cs
    ph = h + end_pose[c, 2]
    # Keep headings small so float32 storage stays precise on long runs.
    ph -= 2.0 * math.pi * math.floor((ph + math.pi) / (2.0 * math.pi))
    return np.float64(np.float32(px)), np.float64(np.float32(pz)), np.float64(np.float32(ph))


@njit(cache=True, nogil=True, inline="always")
def _run_end(c, last, x, z, h, cont, end_pose) -> tuple[float, float, float]:
    """Where the run from clip ``c`` to clip ``last`` (``c, cont[c], ..., last``) played from
    ``(x, z, h)`` ends."""
    while True:
        x, z, h = _step(x, z, h, c, end_pose)
        if c == last:
            return x, z, h
        c = cont[c]


@njit(cache=True, nogil=True)
def _run_is_free(c, last, x, z, h, t, cont, end_pose, clip_dur, timed, clip_arrays,
                 world_arrays, scratch) -> tuple[bool, int, float, float]:
    """Test the run from clip ``c`` to clip ``last`` played from ``(x, z, h)`` from ``t`` (a
    ``tend`` value) segment by segment, each from the pose and time the one before ends at;
    ``timed`` as in ``expand`` (None: a static world). Returns ``(free, tests, end x, end z)``."""
    tests = 0
    while True:
        tests += 1
        if timed is None:
            if not clip_is_free(c, x, z, h, clip_arrays, world_arrays, scratch):
                return False, tests, x, z
        elif not child_is_free_at(c, x, z, h, t, timed, clip_arrays, world_arrays, scratch):
            return False, tests, x, z
        x, z, h = _step(x, z, h, c, end_pose)
        if c == last:
            return True, tests, x, z
        t += clip_dur[c]
        c = cont[c]


@njit(cache=True, nogil=True)
def expand(leaf, tree, prio, graph, coll) -> tuple[int, int]:
    """Test every successor of ``leaf``'s clip (of the last clip of its run, for a coarse
    leaf) at the pose where it ends; feasible ones become its children (in successor order,
    coarse ones when ``M_COARSE`` is set) and are queued. Returns ``(tests, nodes added)``.

    ``tree``, ``prio``, ``graph`` and ``coll`` are the bundles ``fmt.Planner`` builds (see the
    module glossary).
    """
    # Fields read once, by name: a bundle field read per node or per test costs speed.
    meta = tree.meta
    clip = tree.clip
    parent = tree.parent
    child = tree.child
    sib = tree.sib
    depth = tree.depth
    flags = tree.flags
    pose = tree.pose
    end = tree.end
    logp = tree.logp
    hkey = tree.hkey
    hnode = tree.hnode
    defer = tree.defer
    tend = tree.tend
    fpar = prio.fpar
    stat_shape = prio.stat_shape
    cell_p = prio.cell_p
    trans_p = prio.trans_p
    clip_dur = prio.clip_dur
    traj = prio.traj
    clip_turn = prio.clip_turn
    clip_cost = prio.clip_cost
    chain_dur = prio.chain_dur
    chain_turn = prio.chain_turn
    succ_offset = graph.succ_offset
    succ = graph.succ
    end_pose = graph.end_pose
    succ_fine = graph.succ_fine
    cont = graph.cont
    chain_last = graph.chain_last
    clip_arrays = coll.clips
    world_arrays = coll.world
    scratch = coll.scratch
    clip_effort = prio.clip_effort
    chain_effort = prio.chain_effort
    coarse = meta[M_COARSE] != 0
    timed = timed_part(coll)  # None in a static world
    t_leaf = float(tend[leaf])  # the children start as the leaf ends
    c = clip[leaf]
    x0 = float(pose[leaf, 0])
    z0 = float(pose[leaf, 1])
    h0 = float(pose[leaf, 2])
    if flags[leaf] & COARSE:
        px, pz, ph = _run_end(c, chain_last[c], x0, z0, h0, cont, end_pose)
        c = chain_last[c]
    else:
        px, pz, ph = _step(x0, z0, h0, c, end_pose)
    cs2 = math.cos(ph)
    sn2 = math.sin(ph)
    tests = 0
    added = 0
    refine = flags[leaf] & PARTIAL != 0  # its other edges were grown before
    fine_ok = within_fine(leaf, meta, tend, fpar)
    skipped = False
    for e in range(succ_offset[c + 1] - 1, succ_offset[c] - 1, -1):
        if succ_fine[e]:
            if not fine_ok:
                skipped = True
                continue
        elif refine:
            continue
        s = succ[e]
        if coarse:
            free, t, ex, ez = _run_is_free(
                s, chain_last[s], px, pz, ph, t_leaf, cont, end_pose, clip_dur, timed,
                clip_arrays, world_arrays, scratch,
            )
            tests += t
            if not free:
                continue
        else:
            tests += 1
            if timed is None:
                if not clip_is_free(s, px, pz, ph, clip_arrays, world_arrays, scratch):
                    continue
            elif not child_is_free_at(s, px, pz, ph, t_leaf, timed, clip_arrays, world_arrays,
                                      scratch):
                continue
        k = alloc_node(meta, sib)
        clip[k] = s
        parent[k] = leaf
        child[k] = -1
        sib[k] = child[leaf]
        child[leaf] = k
        depth[k] = depth[leaf] + 1
        pose[k, 0] = px
        pose[k, 1] = pz
        pose[k, 2] = ph
        if coarse:
            flags[k] = ALIVE | COARSE
            end[k, 0] = ex
            end[k, 1] = ez
            tend[k] = tend[leaf] + chain_dur[s]
        else:
            flags[k] = ALIVE
            end[k, 0] = px + end_pose[s, 0] * cs2 + end_pose[s, 1] * sn2
            end[k, 1] = pz - end_pose[s, 0] * sn2 + end_pose[s, 1] * cs2
            tend[k] = tend[leaf] + clip_dur[s]
        b = node_base(
            k, meta, clip, parent, flags, pose, end, tend, fpar, stat_shape, cell_p, trans_p,
            clip_dur, traj, clip_turn, clip_cost, chain_dur, chain_turn, clip_effort,
            chain_effort,
        )
        logp[k] = logp[leaf] + math.log(b)
        _queue(k, meta, flags, depth, logp, hkey, hnode, defer, tend, fpar)
        added += 1
    flags[leaf] |= EXPANDED
    if skipped:
        flags[leaf] |= PARTIAL
    else:
        flags[leaf] &= ~PARTIAL
    return tests, added


@njit(cache=True, nogil=True)
def refine(k, tree, prio, graph) -> int:
    """Split coarse node ``k`` (see the glossary) into its first segment, a fine node whose
    exits are still to grow, and a coarse node for the rest of its run, which takes over its
    children, flags and end. Returns the new node (-1 when ``k`` is one segment: it only turns
    fine). No test is needed: every pose is where the run was tested.
    Priorities of the subtree are left as they were: a refresh recomputes them."""
    meta = tree.meta
    clip = tree.clip
    parent = tree.parent
    child = tree.child
    sib = tree.sib
    depth = tree.depth
    flags = tree.flags
    pose = tree.pose
    end = tree.end
    logp = tree.logp
    tend = tree.tend
    cont = graph.cont
    c = clip[k]
    nxt = cont[c]
    f = flags[k]
    if graph.chain_last[c] == c:
        # One segment: its children already are its successors, exits included.
        flags[k] = f & ~COARSE
        return -1
    k2 = alloc_node(meta, sib)
    x, z, h = _step(float(pose[k, 0]), float(pose[k, 1]), float(pose[k, 2]), c, graph.end_pose)
    clip[k2] = nxt
    parent[k2] = k
    sib[k2] = -1
    depth[k2] = depth[k] + 1
    pose[k2, 0] = x
    pose[k2, 1] = z
    pose[k2, 2] = h
    end[k2, 0] = end[k, 0]
    end[k2, 1] = end[k, 1]
    tend[k2] = tend[k]
    logp[k2] = logp[k]
    # The rest of the run keeps what the whole had: its children, expansion and cut-off state.
    flags[k2] = f & (ALIVE | COARSE | EXPANDED | DEFERRED)
    if f & DEFERRED:
        tree.defer[meta[M_DEFER]] = k2
        meta[M_DEFER] += 1
    g = child[k]
    child[k2] = g
    while g >= 0:
        parent[g] = k2
        g = sib[g]
    # One generation more below: keep depth[child] = depth[parent] + 1.
    n = child[k2]
    while n >= 0:
        depth[n] += 1
        n = next_preorder(n, k2, parent, child, sib)
    child[k] = k2
    end[k, 0] = x
    end[k, 1] = z
    tend[k] = tend[k2] - prio.chain_dur[nxt]
    flags[k] = ALIVE | EXPANDED | PARTIAL
    return k2


@njit(cache=True, nogil=True)
def refine_near(tree, prio, graph, fine_s) -> int:
    """Refine the root if it is coarse, and the runs it continues into while they start less
    than ``fine_s`` seconds after the root's end, so that the decision points of the motion
    playing have their exits. Returns the nodes added."""
    meta = tree.meta
    clip = tree.clip
    flags = tree.flags
    tend = tree.tend
    sib = tree.sib
    child = tree.child
    cont = graph.cont
    r = meta[M_ROOT]
    added = 0
    k = r
    while k >= 0:
        if flags[k] & COARSE and refine(k, tree, prio, graph) >= 0:
            added += 1
        if tend[k] - tend[r] >= fine_s:
            break
        nxt = cont[clip[k]]
        g = child[k] if nxt >= 0 else -1
        k = -1
        while g >= 0:
            if clip[g] == nxt:
                k = g
                break
            g = sib[g]
    return added


@njit(cache=True, nogil=True)
def grow(max_tests, max_pops, tree, prio, graph, coll, counts) -> int:
    """Expand the best leaves until ``max_tests`` tests are done (an expansion is never split)
    or ``max_pops`` heap entries have been taken (stale and cut-off entries cost no test, and a
    wall-clock chunk must stay short even when it meets many of them).

    Adds the tests done and nodes added to ``counts[0]`` and ``counts[1]``; returns the stop
    reason (R_BUDGET, R_EMPTY or R_FULL).
    """
    meta = tree.meta
    clip = tree.clip
    depth = tree.depth
    flags = tree.flags
    logp = tree.logp
    hkey = tree.hkey
    hnode = tree.hnode
    defer = tree.defer
    tend = tree.tend
    fpar = prio.fpar
    succ_offset = graph.succ_offset
    cap = clip.shape[0]
    tests = 0
    pops = 0
    while tests < max_tests and pops < max_pops:
        pops += 1
        k, key = heap_pop(meta, hkey, hnode)
        if k < 0:
            counts[0] += tests
            return R_EMPTY
        if flags[k] & DEFERRED or not growable(k, meta, flags, tend, fpar):
            continue
        if key != np.float32(node_key(k, meta, depth, logp, tend, fpar)):
            continue  # stale entry left by an earlier occupant of this slot
        if at_cutoff(k, meta, depth, tend, fpar):
            _queue(k, meta, flags, depth, logp, hkey, hnode, defer, tend, fpar)
            continue
        c = clip[k]
        if flags[k] & COARSE:
            c = graph.chain_last[c]
        if meta[M_ALIVE] + succ_offset[c + 1] - succ_offset[c] > cap:
            heap_push(meta, hkey, hnode, node_key(k, meta, depth, logp, tend, fpar), k)
            counts[0] += tests
            return R_FULL
        t, a = expand(k, tree, prio, graph, coll)
        tests += t
        counts[1] += a
    counts[0] += tests
    return R_BUDGET


@njit(cache=True, nogil=True)
def heapify(meta, hkey, hnode) -> None:
    """Make the first ``meta[M_HEAP]`` entries a max-heap (bottom-up, linear time)."""
    n = meta[M_HEAP]
    for start in range(n // 2 - 1, -1, -1):
        _sift_down(hkey, hnode, start, n, hkey[start], hnode[start])


WALK_DONE = -1
WALK_START = -2


@njit(cache=True, nogil=True)
def refresh_step(tree, prio, walk, max_visits) -> bool:
    """Recompute base and path priorities with the current command, resumably.

    A pre-order walk from the root (parents before children) visits at most ``max_visits``
    nodes per call; ``walk[0]`` holds where it stopped (``WALK_START`` to begin, ``WALK_DONE``
    when finished). Leaves are collected unsorted and heapified once at the end, so growth must
    wait until this returns True. A wall-clock budget can thus spread the refresh of a large
    tree over several chunks, or frames, without overrunning.
    """
    meta = tree.meta
    clip = tree.clip
    parent = tree.parent
    child = tree.child
    sib = tree.sib
    depth = tree.depth
    flags = tree.flags
    pose = tree.pose
    end = tree.end
    logp = tree.logp
    hkey = tree.hkey
    hnode = tree.hnode
    defer = tree.defer
    tend = tree.tend
    fpar = prio.fpar
    stat_shape = prio.stat_shape
    cell_p = prio.cell_p
    trans_p = prio.trans_p
    clip_dur = prio.clip_dur
    traj = prio.traj
    clip_turn = prio.clip_turn
    clip_cost = prio.clip_cost
    chain_dur = prio.chain_dur
    chain_turn = prio.chain_turn
    clip_effort = prio.clip_effort
    chain_effort = prio.chain_effort
    r = meta[M_ROOT]
    n = walk[0]
    if n == WALK_DONE:
        return True
    if n == WALK_START:
        logp[r] = 0.0
        meta[M_HEAP] = 0
        meta[M_DEFER] = 0
        n = r
    visits = 0
    while n >= 0 and visits < max_visits:
        if n != r:
            b = node_base(
                n, meta, clip, parent, flags, pose, end, tend, fpar, stat_shape, cell_p,
                trans_p, clip_dur, traj, clip_turn, clip_cost, chain_dur, chain_turn,
                clip_effort, chain_effort,
            )
            logp[n] = logp[parent[n]] + math.log(b)
        flags[n] &= ~DEFERRED
        if growable(n, meta, flags, tend, fpar):
            if at_cutoff(n, meta, depth, tend, fpar):
                flags[n] |= DEFERRED
                defer[meta[M_DEFER]] = n
                meta[M_DEFER] += 1
            else:
                h = meta[M_HEAP]
                hkey[h] = node_key(n, meta, depth, logp, tend, fpar)
                hnode[h] = n
                meta[M_HEAP] = h + 1
        n = next_preorder(n, r, parent, child, sib)
        visits += 1
    walk[0] = n
    walk[1] += visits
    if n >= 0:
        return False
    walk[0] = WALK_DONE
    heapify(meta, hkey, hnode)
    return True


@njit(cache=True, nogil=True)
def command_priorities(tree, prio, out_p, out_order) -> int:
    """Path priorities under command matching with the current command, for display and
    selection whatever the strategy. Fills ``out_p[k]`` for every alive node and lists the
    nodes in pre-order in ``out_order``; returns how many."""
    meta = tree.meta
    clip = tree.clip
    parent = tree.parent
    child = tree.child
    sib = tree.sib
    pose = tree.pose
    end = tree.end
    fpar = prio.fpar
    clip_dur = prio.clip_dur
    r = meta[M_ROOT]
    out_p[r] = 1.0
    m = 0
    n = r
    while n >= 0:
        out_order[m] = n
        m += 1
        if n != r:
            out_p[n] = out_p[parent[n]] * _cmd_base(n, clip, pose, end, clip_dur, fpar)
        n = next_preorder(n, r, parent, child, sib)
    return m


@njit(cache=True, nogil=True)
def branch_scores(tree, prio, max_depth, out_child, out_score) -> int:
    """For each child of the root, a weighted sum over its subtree of command-matching path
    priorities, depth ``d`` weighted ``depth_weight ** (d - 1)``: of every node (the paper's
    sum), or with ``P_SELECT_BEST`` of the best node at each depth. A branch with no
    unexpanded node left is a proven dead end and scores almost nothing. Returns the child
    count."""
    meta = tree.meta
    clip = tree.clip
    parent = tree.parent
    child = tree.child
    sib = tree.sib
    depth = tree.depth
    flags = tree.flags
    pose = tree.pose
    end = tree.end
    fpar = prio.fpar
    clip_dur = prio.clip_dur
    r = meta[M_ROOT]
    w = fpar[P_DEPTH_W]
    best_only = fpar[P_SELECT_BEST] > 0.5
    lp = np.empty(max_depth + 2)
    best = np.empty(max_depth + 2)
    lp[0] = 1.0
    m = 0
    c = child[r]
    while c >= 0:
        total = 0.0
        best[:] = 0.0
        open_leaf = False
        n = c
        while n >= 0:
            d = depth[n] - depth[r]
            if not flags[n] & EXPANDED:
                open_leaf = True
            lp[d] = lp[d - 1] * _cmd_base(n, clip, pose, end, clip_dur, fpar)
            if best_only:
                best[d] = max(best[d], lp[d])
            else:
                total += w ** (d - 1) * lp[d]
            n = next_preorder(n, c, parent, child, sib)
        if best_only:
            for d in range(1, max_depth + 2):
                total += w ** (d - 1) * best[d]
        if not open_leaf:
            # Every future of this branch has been tried and ends in a collision within the
            # horizon: choosing it means a forced stop, so only as a last resort.
            total *= 1e-6
        out_child[m] = c
        out_score[m] = total
        m += 1
        c = sib[c]
    return m


@njit(cache=True, nogil=True)
def reroot(new_root, tree, fpar) -> int:
    """Make child ``new_root`` of the root the root; free the old root and the other branches in
    time proportional to what is freed; re-queue deferred leaves the move lifts above the cut-off.
    Returns the number of nodes freed."""
    meta = tree.meta
    parent = tree.parent
    child = tree.child
    sib = tree.sib
    depth = tree.depth
    flags = tree.flags
    logp = tree.logp
    hkey = tree.hkey
    hnode = tree.hnode
    defer = tree.defer
    tend = tree.tend
    old = meta[M_ROOT]
    freed = 0
    c = child[old]
    while c >= 0:
        nxt = sib[c]
        if c != new_root:
            freed += free_subtree(c, meta, parent, child, sib, flags)
        c = nxt
    child[old] = -1
    freed += free_subtree(old, meta, parent, child, sib, flags)
    parent[new_root] = -1
    sib[new_root] = -1
    meta[M_ROOT] = new_root
    # Deferred leaves are one level shallower now; stale entries (freed slots) are dropped.
    n_def = meta[M_DEFER]
    meta[M_DEFER] = 0
    for i in range(n_def):
        k = defer[i]
        if flags[k] & DEFERRED and growable(k, meta, flags, tend, fpar):
            flags[k] &= ~DEFERRED
            _queue(k, meta, flags, depth, logp, hkey, hnode, defer, tend, fpar)
    return freed


@njit(cache=True, nogil=True)
def branch_reach(tree, out_child, out_score, out_reach) -> int:
    """For each child of the root: the best log path priority of an open leaf (an unexpanded
    node: a future not proven to end in a collision) in its subtree, and how far ahead of the
    root's end the furthest such leaf's clip ends, seconds (``-inf`` for both when the branch
    has none: every future of it collides within the horizon). Returns the child count."""
    meta = tree.meta
    parent = tree.parent
    child = tree.child
    sib = tree.sib
    flags = tree.flags
    logp = tree.logp
    tend = tree.tend
    r = meta[M_ROOT]
    t0 = tend[r]
    m = 0
    c = child[r]
    while c >= 0:
        score = -math.inf
        reach = -math.inf
        n = c
        while n >= 0:
            # Open: not proven to end in a collision (unexpanded, or partial with no free
            # continuation but exits still untried).
            f = flags[n]
            if f & EXPANDED == 0 or (f & PARTIAL != 0 and child[n] < 0):
                score = max(score, float(logp[n]))
                reach = max(reach, float(tend[n] - t0))
            n = next_preorder(n, c, parent, child, sib)
        out_child[m] = c
        out_score[m] = score
        out_reach[m] = reach
        m += 1
        c = sib[c]
    return m


# repair() counters
C_RECHECKED = 0  # nodes tested again
C_FREED = 1  # nodes freed (the pruned nodes and everything below them)
C_VISITED = 2  # nodes looked at


@njit(cache=True, nogil=True)
def repair(tree, coll, change_boxes, t_lo, t_hi, clip_dur, counts) -> None:
    """Re-check the nodes a change can touch and prune those no longer free, with their
    subtrees: the tree's answer to new timed boxes or a moving box's new schedule.

    ``coll`` is a ``TimedCollisionArrays`` already holding the new boxes. The change is
    ``change_boxes (K, 6)`` float64 metres over the world-time window ``[t_lo, t_hi]`` seconds.
    A node other than the root (the committed clip playing) is tested again only when its
    clip's time window (its start, ``tpar[T_ORIGIN] + tend[parent]``, to its last frame)
    meets the change's window and its whole-clip box meets one of the change's boxes; the
    others' answer cannot have changed. A node found hit is unlinked and freed with its
    subtree. Adds to ``counts`` (``C_*``).
    """
    meta = tree.meta
    clip = tree.clip
    parent = tree.parent
    child = tree.child
    sib = tree.sib
    flags = tree.flags
    pose = tree.pose
    tend = tree.tend
    clips = coll.clips
    world = coll.world
    scratch = coll.scratch
    moving = coll.moving
    timed = coll.timed
    tpar = coll.tpar
    origin = tpar[T_ORIGIN]
    fps = tpar[T_FPS]
    clip_poly = clips.clip_poly
    clip_y = clips.clip_y
    pad = clips.margin + BROAD_PAD_M
    n_change = change_boxes.shape[0]
    # The change's bounding box grown by the furthest a clip's box reaches from its start:
    # a node starting outside it cannot meet the change (four comparisons, no placement).
    ux0 = math.inf
    uz0 = math.inf
    ux1 = -math.inf
    uz1 = -math.inf
    for j in range(n_change):
        ux0 = min(ux0, change_boxes[j, 0])
        uz0 = min(uz0, change_boxes[j, 2])
        ux1 = max(ux1, change_boxes[j, 3])
        uz1 = max(uz1, change_boxes[j, 5])
    reach = 0.0
    for c in range(clip_poly.shape[0]):
        for k in range(clip_poly.shape[1]):
            reach = max(reach, math.hypot(clip_poly[c, k, 0], clip_poly[c, k, 1]))
    reach += pad
    ux0 -= reach
    uz0 -= reach
    ux1 += reach
    uz1 += reach
    r = meta[M_ROOT]
    # Slots in order (no pointer chasing); the hit ones are freed afterwards, so a node freed
    # with a hit ancestor may have been tested for nothing, never missed.
    hits = np.empty(meta[M_HWM], dtype=np.int64)
    n_hit = 0
    for n in range(meta[M_HWM]):
        if flags[n] & ALIVE == 0 or n == r:
            continue
        counts[C_VISITED] += 1
        c = clip[n]
        ts = origin + float(tend[parent[n]])
        te = ts + clip_dur[c] - 1.0 / fps
        x = float(pose[n, 0])
        z = float(pose[n, 1])
        if not (ts <= t_hi and t_lo <= te and ux0 < x < ux1 and uz0 < z < uz1):
            continue
        h = float(pose[n, 2])
        cminx, cminz, cmaxx, cmaxz = placed_extent(clip_poly, c, x, z, math.cos(h),
                                                   math.sin(h), pad)
        cy0 = clip_y[c, 0]
        cy1 = clip_y[c, 1]
        near = False
        for j in range(n_change):
            if (change_boxes[j, 0] < cmaxx and cminx < change_boxes[j, 3]
                    and change_boxes[j, 2] < cmaxz and cminz < change_boxes[j, 5]
                    and change_boxes[j, 1] < cy1 and cy0 < change_boxes[j, 4]):
                near = True
                break
        if not near:
            continue
        counts[C_RECHECKED] += 1
        if not clip_is_free_at(c, x, z, h, ts, fps, clips, world, moving, timed, scratch):
            hits[n_hit] = n
            n_hit += 1
    for i in range(n_hit):
        n = hits[i]
        if flags[n] & ALIVE == 0:
            continue  # freed with an ancestor
        p = parent[n]
        # Unlink n from its parent's child list, then free it and everything below.
        if child[p] == n:
            child[p] = sib[n]
        else:
            q = child[p]
            while sib[q] != n:
                q = sib[q]
            sib[q] = sib[n]
        sib[n] = -1
        counts[C_FREED] += free_subtree(n, meta, parent, child, sib, flags)
