"""The collision query: is clip ``c`` executed from ground pose ``(x, z, heading)`` free?

Glossary:
- Axes: +Y up, ground y = 0, metres, radians. Heading 0 faces +Z, positive heading turns
  toward +X. A clip-frame point ``(hx, hz)`` placed at pose ``(x, z, h)`` lands at
  ``wx = x + hx cos h + hz sin h``, ``wz = z - hx sin h + hz cos h`` (as ``pose_compose``).
- Box: ``[minx, miny, minz, maxx, maxy, maxz]`` float64, metres, axis-aligned, world frame.
  Obstacles are ``boxes (B, 6)``. Floor bounds are ``bounds (4,) = (minx, minz, maxx, maxz)``.
- Frame box: the AABB of frame ``f``'s hull vertices (``ClipSet.hull``) rotated by the heading,
  grown by ``margin_xz`` on x and z, with y extent ``y_range[f]``. Rotating the hull of the
  joints' ground projections gives the same extremes as rotating the joints, so the box is the
  tight AABB of the placed joints plus the body margin.
- Overlap: the open intervals of two boxes meet on all three axes (``a.min < b.max`` and
  ``b.min < a.max``). For boxes of positive size that is a shared positive volume, and
  touching faces are free; a zero-thickness obstacle (a sheet) still blocks when it cuts
  through the frame box's interior.
- Collision: a frame box overlaps an obstacle, or leaves the bounds (``min >= bounds min``
  and ``max <= bounds max`` is inside). A candidate ``(clip, pose)`` is feasible iff no
  frame collides.
- Broad phase: a uniform grid over x/z from ``origin = (ox, oz)`` with ``grid_shape = (nx, nz)``
  square cells. Coordinate ``x`` falls in column ``floor((x - ox) * (1 / cell))`` clamped to
  ``[0, nx - 1]`` (so about ``[ox + ix cell, ox + (ix + 1) cell)``), likewise for z. Cell
  ``(ix, iz)`` has flat id ``ix * nz + iz``; its boxes are
  ``cell_items[cell_start[id]:cell_start[id + 1]]`` (CSR).

The numba kernels (``clip_is_free``, ``clip_range_is_free``, ``feasible_batch_kernel``) take the
clip set's and the world's arrays as two named bundles, ``ClipArrays`` and ``WorldArrays``
(NamedTuples numba compiles field access of), so that the planner's own compiled growth loop
can call them and no two arrays can be swapped by position; ``feasible_batch_numpy`` and
``range_free_numpy`` are the brute-force oracles they are tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from motiontree.motion.clip import ClipSet

__all__ = [
    "COLLISION_DEFAULTS",
    "CollisionDefaults",
    "CollisionWorld",
    "boxes_overlap",
    "clip_is_free",
    "ClipArrays",
    "WorldArrays",
    "clip_octagons",
    "clip_range_is_free",
    "clipset_kernel_args",
    "feasible_batch",
    "feasible_batch_kernel",
    "feasible_batch_numpy",
    "frame_aabbs_world",
    "range_free_numpy",
    "range_is_free",
    "sample_free_poses",
]


@dataclass(frozen=True)
class CollisionDefaults:
    """Defaults of the collision broad phase and of free-pose sampling."""

    cell_min_m: float = 0.5  # smaller cells register each box in too many cells
    cell_max_m: float = 2.0  # larger cells hand the narrow phase boxes far from the clip
    clip_extent_m: float = 1.5  # typical side of a clip's ground AABB (about one stride)
    max_cells: int = 4_000_000  # the grid grows its cells rather than exceed this many
    sample_body_height_m: float = 1.0  # a sampled pose is "free" when no box at its root is lower


COLLISION_DEFAULTS = CollisionDefaults()

class ClipArrays(NamedTuple):
    """A clip set's arrays as the kernels read them (``clipset_kernel_args`` builds it).

    - ``frame_offset``: ``(C + 1,)`` int64, clip ``c`` owns frame rows
      ``frame_offset[c]:frame_offset[c + 1]``.
    - ``hull``: ``(T, K, 2)`` float64, per-frame hull vertices, clip frame (x, z), metres.
    - ``y_range``: ``(T, 2)`` float64, per-frame [min y, max y], metres.
    - ``clip_poly``: ``(C, P, 2)`` float64, clip frame (x, z): any polygon containing every
      frame hull of the clip (``clip_octagons``, or the exact but larger ``ClipSet.clip_hull``).
    - ``clip_y``: ``(C, 2)`` float64, [min y, max y] over the clip's frames.
    - ``margin``: float, metres (``ClipSet.margin_xz``).
    """

    frame_offset: np.ndarray
    hull: np.ndarray
    y_range: np.ndarray
    clip_poly: np.ndarray
    clip_y: np.ndarray
    margin: float


class WorldArrays(NamedTuple):
    """A collision world's arrays as the kernels read them (``CollisionWorld.kernel_args``).

    - ``boxes``: ``(B, 6)`` float64; ``bounds``: ``(4,)`` float64 ``(minx, minz, maxx, maxz)``.
    - ``grid_origin``: ``(2,)`` float64; ``grid_cell``: float, metres; ``grid_shape``: ``(2,)``
      int64 ``(nx, nz)``; ``cell_start``: ``(nx nz + 1,)`` int64; ``cell_items``: ``(M,)`` int64.
    """

    boxes: np.ndarray
    bounds: np.ndarray
    grid_origin: np.ndarray
    grid_cell: float
    grid_shape: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray


# A clip's hull comes from rounded frame-hull vertices and its rotation rounds too; growing the
# whole-clip box by far more than that keeps it a superset of every frame box (a constant, as
# the kernel compiles it in).
BROAD_PAD_M = 1e-9


def _as_boxes(boxes: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(boxes, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 6), dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise ValueError(f"boxes must have shape (B, 6), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("boxes must be finite")
    if np.any(arr[:, :3] > arr[:, 3:]):
        bad = int(np.flatnonzero(np.any(arr[:, :3] > arr[:, 3:], axis=1))[0])
        raise ValueError(f"box {bad} has a minimum above its maximum: {arr[bad].tolist()}")
    return arr


def _as_bounds(bounds: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(bounds, dtype=np.float64).reshape(-1)
    if arr.shape != (4,):
        raise ValueError(f"bounds must be (minx, minz, maxx, maxz), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or arr[0] >= arr[2] or arr[1] >= arr[3]:
        raise ValueError(f"bounds must be finite with min < max, got {arr.tolist()}")
    return arr


def _cell_index(v: np.ndarray, origin: float, cell: float, n: int) -> np.ndarray:
    """Cell index of coordinates ``v``, clamped to ``[0, n - 1]``.

    The kernel computes the same ``floor((v - origin) * (1 / cell))``: the expression is
    monotone in ``v`` under rounding, so a box and a query box that share an interior point
    share a cell, which keeps the broad phase exact without epsilons.
    """
    inv = 1.0 / cell
    f = np.floor((v - origin) * inv)
    return np.clip(f, 0, n - 1).astype(np.int64)


class CollisionWorld:
    """Obstacle boxes, floor bounds and a uniform x/z grid over the bounds (CSR).

    Attributes (all read by the kernels; do not mutate):
    - ``boxes``: ``(B, 6)`` float64, metres. ``B`` may be 0.
    - ``bounds``: ``(4,)`` float64 ``(minx, minz, maxx, maxz)``.
    - ``grid_origin``: ``(2,)`` float64 ``(ox, oz)``, the bounds' minimum corner.
    - ``grid_cell``: float, cell side in metres.
    - ``grid_shape``: ``(2,)`` int64 ``(nx, nz)``.
    - ``cell_start``: ``(nx * nz + 1,)`` int64; ``cell_items``: ``(M,)`` int64 box indices.

    Boxes are registered in every cell their x/z footprint reaches (clamped to the grid, since
    only the part inside the bounds can matter: a frame box outside the bounds collides anyway).
    ``cell_m=None`` picks the cell from the boxes' footprint sizes and ``clip_extent_m``.
    Raises ``ValueError`` for malformed boxes or bounds.
    """

    def __init__(
        self,
        boxes: np.ndarray,
        bounds: np.ndarray,
        cell_m: float | None = None,
        clip_extent_m: float = COLLISION_DEFAULTS.clip_extent_m,
        defaults: CollisionDefaults = COLLISION_DEFAULTS,
    ) -> None:
        self.boxes = _as_boxes(boxes)
        self.bounds = _as_bounds(bounds)
        width = float(self.bounds[2] - self.bounds[0])
        depth = float(self.bounds[3] - self.bounds[1])
        if cell_m is None:
            cell_m = self._auto_cell(clip_extent_m, defaults)
        elif not (math.isfinite(cell_m) and cell_m > 0):
            raise ValueError(f"cell_m must be a positive number of metres, got {cell_m}")
        # Never more than max_cells: a huge floor with tiny cells would only waste memory.
        min_cell = math.sqrt(width * depth / defaults.max_cells)
        self.grid_cell = float(max(cell_m, min_cell))
        nx = max(1, math.ceil(width / self.grid_cell))
        nz = max(1, math.ceil(depth / self.grid_cell))
        self.grid_origin = self.bounds[:2].copy()
        self.grid_shape = np.array([nx, nz], dtype=np.int64)
        self.cell_start, self.cell_items = self._build_csr()

    @property
    def n_boxes(self) -> int:
        return int(self.boxes.shape[0])

    def _auto_cell(self, clip_extent_m: float, d: CollisionDefaults) -> float:
        # Cost per query ~ cells the clip covers x boxes per cell: a cell near the size of the
        # obstacles, but not far below half a clip, balances the two.
        if self.n_boxes == 0:
            return d.cell_max_m
        sides = np.sqrt(
            (self.boxes[:, 3] - self.boxes[:, 0]) * (self.boxes[:, 5] - self.boxes[:, 2])
        )
        side = float(np.median(sides))
        return float(np.clip(max(side, 0.5 * clip_extent_m), d.cell_min_m, d.cell_max_m))

    def _build_csr(self) -> tuple[np.ndarray, np.ndarray]:
        nx, nz = int(self.grid_shape[0]), int(self.grid_shape[1])
        n_cells = nx * nz
        if self.n_boxes == 0:
            return np.zeros(n_cells + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
        ox, oz = float(self.grid_origin[0]), float(self.grid_origin[1])
        ix0 = _cell_index(self.boxes[:, 0], ox, self.grid_cell, nx)
        ix1 = _cell_index(self.boxes[:, 3], ox, self.grid_cell, nx)
        iz0 = _cell_index(self.boxes[:, 2], oz, self.grid_cell, nz)
        iz1 = _cell_index(self.boxes[:, 5], oz, self.grid_cell, nz)
        cells, items = _register_boxes(ix0, ix1, iz0, iz1, nz)
        order = np.argsort(cells, kind="stable")
        counts = np.bincount(cells, minlength=n_cells)
        start = np.zeros(n_cells + 1, dtype=np.int64)
        np.cumsum(counts, out=start[1:])
        return start, items[order]

    def kernel_args(self) -> WorldArrays:
        """The world's arrays as one ``WorldArrays`` bundle for the kernels."""
        return WorldArrays(
            self.boxes,
            self.bounds,
            self.grid_origin,
            self.grid_cell,
            self.grid_shape,
            self.cell_start,
            self.cell_items,
        )

    def new_scratch(self) -> np.ndarray:
        """A zeroed ``(1 + 2 B,)`` int64 scratch buffer for the kernels (one per thread)."""
        return np.zeros(1 + 2 * self.n_boxes, dtype=np.int64)


