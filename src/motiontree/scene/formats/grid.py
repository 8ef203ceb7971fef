"""Scene files: TOML scenes, ASCII mazes, Moving AI ``.map`` grids and ``.scen`` problems.

Glossary:
- Axes: +Y up, ground y = 0, metres; heading 0 faces +Z, positive toward +X. Degrees appear
  only in files (``heading_deg``, ``fov_deg``); scenes hold radians.
- Grid formats (ASCII maze, Moving AI map): row ``r`` (counted from the top of the text, 0
  first), column ``c`` (from the left) is the square ``[c cell, (c + 1) cell) x [r cell,
  (r + 1) cell)`` on the ground, centred at ``x = (c + 0.5) cell``, ``z = (r + 0.5) cell``: the
  text's rows run along +Z and its columns along +X, so the text is the scene seen from
  above. The floor bounds are ``(0, 0, W cell, H cell)``.
- Cell rectangle: ``[col0, row0, col1, row1)`` int64, half-open, as ``merge_cells`` returns.
- Merging: blocked cells of one kind become few boxes, greedily: each row's runs of
  consecutive cells, then runs with the same columns in consecutive rows are joined (and the
  same along columns; the smaller result is kept). The boxes cover exactly the blocked cells
  and do not overlap.
- Moving AI ``.scen`` coordinates: ``x`` is the column and ``y`` the row, (0, 0) top left.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from motiontree.errors import InputError
from motiontree.scene.cameras import auto_cameras, camera_for_region, fov_to_cover
from motiontree.scene.model import (
    DEFAULTS,
    Camera,
    Scene,
    SceneDefaults,
    SourceLines,
    check_scene,
    scene_chars,
)
from motiontree.toml_writer import toml_float, toml_floats, toml_str

# Cell codes shared by both grid formats. The order is the order boxes are listed in.
FREE, WALL, TREE, WATER, LOW, PILLAR, BEAM, TABLE = range(8)
_CODE_KIND = {WALL: "wall", TREE: "tree", WATER: "water", LOW: "low", PILLAR: "pillar",
              BEAM: "beam", TABLE: "table"}

#: ASCII maze characters and the cell each one stands for.
ASCII_CELLS: dict[str, int] = {"#": WALL, ".": FREE, " ": FREE, "S": FREE, "G": FREE,
                               "b": BEAM, "t": TABLE, "l": LOW, "p": PILLAR}
#: Moving AI map characters: ``@ O T W`` are blocked, ``. G S`` free.
MOVINGAI_CELLS: dict[str, int] = {"@": WALL, "O": WALL, "T": TREE, "W": WATER,
                                  ".": FREE, "G": FREE, "S": FREE}
_ASCII_KEYS = ("name", "cell", "wall_height", "heading", "goal_radius")
_HEADER_RE = re.compile(r"^#\s*([A-Za-z_]+)\s*:\s*(.*?)\s*$")


# --------------------------------------------------------------------------- merging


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


def _marked_rect(cells: list[tuple[int, int, int]], ch: str,
                 source: str) -> tuple[tuple[int, int, int, int], int] | None:
    """The rectangle ``(row0, col0, row1, col1)`` of the cells marked ``ch`` and the line of the
    first one; ``InputError`` when the marks do not fill one rectangle."""
    if not cells:
        return None
    rows = [r for r, _, _ in cells]
    cols = [c for _, c, _ in cells]
    rect = (min(rows), min(cols), max(rows), max(cols))
    area = (rect[2] - rect[0] + 1) * (rect[3] - rect[1] + 1)
    if area != len(cells):
        raise InputError(f"the {ch!r} cells must fill one rectangle (several cells mark their "
                         "centre)", source, cells[0][2])
    return rect, cells[0][2]


def movingai_cell_to_world(col: Any, row: Any, cell_m: float) -> tuple[Any, Any]:
    """Ground point ``(x, z)`` in metres of a grid cell's centre (floats or arrays)."""
    return (np.asarray(col) + 0.5) * cell_m, (np.asarray(row) + 0.5) * cell_m


def world_to_movingai_cell(x: Any, z: Any, cell_m: float) -> tuple[Any, Any]:
    """Grid ``(col, row)`` (int64) of the cell that contains ground point ``(x, z)``."""
    return (np.floor(np.asarray(x) / cell_m).astype(np.int64),
            np.floor(np.asarray(z) / cell_m).astype(np.int64))


