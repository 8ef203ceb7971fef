"""The grid formats' common part: cell codes, merging blocked cells into boxes, and the
scene of a grid of cell codes.

Glossary:
- Axes: +Y up, ground y = 0, metres; heading 0 faces +Z, positive toward +X.
- Grid (ASCII maze, Moving AI map): row ``r`` (counted from the top of the text, 0
  first), column ``c`` (from the left) is the square ``[c cell, (c + 1) cell) x [r cell,
  (r + 1) cell)`` on the ground, centred at ``x = (c + 0.5) cell``, ``z = (r + 0.5) cell``: the
  text's rows run along +Z and its columns along +X, so the text is the scene seen from
  above. The floor bounds are ``(0, 0, W cell, H cell)``.
- Cell rectangle: ``[col0, row0, col1, row1)`` int64, half-open, as ``merge_cells`` returns.
- Merging: blocked cells of one kind become few boxes, greedily: each row's runs of
  consecutive cells, then runs with the same columns in consecutive rows are joined (and the
  same along columns; the smaller result is kept). The boxes cover exactly the blocked cells
  and do not overlap.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import ndimage

from motiontree.errors import InputError
from motiontree.io import LIMITS, check_float
from motiontree.scene.cameras import auto_cameras
from motiontree.scene.model import (
    Scene,
    SceneDefaults,
    SourceLines,
)

# Cell codes shared by both grid formats. The order is the order boxes are listed in.
FREE, WALL, TREE, WATER, LOW, PILLAR, BEAM, TABLE = range(8)
_CODE_KIND = {WALL: "wall", TREE: "tree", WATER: "water", LOW: "low", PILLAR: "pillar",
              BEAM: "beam", TABLE: "table"}


def _merge_rows(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    rects: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}
    h = mask.shape[0]
    padded = np.zeros((h, mask.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    edges = np.diff(padded, axis=1)
    for r in range(h):
        starts = np.flatnonzero(edges[r] == 1)
        stops = np.flatnonzero(edges[r] == -1)
        runs = set(zip(starts.tolist(), stops.tolist(), strict=True))
        for key in [k for k in open_runs if k not in runs]:
            rects.append((key[0], open_runs.pop(key), key[1], r))
        for key in runs:
            open_runs.setdefault(key, r)
    rects.extend((k[0], r0, k[1], h) for k, r0 in open_runs.items())
    return rects


def merge_cells(mask: np.ndarray) -> np.ndarray:
    """Disjoint rectangles covering exactly the True cells of ``mask (H, W)`` bool.

    Returns ``(N, 4)`` int64 rows ``[col0, row0, col1, row1)`` sorted by row, then column.
    Greedy (see the module glossary), not a minimum cover.
    """
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {m.shape}")
    by_rows = _merge_rows(m)
    by_cols = [(r0, c0, r1, c1) for (c0, r0, c1, r1) in _merge_rows(m.T)]
    rects = by_rows if len(by_rows) <= len(by_cols) else by_cols
    out = np.array(sorted(rects, key=lambda t: (t[1], t[0])), dtype=np.int64)
    return out.reshape(-1, 4)


def _cell_boxes(codes: np.ndarray, cell_m: float, wall_height_m: float, first_line: int,
                d: SceneDefaults) -> tuple[np.ndarray, tuple[str, ...], tuple[int, ...]]:
    """Boxes ``(B, 6)``, kinds and source lines of a grid of cell codes ``(H, W)``."""
    rows: list[list[float]] = []
    kinds: list[str] = []
    lines: list[int] = []

    def add(box: list[float], kind: str, r: int) -> None:
        rows.append(box)
        kinds.append(kind)
        lines.append(first_line + r)

    for code in (WALL, TREE, WATER, LOW, PILLAR, BEAM, TABLE):
        mask = codes == code
        if not mask.any():
            continue
        kind = _CODE_KIND[code]
        if code == PILLAR:
            side = min(d.pillar_side_m, cell_m)
            for r, c in zip(*np.nonzero(mask), strict=True):
                cx, cz = (c + 0.5) * cell_m, (r + 0.5) * cell_m
                add([cx - side / 2, 0.0, cz - side / 2, cx + side / 2, wall_height_m,
                     cz + side / 2], kind, int(r))
            continue
        y0, y1 = {WALL: (0.0, wall_height_m), TREE: (0.0, wall_height_m),
                  WATER: (0.0, d.water_height_m), LOW: (0.0, d.low_height_m),
                  BEAM: d.beam_y_m, TABLE: d.table_top_y_m}[code]
        for c0, r0, c1, r1 in merge_cells(mask).tolist():
            x0, z0, x1, z1 = c0 * cell_m, r0 * cell_m, c1 * cell_m, r1 * cell_m
            add([x0, y0, z0, x1, y1, z1], kind, r0)
            if code == TABLE:
                leg = min(d.table_leg_m, (x1 - x0) / 2, (z1 - z0) / 2)
                for lx in (x0, x1 - leg):
                    for lz in (z0, z1 - leg):
                        add([lx, 0.0, lz, lx + leg, y0, lz + leg], "leg", r0)
    boxes = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return boxes, tuple(kinds), tuple(lines)


def _open_heading(free: np.ndarray, rect: tuple[int, int, int, int]) -> float:
    """Heading (radians) from the cell rectangle ``rect = (row0, col0, row1, col1)`` (inclusive)
    along the longest straight run of rows or columns that are floor across its whole width.

    Ties go to +Z, then +X, -Z, -X.
    """
    h, w = free.shape
    r0, c0, r1, c1 = rect
    best, best_len = 0.0, -1
    for dr, dc in ((1, 0), (0, 1), (-1, 0), (0, -1)):
        n = 0
        while True:
            if dr:
                r = r1 + 1 + n if dr > 0 else r0 - 1 - n
                ok = 0 <= r < h and bool(free[r, c0 : c1 + 1].all())
            else:
                c = c1 + 1 + n if dc > 0 else c0 - 1 - n
                ok = 0 <= c < w and bool(free[r0 : r1 + 1, c].all())
            if not ok:
                break
            n += 1
        if n > best_len:
            best, best_len = math.atan2(dc, dr), n
    return best


def movingai_cell_to_world(col: Any, row: Any, cell_m: float) -> tuple[Any, Any]:
    """Ground point ``(x, z)`` in metres of a grid cell's centre (floats or arrays)."""
    return (np.asarray(col) + 0.5) * cell_m, (np.asarray(row) + 0.5) * cell_m