@njit(cache=True)
def _register_boxes(
    ix0: np.ndarray, ix1: np.ndarray, iz0: np.ndarray, iz1: np.ndarray, nz: int
) -> tuple[np.ndarray, np.ndarray]:
    total = 0
    for b in range(ix0.shape[0]):
        total += (ix1[b] - ix0[b] + 1) * (iz1[b] - iz0[b] + 1)
    cells = np.empty(total, dtype=np.int64)
    items = np.empty(total, dtype=np.int64)
    k = 0
    for b in range(ix0.shape[0]):
        for ix in range(ix0[b], ix1[b] + 1):
            for iz in range(iz0[b], iz1[b] + 1):
                cells[k] = ix * nz + iz
                items[k] = b
                k += 1
    return cells, items


def clip_octagons(clip_hull: np.ndarray) -> np.ndarray:
    """Octagons ``(C, 8, 2)`` float64 (clip frame, metres) enclosing each clip's hull.

    ``clip_hull (C, K2, 2)``. The octagon's edges have normals every 45 degrees and touch the
    hull (support values, padded by ``BROAD_PAD_M``), so the AABB of a rotated octagon is only
    slightly looser than that of the rotated hull but costs 8 vertex rotations, not ``K2``.
    """
    hull = np.asarray(clip_hull, dtype=np.float64)
    ang = np.arange(8) * (math.pi / 4)
    normal = np.column_stack((np.cos(ang), np.sin(ang)))  # (8, 2)
    support = np.einsum("ckj,dj->cdk", hull, normal).max(axis=2) + BROAD_PAD_M  # (C, 8)
    out = np.empty((hull.shape[0], 8, 2), dtype=np.float64)
    for k in range(8):
        k1 = (k + 1) % 8
        # Vertex k is where the supporting lines of normals k and k + 1 meet.
        inv = np.linalg.inv(np.stack((normal[k], normal[k1])))
        out[:, k] = np.column_stack((support[:, k], support[:, k1])) @ inv.T
    return out