def _grid_scene(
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


# --------------------------------------------------------------------------- files


def _read_text(path: Path) -> str:
    if not path.exists():
        raise InputError("no such file", path=str(path))
    if not path.is_file():
        raise InputError("not a file", path=str(path))
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"not a UTF-8 text file ({exc.reason} at byte {exc.start})",
                         path=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path=str(path)) from None


def _positive(value: str, key: str, source: str, line: int) -> float:
    try:
        v = float(value)
    except ValueError:
        raise InputError(f"{key} must be a number, got {value!r}", source, line) from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{key} must be a positive number, got {value!r}", source, line)
    return v


# --------------------------------------------------------------------------- ASCII maze


def parse_ascii_maze(
    text: str,
    source: str = "<maze>",
    cell_m: float | None = None,
    wall_height_m: float | None = None,
    defaults: SceneDefaults = DEFAULTS,
) -> Scene:
    """Read an ASCII maze (see docs/FORMATS.md): ``#`` wall, ``.`` or space floor, ``S`` start,
    ``G`` goal, ``b`` beam, ``t`` table, ``l`` low block, ``p`` pillar. Several ``S`` (or
    ``G``) cells filling a rectangle put the start (goal) at the rectangle's centre.

    Optional header lines at the top: ``# name: ...``, ``# cell: M``, ``# wall_height: M``,
    ``# heading: DEG``, ``# goal_radius: M``. ``cell_m`` and ``wall_height_m`` override the
    header, which overrides ``defaults``. Short rows are padded with floor. Without a heading
    the start faces along its longest straight run of floor (as wide as the start's rectangle).
    The scene is not validated.
    """
    lines = text.splitlines()
    opts: dict[str, tuple[str, int]] = {}
    i = 0
    while i < len(lines):
        raw = lines[i]
        m = _HEADER_RE.match(raw)
        if m:
            key = m.group(1).lower()
            if key not in _ASCII_KEYS:
                raise InputError(f"unknown header option {key!r} (known: "
                                 f"{', '.join(_ASCII_KEYS)})", source, i + 1)
            opts[key] = (m.group(2), i + 1)
        elif raw.strip():
            break
        i += 1
    first = i
    last = len(lines)
    while last > first and not lines[last - 1].strip():
        last -= 1
    grid_lines = lines[first:last]
    if not grid_lines:
        raise InputError("no maze rows", source)
    width = max(len(row) for row in grid_lines)
    codes = np.zeros((len(grid_lines), width), dtype=np.int8)
    marks: dict[str, list[tuple[int, int, int]]] = {"S": [], "G": []}
    for r, row in enumerate(grid_lines):
        for c, ch in enumerate(row):
            if ch not in ASCII_CELLS:
                raise InputError(f"column {c + 1}: unknown character {ch!r} (expected one of "
                                 f"'# . S G b t l p' or space)", source, first + r + 1)
            codes[r, c] = ASCII_CELLS[ch]
            if ch in marks:
                marks[ch].append((r, c, first + r + 1))
    start = _marked_rect(marks["S"], "S", source)
    goal = _marked_rect(marks["G"], "G", source)
    if start is None:
        raise InputError("no start 'S' in the maze", source)
    if goal is None:
        raise InputError("no goal 'G' in the maze", source)

    def opt(key: str) -> float | None:
        if key not in opts:
            return None
        value, line = opts[key]
        if key == "heading":
            try:
                return math.radians(float(value))
            except ValueError:
                raise InputError(f"heading must be a number of degrees, got {value!r}",
                                 source, line) from None
        return _positive(value, key, source, line)

    cell = cell_m if cell_m is not None else (opt("cell") or defaults.grid_cell_m)
    wall = wall_height_m if wall_height_m is not None else (
        opt("wall_height") or defaults.wall_height_m)
    name = opts["name"][0] if "name" in opts else Path(source).stem
    return _grid_scene(
        codes, name=name, source=source, cell_m=cell, wall_height_m=wall,
        first_line=first + 1, start_rect=start[0], goal_rect=goal[0], start_line=start[1],
        goal_line=goal[1], heading_rad=opt("heading"),
        goal_radius_m=opt("goal_radius") or defaults.goal_radius_m, d=defaults,
    )


