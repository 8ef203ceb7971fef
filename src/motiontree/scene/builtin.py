"""The built-in scenes: ``maze``, ``obstacles`` and ``open``, as ASCII mazes plus designer cameras.

Glossary:
- Each scene is an ASCII maze (see ``formats.parse_ascii_maze``) with a 1 m cell: rows run
  along +Z (down the text), columns along +X; corridors are two cells (2 m) wide so that
  walking turns fit, and start and goal are 2 x 2 blocks of ``S`` / ``G``, which puts them on
  their corridor's centre line.
- Designer cameras are given in cells as a region ``(col0, row0, col1, row1)`` and a view
  heading in degrees; they scale with the cell size, are placed by
  ``cameras.camera_for_region`` and tile the floor (neighbours share borders).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motiontree.errors import InputError
from motiontree.scene.cameras import camera_for_region
from motiontree.scene.formats import parse_ascii_maze
from motiontree.scene.model import DEFAULTS, Scene, SceneDefaults

# A 6 x 6 grid of 2 m rooms joined as a perfect maze (one route between any two places, with
# dead ends), 19 m x 19 m. S and G are in opposite corners; the route between them is about
# 40 m with ten turns, and dead ends branch off it.
MAZE = """\
# name: maze
# cell: 1.0
###################
#SS...#...........#
#SS...#...........#
####..#######..####
#.....#.....#.....#
#.....#.....#.....#
#..####..#..####..#
#.....#..#........#
#.....#..#........#
####..#..##########
#..#..#...........#
#..#..#...........#
#..#..#..#######..#
#..#..#..#.....#..#
#..#..#..#.....#..#
#..#..####..#..#..#
#...........#...GG#
#...........#...GG#
###################
"""

# One route from S to G with three obstacles in this order: a beam at 1.25 m spanning the
# first hall wall to wall (crouch under it), a knee-high block in line with the corridor that
# enters the room (walk around it), and a high table spanning the last hall (crouch under it).
# The two side branches are dead ends. 20 m x 17 m.
OBSTACLES = """\
# name: obstacles
# cell: 1.0
####################
#SS....b...........#
#SS....b...........#
###..############..#
###..############..#
###..########......#
###..########......#
#############......#
#############...lll#
#############...lll#
###..########......#
###..########......#
###..########..#####
###..########..#####
#GG....tt......#####
#GG....tt......#####
####################
"""

# An empty 20 m x 20 m floor (no boxes; the floor's edge is the only limit), start in the middle
# facing the goal 7 m ahead.
OPEN = "# name: open\n# cell: 1.0\n# heading: 0\n" + "".join(
    "." * 9 + {9: "SS", 10: "SS", 16: "GG", 17: "GG"}.get(r, "..") + "." * 9 + "\n"
    for r in range(20)
)


@dataclass(frozen=True)
class CameraSpec:
    """A designer camera in cells: region ``(col0, row0, col1, row1)``, view heading in degrees."""

    name: str
    region: tuple[float, float, float, float]
    view_heading_deg: float


# Each quadrant's camera stands outside the maze's outer corner and looks toward its centre.
_MAZE_CAMERAS = (
    CameraSpec("northwest", (0.0, 0.0, 9.5, 9.5), 45.0),
    CameraSpec("northeast", (9.5, 0.0, 19.0, 9.5), -45.0),
    CameraSpec("southwest", (0.0, 9.5, 9.5, 19.0), 135.0),
    CameraSpec("southeast", (9.5, 9.5, 19.0, 19.0), -135.0),
)

# Each camera looks along the way the route runs through its region.
_OBSTACLE_CAMERAS = (
    CameraSpec("hall", (0.0, 0.0, 12.0, 7.0), 90.0),
    CameraSpec("bend", (12.0, 0.0, 20.0, 7.0), 0.0),
    CameraSpec("room", (12.0, 7.0, 20.0, 13.0), 0.0),
    CameraSpec("counter", (0.0, 7.0, 12.0, 17.0), -90.0),
    CameraSpec("exit", (12.0, 13.0, 20.0, 17.0), -90.0),
)

_BUILTINS: dict[str, tuple[str, tuple[CameraSpec, ...]]] = {
    "maze": (MAZE, _MAZE_CAMERAS),
    "obstacles": (OBSTACLES, _OBSTACLE_CAMERAS),
    "open": (OPEN, ()),
}

BUILTIN_NAMES: tuple[str, ...] = tuple(_BUILTINS)


def builtin_text(name: str) -> str:
    """The ASCII maze text of built-in scene ``name``; ``InputError`` if there is none."""
    if name not in _BUILTINS:
        raise InputError(f"unknown built-in scene {name!r} (choose from "
                         f"{', '.join(BUILTIN_NAMES)})", path=f"builtin:{name}")
    return _BUILTINS[name][0]


def builtin_scene(name: str, cell_m: float | None = None, wall_height_m: float | None = None,
                  defaults: SceneDefaults = DEFAULTS) -> Scene:
    """Built-in scene ``name`` (not validated), optionally with another cell size or wall height.

    Scenes without designer cameras get automatic ones.
    """
    text = builtin_text(name)
    scene = parse_ascii_maze(text, f"builtin:{name}", cell_m, wall_height_m, defaults)
    specs = _BUILTINS[name][1]
    if not specs:
        return scene
    cell = scene.cell_m or 1.0
    cams = [camera_for_region(s.name, np.array(s.region) * cell,
                              math.radians(s.view_heading_deg), defaults) for s in specs]
    return scene.with_cameras(cams)
