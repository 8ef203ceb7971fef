"""Moving AI grid maps and scenario files: import, box merging, problems (real benchmark data)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from motiontree.errors import InputError
from motiontree.scene import (
    DEFAULTS,
    check_scene,
    load_scene,
    movingai_cell_to_world,
    problem_start_goal,
    read_movingai_grid,
    read_movingai_map,
    read_scen,
    world_to_movingai_cell,
)

MAP_NAMES = [
    "32room_000", "8room_000", "arena", "den312d", "maze-128-128-1", "maze-32-32-2",
    "maze512-1-0", "random-32-32-10", "random512-10-0", "room-32-32-4", "room-64-64-16",
]
SCEN_NAMES = [
    "32room_000.map.scen", "8room_000.map.scen", "arena.map.scen", "den312d.map.scen",
    "maze-128-128-1-random-1.scen", "maze-32-32-2-random-1.scen", "maze512-1-0.map.scen",
    "random-32-32-10-random-1.scen", "random512-10-0.map.scen", "room-32-32-4-random-1.scen",
    "room-64-64-16-random-1.scen",
]


@pytest.fixture(scope="module")
def movingai(shared_data: Path) -> Path:
    folder = shared_data / "movingai"
    found = sorted(p.stem for p in folder.glob("*.map"))
    assert found == sorted(MAP_NAMES), "the data folder's maps differ from the ones listed here"
    return folder


def _coverage(boxes: np.ndarray, shape: tuple[int, int], cell: float) -> np.ndarray:
    """How many of ``boxes (B, 6)`` cover each cell, from box corners snapped back to the grid."""
    cover = np.zeros(shape, dtype=np.int64)
    for b in boxes:
        c0, r0, c1, r1 = (b[[0, 2, 3, 5]] / cell).tolist()
        ints = [round(v) for v in (c0, r0, c1, r1)]
        assert np.allclose([c0, r0, c1, r1], ints, atol=1e-9), "box corner off the grid"
        cover[ints[1]:ints[3], ints[0]:ints[2]] += 1
    return cover


@pytest.mark.parametrize("name", MAP_NAMES)
def test_map_boxes_cover_exactly_the_blocked_cells(movingai, name):
    """Every blocked cell lies in exactly one box and no free cell in any; a sample of cell
    centres tested directly against the boxes agrees; the default scene is valid."""
    cell = DEFAULTS.grid_cell_m
    grid = read_movingai_grid(movingai / f"{name}.map")
    scene = load_scene(str(movingai / f"{name}.map"))
    np.testing.assert_array_equal(_coverage(scene.boxes, grid.blocked.shape, cell),
                                  grid.blocked.astype(np.int64))
    np.testing.assert_allclose(scene.bounds, [0, 0, grid.width * cell, grid.height * cell])
    rng = np.random.default_rng(7)
    rows = rng.integers(0, grid.height, 300)
    cols = rng.integers(0, grid.width, 300)
    x, z = movingai_cell_to_world(cols, rows, cell)
    b = scene.boxes
    inside = ((b[None, :, 0] < x[:, None]) & (x[:, None] < b[None, :, 3])
              & (b[None, :, 2] < z[:, None]) & (z[:, None] < b[None, :, 5])).any(axis=1)
    np.testing.assert_array_equal(inside, grid.blocked[rows, cols])
    trees = np.array([k == "tree" for k in scene.kinds], dtype=bool)
    tree_cells = _coverage(scene.boxes[trees], grid.blocked.shape, cell)
    np.testing.assert_array_equal(tree_cells > 0, grid.chars == ord("T"))
    assert np.all(scene.boxes[:, 4] == DEFAULTS.wall_height_m)
    sc, sr = world_to_movingai_cell(scene.start[0], scene.start[1], cell)
    gc, gr = world_to_movingai_cell(scene.goal[0], scene.goal[1], cell)
    assert grid.is_free(int(sc), int(sr)) and grid.is_free(int(gc), int(gr))


def test_box_counts_are_far_below_cell_counts(movingai):
    """Merging leaves far fewer boxes than blocked cells on the large maps."""
    for name in ("maze512-1-0", "32room_000", "8room_000"):
        grid = read_movingai_grid(movingai / f"{name}.map")
        scene = read_movingai_map(movingai / f"{name}.map")
        assert scene.n_boxes * 3 < int(grid.blocked.sum())


def test_cell_and_wall_height_options_scale_the_map(movingai):
    """A 2 m cell doubles every footprint coordinate of a 1 m cell; walls take the height."""
    a = read_movingai_map(movingai / "room-32-32-4.map", cell_m=1.0)
    b = read_movingai_map(movingai / "room-32-32-4.map", cell_m=2.0, wall_height_m=3.0)
    np.testing.assert_allclose(b.boxes[:, [0, 2, 3, 5]], 2 * a.boxes[:, [0, 2, 3, 5]])
    assert np.all(b.boxes[:, 4] == 3.0) and b.cell_m == 2.0


@pytest.mark.parametrize("name", SCEN_NAMES)
def test_scen_files_read_with_free_cells_and_plausible_lengths(movingai, name):
    """Every problem reads; sizes match its map; start and goal cells are free; the optimal
    length is a positive float at least the octile distance between them."""
    problems = read_scen(movingai / name)
    assert len(problems) >= 100
    grid = read_movingai_grid(movingai / problems[0].map_name)
    for p in problems:
        assert p.map_name == problems[0].map_name
        assert (p.width, p.height) == (grid.width, grid.height)
        assert grid.is_free(p.start_col, p.start_row), p
        assert grid.is_free(p.goal_col, p.goal_row), p
        assert isinstance(p.optimal_length, float) and p.optimal_length > 0
        dx, dy = abs(p.goal_col - p.start_col), abs(p.goal_row - p.start_row)
        octile = max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy)
        assert p.optimal_length >= octile - 1e-3, p


@pytest.mark.parametrize("name", ["maze-32-32-2-random-1.scen", "den312d.map.scen"])
def test_problem_start_goal_gives_valid_scenes(movingai, name):
    """Placing the start and goal of a problem on its map gives a scene that validates, with
    the start facing the goal and the goal in the goal cell."""
    problems = read_scen(movingai / name)
    scene = read_movingai_map(movingai / problems[0].map_name)
    for p in problems[::7]:
        start, goal = problem_start_goal(p, scene.cell_m)
        s = check_scene(scene.with_start_goal(start, goal))
        assert s.goal_reached(*movingai_cell_to_world(p.goal_col, p.goal_row, scene.cell_m))
        sc, sr = world_to_movingai_cell(start[0], start[1], scene.cell_m)
        assert (int(sc), int(sr)) == (p.start_col, p.start_row)
        if (p.start_col, p.start_row) != (p.goal_col, p.goal_row):
            to_goal = np.array(goal[:2]) - start[:2]
            facing = np.array([math.sin(start[2]), math.cos(start[2])])
            assert facing @ to_goal == pytest.approx(np.linalg.norm(to_goal))


MAP_OK = "type octile\nheight 2\nwidth 3\nmap\n@.@\n...\n"


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("type octile\nheight 2\nwidth 3\n", 4, "header ends early"),
        ("type octile\nwidth 3\nheight 2\nmap\n...\n...\n", 2, "expected 'height VALUE'"),
        ("type octile\nheight two\nwidth 3\nmap\n...\n...\n", 2, "height must be a whole number"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", 6, "row has 2 cells, expected 3"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n", 6, "expected 2 map rows, found 1"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n.x.\n", 6, "column 2: unknown map character"),
    ],
)
def test_map_errors_name_file_and_line(tmp_path, text, line, words):
    """Malformed maps raise one InputError naming the file, line and problem."""
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        read_movingai_map(path)
    assert str(err.value).startswith(f"{path}:{line}: ") and words in str(err.value)


def test_small_map_merges_and_defaults_start_goal(tmp_path):
    """A hand-made map: walls and water become boxes, start and goal land far apart on floor."""
    path = tmp_path / "small.map"
    path.write_text("type octile\nheight 3\nwidth 4\nmap\n@@@@\n.W..\n....\n")
    s = read_movingai_map(path, cell_m=1.0)
    np.testing.assert_allclose(s.boxes, [[0, 0, 0, 4, 2.5, 1],
                                         [1, 0, 1, 2, DEFAULTS.water_height_m, 2]])
    assert s.kinds == ("wall", "water") and s.lines.boxes == (5, 6)
    np.testing.assert_allclose(s.start[:2], [0.5, 1.5])  # first floor cell
    np.testing.assert_allclose(s.goal[:2], [3.5, 2.5])  # farthest from it


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ("1\tm.map\t3\t2\t0\t1", "expected 9 tab-separated fields"),
        ("1\tm.map\t3\t2\t0\tone\t2\t1\t3.0", "start y must be an integer"),
        ("1\tm.map\t3\t2\t0\t1\t2\t1\tfar", "optimal length must be a number"),
        ("1\tm.map\t3\t2\t5\t1\t2\t1\t3.0", "start cell (5, 1) is outside the 3 x 2 map"),
        ("1\tm.map\t3\t2\t0\t1\t2\t1\t-1", "optimal length must be >= 0"),
    ],
)
def test_scen_errors_name_file_and_line(tmp_path, line, words):
    """A malformed scenario line raises InputError with its line number."""
    path = tmp_path / "bad.scen"
    path.write_text("version 1\n1\tm.map\t3\t2\t0\t1\t2\t1\t2.0\n" + line + "\n")
    with pytest.raises(InputError) as err:
        read_scen(path)
    assert str(err.value).startswith(f"{path}:3: ") and words in str(err.value)


def test_scen_reads_fields_in_order(tmp_path):
    """Columns are x (column) then y (row); the map path is kept as written."""
    path = tmp_path / "ok.scen"
    path.write_text("version 1\n4\tmaps/a/m.map\t3\t2\t0\t1\t2\t0\t2.41421\n")
    (p,) = read_scen(path)
    assert (p.bucket, p.map, p.map_name, p.width, p.height) == (4, "maps/a/m.map", "m.map", 3, 2)
    assert (p.start_col, p.start_row, p.goal_col, p.goal_row) == (0, 1, 2, 0)
    assert p.optimal_length == 2.41421 and p.line == 2
