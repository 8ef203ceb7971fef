"""Scene model, validation, ASCII and TOML formats, built-in scenes, cameras and the scene CLI."""

from __future__ import annotations

import json
import math
import re
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import motiontree.cli
from motiontree.cli._app import app
from motiontree.errors import InputError
from motiontree.scene import (
    BUILTIN_NAMES,
    DEFAULTS,
    Camera,
    Scene,
    auto_cameras,
    builtin_scene,
    camera_for_region,
    load_scene,
    merge_cells,
    occupancy_grid,
    parse_ascii_maze,
    parse_toml_scene,
    scene_to_ascii,
    scene_to_toml,
    tile_regions,
    top_view,
    validate_scene,
)
from strategies import ascii_maze_texts, blocked_grids

DOCS = Path(__file__).resolve().parents[1] / "docs" / "FORMATS.md"

GOLDEN_MAZE = """\
# name: tiny
# cell: 1.0
######
#S..b#
#.p.t#
#l..G#
######
"""

# Worked out by hand from the format: walls merge row by row (top row, the two side columns,
# bottom row), then low block, pillar, beam, and the table top with its four legs.
GOLDEN_BOXES = [
    ([0, 0, 0, 6, 2.5, 1], "wall", 3),
    ([0, 0, 1, 1, 2.5, 4], "wall", 4),
    ([5, 0, 1, 6, 2.5, 4], "wall", 4),
    ([0, 0, 4, 6, 2.5, 5], "wall", 7),
    ([1, 0, 3, 2, 0.5, 4], "low", 6),
    ([2.25, 0, 2.25, 2.75, 2.5, 2.75], "pillar", 5),
    ([4, 1.25, 1, 5, 1.45, 2], "beam", 4),
    ([4, 1.25, 2, 5, 1.33, 3], "table", 5),
    ([4, 0, 2, 4.08, 1.25, 2.08], "leg", 5),
    ([4, 0, 2.92, 4.08, 1.25, 3], "leg", 5),
    ([4.92, 0, 2, 5, 1.25, 2.08], "leg", 5),
    ([4.92, 0, 2.92, 5, 1.25, 3], "leg", 5),
]


def _scene(boxes: list[list[float]], start=(5.0, 5.0, 0.0), goal=(8.0, 8.0, 1.0),
           bounds=(0.0, 0.0, 10.0, 10.0), kinds: list[str] | None = None) -> Scene:
    return Scene(name="t", boxes=np.array(boxes, dtype=np.float64).reshape(-1, 6),
                 kinds=tuple(kinds or ["wall"] * len(boxes)), start=np.array(start),
                 goal=np.array(goal), cameras=(), bounds=np.array(bounds), source="t.toml")


