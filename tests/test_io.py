"""motiontree.io: the regular-file check, the finite-float check, the stated limits and the
atomic writer every command uses."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from motiontree.control.autopilot import Autopilot
from motiontree.errors import InputError
from motiontree.io import (
    LIMITS,
    check_float,
    check_regular_file,
    parse_json,
    parse_toml,
    parse_whole,
    quote,
    read_text,
    replacing,
    write_atomic,
)
from motiontree.motion.bvh import parse_bvh
from motiontree.scene.formats import parse_ascii_maze


def test_regular_file_check_refuses_fifos_folders_and_devices_without_opening(
        tmp_path: Path) -> None:
    """A FIFO (which would block), a folder and /dev/zero are each refused by name."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="pipe: is a FIFO, not a BVH file"):
        check_regular_file(fifo, "BVH file")
    with pytest.raises(InputError, match="is a directory, not a text file"):
        read_text(tmp_path)
    with pytest.raises(InputError, match="is a character device"):
        read_text("/dev/zero")
    with pytest.raises(InputError, match="no such command log"):
        read_text(tmp_path / "gone", "command log")


def test_read_text_states_the_size_and_line_limits(tmp_path: Path) -> None:
    """A file over the byte limit or the line limit is refused with the limit in the message."""
    p = tmp_path / "big.txt"
    p.write_bytes(b"x" * 2048)
    with pytest.raises(InputError, match="is 2048 bytes, larger than the limit of 1024 bytes"):
        read_text(p, max_bytes=1024)
    p.write_bytes(b"\n" * (LIMITS.max_lines + 1))
    with pytest.raises(InputError, match=f"more than the limit of {LIMITS.max_lines}"):
        read_text(p)


@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(),
                 st.booleans(), st.text(max_size=5)))
def test_check_float_accepts_exactly_finite_numbers_in_range(value: object) -> None:
    """check_float returns the value for a finite number in [lo, hi] and raises otherwise."""
    lo, hi = -10.0, 1e6
    ok = (not isinstance(value, bool) and isinstance(value, int | float)
          and -10 <= value <= 1e6 and not (isinstance(value, float) and math.isnan(value)))
    if ok:
        assert check_float(value, "x", lo, hi) == float(value)  # type: ignore[arg-type]
    else:
        with pytest.raises(InputError, match=r"x must be a (finite )?number"):
            check_float(value, "x", lo, hi)


def test_check_float_open_lower_bound_and_huge_integers() -> None:
    """``lo_open`` refuses the bound itself; a 400-digit integer is refused, not overflowed."""
    assert check_float(0.5, "c", 0.0, 1.0, lo_open=True) == 0.5
    with pytest.raises(InputError, match=r"in \(0, 1\]"):
        check_float(0, "c", 0.0, 1.0, lo_open=True)
    with pytest.raises(InputError, match="c must be a finite number"):
        check_float(10**400, "c", 0.0, 1.0)


def test_parse_whole_refuses_huge_digit_strings_without_converting() -> None:
    """``10**100`` and 5,000 digits are refused with the limit; leading zeros are fine."""
    assert parse_whole("007", "n", 10) == 7
    with pytest.raises(InputError, match="more than the limit of 1000"):
        parse_whole("1" + "0" * 100, "n", 1000)
    with pytest.raises(InputError, match="more than the limit"):
        parse_whole("9" * 5000, "n", 1000)
    with pytest.raises(InputError, match="must be a whole number"):
        parse_whole("-1", "n", 1000)


def test_quote_cuts_long_tokens() -> None:
    """A long token is cut to the limit and its length said; a short one is its repr."""
    assert quote("abc") == "'abc'"
    q = quote("x" * 50_000_000)
    assert len(q) < 100 and "50000000 characters" in q


def test_deep_nesting_is_one_error() -> None:
    """TOML and JSON nested far too deep are one InputError each, not a RecursionError."""
    with pytest.raises(InputError, match="nested too deeply"):
        parse_toml("x = " + "[" * 10_000 + "]" * 10_000, "s.toml")
    with pytest.raises(InputError, match="nested too deeply"):
        parse_json("[" * 100_000 + "]" * 100_000, "c.jsonl", 1)
    with pytest.raises(InputError, match="not valid JSON"):
        parse_json('{"t": NaN}', "c.jsonl", 1)


def test_toml_syntax_error_at_the_end_has_the_last_line() -> None:
    """An unclosed string at the end of a document is reported at its last line."""
    with pytest.raises(InputError) as exc:
        parse_toml('a = 1\nb = "open', "s.toml")
    assert exc.value.line == 2


