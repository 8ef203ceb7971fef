"""BVH reading and writing: the real CMU files, FK against pybvh, round trips, bad input, CLI."""

from __future__ import annotations

import json
import re
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motiontree.cli import main
from motiontree.errors import InputError
from motiontree.motion import Motion, detect_tpose, format_bvh, parse_bvh, read_bvh, write_bvh
from motiontree.motion.bvh import _euler_deg_to_quat
from motiontree.motion.quat import quat_from_euler
from strategies import bvh_motions

# ------------------------------------------------------------------------------------ helpers


@pytest.fixture(scope="session")
def bvh_paths(shared_data: Path) -> list[Path]:
    paths = sorted((shared_data / "cmu_bvh").glob("*.bvh"))
    assert len(paths) >= 10, "the shared data should hold the CMU BVH files"
    return paths


@pytest.fixture(scope="session")
def motions(bvh_paths: list[Path]) -> dict[str, Motion]:
    return {p.name: read_bvh(p) for p in bvh_paths}


def size_of(motion: Motion) -> float:
    """Largest extent of all joint positions over the take, file units."""
    p = motion.world_positions().reshape(-1, 3)
    return float(np.ptp(p, axis=0).max())


def quat_close(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference between quaternions, ignoring the sign (q and -q are one rotation)."""
    return float(np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)).max(initial=0))


def has_position_channels_below_root(motion: Motion) -> bool:
    return any(
        motion.parents[j] >= 0 and any(c.endswith("position") for c in ch)
        for j, ch in enumerate(motion.channels)
    )


def header_counts(path: Path) -> tuple[int, int, int]:
    """(joints, End Sites, channels) counted straight from the text, independently of the reader."""
    text = path.read_text()
    joints = len(re.findall(r"^\s*(?:ROOT|JOINT)\s", text, flags=re.M))
    ends = len(re.findall(r"^\s*End Site", text, flags=re.M))
    chans = sum(int(n) for n in re.findall(r"CHANNELS\s+(\d+)", text))
    return joints, ends, chans


TINY = """HIERARCHY
ROOT hips
{
\tOFFSET 1 2 3
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT chest
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
\tJOINT leg
\t{
\t\tOFFSET 2 -8 0
\t\tCHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -9 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 10 0 0 2.5 -8 0 0 0 0
1 91 0 0 0 90 0 20 0 2.5 -8 0 0 0 0
2 92 0 45 0 0 0 0 30 3 -7.5 0.5 1e1 -2.5E+1 .5
"""
# Line numbers in TINY (1-based): hierarchy 1-24, MOTION 25, Frames 26, Frame Time 27, data 28-30.


def tiny_lines() -> list[str]:
    return TINY.splitlines()


def join(lines: list[str]) -> str:
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------- the real data files


def test_every_shared_file_loads(bvh_paths: list[Path], motions: dict[str, Motion]) -> None:
    """Every shared BVH loads with the joints, channels and frames its text declares."""
    for path in bvh_paths:
        m = motions[path.name]
        joints, ends, chans = header_counts(path)
        declared = int(re.search(r"Frames:\s*(\d+)", path.read_text()).group(1))
        assert m.n_frames == declared, path.name
        assert int((~m.is_end_site).sum()) == joints and int(m.is_end_site.sum()) == ends
        assert sum(len(c) for c in m.channels) == chans, path.name
        assert m.fps in (30.0, 120.0), path.name
        assert np.all(m.parents[1:] < np.arange(1, m.n_joints)) and m.parents[0] == -1
        assert np.allclose(np.linalg.norm(m.rotations, axis=-1), 1.0)
        assert np.all(np.isfinite(m.translations))
        for j in np.flatnonzero(m.is_end_site):
            assert m.joint_names[j] == m.joint_names[m.parents[j]] + "_End"
            assert m.channels[j] == ()


def test_shared_files_cover_the_formats(bvh_paths: list[Path], motions: dict[str, Motion]) -> None:
    """The data exercises what the reader claims to handle: several rotation orders, position
    channels below the root, CRLF, mixed line ends, tabs, exponents, 30 and 120 fps."""
    orders = {
        "".join(c[0] for c in ch if c.endswith("rotation"))
        for m in motions.values()
        for ch in m.channels
    }
    assert {"ZXY", "ZYX"} <= orders
    assert any(has_position_channels_below_root(m) for m in motions.values())
    raw = [p.read_bytes() for p in bvh_paths]
    assert any(b"\r\n" in r for r in raw) and any(b"\r\n" not in r for r in raw)
    assert any(b"\r\n" in r and re.search(rb"[^\r]\n", r) for r in raw)  # mixed line ends
    assert any(b"\t" in r for r in raw)
    assert any(re.search(rb"\de-\d", r) for r in raw)
    assert {m.fps for m in motions.values()} == {30.0, 120.0}


def test_fk_matches_pybvh(bvh_paths: list[Path], motions: dict[str, Motion]) -> None:
    """World joint positions agree with pybvh's to 1e-6 of the skeleton size.

    pybvh rejects position channels below the root, so those files (Bandai Namco's) are left
    out of this comparison; the test checks that nothing else is left out.
    """
    pybvh = pytest.importorskip("pybvh")
    compared = 0
    for path in bvh_paths:
        m = motions[path.name]
        if has_position_channels_below_root(m):
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pybvh's up-axis guesses
            ref = pybvh.read_bvh_file(path, world_up="+y").node_positions()
        ours = m.world_positions()
        assert ref.shape == ours.shape, path.name
        assert np.abs(ref - ours).max() <= 1e-6 * size_of(m), path.name
        compared += 1
    assert compared == len(bvh_paths) - 1


def test_bone_lengths_constant(motions: dict[str, Motion]) -> None:
    """Every bone keeps its length in every frame, except where position channels animate it
    (only Bandai Namco's hips, which move relative to a floor-level root)."""
    for name, m in motions.items():
        p = m.world_positions()
        size = size_of(m)
        varying = []
        for j in range(1, m.n_joints):
            length = np.linalg.norm(p[:, j] - p[:, m.parents[j]], axis=-1)
            if np.ptp(length) > 1e-9 * size:
                varying.append(m.joint_names[j])
            elif not any(c.endswith("position") for c in m.channels[j]):
                assert np.allclose(length, np.linalg.norm(m.offsets[j]), atol=1e-9), name
        assert varying == (["Hips"] if name.startswith("dataset-1") else []), name


def test_round_trip_real_files(tmp_path: Path, motions: dict[str, Motion]) -> None:
    """read -> write -> read keeps skeleton, channel orders, rotations and positions to 1e-6."""
    for name, m in motions.items():
        out = tmp_path / name
        write_bvh(m, out)
        back = read_bvh(out)
        assert back.joint_names == m.joint_names and back.channels == m.channels, name
        assert np.array_equal(back.parents, m.parents)
        assert np.array_equal(back.is_end_site, m.is_end_site)
        assert back.fps == m.fps
        assert np.abs(back.offsets - m.offsets).max() <= 1e-12
        assert np.abs(back.translations - m.translations).max() <= 1e-6
        assert quat_close(back.rotations, m.rotations) <= 1e-6
        assert np.abs(back.world_positions() - m.world_positions()).max() <= 1e-6 * size_of(m)


@settings(max_examples=80)
@given(bvh_motions())
def test_round_trip_random_motions(m: Motion) -> None:
    """Any motion a BVH file can express survives format -> parse."""
    back = parse_bvh(format_bvh(m))
    assert back.joint_names == m.joint_names
    assert back.channels == m.channels
    assert np.array_equal(back.parents, m.parents)
    assert np.array_equal(back.is_end_site, m.is_end_site)
    assert back.n_frames == m.n_frames
    assert abs(back.fps - m.fps) <= 1e-8 * m.fps
    assert np.allclose(back.offsets, m.offsets, atol=1e-12)
    assert np.abs(back.translations - m.translations).max(initial=0) <= 1e-6
    assert quat_close(back.rotations, m.rotations) <= 1e-6


def test_cmu_tpose_frame(motions: dict[str, Motion], bvh_paths: list[Path]) -> None:
    """Only the MotionBuilder conversion starts with a synthetic T-pose; dropping it leaves the
    2751 frames of the AMC original, and files without one are left whole."""
    found = {name for name, m in motions.items() if detect_tpose(m)}
    assert found == {"01_01_playground_jumps_turn_around_cgspeed_mb.bvh"}
    for path in bvh_paths:
        full = motions[path.name]
        dropped = read_bvh(path, drop_tpose=True)
        if path.name in found:
            assert dropped.n_frames == full.n_frames - 1 == 2751
            assert np.array_equal(dropped.rotations[0], full.rotations[1])
            assert not detect_tpose(dropped)
        else:
            assert dropped.n_frames == full.n_frames


# ------------------------------------------------------------------------ conventions, by hand


def test_position_channels_replace_offsets() -> None:
    """Position channels give the joint's translation in place of its OFFSET (root included)."""
    m = parse_bvh(TINY)
    p = m.world_positions()
    hips, leg = m.joint_index("hips"), m.joint_index("leg")
    assert np.allclose(p[0, hips], [0, 90, 0])  # root OFFSET (1, 2, 3) is not added
    assert np.allclose(p[0, leg] - p[0, hips], [2.5, -8, 0])  # not 2.5 + 2
    assert np.allclose(m.translations[2, leg], [3, -7.5, 0.5])
    assert np.allclose(m.translations[:, m.joint_index("chest")], [0, 10, 0])


def test_euler_orders_and_exponents() -> None:
    """Each joint's channels are applied in its own listed order; exponents parse."""
    m = parse_bvh(TINY)
    expect = quat_from_euler(np.deg2rad(np.array([10.0, -25.0, 0.5])), "XYZ")
    assert quat_close(m.rotations[2, m.joint_index("leg")], expect) <= 1e-12
    expect = quat_from_euler(np.deg2rad(np.array([0.0, 20.0, 0.0])), "ZYX")
    assert quat_close(m.rotations[1, m.joint_index("chest")], expect) <= 1e-12
    expect = quat_from_euler(np.deg2rad(np.array([0.0, 0.0, 90.0])), "ZXY")
    assert quat_close(m.rotations[1, m.joint_index("hips")], expect) <= 1e-12
    expect = quat_from_euler(np.deg2rad(np.array([45.0, 0.0, 0.0])), "ZXY")
    assert quat_close(m.rotations[2, m.joint_index("hips")], expect) <= 1e-12


def test_fast_euler_matches_oracle() -> None:
    """The reader's Euler conversion equals ``quat_from_euler`` for all six orders."""
    rng = np.random.default_rng(3)
    values = rng.uniform(-720.0, 720.0, (40, 9))
    cols = np.array([[0, 1, 2], [6, 7, 8], [3, 4, 5]])
    for order in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"):
        fast = _euler_deg_to_quat(values, cols, order)
        slow = quat_from_euler(np.deg2rad(values[:, cols]), order)
        assert np.abs(fast - slow).max() <= 1e-14


def test_end_sites_and_names() -> None:
    """End Sites are channel-less joints named after their parent."""
    m = parse_bvh(TINY)
    assert m.joint_names == ["hips", "chest", "chest_End", "leg", "leg_End"]
    assert m.is_end_site.tolist() == [False, False, True, False, True]
    assert m.parents.tolist() == [-1, 0, 1, 0, 3]
    assert m.channels[2] == () and np.allclose(m.offsets[2], [0, 5, 0])


@pytest.mark.parametrize(
    "variant",
    [
        lambda t: t.replace("\n", "\r\n"),
        lambda t: t.replace("\n", "\r"),
        lambda t: t.replace("\t", "  "),
        lambda t: t.replace(" ", "\t"),
        lambda t: "\ufeff" + t.replace("\n", "\n\n"),
    ],
    ids=["crlf", "cr", "spaces", "tabs", "bom-blank-lines"],
)
def test_layout_variants_read_the_same(variant) -> None:
    """Line endings, tabs or spaces, blank lines and a BOM do not change what is read."""
    ref = parse_bvh(TINY)
    other = parse_bvh(variant(TINY).encode("utf-8"))
    assert other.joint_names == ref.joint_names
    assert np.array_equal(other.rotations, ref.rotations)
    assert np.array_equal(other.translations, ref.translations)


@pytest.mark.parametrize(
    ("frame_time", "fps"),
    [(".0083333", 120.0), ("0.0333333", 30.0), ("0.04", 25.0), ("0.0417083", 1 / 0.0417083)],
)
def test_fps_snaps_to_whole_rates(frame_time: str, fps: float) -> None:
    """Truncated 1/N frame times read as N fps; a rate like 23.976 fps stays as it is."""
    text = TINY.replace("Frame Time: 0.0333333", f"Frame Time: {frame_time}")
    assert parse_bvh(text).fps == pytest.approx(fps, rel=1e-12)


def test_writer_keeps_channel_orders_and_one_root() -> None:
    """The written file lists every joint's channels in the original order."""
    text = format_bvh(parse_bvh(TINY))
    assert "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" in text
    assert "CHANNELS 3 Zrotation Yrotation Xrotation" in text
    assert "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation" in text
    assert text.count("ROOT ") == 1 and text.count("End Site") == 2


# ---------------------------------------------------------------------------------- bad input


def _edit(line_no: int, new: str | None) -> str:
    lines = tiny_lines()
    if new is None:
        del lines[line_no - 1]
    else:
        lines[line_no - 1] = new
    return join(lines)


MALFORMED = [
    ("truncated mid-line", join(tiny_lines()[:29]) + "2 92 0 45", 30, "expected 15 numbers"),
    ("truncated at a line end", join(tiny_lines()[:29]), 29, "file ends after 2 of 3 frames"),
    ("truncated in hierarchy", join(tiny_lines()[:12]), 12, "file ends inside HIERARCHY"),
    ("short motion line", _edit(29, "1 91 0 0 0 90 0 20 0 2.5 -8 0 0 0"), 29, "got 14"),
    ("long motion line", _edit(28, tiny_lines()[27] + " 7"), 28, "got 16"),
    ("word in motion", _edit(29, tiny_lines()[28].replace("91", "abc")), 29, "not a number"),
    ("nan in motion", _edit(29, tiny_lines()[28].replace("91", "nan")), 29, "not a number"),
    ("word in OFFSET", _edit(8, "\t\tOFFSET 0 ten 0"), 8, "OFFSET needs three numbers"),
    ("short OFFSET", _edit(8, "\t\tOFFSET 0 10"), 8, "OFFSET needs three numbers"),
    ("missing MOTION", join(tiny_lines()[:24]), 24, "missing MOTION"),
    ("missing HIERARCHY", join(tiny_lines()[1:]), 1, "missing HIERARCHY"),
    ("empty file", "", 1, "missing HIERARCHY"),
    ("bad Frames", _edit(26, "Frames: many"), 26, "bad Frames"),
    ("negative Frames", _edit(26, "Frames: -3"), 26, "bad Frames"),
    ("no Frames line", _edit(26, None), 26, "expected 'Frames: N'"),
    ("bad Frame Time", _edit(27, "Frame Time: fast"), 27, "bad Frame Time"),
    ("zero Frame Time", _edit(27, "Frame Time: 0"), 27, "bad Frame Time"),
    ("no Frame Time", _edit(27, None), 27, "expected 'Frame Time"),
    ("extra closing brace", _edit(14, "\t}\n}"), 16, "unbalanced braces"),
    ("missing closing brace", _edit(14, None), 24, "unbalanced braces"),
    ("unknown channel", _edit(9, "\t\tCHANNELS 3 Zrotation Yrotation Wrotation"), 9, "Wrotation"),
    ("channel count", _edit(9, "\t\tCHANNELS 3 Zrotation Yrotation"), 9, "says 3 but lists 2"),
    ("more motion lines", TINY + tiny_lines()[29] + "\n", 31, "more motion lines"),
    ("second root", _edit(24, "}\nROOT x"), 25, "second ROOT"),
]


@pytest.mark.parametrize(
    ("text", "line", "fragment"), [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED]
)
def test_malformed_file_one_line_error(tmp_path: Path, text: str, line: int, fragment: str) -> None:
    """Each kind of damage gives one InputError line naming the file, the line and the problem."""
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_bvh(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert info.value.line == line, msg
    assert msg.startswith(f"{path}:{line}: "), msg
    assert fragment in msg


def test_non_utf8_bytes_name_their_line(tmp_path: Path) -> None:
    """Bytes that are not UTF-8 give an InputError at their line."""
    data = TINY.encode().replace(b"chest", b"ch\xe9st", 1)
    path = tmp_path / "latin1.bvh"
    path.write_bytes(data)
    with pytest.raises(InputError, match=r"latin1\.bvh:6: not UTF-8"):
        read_bvh(path)


def test_missing_file_and_directory(tmp_path: Path) -> None:
    """A missing path or a directory is an InputError, not an OSError."""
    with pytest.raises(InputError, match="no such file"):
        read_bvh(tmp_path / "nope.bvh")
    with pytest.raises(InputError, match="directory"):
        read_bvh(tmp_path)


_NUMBER = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
# Words that are not BVH numbers, though some pass for one with float() or numpy.
WORDS = [b"oops", b"nan", b"inf", b"1e999", b"1_0", b"0x10", b"1.2.3", b"--1", "\u00b2".encode()]


@pytest.fixture(scope="module")
def small_files(bvh_paths: list[Path]) -> list[bytes]:
    """The shared files small enough to corrupt many times over quickly."""
    return [p.read_bytes() for p in bvh_paths if p.stat().st_size < 350_000]


def _motion_start(data: bytes) -> int:
    """Byte offset of the first motion line."""
    i = data.index(b"Frame Time:")
    return data.index(b"\n", i) + 1


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_corrupted_real_files_fail_cleanly(small_files: list[bytes], data: st.DataObject) -> None:
    """Truncating a real file, inserting a random byte, putting a word for a number or dropping
    a number from a motion line gives InputError (with the damaged line where there is one) or
    a clean parse, never another exception."""
    raw = data.draw(st.sampled_from(small_files), label="file")
    kind = data.draw(st.sampled_from(["truncate", "byte", "word", "drop"]), label="kind")
    if kind in ("truncate", "byte"):
        at = data.draw(st.integers(0, len(raw) - 1), label="at")
        if kind == "truncate":
            bad = raw[:at]
        else:
            bad = raw[:at] + bytes([data.draw(st.integers(0, 255), label="byte")]) + raw[at:]
        try:
            parse_bvh(bad, source="cut.bvh")
        except InputError as exc:
            assert exc.path == "cut.bvh" and exc.line is not None
        return
    start = _motion_start(raw)
    numbers = list(_NUMBER.finditer(raw, start if kind == "drop" else 0))
    numbers = [n for n in numbers if raw[n.start() - 1 : n.start()] in (b" ", b"\t", b"")]
    hit = numbers[data.draw(st.integers(0, len(numbers) - 1), label="number")]
    if kind == "word":
        word = data.draw(st.sampled_from(WORDS), label="word")
        bad = raw[: hit.start()] + word + raw[hit.end() :]
    else:
        bad = raw[: hit.start()] + raw[hit.end() :]
    line = raw.count(b"\n", 0, hit.start()) + 1
    with pytest.raises(InputError) as info:
        parse_bvh(bad, source="bad.bvh")
    if hit.start() >= start:
        assert info.value.line == line, str(info.value)


# ------------------------------------------------------------------------------------------ CLI


def run_cli(monkeypatch: pytest.MonkeyPatch, capsys, *args: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["motiontree", *args])
    with pytest.raises(SystemExit) as info:
        main()
    out = capsys.readouterr()
    return int(info.value.code or 0), out.out, out.err


def test_cli_info_json(monkeypatch: pytest.MonkeyPatch, capsys, bvh_paths: list[Path]) -> None:
    """``bvh info --json`` reports the take, its units and its T-pose."""
    path = next(p for p in bvh_paths if p.name.startswith("01_01"))
    code, out, err = run_cli(monkeypatch, capsys, "bvh", "info", str(path), "--json")
    assert code == 0, err
    s = json.loads(out)
    assert s["frames"] == 2752 and s["fps"] == 120.0 and s["joints"] == 31
    assert s["duration_s"] == pytest.approx(2752 / 120)
    assert s["units"] == "cmu" and s["scale_m_per_unit"] == pytest.approx(0.0254 / 0.45)
    assert 1.5 <= s["height_m"] <= 2.0
    assert s["rotation_orders"] == {"ZYX": 31}
    assert s["tpose_first_frame"] is True


def test_cli_info_table(monkeypatch: pytest.MonkeyPatch, capsys, bvh_paths: list[Path]) -> None:
    """The table form names the units and the height."""
    path = next(p for p in bvh_paths if p.name.startswith("dataset-1"))
    code, out, _ = run_cli(monkeypatch, capsys, "bvh", "info", str(path))
    assert code == 0
    assert "centimetres" in out and "ZXY" in out and "non-root" in out


def test_cli_bad_file(monkeypatch: pytest.MonkeyPatch, capsys, tmp_path: Path) -> None:
    """A malformed file prints ``error: FILE:LINE: ...`` on one line and exits with 2."""
    path = tmp_path / "bad.bvh"
    path.write_text(_edit(29, "1 91 0"))
    code, out, err = run_cli(monkeypatch, capsys, "bvh", "info", str(path))
    assert code == 2 and out == ""
    assert err == f"error: {path}:29: expected 15 numbers (one per channel), got 3\n"


def test_cli_missing_file(monkeypatch: pytest.MonkeyPatch, capsys, tmp_path: Path) -> None:
    """A missing file is one error line and exit code 2."""
    code, _, err = run_cli(monkeypatch, capsys, "bvh", "info", str(tmp_path / "none.bvh"))
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and "no such file" in err