def clipset_kernel_args(clipset: ClipSet) -> ClipArrays:
    """The clip set's arrays as one ``ClipArrays`` bundle for the kernels.

    ``clip_poly`` is ``clip_octagons(clipset.clip_hull)``; the rest are the clip set's arrays.
    """
    return ClipArrays(
        np.ascontiguousarray(clipset.frame_offset, dtype=np.int64),
        np.ascontiguousarray(clipset.hull, dtype=np.float64),
        np.ascontiguousarray(clipset.y_range, dtype=np.float64),
        clip_octagons(clipset.clip_hull),
        np.ascontiguousarray(clipset.clip_y, dtype=np.float64),
        float(clipset.margin_xz),
    )


@njit(cache=True, nogil=True, inline="always")
def _grid_range(lo: float, hi: float, origin: float, inv_cell: float, n: int) -> tuple[int, int]:
    # Clamp while still a float: a pose far off the map would overflow the int conversion.
    a = min(max(math.floor((lo - origin) * inv_cell), 0.0), n - 1.0)
    b = min(max(math.floor((hi - origin) * inv_cell), 0.0), n - 1.0)
    return int(a), int(b)


@njit(cache=True, nogil=True, inline="always")
def _rows_free(
    c: int,
    r0: int,
    r1: int,
    x: float,
    z: float,
    heading: float,
    clips: ClipArrays,
    world: WorldArrays,
    scratch: np.ndarray,
) -> bool:
    """True iff frame rows ``[r0, r1)`` (rows of ``hull`` and ``y_range``, all of clip ``c``)
    are free with the clip's frame 0 root at ``(x, z, heading)``; the broad phase is the whole
    clip's (a superset of any of its frame ranges). See ``clip_is_free``."""
    hull = clips.hull
    y_range = clips.y_range
    clip_poly = clips.clip_poly
    clip_y = clips.clip_y
    margin = clips.margin
    boxes = world.boxes
    bounds = world.bounds
    grid_origin = world.grid_origin
    grid_cell = world.grid_cell
    grid_shape = world.grid_shape
    cell_start = world.cell_start
    cell_items = world.cell_items
    cs = math.cos(heading)
    sn = math.sin(heading)
    inf = math.inf

    # Whole-clip box.
    cminx = inf
    cminz = inf
    cmaxx = -inf
    cmaxz = -inf
    for k in range(clip_poly.shape[1]):
        hx = clip_poly[c, k, 0]
        hz = clip_poly[c, k, 1]
        wx = x + hx * cs + hz * sn
        wz = z - hx * sn + hz * cs
        cminx = min(cminx, wx)
        cmaxx = max(cmaxx, wx)
        cminz = min(cminz, wz)
        cmaxz = max(cmaxz, wz)
    # The pad covers the hull's vertex rounding; the frame tests below stay exact.
    pad = margin + BROAD_PAD_M
    cminx -= pad
    cminz -= pad
    cmaxx += pad
    cmaxz += pad
    cy0 = clip_y[c, 0]
    cy1 = clip_y[c, 1]
    inside = cminx >= bounds[0] and cminz >= bounds[1] and cmaxx <= bounds[2] and cmaxz <= bounds[3]

    # Broad phase: boxes overlapping the whole-clip box, each once (stamped with a generation).
    nb = boxes.shape[0]
    n_cand = 0
    if nb > 0:
        gen = scratch[0] + 1
        scratch[0] = gen
        nx = grid_shape[0]
        nz = grid_shape[1]
        inv_cell = 1.0 / grid_cell
        ix0, ix1 = _grid_range(cminx, cmaxx, grid_origin[0], inv_cell, nx)
        iz0, iz1 = _grid_range(cminz, cmaxz, grid_origin[1], inv_cell, nz)
        cand0 = 1 + nb
        for ix in range(ix0, ix1 + 1):
            row = ix * nz
            for iz in range(iz0, iz1 + 1):
                cell = row + iz
                for p in range(cell_start[cell], cell_start[cell + 1]):
                    b = cell_items[p]
                    if scratch[1 + b] == gen:
                        continue
                    scratch[1 + b] = gen
                    if (
                        boxes[b, 0] < cmaxx
                        and cminx < boxes[b, 3]
                        and boxes[b, 2] < cmaxz
                        and cminz < boxes[b, 5]
                        and boxes[b, 1] < cy1
                        and cy0 < boxes[b, 4]
                    ):
                        scratch[cand0 + n_cand] = b
                        n_cand += 1
    if n_cand == 0 and inside:
        return True

    # Narrow phase, frame by frame.
    cand0 = 1 + nb
    for f in range(r1 - 1, r0 - 1, -1):
        y0 = y_range[f, 0]
        y1 = y_range[f, 1]
        if inside:
            hit_y = False
            for i in range(n_cand):
                b = scratch[cand0 + i]
                if boxes[b, 1] < y1 and y0 < boxes[b, 4]:
                    hit_y = True
                    break
            if not hit_y:
                continue
        fminx = inf
        fminz = inf
        fmaxx = -inf
        fmaxz = -inf
        for k in range(hull.shape[1]):
            hx = hull[f, k, 0]
            hz = hull[f, k, 1]
            wx = x + hx * cs + hz * sn
            wz = z - hx * sn + hz * cs
            fminx = min(fminx, wx)
            fmaxx = max(fmaxx, wx)
            fminz = min(fminz, wz)
            fmaxz = max(fmaxz, wz)
        fminx -= margin
        fminz -= margin
        fmaxx += margin
        fmaxz += margin
        if not inside and (
            fminx < bounds[0] or fminz < bounds[1] or fmaxx > bounds[2] or fmaxz > bounds[3]
        ):
            return False
        for i in range(n_cand):
            b = scratch[cand0 + i]
            if (
                boxes[b, 1] < y1
                and y0 < boxes[b, 4]
                and boxes[b, 0] < fmaxx
                and fminx < boxes[b, 3]
                and boxes[b, 2] < fmaxz
                and fminz < boxes[b, 5]
            ):
                return False
    return True


