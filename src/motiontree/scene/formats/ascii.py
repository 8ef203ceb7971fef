"""ASCII mazes: a text grid of characters, one cell each, with ``# key: value`` header lines.

Glossary:
- Axes: +Y up, ground y = 0, metres; heading 0 faces +Z, positive toward +X.
- Cells: row ``r`` from the top and column ``c`` from the left, as ``grid`` describes (rows
  along +Z, columns along +X, the text seen from above).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from motiontree.errors import InputError
from motiontree.io import LIMITS, check_float, check_grid, quote
from motiontree.scene.formats.grid import BEAM, FREE, LOW, PILLAR, TABLE, WALL, grid_scene
from motiontree.scene.model import (
    DEFAULTS,
    Scene,
    SceneDefaults,
    scene_chars,
)

#: ASCII maze characters and the cell each one stands for.
ASCII_CELLS: dict[str, int] = {"#": WALL, ".": FREE, " ": FREE, "S": FREE, "G": FREE,
                               "b": BEAM, "t": TABLE, "l": LOW, "p": PILLAR}


_ASCII_KEYS = ("name", "cell", "wall_height", "heading", "goal_radius")
_HEADER_RE = re.compile(r"^#\s*([A-Za-z_]+)\s*:\s*(.*?)\s*$")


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


#: Ranges of the numeric header options, metres (``heading`` is degrees).
_RANGES = {"cell": (LIMITS.min_cell_m, LIMITS.max_cell_m), "wall_height": (0.0, LIMITS.max_cell_m),
           "goal_radius": (0.0, LIMITS.max_floor_m), "heading": (-3600.0, 3600.0)}


def _header_number(value: str, key: str, source: str, line: int) -> float:
    try:
        v = float(value)
    except ValueError:
        raise InputError(f"{key} must be a number, got {quote(value)}", source, line) from None
    lo, hi = _RANGES[key]
    return check_float(v, key, lo, hi, lo_open=key != "heading" and key != "cell",
                       unit="degrees" if key == "heading" else "m", source=source, line=line)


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
                raise InputError(f"unknown header option {quote(key)} (known: "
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
    check_grid(width, len(grid_lines), "the maze", source=source, line=first + 1)
    codes = np.zeros((len(grid_lines), width), dtype=np.int8)
    marks: dict[str, list[tuple[int, int, int]]] = {"S": [], "G": []}
    for r, row in enumerate(grid_lines):
        for c, ch in enumerate(row):
            if ch not in ASCII_CELLS:
                raise InputError(f"column {c + 1}: unknown character {quote(ch)} (expected one of "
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
        v = _header_number(value, key, source, line)
        return math.radians(v) if key == "heading" else v

    cell = cell_m if cell_m is not None else (opt("cell") or defaults.grid_cell_m)
    wall = wall_height_m if wall_height_m is not None else (
        opt("wall_height") or defaults.wall_height_m)
    name = opts["name"][0] if "name" in opts else Path(source).stem
    return grid_scene(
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