def scene_to_ascii(scene: Scene, cell_m: float | None = None) -> str:
    """The scene as an ASCII maze at ``cell_m`` (default its grid cell, else 1 m).

    Grid scenes made from an ASCII maze read back to the same boxes, start and goal.
    """
    cell = cell_m or scene.cell_m or 1.0
    chars = scene_chars(scene, cell)
    # Kinds the maze alphabet lacks become the letter that blocks the same way; table legs
    # come back with their table.
    chars[chars == "^"] = "b"
    chars[(chars == "%") | (chars == "W")] = "#"
    chars[chars == "T"] = "#"
    header = [f"# name: {scene.name}", f"# cell: {cell!r}",
              f"# heading: {math.degrees(float(scene.start[2]))!r}",
              f"# goal_radius: {float(scene.goal[2])!r}"]
    walls = [scene.boxes[i, 4] for i, k in enumerate(scene.kinds) if k == "wall"]
    if walls:
        header.append(f"# wall_height: {float(max(walls))!r}")
    return "\n".join(header + ["".join(row) for row in chars]) + "\n"


# --------------------------------------------------------------------------- Moving AI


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
            raise InputError(f"expected {want!r}, got {lines[k].strip()!r}", path, k + 1)
        if key != "map":
            header[key] = parts[1]
    dims = []
    for k, key in ((1, "height"), (2, "width")):
        try:
            v = int(header[key])
        except ValueError:
            v = 0
        if v <= 0:
            raise InputError(f"{key} must be a positive integer, got {header[key]!r}", path, k + 1)
        dims.append(v)
    h, w = dims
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
    codes, raw, _ = _movingai_codes(str(p), _read_text(p))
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
    codes, _, first_line = _movingai_codes(str(p), _read_text(p))
    cell = cell_m if cell_m is not None else defaults.grid_cell_m
    wall = wall_height_m if wall_height_m is not None else defaults.wall_height_m
    return _grid_scene(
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
    text = _read_text(p)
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
                raise InputError(f"{label} must be an integer, got {value!r}", str(p), k) from None
        try:
            length = float(parts[8])
        except ValueError:
            raise InputError(f"optimal length must be a number, got {parts[8]!r}",
                             str(p), k) from None
        bucket, width, height, sc, sr, gc, gr = ints
        if width <= 0 or height <= 0:
            raise InputError(f"map size {width} x {height} must be positive", str(p), k)
        for label, c, r in (("start", sc, sr), ("goal", gc, gr)):
            if not (0 <= c < width and 0 <= r < height):
                raise InputError(f"{label} cell ({c}, {r}) is outside the {width} x {height} map",
                                 str(p), k)
        if not (math.isfinite(length) and length >= 0):
            raise InputError(f"optimal length must be >= 0, got {parts[8]!r}", str(p), k)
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


# --------------------------------------------------------------------------- TOML


_TOML_TABLES = {"scene": ("name", "bounds"), "box": ("min", "max", "kind"),
                "start": ("x", "z", "heading_deg"), "goal": ("x", "z", "radius"),
                "camera": ("name", "region", "position", "target", "fov_deg",
                           "view_heading_deg")}


def _header_lines(text: str, table: str, array: bool) -> list[int]:
    pat = (rf"^\s*\[\[\s*{table}\s*\]\]" if array else rf"^\s*\[\s*{table}\s*\]")
    rx = re.compile(pat)
    return [k for k, line in enumerate(text.splitlines(), start=1) if rx.match(line)]


class _Toml:
    """Typed access to one TOML table, raising ``InputError`` at the table's line."""

    def __init__(self, data: Any, what: str, source: str, line: int | None) -> None:
        self.source, self.line, self.what = source, line, what
        if not isinstance(data, dict):
            self.fail(f"[{what}] must be a table")
        self.data: dict[str, Any] = data
        allowed = _TOML_TABLES[what]
        for key in data:
            if key not in allowed:
                self.fail(f"[{what}]: unknown key {key!r} (known: {', '.join(allowed)})")

    def fail(self, message: str) -> None:
        raise InputError(message, self.source, self.line)

    def number(self, key: str, default: float | None = None) -> float:
        if key not in self.data:
            if default is None:
                self.fail(f"[{self.what}]: missing {key!r}")
            return float(default)  # type: ignore[arg-type]
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int | float):
            self.fail(f"[{self.what}]: {key} must be a number, got {v!r}")
        return float(v)

    def vector(self, key: str, n: int, required: bool = True) -> np.ndarray | None:
        if key not in self.data:
            if required:
                self.fail(f"[{self.what}]: missing {key!r}")
            return None
        v = self.data[key]
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(e, bool) or not isinstance(e, int | float) for e in v)):
            self.fail(f"[{self.what}]: {key} must be a list of {n} numbers, got {v!r}")
        return np.array(v, dtype=np.float64)

    def string(self, key: str, default: str) -> str:
        v = self.data.get(key, default)
        if not isinstance(v, str) or not v:
            self.fail(f"[{self.what}]: {key} must be a non-empty string, got {v!r}")
        return v


