"""Headless runs and ``motiontree run``: safety, replay, camera switching, files and errors."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from motiontree.cli import main
from motiontree.control import (
    TRAJECTORY_COLUMNS,
    BudgetSpec,
    CommandRecord,
    keys_to_command,
    read_commands,
    read_trajectory,
    run_headless,
    trajectory_collisions,
)
from motiontree.control.cameras import region_depth
from motiontree.errors import InputError
from motiontree.graph import load_graph
from motiontree.scene import Camera, Scene, load_scene
from strategies import key_sequences, room_scenes

GRAPH = load_graph("builtin:default")


def _rows_colliding(traj: dict[str, np.ndarray], boxes: np.ndarray, bounds: np.ndarray) -> list:
    """Rows whose avatar box shares volume with a box or leaves the floor (plain loops)."""
    bad = []
    for i in range(len(traj["frame"])):
        lo = [traj[f"aabb_min_{a}"][i] for a in "xyz"]
        hi = [traj[f"aabb_max_{a}"][i] for a in "xyz"]
        if lo[0] < bounds[0] or lo[2] < bounds[1] or hi[0] > bounds[2] or hi[2] > bounds[3]:
            bad.append((i, "bounds"))
        for b in boxes:
            if all(lo[k] < b[k + 3] and b[k] < hi[k] for k in range(3)):
                bad.append((i, tuple(b)))
    return bad


def _records(segments, dt: float = 1 / 30) -> list[CommandRecord]:
    out, k = [], 0
    for frames, keys in segments:
        cmd = keys_to_command(keys)
        for _ in range(frames):
            out.append(CommandRecord(k, k * dt, (float(cmd[0]), float(cmd[1])), keys, ""))
            k += 1
    return out


@settings(max_examples=15, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(room_scenes(), key_sequences(), st.sampled_from([(0, 200), (1, 200), (1, 0), (2, 40)]))
def test_no_executed_frame_overlaps_an_obstacle(scene, segments, strategy_budget):
    """Whatever the room and the keys, no trajectory row's avatar box overlaps a box or
    leaves the floor (checked from the rows alone)."""
    strategy, tests = strategy_budget
    try:
        result = run_headless(scene, GRAPH, strategy, BudgetSpec(tests=tests),
                              commands=_records(segments), seconds=8.0, stop_at_goal=False)
    except InputError as exc:  # a start where no clip fits is the scene's problem, not a run's
        assert "no clip can start" in str(exc)
        assume(False)
    assert _rows_colliding(result.trajectory, scene.boxes, scene.bounds) == []
    assert result.summary["collisions"] == 0 and result.summary["out_of_bounds"] == 0


def _run_cli(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["motiontree", *args])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


_RUN = ["run", "--scene", "builtin:obstacles", "--budget-tests", "200", "--seconds", "6"]


def test_cli_run_writes_trajectory_commands_and_summary(tmp_path, monkeypatch, capsys):
    """'motiontree run --autopilot' writes the three files with the promised fields."""
    code, out, err = _run_cli(monkeypatch, capsys, *_RUN, "--autopilot", "--out", str(tmp_path))
    assert code == 0, err
    traj = read_trajectory(tmp_path / "trajectory.csv")
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == TRAJECTORY_COLUMNS
    assert len(traj["frame"]) == 181 and traj["t"][-1] == pytest.approx(6.0)
    assert np.array_equal(traj["frame"], np.arange(181))
    recs = read_commands(tmp_path / "commands.jsonl")
    assert len(recs) == 181 and any(r.keys for r in recs)
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("reached_goal", "time_to_goal_s", "frames", "mean_tree_size", "forced_stops",
                "collisions", "strategy", "budget", "clips_used"):
        assert key in s
    assert s["frames"] == 181 and s["budget"]["tests"] == 200 and s["strategy"] == 5
    assert s["mean_tree_size"] == pytest.approx(float(np.mean(traj["tree_size"])))
    assert "mean tree size" in out


def test_replay_with_a_test_budget_is_bit_identical(tmp_path, monkeypatch, capsys):
    """Replaying the autopilot's log twice gives byte-identical trajectories, the same as the
    recorded run's (same clips, same poses)."""
    rec, a, b = tmp_path / "rec", tmp_path / "a", tmp_path / "b"
    assert _run_cli(monkeypatch, capsys, *_RUN, "--autopilot", "--out", str(rec))[0] == 0
    log = str(rec / "commands.jsonl")
    for out in (a, b):
        code, _, err = _run_cli(monkeypatch, capsys, *_RUN, "--commands", log, "--out", str(out))
        assert code == 0, err
    ta = (a / "trajectory.csv").read_bytes()
    assert ta == (b / "trajectory.csv").read_bytes()
    assert ta == (rec / "trajectory.csv").read_bytes()
    assert (a / "commands.jsonl").read_bytes() == (rec / "commands.jsonl").read_bytes()
    assert len(set(read_trajectory(a / "trajectory.csv")["clip"])) >= 2


