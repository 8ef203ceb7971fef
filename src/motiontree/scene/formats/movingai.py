"""Moving AI benchmark files: ``.map`` grids and ``.scen`` problem lists.

Glossary:
- Axes: +Y up, ground y = 0, metres; heading 0 faces +Z, positive toward +X.
- Cells: row ``r`` from the top and column ``c`` from the left, as ``grid`` describes (rows
  along +Z, columns along +X, the text seen from above).
- Moving AI ``.scen`` coordinates: ``x`` is the column and ``y`` the row, (0, 0) top left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motiontree.errors import InputError
from motiontree.io import LIMITS, check_grid, parse_whole, quote
from motiontree.scene.formats.files import read_text
from motiontree.scene.formats.grid import (
    FREE,
    TREE,
    WALL,
    WATER,
    grid_scene,
    movingai_cell_to_world,
)
from motiontree.scene.model import (
    DEFAULTS,
    Scene,
    SceneDefaults,
)

#: Moving AI map characters: ``@ O T W`` are blocked, ``. G S`` free.
MOVINGAI_CELLS: dict[str, int] = {"@": WALL, "O": WALL, "T": TREE, "W": WATER,
                                  ".": FREE, "G": FREE, "S": FREE}


@dataclass(frozen=True, eq=False)
class MovingAIMap:
    """A Moving AI grid: ``chars (H, W)`` uint8 (the file's characters), ``blocked (H, W)`` bool."""

    path: str
    width: int
    height: int
    chars: np.ndarray
    blocked: np.ndarray

    def is_free(self, col: int, row: int) -> bool:
        """True for a cell inside the map that is not blocked."""
        return bool(0 <= col < self.width and 0 <= row < self.height
                    and not self.blocked[row, col])


_MAI_LUT = np.full(256, -1, dtype=np.int8)
for _ch, _code in MOVINGAI_CELLS.items():
    _MAI_LUT[ord(_ch)] = _code


def _movingai_codes(path: str, text: str) -> tuple[np.ndarray, np.ndarray, int]:
    """Cell codes ``(H, W)`` int8, the raw characters ``(H, W)`` uint8 and the first row's line."""
    lines = text.splitlines()
    header: dict[str, str] = {}
    expected = ("type", "height", "width", "map")
    for k, key in enumerate(expected):
        if k >= len(lines):
            raise InputError(f"header ends early: expected a {key!r} line", path, k + 1)
        parts = lines[k].split()
        if not parts or parts[0].lower() != key or len(parts) != (1 if key == "map" else 2):
            want = "map" if key == "map" else f"{key} VALUE"
            raise InputError(f"expected {want!r}, got {quote(lines[k].strip())}", path, k + 1)
        if key != "map":
            header[key] = parts[1]
    dims = []
    for k, key in ((1, "height"), (2, "width")):
        v = parse_whole(header[key], key, LIMITS.max_grid_cells, source=path, line=k + 1)
        if v <= 0:
            raise InputError(f"{key} must be a positive integer, got {quote(header[key])}",
                             path, k + 1)
        dims.append(v)
    h, w = dims
    check_grid(w, h, "the map", source=path, line=2)
    rows = lines[4:]
    while rows and not rows[-1].strip():
        rows.pop()
    if len(rows) != h:
        # Point at the first missing row, or at the first row too many.
        raise InputError(f"expected {h} map rows, found {len(rows)}", path,
                         4 + min(len(rows), h) + 1)
    raw = np.zeros((h, w), dtype=np.uint8)
    for r, row in enumerate(rows):
        line_no = 5 + r
        row = row.rstrip("\r")
        if len(row) != w:
            raise InputError(f"row has {len(row)} cells, expected {w}", path, line_no)
        try:
            raw[r] = np.frombuffer(row.encode("ascii"), dtype=np.uint8)
        except UnicodeEncodeError:
            raise InputError("row has a non-ASCII character", path, line_no) from None
    codes = _MAI_LUT[raw]
    bad = np.argwhere(codes < 0)
    if len(bad):
        r, c = (int(v) for v in bad[0])
        raise InputError(f"column {c + 1}: unknown map character {chr(raw[r, c])!r} "
                         "(expected one of '@ O T W . G S')", path, 5 + r)
    return codes, raw, 5


def read_movingai_grid(path: str | Path) -> MovingAIMap:
    """Read a Moving AI ``.map`` file's grid. Raises ``InputError`` naming the line."""
    p = Path(path)
    codes, raw, _ = _movingai_codes(str(p), read_text(p))
    return MovingAIMap(str(p), codes.shape[1], codes.shape[0], raw, codes != FREE)


def read_movingai_map(
    path: str | Path,
    cell_m: float | None = None,
    wall_height_m: float | None = None,
    defaults: SceneDefaults = DEFAULTS,
) -> Scene:
    """A Moving AI ``.map`` as a scene (not validated): merged boxes, automatic cameras.

    ``@`` and ``O`` become walls, ``T`` trees (both ``wall_height_m`` tall), ``W`` low water.
    The start and goal, which a map does not have, are the first cell of the largest
    connected free area and the cell of that area farthest from it; ``Scene.with_start_goal``
    and ``problem_start_goal`` set them per ``.scen`` problem.
    """
    p = Path(path)
    codes, _, first_line = _movingai_codes(str(p), read_text(p))
    cell = cell_m if cell_m is not None else defaults.grid_cell_m
    wall = wall_height_m if wall_height_m is not None else defaults.wall_height_m
    return grid_scene(
        codes, name=p.stem, source=str(p), cell_m=cell, wall_height_m=wall,
        first_line=first_line, start_rect=None, goal_rect=None, start_line=None, goal_line=None,
        heading_rad=None, goal_radius_m=defaults.goal_radius_m, d=defaults,
    )


@dataclass(frozen=True)
class ScenProblem:
    """One line of a Moving AI ``.scen`` file (cells as ``(col, row)``, (0, 0) top left)."""

    bucket: int
    map: str  # the map path as written in the file
    width: int
    height: int
    start_col: int
    start_row: int
    goal_col: int
    goal_row: int
    optimal_length: float  # octile length in cells (straight 1, diagonal sqrt 2)
    line: int = 0  # 1-based line in the .scen file

    @property
    def map_name(self) -> str:
        """The map's file name without folders, e.g. ``maze512-1-0.map``."""
        return self.map.replace("\\", "/").rsplit("/", 1)[-1]


def read_scen(path: str | Path) -> list[ScenProblem]:
    """Every problem of a ``.scen`` file. Raises ``InputError`` naming a malformed line."""
    p = Path(path)
    text = read_text(p)
    out: list[ScenProblem] = []
    names = ("bucket", "map width", "map height", "start x", "start y", "goal x", "goal y")
    for k, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or (k == 1 and line.split()[0].lower() == "version"):
            continue
        parts = line.split("\t") if "\t" in line else line.split()
        parts = [s.strip() for s in parts]
        if len(parts) != 9:
            raise InputError(f"expected 9 tab-separated fields (bucket, map, width, height, "
                             f"start x, start y, goal x, goal y, optimal length), got "
                             f"{len(parts)}", str(p), k)
        ints = []
        for label, value in zip(names, [parts[0]] + parts[2:8], strict=True):
            try:
                ints.append(int(value))
            except ValueError:
                raise InputError(f"{label} must be an integer, got {quote(value)}",
                                 str(p), k) from None
        try:
            length = float(parts[8])
        except ValueError:
            raise InputError(f"optimal length must be a number, got {quote(parts[8])}",
                             str(p), k) from None
        bucket, width, height, sc, sr, gc, gr = ints
        if width <= 0 or height <= 0:
            raise InputError(f"map size {width} x {height} must be positive", str(p), k)
        check_grid(width, height, "the map", source=str(p), line=k)
        for label, c, r in (("start", sc, sr), ("goal", gc, gr)):
            if not (0 <= c < width and 0 <= r < height):
                raise InputError(f"{label} cell ({c}, {r}) is outside the {width} x {height} map",
                                 str(p), k)
        if not (math.isfinite(length) and length >= 0):
            raise InputError(f"optimal length must be >= 0, got {quote(parts[8])}", str(p), k)
        out.append(ScenProblem(bucket, parts[1], width, height, sc, sr, gc, gr, length, k))
    return out


def problem_start_goal(problem: ScenProblem, cell_m: float,
                       goal_radius_m: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Start ``(x, z, heading_rad)`` facing the goal and goal ``(x, z, radius_m)`` of a problem.

    The radius defaults to half a cell, so reaching the goal means entering its cell.
    """
    sx, sz = movingai_cell_to_world(problem.start_col, problem.start_row, cell_m)
    gx, gz = movingai_cell_to_world(problem.goal_col, problem.goal_row, cell_m)
    heading = math.atan2(float(gx - sx), float(gz - sz))
    radius = 0.5 * cell_m if goal_radius_m is None else goal_radius_m
    return (np.array([float(sx), float(sz), heading]),
            np.array([float(gx), float(gz), radius]))