def parse_toml_scene(text: str, source: str = "<scene.toml>",
                     defaults: SceneDefaults = DEFAULTS) -> Scene:
    """Read a TOML scene (format in docs/FORMATS.md). The scene is not validated."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            msg = msg[: m.start()].strip() + f" (column {m.group(2)})"
            raise InputError(f"TOML syntax: {msg}", source, int(m.group(1))) from None
        raise InputError(f"TOML syntax: {msg}", source) from None
    for key in doc:
        if key not in _TOML_TABLES:
            raise InputError(f"unknown table or key {key!r} (known: "
                             f"{', '.join(_TOML_TABLES)})", source)

    def lines_for(table: str, array: bool, n: int) -> list[int | None]:
        found = _header_lines(text, table, array)
        return list(found) if len(found) == n else [None] * n

    def entries(table: str) -> list[Any]:
        v = doc.get(table, [])
        if not isinstance(v, list):
            found = _header_lines(text, table, False)
            raise InputError(f"{table} must be written as [[{table}]] tables", source,
                             found[0] if found else None)
        return v

    box_entries = entries("box")
    box_lines = lines_for("box", True, len(box_entries))
    boxes, kinds = [], []
    for entry, line in zip(box_entries, box_lines, strict=True):
        t = _Toml(entry, "box", source, line)
        lo, hi = t.vector("min", 3), t.vector("max", 3)
        assert lo is not None and hi is not None
        boxes.append([lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]])
        kinds.append(t.string("kind", "wall"))

    def single(table: str, required: bool) -> _Toml | None:
        if table not in doc:
            if required:
                raise InputError(f"missing [{table}] table", source)
            return None
        found = _header_lines(text, table, False)
        return _Toml(doc[table], table, source, found[0] if len(found) == 1 else None)

    st, gt = single("start", True), single("goal", True)
    assert st is not None and gt is not None
    start = (st.number("x"), st.number("z"), math.radians(st.number("heading_deg", 0.0)))
    goal = (gt.number("x"), gt.number("z"), gt.number("radius", defaults.goal_radius_m))
    sc = single("scene", False)
    name = sc.string("name", Path(source).stem) if sc else Path(source).stem
    bounds = sc.vector("bounds", 4, required=False) if sc else None
    box_arr = np.array(boxes, dtype=np.float64).reshape(-1, 6)
    if bounds is None:
        bounds = _default_bounds(box_arr, start, goal)

    cam_entries = entries("camera")
    cam_lines = lines_for("camera", True, len(cam_entries))
    cameras: list[Camera] = []
    for k, (entry, line) in enumerate(zip(cam_entries, cam_lines, strict=True)):
        t = _Toml(entry, "camera", source, line)
        cname = t.string("name", f"camera_{k}")
        region = t.vector("region", 4)
        assert region is not None
        pos, tgt = t.vector("position", 3, False), t.vector("target", 3, False)
        if (pos is None) != (tgt is None):
            t.fail(f"[camera] {cname!r}: give both position and target, or neither")
        if pos is None:
            if "fov_deg" in t.data:
                t.fail(f"[camera] {cname!r}: fov_deg needs position and target")
            heading = math.radians(t.number("view_heading_deg",
                                            defaults.camera_view_heading_deg))
            cameras.append(camera_for_region(cname, region, heading, defaults))
            continue
        if "view_heading_deg" in t.data:
            t.fail(f"[camera] {cname!r}: view_heading_deg is for cameras without a position")
        assert tgt is not None
        fov = (t.number("fov_deg") if "fov_deg" in t.data
               else fov_to_cover(pos, tgt, region, defaults))
        cameras.append(Camera(cname, pos, tgt, fov, region))
    if not cameras:
        cameras = list(auto_cameras(bounds, defaults))
        cam_lines = []
    scene_line = None
    if sc is not None:
        scene_line = sc.line
    return Scene(
        name=name, boxes=box_arr, kinds=tuple(kinds), start=np.array(start),
        goal=np.array(goal),
        cameras=tuple(cameras), bounds=bounds, source=source,
        lines=SourceLines(boxes=tuple(box_lines), start=st.line, goal=gt.line,
                          cameras=tuple(cam_lines), bounds=scene_line),
    )


def _default_bounds(boxes: np.ndarray, start: tuple[float, float, float],
                    goal: tuple[float, float, float]) -> np.ndarray:
    """The union of box footprints, the start and the goal circle, grown by 1 m."""
    xs = [start[0], goal[0] - goal[2], goal[0] + goal[2]]
    zs = [start[1], goal[1] - goal[2], goal[1] + goal[2]]
    ok = boxes[np.all(np.isfinite(boxes), axis=1)]
    if len(ok):
        xs += [float(ok[:, 0].min()), float(ok[:, 3].max())]
        zs += [float(ok[:, 2].min()), float(ok[:, 5].max())]
    return np.array([min(xs) - 1.0, min(zs) - 1.0, max(xs) + 1.0, max(zs) + 1.0])


def scene_to_toml(scene: Scene) -> str:
    """The scene in the TOML scene format; reading it back gives the same scene."""
    out = ["[scene]", f"name = {toml_str(scene.name)}",
           f"bounds = {toml_floats(scene.bounds)}", "",
           "[start]", f"x = {toml_float(scene.start[0])}", f"z = {toml_float(scene.start[1])}",
           f"heading_deg = {toml_float(math.degrees(float(scene.start[2])))}", "",
           "[goal]", f"x = {toml_float(scene.goal[0])}", f"z = {toml_float(scene.goal[1])}",
           f"radius = {toml_float(scene.goal[2])}", ""]
    for cam in scene.cameras:
        out += ["[[camera]]", f"name = {toml_str(cam.name)}",
                f"region = {toml_floats(cam.region)}",
                f"position = {toml_floats(cam.position)}",
                f"target = {toml_floats(cam.target)}",
                f"fov_deg = {toml_float(cam.fov_deg)}", ""]
    for box, kind in zip(scene.boxes, scene.kinds, strict=True):
        out += ["[[box]]", f"min = {toml_floats(box[:3])}", f"max = {toml_floats(box[3:])}",
                f"kind = {toml_str(kind)}", ""]
    return "\n".join(out)


# --------------------------------------------------------------------------- loading


_SUFFIXES: Mapping[str, str] = {".toml": "toml", ".txt": "ascii", ".maze": "ascii",
                                ".map": "movingai"}


def load_scene(
    spec: str,
    cell_m: float | None = None,
    wall_height_m: float | None = None,
    *,
    check: bool = True,
    defaults: SceneDefaults = DEFAULTS,
) -> Scene:
    """Load ``builtin:NAME``, a ``.toml`` scene, a ``.txt``/``.maze`` ASCII maze or a ``.map``.

    ``cell_m`` (grid cell, metres) and ``wall_height_m`` apply to the grid formats and the
    built-ins; ``None`` means the file's header or ``defaults`` (1.5 m cells, 2.5 m walls).
    With ``check`` the scene is validated and its first problem raised as ``InputError``.
    """
    for label, v in (("cell size", cell_m), ("wall height", wall_height_m)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise InputError(f"{label} must be a positive number of metres, got {v}", path=spec)
    if spec.startswith("builtin:"):
        from motiontree.scene.builtin import builtin_scene

        scene = builtin_scene(spec.removeprefix("builtin:"), cell_m, wall_height_m, defaults)
    else:
        path = Path(spec)
        fmt = _SUFFIXES.get(path.suffix.lower())
        if fmt is None:
            raise InputError("unknown scene format (expected builtin:NAME, .toml, .txt, .maze "
                             "or .map)", path=spec)
        readers: dict[str, Callable[[], Scene]] = {
            "toml": lambda: parse_toml_scene(_read_text(path), spec, defaults),
            "ascii": lambda: parse_ascii_maze(_read_text(path), spec, cell_m, wall_height_m,
                                              defaults),
            "movingai": lambda: read_movingai_map(path, cell_m, wall_height_m, defaults),
        }
        scene = readers[fmt]()
    return check_scene(scene, defaults) if check else scene
