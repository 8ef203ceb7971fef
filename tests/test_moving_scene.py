"""Moving boxes in scenes (motiontree.scene.moving): paths, the TOML syntax and its errors,
validation, the built-in ``doors`` scene, ``scene check/show/export``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from motiontree.errors import InputError
from motiontree.scene import builtin_scene, load_scene, parse_toml_scene, scene_to_toml
from motiontree.scene.model import validate_scene
from motiontree.scene.moving import (
    MovingBoxes,
    moving_boxes_at,
    moving_positions,
    path_boxes,
)
from strategies import moving_paths

DOCS = Path(__file__).resolve().parents[1] / "docs" / "FORMATS.md"

HEAD = """\
[scene]
bounds = [0.0, 0.0, 10.0, 10.0]

[start]
x = 1.0
z = 1.0

[goal]
x = 9.0
z = 9.0
"""

CART = """
[[moving_box]]
kind = "cart"
size = [1.0, 1.0, 0.5]
mode = "ping-pong"
times = [0.0, 4.0]
min = [[2.0, 0.0, 5.0], [7.0, 0.0, 5.0]]
"""


def _write(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


# --------------------------------------------------------------------------- paths


def test_loop_and_ping_pong_positions_by_hand():
    """Loop jumps back to the first key after the span; ping-pong runs the keys backward; times
    before the first key repeat the same way; one key stands still."""
    mv = MovingBoxes.from_paths([
        ((1.0, 1.0, 1.0), [1.0, 3.0], [(0.0, 0.0, 0.0), (4.0, 0.0, 2.0)], "loop"),
        ((1.0, 1.0, 1.0), [1.0, 3.0], [(0.0, 0.0, 0.0), (4.0, 0.0, 2.0)], "ping-pong"),
        ((2.0, 1.0, 1.0), [5.0], [(3.0, 0.5, 3.0)], "loop"),
    ])
    t = np.array([1.0, 2.0, 2.5, 3.5, 4.0, 0.0, -1.0])
    p = moving_positions(mv, t)
    np.testing.assert_allclose(p[:, 0, 0], [0.0, 2.0, 3.0, 1.0, 2.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(p[:, 1, 0], [0.0, 2.0, 3.0, 3.0, 2.0, 2.0, 4.0], atol=1e-12)
    np.testing.assert_allclose(p[:, 0, 2], 0.5 * p[:, 0, 0], atol=1e-12)
    np.testing.assert_array_equal(p[:, 2], np.tile([3.0, 0.5, 3.0], (len(t), 1)))
    boxes = moving_boxes_at(mv, 2.0)
    np.testing.assert_allclose(boxes[2], [3.0, 0.5, 3.0, 5.0, 1.5, 4.0])
    assert mv.period_s(0) == 2.0 and mv.period_s(1) == 4.0 and mv.period_s(2) == 0.0


@given(moving_paths(lattice=False), st.floats(-50.0, 50.0, allow_nan=False))
def test_paths_are_periodic_and_stay_in_their_path_box(mv, t):
    """A path is where it was one period earlier (to rounding; away from a loop's jump back to
    its first key), and always inside its path box; a ping-pong path is symmetric about its
    last key."""
    pb = path_boxes(mv)
    p = moving_positions(mv, np.array([t]))[0]
    assert np.all(p >= pb[:, :3]) and np.all(p + mv.size <= pb[:, 3:])
    for m in range(mv.n_boxes):
        period = mv.period_s(m)
        phase = (t - mv.keys(m)[0][0]) % period if period > 0 else 0.5
        if mv.mode[m] == 0 and min(phase, period - phase) < 1e-6:
            continue
        later = moving_positions(mv.subset([m]), np.array([t + period]))[0, 0]
        np.testing.assert_allclose(later, p[m], atol=1e-6)
        if mv.mode[m] == 1 and period > 0:
            last = mv.keys(m)[0][-1]
            a = moving_positions(mv.subset([m]), np.array([last - 0.3, last + 0.3]))[:, 0]
            np.testing.assert_allclose(a[0], a[1], atol=1e-6)


@given(moving_paths(lattice=False))
def test_keys_are_visited(mv):
    """At each key's time the box's corner is at that key (to rounding); a loop's last key is
    where it is just before jumping back to the first."""
    for m in range(mv.n_boxes):
        times, mins = mv.keys(m)
        if mv.mode[m] == 0 and len(times) > 1:
            times = np.append(times[:-1], times[-1] - 1e-9)
        got = moving_positions(mv.subset([m]), times)[:, 0]
        np.testing.assert_allclose(got, mins, atol=1e-6)


def test_malformed_arrays_are_refused():
    """Shapes that do not fit together raise ValueError."""
    with pytest.raises(ValueError, match="key_start"):
        MovingBoxes(np.ones((1, 3)), [0, 0], np.zeros(0), np.zeros((0, 3)), [0])
    with pytest.raises(ValueError, match="keys expected"):
        MovingBoxes(np.ones((1, 3)), [0, 2], np.zeros(1), np.zeros((2, 3)), [0])
    with pytest.raises(ValueError, match="mode"):
        MovingBoxes(np.ones((1, 3)), [0, 1], np.zeros(1), np.zeros((1, 3)), [2])


# --------------------------------------------------------------------------- TOML


def test_toml_moving_box_is_read_with_its_line(tmp_path):
    """A [[moving_box]] table becomes one moving box with its size, keys, mode and kind."""
    s = load_scene(_write(tmp_path, "cart.toml", HEAD + CART))
    mv = s.moving
    assert mv.n_boxes == 1 and mv.kinds == ("cart",) and mv.mode.tolist() == [1]
    np.testing.assert_array_equal(mv.size, [[1.0, 1.0, 0.5]])
    np.testing.assert_array_equal(mv.key_time, [0.0, 4.0])
    np.testing.assert_array_equal(mv.key_min, [[2.0, 0.0, 5.0], [7.0, 0.0, 5.0]])
    assert s.lines.moving == (HEAD.count("\n") + 2,)
    assert s.n_boxes == 0


def test_static_scenes_have_no_moving_boxes():
    """Static scenes are unchanged: no moving boxes, the same JSON plus an empty list."""
    s = builtin_scene("maze")
    assert s.moving.n_boxes == 0 and s.to_json_dict()["moving"] == []
    assert "moving_box" not in scene_to_toml(s)


def test_toml_round_trip_keeps_moving_boxes():
    """scene_to_toml then parse gives back the same moving boxes, bit for bit."""
    s = builtin_scene("doors")
    back = parse_toml_scene(scene_to_toml(s), "back.toml")
    for name in ("size", "key_start", "key_time", "key_min", "mode"):
        np.testing.assert_array_equal(getattr(back.moving, name), getattr(s.moving, name))
    assert back.moving.kinds == s.moving.kinds


BAD_TOML = [
    ('size = [1.0, 1.0]', "[moving_box]: size must be a list of 3 numbers"),
    ('times = []', "[moving_box]: times must be a non-empty list of numbers"),
    ('times = [0.0, "a"]', "[moving_box]: times must be a non-empty list of numbers"),
    ('min = [[2.0, 0.0, 5.0]]', "[moving_box]: min must be a list of 2 [x, y, z] points"),
    ('min = [[2.0, 0.0], [7.0, 0.0, 5.0]]', "[moving_box]: min must be a list of 2"),
    ('mode = "bounce"', "[moving_box]: mode must be one of loop, ping-pong, got 'bounce'"),
    ('speed = 2.0', "[moving_box]: unknown key 'speed'"),
]


@pytest.mark.parametrize(("line", "message"), BAD_TOML)
def test_toml_moving_box_errors_name_file_and_line(tmp_path, line, message):
    """Each malformed moving-box key is one InputError naming the file and the table's line."""
    key = line.split(" = ")[0]
    body = "\n".join(r for r in CART.splitlines() if not r.startswith(key + " ="))
    path = _write(tmp_path, "bad.toml", HEAD + body + "\n" + line + "\n")
    with pytest.raises(InputError) as err:
        parse_toml_scene(Path(path).read_text(), path)
    assert str(err.value).startswith(f"{path}:{HEAD.count(chr(10)) + 2}: {message}")