_MAZE = ["run", "--scene", "builtin:maze", "--budget-tests", "200", "--seconds", "20"]


def test_run_planner_mm_writes_a_collision_free_trajectory(tmp_path, monkeypatch, capsys):
    """'run --planner mm' on builtin:maze drives motion matching through the same frame loop:
    it names the planner, changes clips, and no frame of its trajectory overlaps a wall
    (the independent row check)."""
    code, out, err = _run_cli(monkeypatch, capsys, *_MAZE, "--planner", "mm", "--autopilot",
                              "--out", str(tmp_path))
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["strategy_name"] == "mm" and s["planner"] == "mm" and s["strategy"] is None
    assert "planner" in out and "mm" in out
    traj = read_trajectory(tmp_path / "trajectory.csv")
    scene = load_scene("builtin:maze")
    assert len(traj["frame"]) > 100
    assert _rows_colliding(traj, scene.boxes, scene.bounds) == []
    assert s["collisions"] == 0 and s["clip_changes"] >= 2


def test_replay_of_an_mm_run_is_bit_identical(tmp_path, monkeypatch, capsys):
    """Under a test budget, replaying the log of an mm autopilot run gives the recorded
    trajectory byte for byte, twice."""
    rec, a, b = tmp_path / "rec", tmp_path / "a", tmp_path / "b"
    args = [*_RUN, "--planner", "mm"]
    assert _run_cli(monkeypatch, capsys, *args, "--autopilot", "--out", str(rec))[0] == 0
    log = str(rec / "commands.jsonl")
    for out in (a, b):
        code, _, err = _run_cli(monkeypatch, capsys, *args, "--commands", log, "--out", str(out))
        assert code == 0, err
    ta = (a / "trajectory.csv").read_bytes()
    assert ta == (b / "trajectory.csv").read_bytes() == (rec / "trajectory.csv").read_bytes()
    assert len(set(read_trajectory(a / "trajectory.csv")["clip"])) >= 2


def test_strategy_keeps_working_and_planner_fmt_is_the_same_run(tmp_path, monkeypatch, capsys):
    """'--strategy 2' and '--planner fmt2' make the same trajectory."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert _run_cli(monkeypatch, capsys, *_RUN, "--strategy", "2", "--autopilot",
                    "--out", str(a))[0] == 0
    assert _run_cli(monkeypatch, capsys, *_RUN, "--planner", "fmt2", "--autopilot",
                    "--out", str(b))[0] == 0
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()


def test_replay_at_another_interval_follows_the_log_by_time():
    """A log recorded at 30 fps drives a 20 fps run with the command in force at each time."""
    recs = _records([(30, ("up",)), (30, ("left",)), (30, ())])
    result = run_headless("builtin:maze", GRAPH, 1, BudgetSpec(interval_s=0.05, tests=100),
                          commands=recs, seconds=10.0)
    t = result.trajectory["t"]
    assert t[-1] == pytest.approx(recs[-1].t, abs=0.05)
    got = [r.keys for r in result.commands]
    assert got[0] == ("up",) and got[int(1.2 / 0.05)] == ("left",) and got[-1] == ()


def test_output_is_never_overwritten_without_force(tmp_path, monkeypatch, capsys):
    """A second run into the same folder is refused; --force replaces only the run's files."""
    out = str(tmp_path)
    assert _run_cli(monkeypatch, capsys, *_RUN, "--autopilot", "--out", out)[0] == 0
    (tmp_path / "notes.txt").write_text("mine")
    before = (tmp_path / "summary.json").read_text()
    code, _, err = _run_cli(monkeypatch, capsys, *_RUN, "--autopilot", "--out", out)
    assert code == 2 and err.startswith("error: ") and "--force" in err
    assert (tmp_path / "summary.json").read_text() == before
    code, _, err = _run_cli(monkeypatch, capsys, *_RUN, "--autopilot", "--seed", "3",
                            "--out", out, "--force")
    assert code == 0, err
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert json.loads((tmp_path / "summary.json").read_text())["seed"] == 3


