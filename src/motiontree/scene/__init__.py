"""Scenes: obstacle boxes, start and goal, designer cameras; scene files and built-ins.

The collision query lives in ``motiontree.scene.collision``; moving boxes in
``motiontree.scene.moving``; the time-aware query (moving and timed boxes) and the crowd
trajectory check in ``motiontree.scene.timed``.
"""

from motiontree.scene.builtin import BUILTIN_NAMES, builtin_scene, builtin_text
from motiontree.scene.cameras import auto_cameras, camera_for_region, fov_to_cover, tile_regions
from motiontree.scene.formats import (
    MovingAIMap,
    ScenProblem,
    load_scene,
    merge_cells,
    movingai_cell_to_world,
    parse_ascii_maze,
    parse_toml_scene,
    problem_start_goal,
    read_movingai_grid,
    read_movingai_map,
    read_scen,
    scene_to_ascii,
    scene_to_toml,
    world_to_movingai_cell,
)
from motiontree.scene.model import (
    DEFAULTS,
    Camera,
    Problem,
    Scene,
    SceneDefaults,
    SourceLines,
    check_scene,
    occupancy_grid,
    person_hits,
    raster_boxes,
    scene_chars,
    scene_problems,
    top_view,
    validate_scene,
)
from motiontree.scene.moving import NO_MOVING, MovingBoxes, moving_boxes_at

__all__ = [
    "BUILTIN_NAMES",
    "DEFAULTS",
    "Camera",
    "MovingAIMap",
    "MovingBoxes",
    "NO_MOVING",
    "Problem",
    "ScenProblem",
    "Scene",
    "SceneDefaults",
    "SourceLines",
    "auto_cameras",
    "builtin_scene",
    "builtin_text",
    "camera_for_region",
    "check_scene",
    "fov_to_cover",
    "load_scene",
    "merge_cells",
    "moving_boxes_at",
    "movingai_cell_to_world",
    "occupancy_grid",
    "parse_ascii_maze",
    "parse_toml_scene",
    "person_hits",
    "problem_start_goal",
    "raster_boxes",
    "scene_chars",
    "read_movingai_grid",
    "read_movingai_map",
    "read_scen",
    "scene_problems",
    "scene_to_ascii",
    "scene_to_toml",
    "tile_regions",
    "top_view",
    "validate_scene",
    "world_to_movingai_cell",
]