def _write(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


def _route(scene: Scene, blocked: np.ndarray, cell_m: float = 1.0) -> list[tuple[int, int]] | None:
    """Shortest 4-connected route ``[(row, col), ...]`` on a grid of ``cell_m`` from the
    start's cell to the goal's, or None."""
    s = (int(scene.start[1] // cell_m), int(scene.start[0] // cell_m))
    g = (int(scene.goal[1] // cell_m), int(scene.goal[0] // cell_m))
    prev = {s: s}
    q = deque([s])
    while q:
        cur = q.popleft()
        if cur == g:
            path = [cur]
            while path[-1] != s:
                path.append(prev[path[-1]])
            return path[::-1]
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nxt = (cur[0] + dr, cur[1] + dc)
            if (0 <= nxt[0] < blocked.shape[0] and 0 <= nxt[1] < blocked.shape[1]
                    and not blocked[nxt] and nxt not in prev):
                prev[nxt] = cur
                q.append(nxt)
    return None


def _turns(path: list[tuple[int, int]]) -> int:
    steps = [(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:], strict=False)]
    return sum(1 for a, b in zip(steps, steps[1:], strict=False) if a != b)


# --------------------------------------------------------------------------- ASCII format


def test_golden_ascii_maze_gives_the_hand_worked_boxes():
    """The small maze with every letter becomes exactly the boxes, kinds and lines worked out
    by hand, with start, goal, bounds and the start heading along the longest floor run."""
    s = parse_ascii_maze(GOLDEN_MAZE, "tiny.txt")
    np.testing.assert_allclose(s.boxes, [b for b, _, _ in GOLDEN_BOXES], atol=1e-12)
    assert s.kinds == tuple(k for _, k, _ in GOLDEN_BOXES)
    assert s.lines.boxes == tuple(n for _, _, n in GOLDEN_BOXES)
    np.testing.assert_allclose(s.start, [1.5, 1.5, math.pi / 2])  # faces +X, 2 cells free
    np.testing.assert_allclose(s.goal, [4.5, 3.5, DEFAULTS.goal_radius_m])
    np.testing.assert_allclose(s.bounds, [0, 0, 6, 5])
    assert (s.lines.start, s.lines.goal) == (4, 6)
    assert s.name == "tiny" and s.cell_m == 1.0
    assert validate_scene(s) == []


def test_ascii_header_and_arguments_set_cell_wall_height_heading():
    """Header options apply, and explicit arguments win over the header."""
    text = "# cell: 2\n# wall_height: 3\n# heading: -90\n# goal_radius: 0.5\n#####\n#S.G#\n#####\n"
    s = parse_ascii_maze(text, "h.txt")
    assert s.cell_m == 2.0 and s.boxes[:, 4].max() == 3.0
    assert s.start[2] == pytest.approx(-math.pi / 2) and s.goal[2] == 0.5
    np.testing.assert_allclose(s.start[:2], [3.0, 3.0])
    s2 = parse_ascii_maze(text, "h.txt", cell_m=1.5, wall_height_m=2.0)
    assert s2.cell_m == 1.5 and s2.boxes[:, 4].max() == 2.0
    np.testing.assert_allclose(s2.bounds, [0, 0, 7.5, 4.5])


def test_ascii_block_of_s_and_g_marks_its_centre_and_heading_needs_its_width():
    """A 2 x 2 block of S puts the start on the corner between its cells; the heading follows
    the longest run that is floor across the block's whole width."""
    text = "#######\n#SS...#\n#SS.#.#\n#.....#\n#...GG#\n#######\n"
    s = parse_ascii_maze(text, "b.txt", cell_m=1.0)
    # Row 1 alone is free for 3 cells toward +X, but both rows only for 1; +Z is free for 2.
    np.testing.assert_allclose(s.start, [2.0, 2.0, 0.0])
    np.testing.assert_allclose(s.goal[:2], [5.0, 4.5])
    assert (s.lines.start, s.lines.goal) == (2, 5)
    assert top_view(s) == text.rstrip("\n")
    back = parse_ascii_maze(scene_to_ascii(s), "back.txt")
    np.testing.assert_allclose(back.start, s.start)
    np.testing.assert_allclose(back.goal, s.goal)


def test_ascii_short_rows_are_floor_and_spaces_are_floor():
    """Rows shorter than the longest are padded with floor; a space is floor."""
    s = parse_ascii_maze("#####\n#S G\n###\n", "p.txt")
    occ = occupancy_grid(s, s.cell_m)
    assert occ.shape == (3, 5)
    assert not occ[1, 2] and not occ[1, 4] and not occ[2, 3] and occ[2, 2]


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("#####\n#S.G#\n#.x.#\n", 3, "column 3: unknown character 'x'"),
        ("#####\n#S.S#\n#..G#\n", 2, "the 'S' cells must fill one rectangle"),
        ("#####\n#.GG#\n#SG.#\n", 2, "the 'G' cells must fill one rectangle"),
        ("#####\n#S..#\n", None, "no goal 'G'"),
        ("#####\n#G..#\n", None, "no start 'S'"),
        ("# colour: red\n#S.G#\n", 1, "unknown header option 'colour'"),
        ("# cell: wide\n#S.G#\n", 1, "cell must be a number"),
        ("# cell: -1\n#S.G#\n", 1, "cell must be a finite number in [0.01, 100] m"),
        ("# heading: left\n#S.G#\n", 1, "heading must be a number, got 'left'"),
        ("# cell: 1\n\n\n", None, "no maze rows"),
    ],
)
def test_ascii_maze_errors_name_file_and_line(tmp_path, text, line, words):
    """Each malformed maze raises one InputError naming the file, the line and the problem."""
    path = _write(tmp_path, "bad.txt", text)
    with pytest.raises(InputError) as err:
        load_scene(path)
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    assert str(err.value).startswith(where)
    assert words in str(err.value)


@given(ascii_maze_texts())
@settings(max_examples=60)
def test_ascii_cells_map_to_boxes_of_their_kind(text):
    """Every obstacle cell's centre lies in a box of its letter's kind and every floor cell's
    centre in no box; export back to ASCII gives the same scene."""
    s = parse_ascii_maze(text, "r.txt", cell_m=1.25)
    kinds = {"#": {"wall"}, "b": {"beam"}, "l": {"low"}, "p": {"pillar"}, "t": {"table"}}
    for r, row in enumerate(text.splitlines()):
        for c, ch in enumerate(row):
            x, z = (c + 0.5) * 1.25, (r + 0.5) * 1.25
            inside = {s.kinds[i] for i in range(s.n_boxes)
                      if s.boxes[i, 0] < x < s.boxes[i, 3] and s.boxes[i, 2] < z < s.boxes[i, 5]}
            assert inside == kinds.get(ch, set()), (r, c, ch, inside)
    back = parse_ascii_maze(scene_to_ascii(s), "back.txt")
    np.testing.assert_allclose(back.boxes, s.boxes, atol=1e-9)
    assert back.kinds == s.kinds
    np.testing.assert_allclose(back.start, s.start, atol=1e-9)
    np.testing.assert_allclose(back.goal, s.goal, atol=1e-9)


@given(blocked_grids())
@settings(max_examples=100)
def test_merged_rectangles_cover_exactly_the_blocked_cells(grid):
    """The merged rectangles cover each blocked cell once and no free cell, and there are never
    more of them than there are row runs."""
    rects = merge_cells(grid)
    cover = np.zeros(grid.shape, dtype=np.int64)
    for c0, r0, c1, r1 in rects:
        assert 0 <= c0 < c1 <= grid.shape[1] and 0 <= r0 < r1 <= grid.shape[0]
        cover[r0:r1, c0:c1] += 1
    np.testing.assert_array_equal(cover, grid.astype(np.int64))
    row_runs = int(np.sum(np.diff(np.pad(grid, ((0, 0), (1, 0))).astype(np.int8), axis=1) == 1))
    assert len(rects) <= row_runs


def test_merge_full_grid_is_one_box_and_empty_grid_none():
    """A fully blocked grid is one rectangle; an empty one has none."""
    np.testing.assert_array_equal(merge_cells(np.ones((4, 7), bool)), [[0, 0, 7, 4]])
    assert merge_cells(np.zeros((3, 3), bool)).shape == (0, 4)


# --------------------------------------------------------------------------- model


@given(st.lists(st.floats(-1.0, 3.0, allow_nan=False), min_size=1, max_size=20))
@settings(max_examples=60)
def test_duck_under_is_bottom_at_least_one_metre(bottoms):
    """duck_under (and passable_by_crouching) is exactly 'bottom >= 1.0 m', whatever the kind."""
    boxes = [[0, b, 0, 1, b + 0.2, 1] for b in bottoms]
    s = _scene(boxes, kinds=["wall"] * len(boxes))
    np.testing.assert_array_equal(s.duck_under, np.array(bottoms) >= 1.0)
    assert [s.passable_by_crouching(i) for i in range(len(bottoms))] == [b >= 1.0
                                                                        for b in bottoms]


def test_obstacle_letters_duck_under_as_a_person_expects():
    """Beam and table top can be ducked under; walls, legs, low blocks and pillars cannot."""
    s = parse_ascii_maze(GOLDEN_MAZE, "tiny.txt")
    duck = {k: set() for k in s.kinds}
    for k, d in zip(s.kinds, s.duck_under, strict=True):
        duck[k].add(bool(d))
    assert duck == {"wall": {False}, "low": {False}, "pillar": {False}, "beam": {True},
                    "table": {True}, "leg": {False}}


def test_beam_and_table_heights_block_standing_and_let_crouching_pass():
    """Beam and table bottoms sit between a crouched head (1.2 m) and a standing one (1.75 m)."""
    for y0, y1 in (DEFAULTS.beam_y_m, DEFAULTS.table_top_y_m):
        assert 1.2 < y0 < 1.75 and y1 > y0
    assert DEFAULTS.low_height_m < DEFAULTS.duck_under_min_y_m


def test_goal_reached_scalar_and_array():
    """The goal circle includes its rim; arrays give element-wise answers."""
    s = _scene([], goal=(8.0, 8.0, 1.0))
    assert s.goal_reached(8.0, 9.0) is True and s.goal_reached(8.0, 9.01) is False
    np.testing.assert_array_equal(s.goal_reached(np.array([8.0, 9.5]), np.array([8.5, 8.0])),
                                  [True, False])


def test_with_start_goal_and_json_dict():
    """with_start_goal replaces start and goal only; the JSON dict holds metres and degrees."""
    s = builtin_scene("maze")
    t = s.with_start_goal((2.0, 3.0, math.pi / 2), (15.0, 16.0, 0.5))
    np.testing.assert_allclose(t.start, [2.0, 3.0, math.pi / 2])
    np.testing.assert_allclose(t.goal, [15.0, 16.0, 0.5])
    np.testing.assert_array_equal(t.boxes, s.boxes)
    d = json.loads(json.dumps(t.to_json_dict()))
    assert d["boxes"] == s.boxes.tolist() and d["kinds"] == list(s.kinds)
    assert d["start"] == {"x": 2.0, "z": 3.0, "heading_deg": 90.0}
    assert d["goal"] == {"x": 15.0, "z": 16.0, "radius": 0.5}
    assert d["bounds"] == [0.0, 0.0, 19.0, 19.0]
    assert [c["name"] for c in d["cameras"]] == [c.name for c in s.cameras]
    assert set(d["cameras"][0]) == {"name", "position", "target", "fov_deg", "region"}


def test_scene_arrays_are_read_only():
    """A scene cannot be changed in place through its arrays."""
    s = builtin_scene("open")
    with pytest.raises(ValueError):
        s.start[0] = 1.0
    with pytest.raises(ValueError):
        s.duck_under[:] = True


# --------------------------------------------------------------------------- validation


def test_each_problem_is_found_and_listed():
    """Degenerate and NaN boxes, a start in a wall and outside the bounds, a goal outside the
    bounds and inside a wall, and bad cameras each give a problem."""
    boxes = [[2, 0, 2, 1, 2.5, 3], [float("nan"), 0, 0, 1, 1, 1], [4, 0, 4, 6, 2.5, 6],
             [0, -2, 0, 1, -1, 1]]
    s = _scene(boxes, start=(4.1, 5.0, 0.0), goal=(5.0, 5.0, 1.0))
    msgs = validate_scene(s)
    assert any("box 0 (wall) is empty: min x 2 >= max x 1" in m for m in msgs)
    assert any("box 1 (wall) has a coordinate that is not a finite number" in m for m in msgs)
    assert any("box 3 (wall) is below the ground" in m for m in msgs)
    assert any("start (4.1, 5) collides with box 2" in m and "radius 0.3 m" in m for m in msgs)
    assert any("goal (5, 5) is inside box 2 (wall)" in m for m in msgs)
    t = _scene([], start=(-1.0, 5.0, 0.0), goal=(5.0, 12.0, 0.0))
    msgs = validate_scene(t)
    assert any("start (-1, 5) is outside the scene bounds" in m for m in msgs)
    assert any("goal (5, 12) is outside the scene bounds" in m for m in msgs)
    assert any("goal radius 0 must be > 0" in m for m in msgs)
    cams = (Camera("a", [0, 5, 0], [0, 5, 0], 200.0, [0, 0, 0, 5]),
            Camera("a", [0, 5, 0], [1, 0, 1], 60.0, [0, 0, 5, 5]))
    msgs = validate_scene(t.with_cameras(cams))
    assert any("fov_deg 200 must be in (0, 180)" in m for m in msgs)
    assert any("position and target are the same point" in m for m in msgs)
    assert any("region (0, 0, 0, 5) must have min < max" in m for m in msgs)
    assert any("the name is used twice" in m for m in msgs)



def _camera_problems_one_by_one(cams) -> list[str]:
    """Oracle for the camera checks: each camera on its own, in order, as a reader would."""
    out: list[str] = []
    seen: set[str] = set()
    for cam in cams:
        label = f"camera {cam.name!r}"
        if cam.name in seen:
            out.append(f"{label}: the name is used twice")
        seen.add(cam.name)
        values = np.concatenate((cam.position, cam.target, cam.region, [cam.fov_deg]))
        if not np.all(np.isfinite(values)):
            out.append(f"{label}: numbers must be finite")
            continue
        if not 0.0 < cam.fov_deg < 180.0:
            out.append(f"{label}: fov_deg")
        if np.allclose(cam.position, cam.target):
            out.append(f"{label}: position and target are the same point")
        r = cam.region
        if not (r[0] < r[2] and r[1] < r[3]):
            out.append(f"{label}: region")
    return out


_cam_values = st.sampled_from([0.0, 1.0, 5.0, 5.0 + 1e-9, -2.0, 179.9, 180.0, math.nan,
                               math.inf])


@settings(max_examples=150)
@given(st.lists(st.tuples(st.sampled_from("abc"), st.lists(_cam_values, min_size=11,
                                                           max_size=11)), max_size=8))
def test_camera_checks_report_what_checking_each_camera_alone_reports(specs):
    """Names used twice, numbers not finite, a field of view outside (0, 180), position on
    the target and an empty region: the same problems in the same order as checking each
    camera by itself, however many cameras the scene has."""
    cams = tuple(Camera(name, v[0:3], v[3:6], v[6], v[7:11]) for name, v in specs)
    t = _scene([], start=(5.0, 5.0, 0.0), goal=(7.0, 7.0, 1.0))
    got = [m.split(": ", 1)[1] for m in validate_scene(t.with_cameras(cams))
           if "camera '" in m]
    want = _camera_problems_one_by_one(cams)
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert g.startswith(w)

def test_standing_person_touching_a_face_is_free_and_overhead_boxes_ignored():
    """A start exactly 0.3 m from a wall is fine, 0.29 m is not; a box above 1.8 m never hits."""
    wall = [1.0, 0.0, 0.0, 2.0, 2.5, 10.0]
    assert validate_scene(_scene([wall], start=(2.3, 5.0, 0.0))) == []
    assert validate_scene(_scene([wall], start=(2.29, 5.0, 0.0)))
    high = [0.0, 1.8, 0.0, 10.0, 2.5, 10.0]
    assert validate_scene(_scene([high], start=(5.0, 5.0, 0.0), goal=(7.0, 7.0, 1.0))) == []


def test_goal_under_a_table_is_allowed():
    """A goal under something one can duck under is not 'inside a wall'."""
    table = [6.0, 1.25, 6.0, 9.0, 1.33, 9.0]
    assert validate_scene(_scene([table], goal=(7.5, 7.5, 1.0), kinds=["table"])) == []


TOML_WITH_PROBLEMS = """\
[scene]
name = "broken"
bounds = [0.0, 0.0, 10.0, 10.0]

[start]
x = 1.1
z = 5.0

[goal]
x = 12.0
z = 5.0

[[box]]
min = [0.0, 0.0, 0.0]
max = [1.0, 2.5, 10.0]

[[box]]
min = [5.0, 0.0, 5.0]
max = [5.0, 1.0, 6.0]
kind = "low"

[[camera]]
name = "top"
region = [0.0, 0.0, 10.0, 10.0]
position = [5.0, 8.0, -2.0]
target = [5.0, 0.0, 5.0]
fov_deg = 0
"""


def test_toml_problems_carry_their_lines(tmp_path):
    """check lists every problem with the line of the table it comes from; load stops at
    the first."""
    path = _write(tmp_path, "broken.toml", TOML_WITH_PROBLEMS)
    s = load_scene(path, check=False)
    msgs = validate_scene(s)
    assert f"{path}:17: box 1 (low) is empty: min x 5 >= max x 5" in msgs
    assert any(m.startswith(f"{path}:5: start (1.1, 5) collides with box 0 (wall, line 13)")
               for m in msgs)
    assert any(m.startswith(f"{path}:9: goal (12, 5) is outside the scene bounds") for m in msgs)
    assert f"{path}:22: camera 'top': fov_deg 0 must be in (0, 180)" in msgs
    with pytest.raises(InputError) as err:
        load_scene(path)
    assert str(err.value) == msgs[0]


def test_ascii_start_collision_names_the_start_line(tmp_path):
    """With cells too small for a person, the start collides; the message points at 'S'."""
    path = _write(tmp_path, "narrow.txt", "####\n#..#\n#S.#\n#.G#\n####\n")
    with pytest.raises(InputError, match=re.escape(f"{path}:3: start (0.375, 0.625) collides")):
        load_scene(path, cell_m=0.25)
    assert load_scene(path, cell_m=1.0).cell_m == 1.0


# --------------------------------------------------------------------------- TOML format


def test_toml_round_trip_keeps_everything(tmp_path):
    """scene_to_toml then parse gives back the same boxes, kinds, start, goal, bounds, cameras."""
    for name in BUILTIN_NAMES:
        s = builtin_scene(name)
        back = parse_toml_scene(scene_to_toml(s), "back.toml")
        np.testing.assert_array_equal(back.boxes, s.boxes)
        assert back.kinds == s.kinds and back.name == s.name
        np.testing.assert_allclose(back.start, s.start, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(back.goal, s.goal)
        np.testing.assert_array_equal(back.bounds, s.bounds)
        assert [c.name for c in back.cameras] == [c.name for c in s.cameras]
        for a, b in zip(back.cameras, s.cameras, strict=True):
            np.testing.assert_array_equal(a.position, b.position)
            np.testing.assert_array_equal(a.region, b.region)
            assert a.fov_deg == b.fov_deg


def _documented(pattern: str) -> str:
    """The example of docs/FORMATS.md that ``pattern``'s first group captures."""
    block = re.search(pattern, DOCS.read_text(encoding="utf-8"), re.S)
    assert block is not None, f"docs/FORMATS.md has no example matching {pattern!r}"
    return block.group(1)


def test_documented_toml_example_loads_and_is_valid():
    """The TOML example in docs/FORMATS.md is a valid scene with the cameras it describes."""
    s = parse_toml_scene(_documented(r"### TOML scenes\s+```toml\n(.*?)```"), "example.toml")
    assert validate_scene(s) == []
    assert s.kinds == ("wall", "beam") and s.duck_under.tolist() == [False, True]
    assert [c.name for c in s.cameras] == ["left room", "right room"]
    assert s.cameras[0].fov_deg == 60.0
    assert s.cameras[1].view_heading_rad == pytest.approx(-math.pi / 2)
    assert s.start[2] == pytest.approx(math.pi / 2)


def test_documented_ascii_example_loads_and_is_valid():
    """The ASCII maze example in docs/FORMATS.md reads with its header and validates."""
    s = parse_ascii_maze(_documented(r"### ASCII mazes.*?```\n(.*?)```"), "courtyard.txt")
    assert validate_scene(s) == []
    assert s.name == "courtyard" and s.cell_m == 1.0
    assert s.start[2] == pytest.approx(math.pi / 2)
    assert set(s.kinds) == {"wall", "beam", "pillar", "low", "table", "leg"}


def test_toml_defaults_bounds_and_automatic_cameras():
    """Without bounds the floor is everything grown by 1 m; without cameras they are automatic."""
    s = parse_toml_scene("[start]\nx = 0\nz = 0\n[goal]\nx = 4\nz = 2\nradius = 0.5\n"
                         "[[box]]\nmin = [1, 0, -3]\nmax = [2, 1, -2]\n", "d.toml")
    np.testing.assert_allclose(s.bounds, [-1.0, -4.0, 5.5, 3.5])
    assert len(s.cameras) == 1 and s.cameras[0].name == "cam_0_0"
    assert s.name == "d" and s.kinds == ("wall",)


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("[start]\nx = 1\nz = \n", 3, "TOML syntax"),
        ("[start]\nx = 1\nz = 1\n", None, "missing [goal] table"),
        ("[start]\nx = 1\nz = 1\n[goal]\nx = 1\nz = 2\n[[box]]\nmin = [0, 0]\nmax = [1, 1, 1]\n",
         7, "min must be a list of 3 numbers"),
        ("[start]\nx = 1\ny = 1\nz = 1\n[goal]\nx = 1\nz = 2\n", 1, "unknown key 'y'"),
        ("[start]\nx = 'a'\nz = 1\n[goal]\nx = 1\nz = 2\n", 1, "x must be a number"),
        ("[start]\nx = 1\nz = 1\n[goal]\nx = 1\nz = 2\n[lights]\nn = 1\n", None,
         "unknown table or key 'lights'"),
        ("[start]\nx = 1\nz = 1\n[goal]\nx = 1\nz = 2\n[[camera]]\nregion = [0, 0, 1, 1]\n"
         "position = [0, 5, 0]\n", 7, "give both position and target"),
    ],
)
def test_toml_errors_name_file_and_line(tmp_path, text, line, words):
    """Malformed TOML scenes raise one InputError naming the file, line and problem."""
    path = _write(tmp_path, "bad.toml", text)
    with pytest.raises(InputError) as err:
        load_scene(path)
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    assert str(err.value).startswith(where) and words in str(err.value)


def test_load_scene_rejects_unknown_inputs(tmp_path):
    """Unknown built-ins, missing files, unknown extensions and bad cells are InputErrors."""
    with pytest.raises(InputError, match="unknown built-in scene 'castle'.*maze, obstacles, open"):
        load_scene("builtin:castle")
    with pytest.raises(InputError, match="nope.toml: no such file"):
        load_scene(str(tmp_path / "nope.toml"))
    with pytest.raises(InputError, match="unknown scene format"):
        load_scene(_write(tmp_path, "a.json", "{}"))
    with pytest.raises(InputError, match=r"cell size must be a finite number in \[0.01, 100\]"):
        load_scene("builtin:maze", cell_m=0.0)
    p = tmp_path / "bin.txt"
    p.write_bytes(b"\xff\xfe#S")
    with pytest.raises(InputError, match="not a UTF-8 text file"):
        load_scene(str(p))


# --------------------------------------------------------------------------- built-ins


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_builtins_are_valid_and_cameras_cover_the_floor(name):
    """Every built-in passes validation and every floor cell lies in some camera's region."""
    s = load_scene(f"builtin:{name}")
    assert validate_scene(s) == []
    assert s.source == f"builtin:{name}"
    free = ~occupancy_grid(s, 1.0, include_duck_under=True)
    for r, c in zip(*np.nonzero(free), strict=True):
        assert any(cam.covers(c + 0.5, r + 0.5) for cam in s.cameras), (r, c)


def test_builtin_maze_is_a_maze_like_figure_8():
    """About 20 m square, 2 m corridors, start and goal in far corners with a long winding
    route, and dead ends off it; four cameras on quadrants, each looking a different way."""
    s = builtin_scene("maze")
    w, d = s.size_m
    assert 18 <= w <= 22 and 18 <= d <= 22
    occ = occupancy_grid(s, 1.0)
    route = _route(s, occ)
    assert route is not None
    assert len(route) - 1 >= 30 and _turns(route) >= 6
    assert math.dist(s.start[:2], s.goal[:2]) > 0.6 * w
    on_route = set(route)
    free = {(int(r), int(c)) for r, c in zip(*np.nonzero(~occ), strict=True)}
    assert len(free - on_route) > len(on_route) // 2  # branches away from the route
    # Every corridor is two cells wide: no free cell is squeezed between walls on both sides.
    for r, c in free:
        assert not (occ[r - 1, c] and occ[r + 1, c]) and not (occ[r, c - 1] and occ[r, c + 1])
    headings = {round(math.degrees(cam.view_heading_rad)) for cam in s.cameras}
    assert 3 <= len(s.cameras) <= 5 and len(headings) == len(s.cameras)


def test_builtin_obstacles_need_crouching_and_a_turn_in_route_order():
    """A standing person cannot reach the goal at all (beam and table span their halls); with
    crouching allowed the route passes beam, then the low block's room, then the table."""
    s = builtin_scene("obstacles")
    fine = 0.25  # finer than the table legs' cells, so the legs do not close the hall
    standing = occupancy_grid(s, fine, include_duck_under=True)
    assert _route(s, standing, fine) is None
    route = _route(s, occupancy_grid(s, fine), fine)
    assert route is not None

    def first_step_near(kind: str) -> int:
        b = s.boxes[s.kinds.index(kind)]
        for k, (r, c) in enumerate(route):
            x, z = (c + 0.5) * fine, (r + 0.5) * fine
            if b[0] - 1 < x < b[3] + 1 and b[2] - 1 < z < b[5] + 1:
                return k
        raise AssertionError(f"route never passes the {kind}")

    assert first_step_near("beam") < first_step_near("low") < first_step_near("table")
    # The beam and the table each fill their corridor from wall to wall.
    coarse = occupancy_grid(s, 1.0, include_duck_under=True)
    for kind in ("beam", "table"):
        b = s.boxes[s.kinds.index(kind)]
        for z in (b[2] - 0.5, b[5] + 0.5):
            assert coarse[int(z), int(b[0])], kind
    # The low block stands in line with the corridor entering its room: walking straight on
    # hits it, so the avatar has to turn.
    low = s.boxes[s.kinds.index("low")]
    lane = [c for c in range(11, int(s.bounds[2])) if not coarse[3, c]]
    assert lane and all(low[0] <= c + 0.5 <= low[3] for c in lane)
    assert low[4] < DEFAULTS.duck_under_min_y_m


def test_builtin_cell_size_scales_the_scene():
    """A built-in at another cell size scales boxes, start, goal and camera regions."""
    a, b = builtin_scene("obstacles"), builtin_scene("obstacles", cell_m=1.5)
    np.testing.assert_allclose(b.boxes[:, [0, 2, 3, 5]], a.boxes[:, [0, 2, 3, 5]] * 1.5,
                               atol=0.06)  # table legs keep their 8 cm
    np.testing.assert_allclose(b.start[:2], a.start[:2] * 1.5)
    np.testing.assert_allclose(b.cameras[2].region, a.cameras[2].region * 1.5)


# --------------------------------------------------------------------------- cameras


@given(st.floats(0.0, 5.0), st.floats(0.0, 5.0), st.floats(2.0, 15.0), st.floats(2.0, 15.0),
       st.floats(-math.pi, math.pi))
@settings(max_examples=80)
def test_camera_stands_behind_and_above_and_sees_its_region(x0, z0, w, d, heading):
    """The camera looks along the heading from behind the region's near edge and above it,
    aimed at the centre, and every region corner is inside its vertical and horizontal view."""
    region = (x0, z0, x0 + w, z0 + d)
    cam = camera_for_region("c", region, heading)
    fwd = np.array([math.sin(heading), math.cos(heading)])
    corners = np.array([[x0, z0], [x0 + w, z0], [x0, z0 + d], [x0 + w, z0 + d]])
    assert (cam.position[[0, 2]] @ fwd) < (corners @ fwd).min()
    assert cam.position[1] >= DEFAULTS.camera_height_m
    np.testing.assert_allclose(cam.target, [x0 + w / 2, 0.0, z0 + d / 2])
    assert abs(math.remainder(cam.view_heading_rad - heading, 2 * math.pi)) < 1e-9
    f = (cam.target - cam.position) / np.linalg.norm(cam.target - cam.position)
    right = np.cross(f, [0, 1, 0])
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    tan_v = math.tan(math.radians(cam.fov_deg) / 2)
    for cx, cz in corners:
        p = np.array([cx, 0.0, cz]) - cam.position
        assert p @ f > 0
        assert abs(p @ up) / (p @ f) <= tan_v + 1e-9
        assert abs(p @ right) / (p @ f) <= tan_v * DEFAULTS.camera_aspect + 1e-9


@given(st.floats(1.0, 80.0), st.floats(1.0, 80.0))
@settings(max_examples=60)
def test_automatic_regions_tile_the_floor(w, d):
    """Automatic regions are at most 12 m a side, share borders and add up to the floor; all
    automatic cameras look the same way."""
    regions = tile_regions((0.0, 0.0, w, d))
    assert np.all(regions[:, 2] - regions[:, 0] <= DEFAULTS.camera_region_max_m + 1e-9)
    assert np.all(regions[:, 3] - regions[:, 1] <= DEFAULTS.camera_region_max_m + 1e-9)
    area = np.sum((regions[:, 2] - regions[:, 0]) * (regions[:, 3] - regions[:, 1]))
    assert area == pytest.approx(w * d)
    xs, zs = np.unique(regions[:, [0, 2]]), np.unique(regions[:, [1, 3]])
    assert len(regions) == (len(xs) - 1) * (len(zs) - 1)  # a grid: borders shared exactly
    cams = auto_cameras((0.0, 0.0, w, d))
    assert len({round(c.view_heading_rad, 9) for c in cams}) == 1
    for cam, reg in zip(cams, regions, strict=True):
        np.testing.assert_array_equal(cam.region, reg)
        assert cam.covers((reg[0] + reg[2]) / 2, (reg[1] + reg[3]) / 2)


# --------------------------------------------------------------------------- top view


def test_top_view_of_an_ascii_maze_is_the_maze():
    """The top view draws an ASCII maze's own characters back (legs drawn as table)."""
    s = parse_ascii_maze(GOLDEN_MAZE, "tiny.txt")
    assert top_view(s) == "\n".join(GOLDEN_MAZE.splitlines()[2:])


def test_top_view_fits_width_and_keeps_thin_walls():
    """Wide scenes are drawn coarser to fit; a wall thinner than a character still shows."""
    s = _scene([[10.0, 0.0, 0.0, 10.05, 2.5, 10.0]], bounds=(0.0, 0.0, 200.0, 10.0),
               start=(2.0, 5.0, 0.0), goal=(20.0, 5.0, 1.0))
    rows = top_view(s, max_cols=100).splitlines()
    assert max(len(r) for r in rows) <= 100
    assert all(r[5] == "#" for r in rows)


# --------------------------------------------------------------------------- CLI



def test_cli_check_ok_for_builtins(cli):
    """'scene check' prints OK and a summary for a valid scene, exit 0."""
    assert motiontree.cli.app is app
    result = cli("scene", "check", "builtin:obstacles")
    assert result.code == 0, result.out
    assert result.out.startswith("OK obstacles: 20 m x 17 m, 16 boxes, 5 cameras")


def test_cli_check_lists_every_problem_and_exits_2(tmp_path, cli):
    """'scene check' on a broken scene prints each problem with its line, exit code 2."""
    path = _write(tmp_path, "broken.toml", TOML_WITH_PROBLEMS)
    result = cli("scene", "check", path)
    assert result.code == 2
    lines = result.out.strip().splitlines()
    assert lines[-1] == f"{len(lines) - 1} problems"
    assert f"{path}:17: box 1 (low) is empty: min x 5 >= max x 5" in lines
    assert any(line.startswith(f"{path}:22: camera 'top'") for line in lines)


def test_cli_check_cell_option_changes_the_grid(tmp_path, cli):
    """'--cell' reaches the maze reader: a too-small cell makes the start collide."""
    path = _write(tmp_path, "m.txt", "#####\n#S.G#\n#####\n")
    assert cli("scene", "check", path, "--cell", "1.2").code == 0
    result = cli("scene", "check", path, "--cell", "0.5")
    assert result.code == 2 and "collides" in result.out


def test_cli_show_prints_tables_and_top_view(cli):
    """'scene show' prints boxes by kind, start, goal, cameras and the top view."""
    result = cli("scene", "show", "builtin:obstacles")
    assert result.code == 0, result.out
    out = result.out
    for word in ("Boxes by kind", "beam", "table", "leg", "Cameras (5)", "hall", "(2.00, 2.00)"):
        assert word in out
    from motiontree.scene.builtin import OBSTACLES
    for row in OBSTACLES.splitlines()[2:]:
        assert row in out


def test_cli_export_json_toml_ascii(tmp_path, cli):
    """'scene export' writes the JSON dict, TOML that reads back, or an ASCII maze; it asks
    for exactly one format."""
    result = cli("scene", "export", "builtin:maze", "--json")
    assert result.code == 0
    assert json.loads(result.out) == json.loads(json.dumps(builtin_scene("maze").to_json_dict()))
    out = tmp_path / "maze.toml"
    assert cli("scene", "export", "builtin:maze", "--toml", "-o",
                               str(out)).code == 0
    np.testing.assert_array_equal(load_scene(str(out)).boxes, builtin_scene("maze").boxes)
    result = cli("scene", "export", "builtin:maze", "--ascii")
    from motiontree.scene.builtin import MAZE
    assert result.out.splitlines()[-19:] == MAZE.splitlines()[2:]
    assert cli("scene", "export", "builtin:maze").code == 2


def test_cli_bad_input_is_one_error_line_exit_2(tmp_path, cli):
    """Through the program's entry point, a missing scene file is 'error: ...', exit code 2."""
    missing = str(tmp_path / "missing.toml")
    result = cli("scene", "check", missing)
    assert result.code == 2
    assert result.err == f"error: {missing}: no such file\n"
