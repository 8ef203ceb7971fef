"""Outputs of the commands that write several files: nothing replaced without --force, only
regular files ever replaced, and nothing half-written when a command fails."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from motiontree.errors import InputError
from motiontree.experiments.common import check_outputs, write_config
from motiontree.experiments.tree_size import write_rows
from motiontree.io import copy_atomic, replacing


def _snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every entry below ``folder``: file bytes, None for a folder."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


def _one_error(r, *parts: str) -> None:
    assert r.code == 2, (r.out, r.err)
    lines = r.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.err
    for p in parts:
        assert p in lines[0], lines[0]


# ------------------------------------------------------------------------- library commands


@pytest.mark.parametrize("command,suffix", [("export", ".bvh"), ("render", ".png")])
def test_library_outputs_need_force_and_are_all_or_nothing(tmp_path: Path, cli, command,
                                                           suffix) -> None:
    """An existing file of the same name: exit 2 and the folder unchanged; with --force it
    is replaced. A folder where one of the files would go: one line, even with --force, and
    none of the other files is written."""
    args = ["library", command, str(tmp_path), "--clip", "walk", "--clip", "idle"]
    if command == "render":
        args += ["--frames", "2"]
    (tmp_path / f"walk{suffix}").write_bytes(b"mine")
    before = _snapshot(tmp_path)
    _one_error(cli(*args), "walk", "use --force")
    assert _snapshot(tmp_path) == before
    r = cli(*args, "--force")
    assert r.code == 0, r.err
    assert (tmp_path / f"walk{suffix}").read_bytes() != b"mine"
    assert (tmp_path / f"idle{suffix}").is_file()
    sub = tmp_path / "again"
    sub.mkdir()
    (sub / f"idle{suffix}").mkdir()
    _one_error(cli("library", command, str(sub), "--clip", "walk", "--clip", "idle", "--force"),
               f"idle{suffix}", "only a regular file is ever replaced")
    assert _snapshot(sub) == {f"idle{suffix}": None}


def test_library_export_below_a_file_is_one_line(tmp_path: Path, cli) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    _one_error(cli("library", "export", str(f / "bvh"), "--clip", "walk"), "is a file")
    _one_error(cli("library", "export", str(f), "--clip", "walk"), "is not a folder")
    assert f.read_text() == "x"


# ------------------------------------------------------------------------------ experiments


def test_check_outputs_refuses_folders_and_devices_even_with_force(tmp_path: Path) -> None:
    (tmp_path / "tree_size.json").mkdir()
    (tmp_path / "tree_size.csv").write_text("old")
    names = ("tree_size.csv", "tree_size.json", "tree_size.png")
    with pytest.raises(InputError, match="already holds tree_size.csv, tree_size.json"):
        check_outputs(tmp_path, names, force=False)
    with pytest.raises(InputError, match="tree_size.json: is a directory"):
        check_outputs(tmp_path, names, force=True)
    (tmp_path / "tree_size.png").symlink_to("/dev/null")
    (tmp_path / "tree_size.json").rmdir()
    with pytest.raises(InputError, match="symbolic link"):
        check_outputs(tmp_path, names, force=True)
    with pytest.raises(InputError, match="is a file"):
        check_outputs(tmp_path / "tree_size.csv" / "sub", names, force=True)
    assert (tmp_path / "tree_size.csv").read_text() == "old"


def test_tree_size_with_a_folder_among_its_outputs_stops_before_writing(tmp_path: Path,
                                                                        cli) -> None:
    """The case of the issue: with --force, when one output is a folder, nothing else is
    overwritten first (it stops before the experiment runs)."""
    out = tmp_path / "ts"
    out.mkdir()
    (out / "tree_size.csv").write_text("earlier rows")
    (out / "tree_size.json").mkdir()
    before = _snapshot(out)
    _one_error(cli("experiment", "tree-size", "--out", str(out), "--force"),
               "tree_size.json", "only a regular file")
    assert _snapshot(out) == before
    _one_error(cli("experiment", "tree-size", "--out", str(out)), "use --force")
    assert _snapshot(out) == before


def test_record_stats_refuses_to_replace_without_force(tmp_path: Path, cli) -> None:
    out = tmp_path / "stats.json"
    out.write_text("{}")
    _one_error(cli("experiment", "record-stats", "--autopilot", "1", "--out", str(out)),
               "stats.json", "use --force")
    assert out.read_text() == "{}"
    (tmp_path / "stats.config.json").mkdir()
    _one_error(cli("experiment", "record-stats", "--autopilot", "1", "--out", str(out),
                   "--force"), "stats.config.json", "only a regular file")
    assert out.read_text() == "{}"
    _one_error(cli("experiment", "record-stats", "--autopilot", "1", "--out", str(tmp_path)),
               "is a folder")


def test_experiment_writers_are_atomic(tmp_path: Path) -> None:
    """The CSV and JSON writers replace a regular file whole and refuse anything else,
    leaving no temporary file; a copy refuses a device."""
    p = tmp_path / "rows.csv"
    write_rows(p, [{"a": 1.5, "b": "x"}], ("a", "b"))
    assert p.read_text(encoding="utf-8") == "a,b\n1.5,x\n"
    write_rows(p, [{"a": 2.0, "b": "y"}], ("a", "b"))
    assert p.read_text(encoding="utf-8") == "a,b\n2.0,y\n"
    os.mkfifo(tmp_path / "fifo.csv")
    with pytest.raises(InputError, match="is a FIFO"):
        write_rows(tmp_path / "fifo.csv", [{"a": 1.0}], ("a",))
    (tmp_path / "cfg.json").mkdir()
    with pytest.raises(InputError, match="is a directory"):
        write_config(tmp_path / "cfg.json", {"x": 1})
    with pytest.raises(InputError, match="character device"):
        copy_atomic(p, "/dev/full", force=True)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["cfg.json", "fifo.csv", "rows.csv"]


def test_a_failed_figure_leaves_no_partial_file(tmp_path: Path, monkeypatch) -> None:
    """A PNG whose encoding fails part-way leaves the earlier figure as it was."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from motiontree.experiments import figures

    out = tmp_path / "fig.png"
    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot(np.arange(3))
    figures._save(fig, out)
    first = out.read_bytes()
    assert first[:8] == b"\x89PNG\r\n\x1a\n"

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(InputError, match="No space left on device"):
        figures._save(fig, out)
    assert out.read_bytes() == first
    assert [q.name for q in tmp_path.iterdir()] == ["fig.png"]