def test_toml_missing_times_is_an_error(tmp_path):
    """A moving box without times is refused at its line."""
    body = "\n".join(r for r in CART.splitlines() if not r.startswith("times"))
    path = _write(tmp_path, "bad.toml", HEAD + body)
    with pytest.raises(InputError, match=re.escape(f"{path}:12: [moving_box]: missing 'times'")):
        load_scene(path)


PROBLEMS = [
    (CART.replace("[1.0, 1.0, 0.5]", "[1.0, 0.0, 0.5]"),
     "moving box 0 (cart) has size y 0, which must be > 0"),
    (CART.replace("[0.0, 4.0]", "[4.0, 4.0]"),
     "moving box 0 (cart): key times must increase, but time 1 (4 s) is not after time 0 (4 s)"),
    (CART.replace("[0.0, 4.0]", "[0.0, nan]"),
     "moving box 0 (cart) has a size, time or position that is not a finite number"),
    (CART.replace("0.0, 5.0]", "-3.0, 5.0]"),
     "moving box 0 (cart) is below the ground at every key"),
    (CART.replace("[2.0, 0.0, 5.0]", "[0.5, 0.0, 0.5]"),
     "start (1, 1) collides at time 0 with moving box 0 (cart, line 12) for a standing person"),
]


@pytest.mark.parametrize(("text", "message"), PROBLEMS)
def test_validation_reports_bad_paths_at_their_line(tmp_path, text, message):
    """Bad values are validation problems 'FILE:LINE: ...' (exit 2 through the CLI)."""
    path = _write(tmp_path, "p.toml", HEAD + text)
    s = load_scene(path, check=False)
    problems = validate_scene(s)
    line = 12 if "start" not in message else 4
    assert f"{path}:{line}: {message}" in problems, problems


