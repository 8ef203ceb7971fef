"""The autopilot: a simulated user who steers toward the goal by pressing keys.

It behaves like a person at a keyboard who can see the scene and the avatar but knows nothing
of the motion library or the planner: it plans a route over the floor it believes passable,
watches where the avatar is, and holds the one of the eight camera-relative key directions
that points best along the route, changing keys only after a human reaction time.

Glossary:
- Axes: +Y up, ground y = 0, metres; ground points ``(x, z)``; headings in radians (0 toward
  +Z, positive toward +X). Camera space: ``x`` right, ``y`` up the screen.
- Navigation grid: square cells of ``cell`` metres over the floor bounds, cell ``(i, j)``
  centred at ``(x0 + (i + 0.5) cell, z0 + (j + 0.5) cell)``; arrays are ``(nx, nz)`` indexed
  ``[i, j]`` (x first). A cell is *blocked* when a blocking box's footprint overlaps it or it
  lies outside the bounds; a box whose bottom is at least ``duck_clearance_m`` up does not
  block (a person expects to duck under it). *Clearance* is the distance from a cell centre
  to the nearest blocked cell's edge.
- Free with inflation ``r``: clearance greater than ``r`` (the route keeps a person's half
  width plus a margin from walls).
- Route: grid A* (8-connected, no corner cutting) from the avatar's cell to the goal's, with
  cells near walls costing more, so the route keeps to the middle of corridors.
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy import ndimage

from motiontree.control.cameras import camera_to_world, world_to_camera
from motiontree.control.config import AUTOPILOT_DEFAULTS, AutopilotConfig
from motiontree.control.input import best_direction, direction_keys, direction_vector
from motiontree.scene import Scene

# The grid grows its cells rather than exceed this many (huge imported maps).
MAX_GRID_CELLS = 1_500_000

# The eight neighbour steps, straight ones first (the order the open list sees them in).
_NB_I = np.array([1, -1, 0, 0, 1, 1, -1, -1], dtype=np.int64)
_NB_J = np.array([0, 0, 1, -1, 1, -1, 1, -1], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class NavGrid:
    """A navigation grid (see the module glossary)."""

    origin: np.ndarray  # (2,) float64 (x0, z0), metres
    cell_m: float
    blocked: np.ndarray  # (nx, nz) bool
    clearance: np.ndarray  # (nx, nz) float64, metres
    # (inflate_m, comfort_m, comfort_cost) -> (free mask, step costs), filled by ``costs``.
    _costs: dict[tuple[float, float, float], tuple[np.ndarray, np.ndarray]] = field(
        default_factory=dict, repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.blocked.shape[0]), int(self.blocked.shape[1])

    @staticmethod
    def from_boxes(
        boxes: np.ndarray,
        bounds: np.ndarray,
        cell_m: float = AUTOPILOT_DEFAULTS.cell_m,
        duck_clearance_m: float = AUTOPILOT_DEFAULTS.duck_clearance_m,
    ) -> NavGrid:
        """The grid over ``bounds (4,)`` with obstacles ``boxes (B, 6)`` (metres, world)."""
        b = np.asarray(bounds, dtype=np.float64)
        w, d = float(b[2] - b[0]), float(b[3] - b[1])
        cell = max(float(cell_m), math.sqrt(w * d / MAX_GRID_CELLS))
        nx, nz = max(1, math.ceil(w / cell - 1e-9)), max(1, math.ceil(d / cell - 1e-9))
        blocked = np.zeros((nx, nz), dtype=bool)
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
        stops = boxes[(boxes[:, 1] < duck_clearance_m) & (boxes[:, 4] > 0.0)]
        eps = 1e-9
        for bx in stops:
            i0 = max(0, math.floor((bx[0] - b[0]) / cell + eps))
            i1 = min(nx, math.ceil((bx[3] - b[0]) / cell - eps))
            j0 = max(0, math.floor((bx[2] - b[1]) / cell + eps))
            j1 = min(nz, math.ceil((bx[5] - b[1]) / cell - eps))
            if i0 < i1 and j0 < j1:
                blocked[i0:i1, j0:j1] = True
        # A ring of blocked cells outside the floor makes its edge count like a wall.
        padded = np.pad(blocked, 1, constant_values=True)
        dist = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1] * cell
        clearance = np.where(blocked, 0.0, dist - 0.5 * cell)
        return NavGrid(b[:2].copy(), cell, blocked, clearance)

    @staticmethod
    def from_scene(scene: Scene, config: AutopilotConfig = AUTOPILOT_DEFAULTS) -> NavGrid:
        """The grid a person would picture for ``scene`` (its boxes and bounds)."""
        return NavGrid.from_boxes(scene.boxes, scene.bounds, config.cell_m, config.duck_clearance_m)

    def cell_of(self, x: float, z: float) -> tuple[int, int]:
        """Cell ``(i, j)`` holding ground point ``(x, z)``, clamped to the grid."""
        nx, nz = self.shape
        i = math.floor((x - self.origin[0]) / self.cell_m)
        j = math.floor((z - self.origin[1]) / self.cell_m)
        return min(max(i, 0), nx - 1), min(max(j, 0), nz - 1)

    def centre(self, i: int, j: int) -> tuple[float, float]:
        """Ground point ``(x, z)`` at the centre of cell ``(i, j)``."""
        return (
            float(self.origin[0] + (i + 0.5) * self.cell_m),
            float(self.origin[1] + (j + 0.5) * self.cell_m),
        )

    def free(self, inflate_m: float) -> np.ndarray:
        """``(nx, nz)`` bool: cells with clearance above ``inflate_m``."""
        return self.clearance > inflate_m

    def costs(self, inflate_m: float, comfort_m: float,
              comfort_cost: float) -> tuple[np.ndarray, np.ndarray]:
        """The free mask and the ``step_costs`` for one inflation, computed once per grid
        (a route is planned again many times on the same grid; on a 1,225 x 1,225 map the
        two cost about 10 ms)."""
        key = (float(inflate_m), float(comfort_m), float(comfort_cost))
        got = self._costs.get(key)
        if got is None:
            free = self.free(inflate_m)
            got = (free, step_costs(self, free, comfort_m, comfort_cost))
            for arr in got:
                arr.flags.writeable = False  # shared by every route planned on this grid
            if len(self._costs) < 8:
                self._costs[key] = got
        return got

    def nearest_free(self, free: np.ndarray, i: int, j: int) -> tuple[int, int] | None:
        """The free cell nearest to ``(i, j)`` (itself if free); None if nothing is free."""
        if free[i, j]:
            return i, j
        idx = np.argwhere(free)
        if len(idx) == 0:
            return None
        k = int(np.argmin((idx[:, 0] - i) ** 2 + (idx[:, 1] - j) ** 2))
        return int(idx[k, 0]), int(idx[k, 1])


# Grids kept for reuse by ``shared_grid``: an evaluation or a crowd makes an autopilot per run
# or per goal on the same few scenes, and a 1,225 x 1,225 grid takes about 50 ms to build.
_GRID_CACHE: OrderedDict[bytes, NavGrid] = OrderedDict()
_GRID_CACHE_SIZE = 2
_GRID_LOCK = threading.Lock()


def shared_grid(scene: Scene, config: AutopilotConfig = AUTOPILOT_DEFAULTS) -> NavGrid:
    """``NavGrid.from_scene(scene, config)``, built once per scene content (its boxes and
    bounds and the grid's settings) and shared by the autopilots made on it in this process.
    A grid is never changed after it is built, so sharing it is safe."""
    h = hashlib.blake2b(digest_size=16)
    h.update(np.ascontiguousarray(scene.boxes, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(scene.bounds, dtype=np.float64).tobytes())
    h.update(np.array([config.cell_m, config.duck_clearance_m], dtype=np.float64).tobytes())
    key = h.digest()
    with _GRID_LOCK:
        grid = _GRID_CACHE.get(key)
        if grid is not None:
            _GRID_CACHE.move_to_end(key)
            return grid
    grid = NavGrid.from_scene(scene, config)
    with _GRID_LOCK:
        _GRID_CACHE[key] = grid
        while len(_GRID_CACHE) > _GRID_CACHE_SIZE:
            _GRID_CACHE.popitem(last=False)
    return grid


def step_costs(
    grid: NavGrid, free: np.ndarray, comfort_m: float, comfort_cost: float
) -> np.ndarray:
    """Cost factor ``(nx, nz)`` >= 1 of entering each cell (inf where not free).

    Cells closer than ``comfort_m`` to an obstacle cost up to ``1 + comfort_cost``.
    """
    if comfort_m > 0.0:
        near = np.clip((comfort_m - grid.clearance) / comfort_m, 0.0, 1.0)
    else:
        near = np.zeros(grid.shape)
    cost = 1.0 + comfort_cost * near
    return np.where(free, cost, np.inf)


def astar(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]]:
    """Cheapest 8-connected cell path from ``start`` to ``goal`` on ``cost (nx, nz)``.

    Entering cell ``c`` by a straight step costs ``cost[c]``, by a diagonal ``sqrt(2) cost[c]``;
    a diagonal step needs both cells beside it enterable (no cutting corners). Infinite cost
    means blocked. Returns the cells from start to goal inclusive, or ``[]`` when the goal
    cannot be reached or either end is blocked. Octile distance (every factor is >= 1) is the
    heuristic, so the path is optimal. Ties in the open list are broken by ``(f, g, cell)``,
    so the path is the same on every machine.
    """
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    if not (np.isfinite(cost[start]) and np.isfinite(cost[goal])):
        return []
    nz = cost.shape[1]
    path = _astar_kernel(cost, int(start[0]), int(start[1]), int(goal[0]), int(goal[1]))
    return [(int(p) // nz, int(p) % nz) for p in path]


@njit(cache=True, nogil=True, inline="always")
def _heap_less(hf: np.ndarray, hg: np.ndarray, hv: np.ndarray, a: int, b: int) -> bool:
    """Open-list order: by f, then g, then cell index."""
    if hf[a] != hf[b]:
        return hf[a] < hf[b]
    if hg[a] != hg[b]:
        return hg[a] < hg[b]
    return hv[a] < hv[b]


@njit(cache=True, nogil=True, inline="always")
def _heap_swap(hf: np.ndarray, hg: np.ndarray, hv: np.ndarray, a: int, b: int) -> None:
    hf[a], hf[b] = hf[b], hf[a]
    hg[a], hg[b] = hg[b], hg[a]
    hv[a], hv[b] = hv[b], hv[a]


@njit(cache=True, nogil=True)
def _astar_kernel(cost: np.ndarray, si: int, sj: int, gi: int, gj: int) -> np.ndarray:
    """``astar`` on a C-ordered ``cost``: the path as flat cell indices (``i * nz + j``),
    empty when there is none. The open list is a binary heap in three growing arrays."""
    nx, nz = cost.shape
    flat = cost.ravel()
    n = nx * nz
    inf = np.inf
    sqrt2 = math.sqrt(2.0)
    best = np.full(n, inf)
    came = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 1024
    hf = np.empty(cap)
    hg = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    s = si * nz + sj
    target = gi * nz + gj
    best[s] = 0.0
    hf[0], hg[0], hv[0] = 0.0, 0.0, s
    size = 1
    while size > 0:
        g, u = hg[0], hv[0]
        size -= 1
        if size > 0:
            hf[0], hg[0], hv[0] = hf[size], hg[size], hv[size]
            k = 0
            while True:
                c = 2 * k + 1
                if c >= size:
                    break
                if c + 1 < size and _heap_less(hf, hg, hv, c + 1, c):
                    c += 1
                if not _heap_less(hf, hg, hv, c, k):
                    break
                _heap_swap(hf, hg, hv, c, k)
                k = c
        if closed[u]:
            continue
        if u == target:
            m = 1
            w = u
            while came[w] >= 0:
                w = came[w]
                m += 1
            out = np.empty(m, dtype=np.int64)
            w = u
            for q in range(m - 1, -1, -1):
                out[q] = w
                w = came[w]
            return out
        closed[u] = True
        ui, uj = u // nz, u % nz
        for d in range(8):
            di, dj = _NB_I[d], _NB_J[d]
            vi, vj = ui + di, uj + dj
            if vi < 0 or vi >= nx or vj < 0 or vj >= nz:
                continue
            v = vi * nz + vj
            c_v = flat[v]
            if c_v == inf or closed[v]:
                continue
            if di != 0 and dj != 0:
                if flat[ui * nz + vj] == inf or flat[vi * nz + uj] == inf:
                    continue
                c_v *= sqrt2
            ng = g + c_v
            if ng < best[v]:
                best[v] = ng
                came[v] = u
                ax, az = abs(vi - gi), abs(vj - gj)
                h = max(ax, az) + (sqrt2 - 1.0) * min(ax, az)
                if size == cap:
                    cap *= 2
                    hf2 = np.empty(cap)
                    hg2 = np.empty(cap)
                    hv2 = np.empty(cap, dtype=np.int64)
                    hf2[:size] = hf[:size]
                    hg2[:size] = hg[:size]
                    hv2[:size] = hv[:size]
                    hf, hg, hv = hf2, hg2, hv2
                hf[size], hg[size], hv[size] = ng + h, ng, v
                k = size
                size += 1
                while k > 0:
                    parent = (k - 1) // 2
                    if not _heap_less(hf, hg, hv, k, parent):
                        break
                    _heap_swap(hf, hg, hv, k, parent)
                    k = parent
    return np.empty(0, dtype=np.int64)


def segments_clear(grid: NavGrid, free: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """``(K,)`` bool: the segments from ``p0 (2,)`` to each ``p1 (K, 2)`` stay on free cells.

    Every segment is sampled at the same ``n`` evenly spaced points, ``n`` set by the longest
    so that samples are at most a third of a cell apart (points outside the grid count as the
    nearest edge cell).
    """
    p1 = np.ascontiguousarray(p1, dtype=np.float64).reshape(-1, 2)
    p0 = np.asarray(p0, dtype=np.float64)
    if len(p1) == 0:
        return np.zeros(0, dtype=bool)
    length = np.hypot(p1[:, 0] - p0[0], p1[:, 1] - p0[1])
    n = max(2, int(math.ceil(float(length.max(initial=0.0)) / (grid.cell_m / 3.0))) + 1)
    return _segments_clear(np.ascontiguousarray(free), float(grid.origin[0]),
                           float(grid.origin[1]), float(grid.cell_m), float(p0[0]),
                           float(p0[1]), p1, n)


@njit(cache=True, nogil=True)
def _segments_clear(free: np.ndarray, ox: float, oz: float, cell: float, x0: float, z0: float,
                    p1: np.ndarray, n: int) -> np.ndarray:
    """``segments_clear`` with ``n`` samples a segment, at ``k / (n - 1)`` of its length (the
    last exactly at its end), each segment given up at its first blocked sample."""
    out = np.ones(len(p1), dtype=np.bool_)
    for q in range(len(p1)):
        out[q] = _segment_clear(free, ox, oz, cell, x0, z0, p1[q, 0], p1[q, 1], n)
    return out


@njit(cache=True, nogil=True)
def _segment_clear(free: np.ndarray, ox: float, oz: float, cell: float, x0: float, z0: float,
                   x1: float, z1: float, n: int) -> bool:
    """One segment of ``_segments_clear``."""
    nx, nz = free.shape
    step = 1.0 / (n - 1)
    dx, dz = x1 - x0, z1 - z0
    for k in range(n):
        s = 1.0 if k == n - 1 else k * step
        i = int(math.floor(((x0 + dx * s) - ox) / cell))
        j = int(math.floor(((z0 + dz * s) - oz) / cell))
        i = min(max(i, 0), nx - 1)
        j = min(max(j, 0), nz - 1)
        if not free[i, j]:
            return False
    return True


@njit(cache=True, nogil=True)
def _nearest_ahead(route: np.ndarray, cum: np.ndarray, progress: int, px: float, pz: float,
                   lookahead_m: float) -> tuple[int, float]:
    """``(k, d)``: the route point nearest ``(px, pz)`` among those from ``progress`` on
    within ``lookahead_m`` of route length (at least two, where the route has them), as an
    offset ``k`` from ``progress`` (the first of equals), and its distance ``d``."""
    end = int(np.searchsorted(cum, cum[progress] + lookahead_m, side="right"))
    end = max(end, min(progress + 2, len(route)))
    best, best_d = 0, math.inf
    for q in range(progress, end):
        d = math.hypot(route[q, 0] - px, route[q, 1] - pz)
        if d < best_d:
            best, best_d = q - progress, d
    return best, best_d


@njit(cache=True, nogil=True)
def _sight_target(route: np.ndarray, cum: np.ndarray, progress: int, px: float, pz: float,
                  lookahead_m: float, reach_m: float, free: np.ndarray, ox: float, oz: float,
                  cell: float) -> int:
    """The index of the route point to head for from ``(px, pz)``: of every other point from
    ``progress`` to ``lookahead_m`` of route length on (counted back from the last), the
    furthest in straight sight on ``free`` (segments sampled as ``segments_clear`` samples
    them); with none in sight, the point ``reach_m`` of route length on."""
    end = max(int(np.searchsorted(cum, cum[progress] + lookahead_m, side="right")),
              progress + 1)
    longest = 0.0
    for q in range(end - 1, progress - 1, -2):
        longest = max(longest, math.hypot(route[q, 0] - px, route[q, 1] - pz))
    n = max(2, int(math.ceil(longest / (cell / 3.0))) + 1)
    for q in range(end - 1, progress - 1, -2):
        if _segment_clear(free, ox, oz, cell, px, pz, route[q, 0], route[q, 1], n):
            return q
    step = int(np.searchsorted(cum, cum[progress] + reach_m))
    return min(step, len(route) - 1)


def smooth_path(grid: NavGrid, free: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Waypoints ``(M, 2)`` from a dense path ``points (N, 2)``: from each kept point, jump to
    the furthest later point in straight sight (on ``free`` cells). Keeps both ends."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(points) <= 2:
        return points.copy()
    out = [0]
    k = 0
    while k < len(points) - 1:
        ahead = points[k + 1 :]
        ok = segments_clear(grid, free, points[k], ahead)
        # The next point is always kept even if sampling grazes a blocked cell.
        far = int(np.flatnonzero(ok)[-1]) if ok.any() else 0
        k = k + 1 + far
        out.append(k)
    return points[out]


def plan_route(
    grid: NavGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    config: AutopilotConfig = AUTOPILOT_DEFAULTS,
) -> np.ndarray:
    """Dense route ``(N, 2)`` of cell centres from ``start`` to ``goal`` (ground points).

    Ends that fall on cells too close to walls are moved to the nearest free cell; the route
    relaxes the inflation step by step if the full one leaves no way through. Returns an empty
    ``(0, 2)`` array when there is no way at all.
    """
    for inflate in (config.inflate_m, 0.5 * config.inflate_m, 0.0):
        free, cost = grid.costs(inflate, config.comfort_m, config.comfort_cost)
        s = grid.nearest_free(free, *grid.cell_of(*start))
        g = grid.nearest_free(free, *grid.cell_of(*goal))
        if s is None or g is None:
            continue
        cells = astar(cost, s, g)
        if cells:
            return np.array([grid.centre(i, j) for i, j in cells], dtype=np.float64)
    return np.zeros((0, 2), dtype=np.float64)


@dataclass(frozen=True)
class AutopilotDecision:
    """The keys held this frame and why (for logs and tests)."""

    keys: tuple[str, ...]
    direction: int | None  # key direction index (see ``input``), None when no key
    target: tuple[float, float] | None  # the ground point it is heading for
    at_goal: bool


class Autopilot:
    """A simulated player (see the module glossary). Call ``decide`` once per frame.

    ``scene`` gives the boxes, bounds, start and goal; ``rng`` draws reaction times.
    """

    def __init__(
        self,
        scene: Scene,
        config: AutopilotConfig = AUTOPILOT_DEFAULTS,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.grid = shared_grid(scene, config)
        self.goal = np.asarray(scene.goal, dtype=np.float64)
        self._sight = self.grid.free(config.sight_inflate_m)
        self._route_free = self.grid.free(config.inflate_m)
        self.route = np.zeros((0, 2))
        self._cum = np.zeros(0)
        self._progress = 0
        self.replans = 0
        # False once a plan found no way to the goal: the goal is walled in, and planning
        # again every frame from the same region would only find that again.
        self.reachable = True
        self.pressed: int | None = None
        self._pressed_yaw = 0.0
        self._pending: tuple[int | None, float] | None = None
        self._hist: list[tuple[float, int]] = []  # (t, progress index) while a key is held
        self._unstick_until = -1.0
        self._unstick_dir = 0
        self._unstick_turn = 1
        # Circling the goal (see ``AutopilotConfig.circling_s``): since when the avatar is
        # near the goal, and until when the keys stay released.
        self._near_since: float | None = None
        self._settle_until = -1.0
        self.settles = 0
        # When the route was last planned again for being off it (``replan_min_s``).
        self._replan_t = -math.inf
        start = np.asarray(scene.start, dtype=np.float64)
        self._replan(float(start[0]), float(start[1]))

    def retarget(self, goal: Sequence[float] | np.ndarray,
                 position: Sequence[float] | np.ndarray) -> None:
        """Head for a new ``goal (3,)`` (x, z, radius_m) from ground point ``position (2,)``:
        the route is planned again at once and the goal counts as reachable until it fails."""
        self.goal = np.asarray(goal, dtype=np.float64).reshape(3).copy()
        self.reachable = True
        self._unstick_until = -1.0
        self._near_since = None
        self._settle_until = -1.0
        self._replan(float(position[0]), float(position[1]))

    def _replan(self, x: float, z: float) -> None:
        route = plan_route(self.grid, (x, z), (float(self.goal[0]), float(self.goal[1])),
                           self.config)
        self.reachable = len(route) > 0
        if len(route) == 0:
            route = np.array([[self.goal[0], self.goal[1]]])
        self.route = route
        seg = np.hypot(*np.diff(route, axis=0).T) if len(route) > 1 else np.zeros(0)
        self._cum = np.concatenate(([0.0], np.cumsum(seg)))
        self._progress = 0
        self.replans += 1
        self._hist.clear()

    @property
    def waypoints(self) -> np.ndarray:
        """The current route smoothed by line of sight, ``(M, 2)`` ground points."""
        return smooth_path(self.grid, self._route_free, self.route)

    def _target(self, p: np.ndarray, t: float, may_replan: bool = True) -> np.ndarray:
        """The ground point ``(2,)`` to head for from ``p (2,)`` at time ``t``: the furthest
        point of the route's next ``lookahead_m`` in straight sight (``_sight_target``), after
        moving the progress on to the nearest point (it only moves forward, so a route that
        doubles back is followed, not cut); a route strayed from is planned again."""
        cfg = self.config
        px, pz = float(p[0]), float(p[1])
        k, d = _nearest_ahead(self.route, self._cum, self._progress, px, pz, cfg.lookahead_m)
        if (d > cfg.replan_off_path_m and may_replan and self.reachable
                and t >= self._replan_t + cfg.replan_min_s):
            self._replan(px, pz)
            self._replan_t = t
            return self._target(p, t, may_replan=False)
        self._progress += k
        g = self.grid
        q = _sight_target(self.route, self._cum, self._progress, px, pz, cfg.lookahead_m,
                          cfg.reach_m, self._sight, float(g.origin[0]), float(g.origin[1]),
                          float(g.cell_m))
        return self.route[q]

    def decide(self, t: float, position: np.ndarray, camera_yaw: float) -> AutopilotDecision:
        """Keys to hold at time ``t`` (seconds) with the avatar's root at ground point
        ``position (2,)`` (x, z) and the active camera's yaw ``camera_yaw`` (radians)."""
        cfg = self.config
        p = np.asarray(position, dtype=np.float64).reshape(2)
        gd = math.hypot(p[0] - self.goal[0], p[1] - self.goal[1])
        at_goal = gd <= cfg.goal_release_frac * self.goal[2]
        target: tuple[float, float] | None = None
        if at_goal or self._circling(t, gd):
            intent: int | None = None
        else:
            tgt = self._target(p, t)
            target = (float(tgt[0]), float(tgt[1]))
            want = tgt - p
            if math.hypot(want[0], want[1]) < 1e-6:
                want = self.goal[:2] - p
            intent = self._choose(want, camera_yaw)
            intent = self._unstick(t, intent)
        self._react(t, intent, camera_yaw)
        keys = () if self.pressed is None else direction_keys(self.pressed)
        return AutopilotDecision(keys, self.pressed, target, at_goal)

    def _circling(self, t: float, gd: float) -> bool:
        """True while the keys stay released because the avatar spent ``circling_s`` near the
        goal (``gd`` metres from its centre) without arriving (see ``AutopilotConfig``)."""
        cfg = self.config
        if t < self._settle_until:
            return True
        if gd > self.goal[2] + cfg.circling_near_m or gd <= self.goal[2]:
            self._near_since = None  # far off, or arrived
            return False
        if self._near_since is None:
            self._near_since = t
        elif t - self._near_since >= cfg.circling_s:
            self._settle_until = t + cfg.settle_s
            self._near_since = self._settle_until
            self.settles += 1
            return True
        return False

    def _choose(self, want: np.ndarray, camera_yaw: float) -> int | None:
        """The key direction to hold for world direction ``want (2,)``."""
        best = best_direction(world_to_camera(want, camera_yaw))
        if self.pressed is None or best is None:
            return best
        held = camera_to_world(direction_vector(self.pressed), self._pressed_yaw)
        cos_err = float(held @ want) / math.hypot(want[0], want[1])
        keep_within = math.pi / 8.0 + self.config.switch_margin_rad
        if cos_err >= math.cos(keep_within):
            return self.pressed
        if best == self.pressed:
            # The key is right for the camera on screen but is still held in the frame of an
            # earlier one (the held-key rule): let go, then press it again.
            return None
        return best

    def _unstick(self, t: float, intent: int | None) -> int | None:
        """Try a neighbouring key for a while when holding a key gets the avatar nowhere."""
        cfg = self.config
        if t < self._unstick_until:
            return self._unstick_dir
        if intent is None or self.pressed is None:
            self._hist.clear()
            return intent
        self._hist.append((t, self._progress))
        while self._hist and self._hist[0][0] < t - cfg.stuck_s:
            self._hist.pop(0)
        t0, k0 = self._hist[0]
        moved = self._cum[self._progress] - self._cum[k0]
        if t - t0 >= cfg.stuck_s - 1e-9 and moved < cfg.stuck_progress_m:
            self._unstick_dir = (intent + self._unstick_turn) % 8
            self._unstick_turn = -self._unstick_turn
            self._unstick_until = t + cfg.unstick_s
            self._hist.clear()
            return self._unstick_dir
        return intent

    def _react(self, t: float, intent: int | None, camera_yaw: float) -> None:
        """Press ``intent`` once a reaction time has passed since the wish first differed."""
        if intent == self.pressed:
            self._pending = None
            return
        if self._pending is None:
            lo, hi = self.config.reaction_s
            self._pending = (intent, t + float(self.rng.uniform(lo, hi)))
        else:
            self._pending = (intent, self._pending[1])
        want, due = self._pending
        if t + 1e-9 >= due:
            self.pressed = want
            self._pressed_yaw = camera_yaw
            self._pending = None
            self._hist.clear()


def route_length(points: Sequence[Sequence[float]]) -> float:
    """Length in metres of the polyline ``points (N, 2)``."""
    arr = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return float(np.hypot(*np.diff(arr, axis=0).T).sum()) if len(arr) > 1 else 0.0