def test_replacing_keeps_the_suffix_for_writers_that_pick_the_format(tmp_path: Path) -> None:
    target = tmp_path / "demo.mp4"
    with replacing([target], force=False, keep_suffix=True) as (tmp,):
        assert tmp.suffix == ".mp4" and tmp.parent == tmp_path and tmp != target
        tmp.write_bytes(b"video")
    assert target.read_bytes() == b"video"


# ------------------------------------------------------------------------------------ play


def test_play_frame_log_and_record_dir_are_checked_before_a_window(tmp_path: Path,
                                                                   cli) -> None:
    """An existing --frame-log without --force, a folder as --frame-log and a file as
    --record-dir are one-line errors, whether or not a display is there."""
    log = tmp_path / "frames.csv"
    log.write_text("mine")
    _one_error(cli("play", "--frame-log", str(log)), "frames.csv", "--force")
    _one_error(cli("play", "--frame-log", str(tmp_path), "--force"), "only a regular file")
    _one_error(cli("play", "--record-dir", str(log)), "--record-dir is not a folder")
    _one_error(cli("play", "--seconds", "-1"), "--seconds")
    assert log.read_text() == "mine"


def test_demo_out_that_is_a_folder_is_one_line(tmp_path: Path, cli) -> None:
    _one_error(cli("demo", "--out", str(tmp_path), "--force"), "only a regular file")


def test_recorded_command_logs_are_written_whole(tmp_path: Path, monkeypatch) -> None:
    """R in the viewer: the log reserved when recording starts is replaced, when it stops,
    by the complete file; a write that fails part-way leaves the reserved (empty) file and
    no partial log or temporary file."""
    from motiontree.control import CommandRecord, read_commands
    from motiontree.viewer.session import Session

    s = Session("builtin:maze", tests_per_frame=50, record_dir=tmp_path / "logs")

    def record(frames: int) -> Path:
        path = s.toggle_recording()
        assert path is not None and path.exists()
        s.press("Up")
        for _ in range(frames):
            s.tick(1 / 30)
        return path

    path = record(20)
    assert s.toggle_recording() == path
    assert [r.frame for r in read_commands(path)] == list(range(20))

    second = record(10)
    written = []
    to_json = CommandRecord.to_json

    def failing(self: CommandRecord) -> str:
        if len(written) == 5:
            raise OSError(28, "No space left on device")
        written.append(self.frame)
        return to_json(self)

    monkeypatch.setattr(CommandRecord, "to_json", failing)
    with pytest.raises(InputError, match="No space left on device"):
        s.toggle_recording()
    assert second.read_text(encoding="utf-8") == ""
    assert sorted(q.name for q in (tmp_path / "logs").iterdir()) == sorted([path.name,
                                                                            second.name])