@njit(cache=True, nogil=True)
def clip_is_free(
    c: int,
    x: float,
    z: float,
    heading: float,
    clips: ClipArrays,
    world: WorldArrays,
    scratch: np.ndarray,
) -> bool:
    """True iff clip ``c`` placed at ground pose ``(x, z, heading)`` is free in every frame.

    - ``c``: int, clip index in ``[0, C)`` (not checked).
    - ``x, z``: float, metres; ``heading``: float, radians. The pose of the clip's frame 0 root.
    - ``clips``: the clip set's ``ClipArrays`` (``clipset_kernel_args``).
    - ``world``: the obstacles' ``WorldArrays`` (``CollisionWorld.kernel_args``).
    - ``scratch``: ``(1 + 2 B,)`` int64, from ``CollisionWorld.new_scratch``; ``scratch[0]`` is
      a generation counter, ``scratch[1:1 + B]`` per-box stamps, ``scratch[1 + B:]`` the
      candidate list. Modified in place; one buffer per thread; never reset it between calls.

    Allocates nothing. Two early exits: the clip's whole-motion box (its rotated ``clip_poly``)
    gathers the boxes it overlaps from the grid; none and inside the bounds means free at once.
    Otherwise each frame is tested only against those candidates, a frame whose y range meets
    none of them is skipped without rotating its hull, and the first colliding frame returns.
    Frames go last to first: the start pose is usually free (the planner expands from feasible
    nodes), so a collision, if any, tends to lie near the end and is found sooner.
    """
    fo = clips.frame_offset
    return _rows_free(c, fo[c], fo[c + 1], x, z, heading, clips, world, scratch)