def test_documented_moving_box_example_loads():
    """The moving-box example of docs/FORMATS.md is a valid scene with the boxes it describes."""
    text = DOCS.read_text(encoding="utf-8")
    block = re.search(r"### Moving boxes.*?```toml\n(.*?)```", text, re.S)
    assert block is not None
    s = parse_toml_scene(HEAD + block.group(1), "doc.toml")
    assert validate_scene(s) == []
    assert s.moving.n_boxes == 2 and set(s.moving.mode.tolist()) == {0, 1}


# --------------------------------------------------------------------------- built-in doors


def test_doors_door_shuts_and_cart_crosses_the_corridor():
    """The door closes the first opening for a while each period and is fully open at other
    times; the cart passes across the corridor's mouth in the middle hall."""
    s = builtin_scene("doors")
    assert s.moving.kinds == ("door", "cart")
    assert validate_scene(s) == []
    t = np.arange(0.0, 30.0, 0.1)
    door = moving_positions(s.moving, t)[:, 0]
    gap = (9.0, 11.0)  # the opening in the wall at rows 3, x in [9, 11]
    shut = np.isclose(door[:, 0], gap[0])
    opened = door[:, 0] >= gap[1] - 1e-9
    assert shut.any() and opened.any() and 0.2 < shut.mean() < 0.5
    cart = moving_boxes_at(s.moving, 3.0)[1]
    assert 7.0 <= cart[0] and cart[3] <= 9.0  # over the corridor, x in [7, 9]
    assert 8.0 <= cart[2] and cart[5] <= 10.0  # inside the middle hall (z in [8, 10])


def test_doors_scales_with_the_cell():
    """A larger cell scales the moving boxes' x and z with the maze, not their heights."""
    a, b = builtin_scene("doors"), builtin_scene("doors", cell_m=2.0)
    np.testing.assert_allclose(b.moving.key_min[:, [0, 2]], 2.0 * a.moving.key_min[:, [0, 2]])
    np.testing.assert_array_equal(b.moving.size[:, 1], a.moving.size[:, 1])


# --------------------------------------------------------------------------- CLI


def test_cli_check_and_show_report_moving_boxes(cli):
    """'scene check' counts the moving boxes; 'scene show' lists them and marks them 'M'."""
    result = cli("scene", "check", "builtin:doors")
    assert result.code == 0 and "2 moving boxes" in result.out
    out = cli("scene", "show", "builtin:doors").out
    for word in ("Moving boxes (2)", "door", "cart", "ping-pong", "period", "14.40"):
        assert word in out
    assert "#########..MM#######" in out


def test_cli_export_keeps_moving_boxes(tmp_path, cli):
    """JSON and TOML export carry the moving boxes; ASCII refuses them in one line, exit 2."""
    data = json.loads(cli("scene", "export", "builtin:doors", "--json").out)
    assert [m["kind"] for m in data["moving"]] == ["door", "cart"]
    assert data["moving"][0]["times"] == [0.0, 4.0, 5.5, 7.5]
    out = tmp_path / "doors.toml"
    assert cli("scene", "export", "builtin:doors", "--toml", "-o", str(out)).code == 0
    assert load_scene(str(out)).moving.n_boxes == 2
    result = cli("scene", "export", "builtin:doors", "--ascii")
    assert result.code == 2
    assert result.err == ("error: builtin:doors: an ASCII maze cannot hold the scene's 2 moving "
                          "boxes (use --toml or --json)\n")