def test_write_atomic_replaces_only_regular_files(tmp_path: Path) -> None:
    """Without force an existing file is kept; with it a regular file is replaced; a
    folder, a device node and a symbolic link never are."""
    p = tmp_path / "a.txt"
    write_atomic(p, "one\n")
    with pytest.raises(InputError, match="exists; pass --force"):
        write_atomic(p, "two\n")
    write_atomic(p, "two\n", force=True)
    assert p.read_text() == "two\n"
    (tmp_path / "d").mkdir()
    with pytest.raises(InputError, match="is a directory; only a regular file"):
        write_atomic(tmp_path / "d", "x", force=True)
    link = tmp_path / "full"
    link.symlink_to("/dev/full")
    with pytest.raises(InputError, match="symbolic link"):
        write_atomic(link, "x", force=True)
    with pytest.raises(InputError, match="is a character device"):
        write_atomic("/dev/full", "x", force=True)
    with pytest.raises(InputError, match="cannot write: a folder on the way is a file"):
        write_atomic(p / "below.txt", "x")
    assert sorted(q.name for q in tmp_path.iterdir()) == ["a.txt", "d", "full"]


def test_replacing_writes_all_or_nothing(tmp_path: Path) -> None:
    """A failure while writing the second of two files leaves both old files and no
    temporary file; one of the targets being a folder stops before anything is written."""
    a, b = tmp_path / "a", tmp_path / "b"
    a.write_text("old a")
    b.write_text("old b")
    with pytest.raises(InputError, match="cannot write: boom"):
        with replacing([a, b], force=True) as (ta, tb):
            ta.write_text("new a")
            raise OSError(28, "boom")
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b"]
    b.unlink()
    b.mkdir()
    with pytest.raises(InputError, match="b: is a directory"):
        with replacing([a, b], force=True) as (ta, _):
            ta.write_text("new a")
    assert a.read_text() == "old a"


def test_bvh_frames_header_is_checked_against_the_lines_present() -> None:
    """'Frames: 1000' with two lines of data is refused before anything is sized from it,
    as is a count over the limit; a Frame Time or an OFFSET of 1e300 is out of range."""
    head, _, rest = _BVH.partition("Frames: 2")
    with pytest.raises(InputError, match=r"f.bvh:8: 'Frames: 1000' but the file has only 3"):
        parse_bvh(head + "Frames: 1000" + rest, "f.bvh")
    with pytest.raises(InputError, match=r"f.bvh:8: Frames: is '10000000', more than the limit"):
        parse_bvh(head + "Frames: 10000000" + rest, "f.bvh")
    with pytest.raises(InputError, match=r"bad Frame Time: '1e300' \(need 0.0001 to 1 seconds"):
        parse_bvh(_BVH.replace("0.0333", "1e300"), "f.bvh")
    with pytest.raises(InputError, match="OFFSET values must be within"):
        parse_bvh(_BVH.replace("OFFSET 0 0 0", "OFFSET 0 1e300 0"), "f.bvh")
    with pytest.raises(InputError, match="f.bvh:10: a value is out of range"):
        parse_bvh(_BVH.replace("1 2 3", "1e308 2 3"), "f.bvh")


_BVH = """HIERARCHY
ROOT hips
{
OFFSET 0 0 0
CHANNELS 3 Xposition Yposition Zposition
}
MOTION
Frames: 2
Frame Time: 0.0333
1 2 3
1 2 3
"""


def test_maze_cell_and_grid_limits_are_stated() -> None:
    """A maze cell of 1e6 m is out of range; 300 cells of 10 m are a floor over the limit."""
    with pytest.raises(InputError, match=r"m.txt:1: cell must be a finite number in \[0.01, 100\]"):
        parse_ascii_maze("# cell: 1e6\n#SG#\n", "m.txt")
    with pytest.raises(InputError, match="the floor is 3000 m across"):
        parse_ascii_maze("# cell: 10\nS" + "." * 298 + "G\n", "m.txt")


def test_autopilot_plans_a_walled_in_goal_once() -> None:
    """With the goal walled in, the autopilot knows it is unreachable after one plan and does
    not plan again every frame."""
    scene = parse_ascii_maze("#########\n#S......#\n#...###.#\n#...#G#.#\n#...###.#\n"
                             "#########\n", "walled.txt")
    pilot = Autopilot(scene)
    assert not pilot.reachable
    for k in range(50):
        pilot.decide(k / 30.0, np.array([1.5 + 0.05 * k, 2.25]), 0.0)
    assert pilot.replans == 1


def test_run_says_when_the_goal_is_walled_in(tmp_path: Path, cli) -> None:
    """A run toward a walled-in goal ends, notes it on stderr and records it in the summary."""
    maze = tmp_path / "walled.txt"
    maze.write_text("#########\n#S......#\n#...###.#\n#...#G#.#\n#...###.#\n#########\n")
    result = cli("run", "--scene", str(maze), "--autopilot", "--seconds", "1",
                 "--budget-tests", "10", "--out", str(tmp_path / "out"))
    assert result.code == 0, result.err
    assert "found no way to the goal" in result.err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["autopilot_goal_reachable"] is False and summary["autopilot_replans"] == 1
