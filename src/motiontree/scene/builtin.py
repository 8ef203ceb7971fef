"""The built-in scenes: ``maze``, ``obstacles``, ``open``, ``doors`` and ``corridor``, as ASCII
mazes plus designer cameras and moving boxes.

Glossary:
- Each scene is an ASCII maze (see ``formats.parse_ascii_maze``) with a 1 m cell: rows run
  along +Z (down the text), columns along +X; corridors are two cells (2 m) wide so that
  walking turns fit (``corridor``'s are three), and start and goal are blocks of ``S`` / ``G``
  as wide as their corridor, which puts them on its centre line.
- Designer cameras are given in cells as a region ``(col0, row0, col1, row1)`` and a view
  heading in degrees; they scale with the cell size, are placed by
  ``cameras.camera_for_region`` and tile the floor (neighbours share borders).
- Moving boxes are given in cells on x and z (sizes and key corners) and in metres on y, key
  times in seconds; they scale with the cell size like the maze (see ``scene.moving``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from motiontree.errors import InputError
from motiontree.scene.cameras import camera_for_region
from motiontree.scene.formats import parse_ascii_maze
from motiontree.scene.model import DEFAULTS, Scene, SceneDefaults
from motiontree.scene.moving import MovingBoxes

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

# Three halls joined by 2 m openings, 20 m x 15 m. The first opening has a sliding door that
# stays open 4 s, closes in 1.5 s, stays shut 4 s and opens again (ping-pong, period 15 s); the
# corridor below it crosses a hall along which a cart shuttles wall to wall (ping-pong, 2 m/s),
# so the avatar has to wait for the door and time its crossing. The door slides into the wall.
DOORS = """\
# name: doors
# cell: 1.0
####################
#SS................#
#SS................#
#########..#########
#..................#
#..................#
#######..###########
#######..###########
#..................#
#..................#
#######..###########
#######..###########
#......GG..........#
#......GG..........#
####################
"""


# A straight corridor 3 m wide and 21 m long, the start at one end facing down it, then a bend
# toward +X and 10 m more to the goal; 15 m x 27 m. A key changed while walking down the
# straight asks for a turn toward a wall 1.5 m away, or back the way the avatar came.
CORRIDOR = """\
# name: corridor
# cell: 1.0
# heading: 0
###############
#SSS###########
#SSS###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...###########
#...........GG#
#...........GG#
#...........GG#
###############
"""


@dataclass(frozen=True)
class MovingSpec:
    """A moving box in cells (x, z) and metres (y): ``size``, key ``times`` (s), key ``mins``."""

    kind: str
    size: tuple[float, float, float]
    times: tuple[float, ...]
    mins: tuple[tuple[float, float, float], ...]
    mode: str


_DOOR_OPEN = (11.0, 0.0, 3.35)
_DOOR_SHUT = (9.0, 0.0, 3.35)
_DOORS_MOVING = (
    MovingSpec("door", (2.0, 2.2, 0.3), (0.0, 4.0, 5.5, 7.5),
               (_DOOR_OPEN, _DOOR_OPEN, _DOOR_SHUT, _DOOR_SHUT), "ping-pong"),
    MovingSpec("cart", (1.2, 1.0, 1.0), (0.0, 7.2), ((1.2, 0.0, 8.5), (15.6, 0.0, 8.5)),
               "ping-pong"),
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
    "doors": (DOORS, ()),
    "corridor": (CORRIDOR, ()),
}

_MOVING: dict[str, tuple[MovingSpec, ...]] = {"doors": _DOORS_MOVING}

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
    moving = _MOVING.get(name, ())
    if moving:
        scale = np.array([scene.cell_m or 1.0, 1.0, scene.cell_m or 1.0])
        scene = replace(scene, moving=MovingBoxes.from_paths(
            [(np.array(m.size) * scale, m.times, np.array(m.mins) * scale, m.mode)
             for m in moving], tuple(m.kind for m in moving)))
    specs = _BUILTINS[name][1]
    if not specs:
        return scene
    cell = scene.cell_m or 1.0
    cams = [camera_for_region(s.name, np.array(s.region) * cell,
                              math.radians(s.view_heading_deg), defaults) for s in specs]
    return scene.with_cameras(cams)
