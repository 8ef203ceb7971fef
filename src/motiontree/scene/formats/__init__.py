"""Scene files, one module per format, and ``load_scene`` choosing among them.

- ``grid``: what the grid formats share: cell codes, merging cells into boxes, the scene of a
  grid;
- ``ascii``: ASCII mazes; ``movingai``: Moving AI ``.map`` grids and ``.scen`` problems;
- ``toml``: TOML scenes, read and written;
- ``files``: reading a file's text; ``loading``: ``load_scene``.
"""

from motiontree.scene.formats.ascii import ASCII_CELLS, parse_ascii_maze, scene_to_ascii
from motiontree.scene.formats.grid import (
    BEAM,
    FREE,
    LOW,
    PILLAR,
    TABLE,
    TREE,
    WALL,
    WATER,
    grid_scene,
    merge_cells,
    movingai_cell_to_world,
    world_to_movingai_cell,
)
from motiontree.scene.formats.loading import load_scene
from motiontree.scene.formats.movingai import (
    MOVINGAI_CELLS,
    MovingAIMap,
    ScenProblem,
    problem_start_goal,
    read_movingai_grid,
    read_movingai_map,
    read_scen,
)
from motiontree.scene.formats.toml import parse_toml_scene, scene_to_toml

__all__ = [
    "ASCII_CELLS",
    "BEAM",
    "FREE",
    "LOW",
    "MOVINGAI_CELLS",
    "PILLAR",
    "TABLE",
    "TREE",
    "WALL",
    "WATER",
    "MovingAIMap",
    "ScenProblem",
    "grid_scene",
    "load_scene",
    "merge_cells",
    "movingai_cell_to_world",
    "parse_ascii_maze",
    "parse_toml_scene",
    "problem_start_goal",
    "read_movingai_grid",
    "read_movingai_map",
    "read_scen",
    "scene_to_ascii",
    "scene_to_toml",
    "world_to_movingai_cell",
]