@njit(cache=True, nogil=True)
def clip_range_is_free(
    c: int,
    f0: int,
    f1: int,
    x: float,
    z: float,
    heading: float,
    clips: ClipArrays,
    world: WorldArrays,
    scratch: np.ndarray,
) -> bool:
    """True iff frames ``[f0, f1)`` of clip ``c`` are free, the clip placed as in
    ``clip_is_free``: its frame 0 root at ground pose ``(x, z, heading)``.

    ``f0, f1``: int, clip-local frame indices with ``0 <= f0 < f1 <= n_frames`` (not checked;
    ``range_is_free`` checks). ``clips`` from ``clipset_kernel_args``, ``world`` from
    ``CollisionWorld.kernel_args``, ``scratch`` as in ``clip_is_free``. The broad phase is the
    whole clip's, the narrow phase tests exactly the frames asked for, so
    ``clip_range_is_free(c, 0, F, ...)`` equals ``clip_is_free(c, ...)``. Allocates nothing.
    """
    r0 = clips.frame_offset[c]
    return _rows_free(c, r0 + f0, r0 + f1, x, z, heading, clips, world, scratch)


@njit(cache=True, nogil=True)
def feasible_batch_kernel(
    clip_ids: np.ndarray,
    poses: np.ndarray,
    out: np.ndarray,
    clips: ClipArrays,
    world: WorldArrays,
    scratch: np.ndarray,
) -> None:
    """``out[i] = clip_is_free(clip_ids[i], *poses[i], clips, world, scratch)`` for
    ``clip_ids (N,) int64``, ``poses (N, 3) float64`` and ``out (N,) bool``."""
    for i in range(clip_ids.shape[0]):
        out[i] = clip_is_free(
            clip_ids[i], poses[i, 0], poses[i, 1], poses[i, 2], clips, world, scratch
        )


