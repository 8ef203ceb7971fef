"""Tests of where a crowd's avatars go (motiontree.crowd.goals): reachability answered from
free regions agrees with the autopilot's route search, and ``.scen`` problems become starts
and goals, with one-line errors for bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import Cli
from motiontree.control.autopilot import NavGrid, plan_route
from motiontree.control.config import AUTOPILOT_DEFAULTS
from motiontree.crowd import Crowd
from motiontree.crowd.goals import Reachability, problem_poses, scen_problems
from motiontree.errors import InputError
from motiontree.graph import load_graph
from motiontree.scene import load_scene
from strategies import blocked_grids

ROOM = "/work/shared/data/movingai/room-32-32-4.map"
ROOM_SCEN = "/work/shared/data/movingai/room-32-32-4-random-1.scen"
needs_data = pytest.mark.skipif(not Path(ROOM).exists(), reason="Moving AI data not present")


def grid_of(blocked: np.ndarray, cell_m: float) -> NavGrid:
    """A navigation grid whose ``blocked`` cells (rows x, columns z) are walls a cell high."""
    boxes = [[i * cell_m, 0.0, j * cell_m, (i + 1) * cell_m, 2.0, (j + 1) * cell_m]
             for i, j in np.argwhere(blocked)]
    nx, nz = blocked.shape
    return NavGrid.from_boxes(np.array(boxes).reshape(-1, 6),
                              np.array([0.0, 0.0, nx * cell_m, nz * cell_m]), cell_m=cell_m)


@settings(max_examples=60, deadline=None)
@given(blocked_grids(max_rows=9, max_cols=9), st.floats(0.25, 1.0),
       st.lists(st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)), min_size=2, max_size=6))
def test_reachability_agrees_with_the_route_search(blocked, cell_m, points):
    """Whether a route exists between two ground points is exactly whether ``plan_route`` (A*
    without corner cutting, relaxing the inflation) finds one."""
    grid = grid_of(blocked, cell_m)
    reach = Reachability(grid, AUTOPILOT_DEFAULTS)
    nx, nz = blocked.shape
    pts = [(u * nx * cell_m, v * nz * cell_m) for u, v in points]
    for a in pts:
        for b in pts:
            want = len(plan_route(grid, a, b, AUTOPILOT_DEFAULTS)) > 0
            assert reach.reachable(a, b) == want


def test_a_wall_across_the_floor_splits_it():
    """Two rooms with no door between them are not reachable from each other; without the wall
    they are."""
    blocked = np.zeros((12, 5), dtype=bool)
    blocked[6, :] = True
    reach = Reachability(grid_of(blocked, 0.5))
    assert not reach.reachable((0.5, 1.0), (5.5, 1.0))
    assert reach.reachable((0.5, 1.0), (0.5, 2.0))
    blocked[6, :] = False
    assert Reachability(grid_of(blocked, 0.5)).reachable((0.5, 1.0), (5.5, 1.0))


@needs_data
def test_avatars_start_at_the_problems_in_file_order():
    """Each avatar starts on the next problem's start cell, facing its goal."""
    scene = load_scene(ROOM)
    assert scene.cell_m is not None
    starts, goals = problem_poses(scen_problems(ROOM_SCEN, scene), scene.cell_m, 0.5)
    crowd = Crowd(scene, load_graph("builtin:default"), 3, np.random.default_rng(0),
                  problems=(starts, goals[:, :2]))
    placed = np.array([av.controller.ground_pose for av in crowd.avatars])
    assert crowd.problems_skipped == 0  # no start was refused: problems 0, 1 and 2
    np.testing.assert_allclose(placed[:, :2], starts[:3, :2], atol=1e-9)
    np.testing.assert_allclose(placed[:, 2], starts[:3, 2], atol=1e-9)
    np.testing.assert_allclose([av.autopilot.goal[:2] for av in crowd.avatars], goals[:3, :2])


@needs_data
@pytest.mark.parametrize(("text", "message"), [
    ("version 1\n", "has no problems"),
    ("version 1\n1\troom-32-32-4.map\t64\t64\t1\t1\t5\t5\t3\n", "is for a 64 x 64 map"),
    ("version 1\n1\troom-32-32-4.map\t32\t32\t0\t0\t5\t5\t3\n", "blocked in the map"),
    ("version 1\n1\troom-32-32-4.map\t32\t32\t1\t1\t5\t5\n", "expected 9"),
])
def test_bad_scen_files_are_refused_at_their_line(tmp_path: Path, text, message):
    """A bad ``.scen`` file raises an ``InputError`` saying what is wrong."""
    path = tmp_path / "bad.scen"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        scen_problems(path, load_scene(ROOM))


@needs_data
def test_crowd_scen_is_a_one_line_error_for_a_scene_that_is_no_map(cli: Cli, tmp_path: Path):
    """``--scen`` with a scene that is not a Moving AI map: one error line, exit code 2."""
    res = cli("crowd", "--scene", "builtin:maze", "--scen", ROOM_SCEN, "--avatars", "2",
              "--seconds", "1", "--out", str(tmp_path))
    assert res.code == 2
    lines = res.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and ".map scene" in lines[0]


@needs_data
def test_crowd_scen_runs_and_says_so(cli: Cli, tmp_path: Path):
    """A crowd with goals from a ``.scen`` file runs and its summary names the file."""
    import json

    res = cli("crowd", "--scene", ROOM, "--scen", ROOM_SCEN, "--avatars", "3", "--seconds", "1",
              "--budget-tests", "300", "--out", str(tmp_path))
    assert res.code == 0, res.err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["scen"] == ROOM_SCEN and s["avatars"] == 3 and s["collision_frames"] == 0


@needs_data
def test_a_problem_whose_start_is_taken_is_skipped():
    """A problem starting where an avatar already stands is skipped and counted; the next
    avatar takes the problem after it, and arrivals would take the goals after that."""
    scene = load_scene(ROOM)
    assert scene.cell_m is not None
    starts, goals = problem_poses(scen_problems(ROOM_SCEN, scene), scene.cell_m, 0.5)
    twice = (np.concatenate([starts[:1], starts[:3]]), np.concatenate([goals[:1], goals[:3]]))
    crowd = Crowd(scene, load_graph("builtin:default"), 2, np.random.default_rng(0),
                  problems=(twice[0], twice[1][:, :2]))
    assert crowd.problems_skipped == 1
    placed = np.array([av.controller.ground_pose[:2] for av in crowd.avatars])
    np.testing.assert_allclose(placed, starts[[0, 1], :2], atol=1e-9)