def test_replaying_a_log_into_its_own_folder_is_refused(tmp_path, monkeypatch, capsys):
    """--force never overwrites the command log being replayed."""
    out = str(tmp_path)
    assert _run_cli(monkeypatch, capsys, *_RUN, "--autopilot", "--out", out)[0] == 0
    log = str(tmp_path / "commands.jsonl")
    code, _, err = _run_cli(monkeypatch, capsys, *_RUN, "--commands", log, "--out", out, "--force")
    assert code == 2 and "overwrite commands.jsonl" in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ([], "choose exactly one driver"),
        (["--autopilot", "--commands", "x.jsonl"], "choose exactly one driver"),
        (["--autopilot", "--budget-ms", "5"], "choose one budget"),
        (["--autopilot", "--interval-ms", "80"], "at most 66.7 ms"),
        (["--autopilot", "--render-ms", "40"], "leaves no time"),
        (["--autopilot", "--strategy", "7"], "unknown strategy"),
        (["--autopilot", "--strategy", "3"], "needs a statistics file"),
        (["--autopilot", "--planner", "mm3"], "unknown planner 'mm3'"),
        (["--autopilot", "--planner", "mm", "--strategy", "2"], "choose one: --planner"),
        (["--commands", "missing.jsonl"], "no such command log"),
    ],
)
def test_bad_run_arguments_are_one_line_errors(tmp_path, monkeypatch, capsys, extra, message):
    """Each bad combination exits 2 with one 'error: ...' line and writes nothing."""
    out = tmp_path / "out"
    code, _, err = _run_cli(monkeypatch, capsys, *_RUN, *extra, "--out", str(out))
    assert code == 2
    assert err.startswith("error: ") and message in err and err.count("\n") == 1
    assert not out.exists()


def test_a_bad_log_names_its_line(tmp_path, monkeypatch, capsys):
    """A malformed command log is reported with its file and line."""
    log = tmp_path / "c.jsonl"
    log.write_text('{"frame": 0, "t": 0, "command": [0, 1]}\n{"frame": 1, "t": "x"}\n')
    code, _, err = _run_cli(monkeypatch, capsys, *_RUN, "--commands", str(log),
                            "--out", str(tmp_path / "o"))
    assert code == 2 and f"{log}:2:" in err


def test_time_budget_runs_are_marked_not_deterministic():
    """With the frame's spare time as budget the run works and says it will not replay exactly."""
    result = run_headless("builtin:maze", GRAPH, 1, BudgetSpec(interval_s=1 / 30, render_s=0.01),
                          autopilot=True, seconds=2.0)
    s = result.summary
    assert s["budget"]["kind"] == "spare_time" and not s["budget"]["deterministic"]
    assert s["tests_total"] > 0 and s["frames"] == 61