def _check_candidates(clipset: ClipSet, clips: np.ndarray, poses: np.ndarray) -> tuple:
    cl = np.ascontiguousarray(clips, dtype=np.int64).reshape(-1)
    ps = np.ascontiguousarray(poses, dtype=np.float64)
    if ps.shape != (cl.shape[0], 3):
        raise ValueError(f"poses must have shape ({cl.shape[0]}, 3), got {ps.shape}")
    if cl.size and (cl.min() < 0 or cl.max() >= clipset.n_clips):
        raise ValueError(f"clip indices must lie in [0, {clipset.n_clips})")
    return cl, ps


def feasible_batch(
    world: CollisionWorld, clipset: ClipSet, clips: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """Feasibility ``(N,)`` bool of ``clips (N,) int64`` executed from ``poses (N, 3)`` float64.

    Poses are ``(x, z, heading)`` in metres and radians. Raises ``ValueError`` for mismatched
    shapes or clip indices outside the clip set.
    """
    cl, ps = _check_candidates(clipset, clips, poses)
    out = np.empty(cl.shape[0], dtype=np.bool_)
    feasible_batch_kernel(
        cl, ps, out, clipset_kernel_args(clipset), world.kernel_args(), world.new_scratch()
    )
    return out


def _check_range(clipset: ClipSet, clip: int, f0: int, f1: int, pose: np.ndarray) -> np.ndarray:
    if not 0 <= clip < clipset.n_clips:
        raise ValueError(f"clip index {clip} must lie in [0, {clipset.n_clips})")
    n = int(clipset.n_frames[clip])
    if not 0 <= f0 < f1 <= n:
        raise ValueError(f"frame range [{f0}, {f1}) of clip {clip} needs 0 <= f0 < f1 <= {n}")
    ps = np.asarray(pose, dtype=np.float64)
    if ps.shape != (3,):
        raise ValueError(f"origin_pose must have shape (3,), got {ps.shape}")
    if not np.all(np.isfinite(ps)):
        raise ValueError(f"origin_pose must be finite, got {ps.tolist()}")
    return ps


def range_is_free(
    world: CollisionWorld,
    clipset: ClipSet,
    clip: int,
    f0: int,
    f1: int,
    origin_pose: np.ndarray,
) -> bool:
    """Whether frames ``[f0, f1)`` of ``clip`` are free with the clip's origin (its frame 0
    root) at world ground pose ``origin_pose (3,)`` float64 (x, z metres, heading radians).

    ``clip_origin_pose`` turns the pose of a later frame into that origin. Raises
    ``ValueError`` for a clip index outside the clip set, a range that is empty or not within
    ``[0, n_frames]``, or a pose that is not three finite numbers.
    """
    ps = _check_range(clipset, int(clip), int(f0), int(f1), origin_pose)
    return bool(
        clip_range_is_free(
            int(clip),
            int(f0),
            int(f1),
            float(ps[0]),
            float(ps[1]),
            float(ps[2]),
            clipset_kernel_args(clipset),
            world.kernel_args(),
            world.new_scratch(),
        )
    )


def _cos_sin(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # libm's cos/sin (what the kernel calls), not numpy's SIMD ones, which may differ in the
    # last bit; the oracle must agree with the kernel to the bit on touching boxes.
    return (
        np.fromiter(map(math.cos, h.tolist()), dtype=np.float64, count=h.shape[0]),
        np.fromiter(map(math.sin, h.tolist()), dtype=np.float64, count=h.shape[0]),
    )


def _frame_boxes(
    clipset: ClipSet, clips: np.ndarray, poses: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World frame boxes ``(R, 6)`` of all candidates' frames and their candidate ``(R,)``."""
    counts = clipset.n_frames[clips]
    owner = np.repeat(np.arange(clips.shape[0]), counts)
    starts = np.repeat(clipset.frame_offset[clips] - np.cumsum(counts) + counts, counts)
    rows = starts + np.arange(owner.shape[0])
    cs, sn = _cos_sin(poses[:, 2])
    c = cs[owner, None]
    s = sn[owner, None]
    hx = clipset.hull[rows, :, 0]
    hz = clipset.hull[rows, :, 1]
    wx = poses[owner, 0, None] + hx * c + hz * s
    wz = poses[owner, 1, None] - hx * s + hz * c
    m = clipset.margin_xz
    out = np.empty((rows.shape[0], 6), dtype=np.float64)
    out[:, 0] = wx.min(axis=1) - m
    out[:, 2] = wz.min(axis=1) - m
    out[:, 3] = wx.max(axis=1) + m
    out[:, 5] = wz.max(axis=1) + m
    out[:, 1] = clipset.y_range[rows, 0]
    out[:, 4] = clipset.y_range[rows, 1]
    return out, owner


def frame_aabbs_world(clipset: ClipSet, clip: int, pose: np.ndarray) -> np.ndarray:
    """World frame boxes ``(F, 6)`` float64 of clip ``clip`` placed at ``pose (3,)``.

    Each row is ``[minx, miny, minz, maxx, maxy, maxz]`` in metres, margin included: exactly
    the boxes the collision query tests.
    """
    cl, ps = _check_candidates(clipset, np.array([clip]), np.asarray(pose).reshape(1, 3))
    return _frame_boxes(clipset, cl, ps)[0]


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(N, M)`` bool: boxes ``a[i]`` and ``b[j]`` overlap (open intervals meet on all axes;
    touching is False, see the module glossary).

    ``a (N, 6)``, ``b (M, 6)`` float64 ``[minx, miny, minz, maxx, maxy, maxz]``.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 6)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 6)
    hit = np.ones((a.shape[0], b.shape[0]), dtype=np.bool_)
    for k in range(3):
        hit &= a[:, None, k] < b[None, :, k + 3]
        hit &= b[None, :, k] < a[:, None, k + 3]
    return hit


def feasible_batch_numpy(
    boxes: np.ndarray,
    bounds: np.ndarray,
    clipset: ClipSet,
    clips: np.ndarray,
    poses: np.ndarray,
    chunk_pairs: int = 4_000_000,
) -> np.ndarray:
    """Brute-force oracle of ``feasible_batch``: every frame against every box, no grid.

    Same arguments and result as ``feasible_batch`` with the world given as ``boxes (B, 6)``
    and ``bounds (4,)``. ``chunk_pairs`` caps the frame-box pairs held in memory at once.
    """
    boxes = _as_boxes(boxes)
    bounds = _as_bounds(bounds)
    cl, ps = _check_candidates(clipset, clips, poses)
    frames, owner = _frame_boxes(clipset, cl, ps)
    bad = (
        (frames[:, 0] < bounds[0])
        | (frames[:, 2] < bounds[1])
        | (frames[:, 3] > bounds[2])
        | (frames[:, 5] > bounds[3])
    )
    if boxes.shape[0]:
        step = max(1, chunk_pairs // boxes.shape[0])
        for r in range(0, frames.shape[0], step):
            bad[r : r + step] |= boxes_overlap(frames[r : r + step], boxes).any(axis=1)
    hit = np.zeros(cl.shape[0], dtype=np.bool_)
    np.logical_or.at(hit, owner, bad)
    return ~hit


def range_free_numpy(
    boxes: np.ndarray,
    bounds: np.ndarray,
    clipset: ClipSet,
    clip: int,
    f0: int,
    f1: int,
    origin_pose: np.ndarray,
) -> bool:
    """Brute-force oracle of ``range_is_free``: frames ``[f0, f1)`` against every box, no grid.

    The world is given as ``boxes (B, 6)`` and ``bounds (4,)``; the rest as in
    ``range_is_free`` (same ``ValueError`` cases).
    """
    boxes = _as_boxes(boxes)
    bounds = _as_bounds(bounds)
    ps = _check_range(clipset, int(clip), int(f0), int(f1), origin_pose)
    frames = _frame_boxes(clipset, np.array([int(clip)]), ps[None])[0][f0:f1]
    out = (
        (frames[:, 0] >= bounds[0])
        & (frames[:, 2] >= bounds[1])
        & (frames[:, 3] <= bounds[2])
        & (frames[:, 5] <= bounds[3])
    ).all()
    return bool(out and not boxes_overlap(frames, boxes).any())


@njit(cache=True)
def _points_clear(points: np.ndarray, body_height: float, world: WorldArrays) -> np.ndarray:
    boxes = world.boxes
    grid_origin = world.grid_origin
    grid_cell = world.grid_cell
    grid_shape = world.grid_shape
    cell_start = world.cell_start
    cell_items = world.cell_items
    out = np.ones(points.shape[0], dtype=np.bool_)
    inv = 1.0 / grid_cell
    for i in range(points.shape[0]):
        px = points[i, 0]
        pz = points[i, 1]
        ix, _ = _grid_range(px, px, grid_origin[0], inv, grid_shape[0])
        iz, _ = _grid_range(pz, pz, grid_origin[1], inv, grid_shape[1])
        cell = ix * grid_shape[1] + iz
        for p in range(cell_start[cell], cell_start[cell + 1]):
            b = cell_items[p]
            if (
                boxes[b, 0] <= px <= boxes[b, 3]
                and boxes[b, 2] <= pz <= boxes[b, 5]
                and boxes[b, 1] < body_height
            ):
                out[i] = False
                break
    return out


def sample_free_poses(
    world: CollisionWorld,
    n: int,
    rng: np.random.Generator,
    body_height_m: float = COLLISION_DEFAULTS.sample_body_height_m,
) -> np.ndarray:
    """``(n, 3)`` float64 poses uniform over the bounds whose root is in no box reaching below
    ``body_height_m``, with uniform headings: the kind of pose a planner expands from.

    Raises ``ValueError`` when the floor is (almost) entirely covered.
    """
    lo = np.array([world.bounds[0], world.bounds[1]])
    hi = np.array([world.bounds[2], world.bounds[3]])
    out = np.empty((0, 2))
    for _ in range(100):
        pts = rng.uniform(lo, hi, size=(2 * n + 16, 2))
        keep = _points_clear(pts, body_height_m, world.kernel_args())
        out = np.concatenate((out, pts[keep]))
        if out.shape[0] >= n:
            heading = rng.uniform(-math.pi, math.pi, size=n)
            return np.column_stack((out[:n], heading))
    raise ValueError("could not find free poses: the floor is covered by boxes")