def world_to_movingai_cell(x: Any, z: Any, cell_m: float) -> tuple[Any, Any]:
    """Grid ``(col, row)`` (int64) of the cell that contains ground point ``(x, z)``."""
    return (np.floor(np.asarray(x) / cell_m).astype(np.int64),
            np.floor(np.asarray(z) / cell_m).astype(np.int64))


def grid_scene(
    codes: np.ndarray,
    *,
    name: str,
    source: str,
    cell_m: float,
    wall_height_m: float,
    first_line: int,
    start_rect: tuple[int, int, int, int] | None,
    goal_rect: tuple[int, int, int, int] | None,
    start_line: int | None,
    goal_line: int | None,
    heading_rad: float | None,
    goal_radius_m: float,
    d: SceneDefaults,
) -> Scene:
    """The scene of a grid of cell codes ``codes (H, W)`` integers (see the glossary): merged
    boxes, the start and goal from their marked rectangles (or, unmarked, two free cells far
    apart), and cameras over the floor; the ASCII and Moving AI readers share it.

    ``InputError`` when the floor (cells times ``cell_m``) is wider than
    ``LIMITS.max_floor_m`` or the goal radius is not in ``(0, LIMITS.max_floor_m]``."""
    size_m = max(codes.shape) * cell_m
    if size_m > LIMITS.max_floor_m:
        raise InputError(f"the floor is {size_m:g} m across ({max(codes.shape)} cells of "
                         f"{cell_m:g} m), more than the limit of {LIMITS.max_floor_m:g} m",
                         source)
    check_float(goal_radius_m, "the goal radius", 0.0, LIMITS.max_floor_m, lo_open=True,
                unit="m", source=source)
    boxes, kinds, lines = _cell_boxes(codes, cell_m, wall_height_m, first_line, d)
    free = codes == FREE
    if start_rect is None or goal_rect is None:
        (sr, sc), (gr, gc) = _far_apart_cells(free)
        start_rect = start_rect or (sr, sc, sr, sc)
        goal_rect = goal_rect or (gr, gc, gr, gc)
    if heading_rad is None:
        heading_rad = _open_heading(free, start_rect)
    # The centre of a rectangle of cells is the centre of its middle (possibly half) cell.
    sx, sz = movingai_cell_to_world((start_rect[1] + start_rect[3]) / 2,
                                    (start_rect[0] + start_rect[2]) / 2, cell_m)
    gx, gz = movingai_cell_to_world((goal_rect[1] + goal_rect[3]) / 2,
                                    (goal_rect[0] + goal_rect[2]) / 2, cell_m)
    h, w = codes.shape
    bounds = (0.0, 0.0, w * cell_m, h * cell_m)
    return Scene(
        name=name,
        boxes=boxes,
        kinds=kinds,
        start=np.array([sx, sz, heading_rad], dtype=np.float64),
        goal=np.array([gx, gz, goal_radius_m], dtype=np.float64),
        cameras=auto_cameras(bounds, d),
        bounds=np.array(bounds),
        source=source,
        cell_m=cell_m,
        lines=SourceLines(boxes=lines, start=start_line, goal=goal_line),
    )


def _far_apart_cells(free: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    """Start and goal cells for a grid without them: in the largest 4-connected free area,
    its first cell (row-major) and the cell farthest from it in a straight line."""
    labels, n = ndimage.label(free)
    if n == 0:
        return (0, 0), (0, 0)
    sizes = np.bincount(labels.ravel())[1:]
    rows, cols = np.nonzero(labels == 1 + int(np.argmax(sizes)))
    r0, c0 = int(rows[0]), int(cols[0])
    far = int(np.argmax((rows - r0) ** 2 + (cols - c0) ** 2))
    return (r0, c0), (int(rows[far]), int(cols[far]))