def test_cameras_switch_where_the_regions_change_and_held_keys_keep_their_frame():
    """Walking east with "up" held across two camera regions: the view switches once the
    avatar is past the border by the hysteresis, and the held key keeps meaning +X although
    the new camera looks along +Z."""
    west = Camera("west", (-4.0, 6.0, 5.0), (5.0, 0.0, 5.0), 60.0, (0.0, 0.0, 10.0, 10.0))
    east = Camera("east", (20.0, 6.0, -5.0), (20.0, 0.0, 5.0), 60.0, (10.0, 0.0, 30.0, 10.0))
    scene = Scene(name="two rooms", boxes=np.zeros((0, 6)), kinds=(),
                  start=np.array([4.0, 5.0, np.pi / 2]), goal=np.array([28.0, 5.0, 0.5]),
                  cameras=(west, east), bounds=np.array([0.0, 0.0, 30.0, 10.0]))
    recs = _records([(1200, ("up",))])
    result = run_headless(scene, GRAPH, 1, BudgetSpec(tests=200), commands=recs, seconds=40.0)
    traj = result.trajectory
    cam = traj["camera"]
    switches = [i for i in range(1, len(cam)) if cam[i] != cam[i - 1]]
    assert len(switches) == 1 == result.summary["camera_switches"]
    i = switches[0]
    assert (cam[i - 1], cam[i]) == ("west", "east")
    x, z = traj["root_x"], traj["root_z"]
    assert region_depth(np.asarray(west.region)[None], x[i], z[i])[0] < -0.75
    assert region_depth(np.asarray(west.region)[None], x[i - 1], z[i - 1])[0] >= -0.75
    assert region_depth(np.asarray(east.region)[None], x[i], z[i])[0] >= 0.0
    assert np.allclose(traj["command_x"], 1.0) and np.allclose(traj["command_z"], 0.0)
    assert all(r.camera == "west" for r in result.commands[: i + 1])


def test_path_replay_plays_the_same_clips_with_a_smaller_budget():
    """Forcing a run's clip choices (path replay) with its commands reproduces its clips and
    root path with another budget, while the tree sizes differ."""
    first = run_headless("builtin:maze", GRAPH, 0, BudgetSpec(tests=300), autopilot=True,
                         seconds=20.0)
    again = run_headless("builtin:maze", GRAPH, 0, BudgetSpec(tests=30),
                         commands=first.commands, clip_path=first.clip_path, seconds=20.0)
    assert again.clips_played[: len(first.clips_played)] == first.clips_played
    n = first.frames
    for c in ("root_x", "root_z", "heading"):
        assert np.allclose(again.trajectory[c][:n], first.trajectory[c], atol=1e-4)
    assert again.summary["mean_tree_size"] < first.summary["mean_tree_size"]


def _rows_hit_numpy(lo: np.ndarray, hi: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Oracle for the compiled independent checker: all rows against all boxes at once."""
    overlap = np.all((lo[:, None, :] < boxes[None, :, 3:]) & (boxes[None, :, :3] < hi[:, None, :]),
                     axis=2)
    return overlap.any(axis=1)


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 60), st.integers(0, 40))
def test_trajectory_collisions_matches_all_rows_against_all_boxes(seed, n_rows, n_boxes):
    """The independent checker flags exactly the rows whose box overlaps a scene box with
    positive volume (touching faces do not count), and the rows that leave the floor."""
    rng = np.random.default_rng(seed)
    lo = np.round(rng.uniform(-1.0, 9.0, size=(n_rows, 3)), 1)
    hi = lo + np.round(rng.uniform(0.0, 2.0, size=(n_rows, 3)), 1)
    b_lo = np.round(rng.uniform(-1.0, 9.0, size=(n_boxes, 3)), 1)
    boxes = np.hstack((b_lo, b_lo + np.round(rng.uniform(0.0, 3.0, size=(n_boxes, 3)), 1)))
    traj = {f"aabb_min_{a}": lo[:, k].astype(np.float32) for k, a in enumerate("xyz")}
    traj |= {f"aabb_max_{a}": hi[:, k].astype(np.float32) for k, a in enumerate("xyz")}
    bounds = np.array([0.0, 0.0, 8.0, 8.0])
    hit, out = trajectory_collisions(traj, boxes, bounds)
    lo64 = np.stack([traj[f"aabb_min_{a}"] for a in "xyz"], axis=1).astype(np.float64)
    hi64 = np.stack([traj[f"aabb_max_{a}"] for a in "xyz"], axis=1).astype(np.float64)
    assert np.array_equal(hit, _rows_hit_numpy(lo64, hi64, boxes.reshape(-1, 6)))
    assert np.array_equal(out, (lo64[:, 0] < 0) | (lo64[:, 2] < 0) | (hi64[:, 0] > 8)
                          | (hi64[:, 2] > 8))
