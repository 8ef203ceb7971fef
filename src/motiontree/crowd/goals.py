"""Where a crowd's avatars start and go: reachability on the autopilot's grid, and goals from a
Moving AI ``.scen`` file.

Glossary (metres, radians; ground points ``(x, z)``, heading 0 toward +Z, positive toward +X):
- Navigation grid, free cells, inflation: as in ``control.autopilot`` (``NavGrid``).
- Reachable: ``plan_route`` finds a route. It tries the inflations ``inflate_m``,
  ``inflate_m / 2`` and 0 in turn, moving each end to the nearest free cell; its A* steps to the
  8 neighbours but never cuts a corner (a diagonal step needs both cells beside it free), so a
  route exists exactly when the two end cells lie in one 4-connected region of free cells.
  ``Reachability`` labels those regions once per inflation and answers with two look-ups
  instead of a search.
- Problem: one ``.scen`` line (``scene.formats.movingai.ScenProblem``); its start is the start
  cell's centre facing the goal cell's centre, its goal that centre (``problem_start_goal``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy import ndimage

from motiontree.control.autopilot import NavGrid
from motiontree.control.config import AUTOPILOT_DEFAULTS, AutopilotConfig
from motiontree.errors import InputError
from motiontree.scene import Scene
from motiontree.scene.formats.movingai import (
    ScenProblem,
    problem_start_goal,
    read_movingai_grid,
    read_scen,
)

# 4-connected regions: what A* without corner cutting can cross.
_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


class Reachability:
    """Whether ``plan_route(grid, start, goal, config)`` finds a route, answered from the free
    regions of each inflation it tries (see the module glossary)."""

    def __init__(self, grid: NavGrid, config: AutopilotConfig = AUTOPILOT_DEFAULTS) -> None:
        self.grid = grid
        self._levels = []
        for inflate in (config.inflate_m, 0.5 * config.inflate_m, 0.0):
            free = grid.free(inflate)
            labels, _ = ndimage.label(free, structure=_CROSS)
            self._levels.append((free, labels))

    def reachable(self, start: Sequence[float] | np.ndarray,
                  goal: Sequence[float] | np.ndarray) -> bool:
        """True iff a route leads from ground point ``start (2,)`` to ``goal (2,)``."""
        g = self.grid
        for free, labels in self._levels:
            s = g.nearest_free(free, *g.cell_of(float(start[0]), float(start[1])))
            e = g.nearest_free(free, *g.cell_of(float(goal[0]), float(goal[1])))
            if s is not None and e is not None and labels[s] == labels[e]:
                return True
        return False


def scen_problems(path: str | Path, scene: Scene) -> list[ScenProblem]:
    """The problems of the ``.scen`` file at ``path`` for ``scene``, a Moving AI map read with
    its ``cell_m``. ``InputError`` (naming the file and line) for a malformed file, one without
    problems, a problem for another map size, or a start or goal on a blocked cell."""
    source = scene.source or ""
    if not source.lower().endswith(".map") or scene.cell_m is None:
        raise InputError("--scen needs a Moving AI .map scene (--scene FILE.map)", str(path))
    problems = read_scen(path)
    if not problems:
        raise InputError("has no problems", str(path))
    grid = read_movingai_grid(source)
    for p in problems:
        if (p.width, p.height) != (grid.width, grid.height):
            raise InputError(f"this problem is for a {p.width} x {p.height} map, but "
                             f"{Path(source).name} is {grid.width} x {grid.height}",
                             str(path), p.line)
        for label, c, r in (("start", p.start_col, p.start_row), ("goal", p.goal_col, p.goal_row)):
            if not grid.is_free(c, r):
                raise InputError(f"the {label} cell ({c}, {r}) is blocked in the map", str(path),
                                 p.line)
    return problems


def problem_poses(problems: Sequence[ScenProblem], cell_m: float,
                  goal_radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Starts ``(P, 3)`` (x, z, heading_rad, facing the goal) and goals ``(P, 3)``
    (x, z, radius_m) of ``problems``, world metres, in file order."""
    starts, goals = [], []
    for p in problems:
        s, g = problem_start_goal(p, cell_m, goal_radius_m)
        starts.append(s)
        goals.append(g)
    return np.array(starts).reshape(-1, 3), np.array(goals).reshape(-1, 3)
