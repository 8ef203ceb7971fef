"""Long runs: streamed run outputs, roaming goals, real-time pacing, and the soak driver."""

from __future__ import annotations

import gc
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import time
import weakref
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from motiontree.control import (
    AUTOPILOT_DEFAULTS,
    CONTROL_DEFAULTS,
    Autopilot,
    BudgetSpec,
    read_commands,
    read_trajectory,
    run_headless,
    trajectory_collisions,
    write_trajectory,
)
from motiontree.control.heap import HeapSettler
from motiontree.control.roam import Roamer
from motiontree.control.runner import FRAME_LOG_COLUMNS, run_to_files
from motiontree.errors import InputError
from motiontree.graph import load_graph
from motiontree.scene import load_scene
from strategies import room_scenes

ROOT = Path(__file__).resolve().parents[1]
GRAPH = load_graph("builtin:default")
TESTS = BudgetSpec(interval_s=1 / 30, tests=150)


def test_streamed_run_writes_what_run_headless_returns(tmp_path: Path) -> None:
    """``run_to_files`` (rows written every second of frames) gives the same trajectory,
    commands and figures as the in-memory ``run_headless``, to the bit."""
    scene = load_scene("builtin:maze")
    ref = run_headless(scene, GRAPH, budget=TESTS, autopilot=True, seconds=12.0, seed=3)
    summary = run_to_files(scene, GRAPH, tmp_path / "run", budget=TESTS, autopilot=True,
                           seconds=12.0, seed=3)
    write_trajectory(tmp_path / "ref.csv", ref.trajectory)
    assert (tmp_path / "run" / "trajectory.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
    assert read_commands(tmp_path / "run" / "commands.jsonl") == ref.commands
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8"))
    assert on_disk == json.loads(json.dumps(summary))
    for key in ("frames", "collisions", "out_of_bounds", "mean_tree_size", "max_tree_size",
                "tests_total", "hold_frames", "clips_used", "clip_changes", "forced_stops",
                "reached_goal", "time_to_goal_s", "overrun_p99_ms"):
        assert summary[key] == ref.summary[key], key
    assert summary["path_length_m"] == pytest.approx(ref.summary["path_length_m"], rel=1e-12)
    assert summary["frames"] > 30  # more than one chunk of rows was streamed


def test_roaming_sets_new_reachable_goals_and_replays_exactly(tmp_path: Path) -> None:
    """With ``roam`` the run goes on after each arrival, to a new goal; with a test budget
    and a seed the same goals and trajectory come out every time; the rows on disk have no
    collision by the independent checker."""
    scene = load_scene("builtin:open")
    kw = {"budget": TESTS, "autopilot": True, "seconds": 70.0, "seed": 5, "roam": True}
    a = run_to_files(scene, GRAPH, tmp_path / "a", **kw)
    run_to_files(scene, GRAPH, tmp_path / "b", **kw)
    assert a["roam"]["goals_reached"] >= 1
    assert a["roam"]["goals_set"] == a["roam"]["goals_reached"] + a["roam"]["goals_given_up"] + 1
    assert a["frames"] == 70 * 30 + 1  # arriving does not end a roaming run
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == \
        (tmp_path / "b" / "trajectory.csv").read_bytes()
    traj = read_trajectory(tmp_path / "a" / "trajectory.csv")
    hit, out = trajectory_collisions(traj, scene.boxes, scene.bounds)
    assert len(traj["frame"]) == a["frames"]
    assert int(hit.sum()) == a["collisions"] == 0
    assert int(out.sum()) == a["out_of_bounds"] == 0


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(room_scenes(), st.integers(0, 2**32 - 1))
def test_roaming_goals_are_reachable_cells_at_a_roaming_distance(scene, seed) -> None:
    """Every goal drawn is a free cell connected to the avatar's cell, between the roaming
    distances from it (or the furthest connected cell when nothing is that far), and the
    autopilot then has a route to it."""
    pilot = Autopilot(scene)
    roamer = Roamer(pilot, 0.5, np.random.default_rng(seed))
    grid, cfg = pilot.grid, AUTOPILOT_DEFAULTS
    free = grid.free(cfg.inflate_m)
    x, z = float(scene.start[0]), float(scene.start[1])
    here = grid.nearest_free(free, *grid.cell_of(x, z))
    if here is None:
        return
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    same = np.argwhere(labels == labels[here])
    cx = grid.origin[0] + (same[:, 0] + 0.5) * grid.cell_m
    cz = grid.origin[1] + (same[:, 1] + 0.5) * grid.cell_m
    dist = np.hypot(cx - x, cz - z)
    in_range = (dist >= cfg.roam_min_m) & (dist <= cfg.roam_max_m)
    for _ in range(3):
        roamer.new_goal(0.0, x, z)
        gx, gz, r = roamer.goal
        cell = grid.cell_of(gx, gz)
        assert free[cell] and labels[cell] == labels[here]
        d = float(np.hypot(gx - x, gz - z))
        if in_range.any():
            assert cfg.roam_min_m - 1e-9 <= d <= cfg.roam_max_m + 1e-9
        else:
            assert d == pytest.approx(float(dist.max()))
        assert r == 0.5
        assert pilot.reachable and len(pilot.route) > 0
        assert np.allclose(pilot.goal, roamer.goal)


def test_realtime_sleeps_to_the_frame_interval_and_logs_each_frame(tmp_path: Path) -> None:
    """``realtime`` waits out what is left of each frame, never more than one interval (the
    sleep is watched here; nothing is timed), and ``frames.csv`` has one row per frame."""
    slept: list[float] = []

    def sleep(s: float) -> None:
        slept.append(s)
        time.sleep(s)

    s = run_to_files("builtin:maze", GRAPH, tmp_path, budget=TESTS, autopilot=True,
                     seconds=3.0, realtime=True, frame_log=True, sleep=sleep)
    assert len(slept) > 0 and all(0 < t <= 1 / 30 + 1e-9 for t in slept)
    rows = (tmp_path / "frames.csv").read_text(encoding="utf-8").splitlines()
    assert rows[0].split(",") == list(FRAME_LOG_COLUMNS)
    assert len(rows) == 1 + s["frames"]
    f = s["frame_times"]
    assert f["frames"] == s["frames"]
    assert 0 < f["p50_ms"] <= f["p99_ms"] <= f["max_ms"]
    assert s["realtime"] is True
    # The thread's CPU time over a frame: some work in every frame, never more than the
    # frame's wall-clock length (the sleep costs none); the switch count is a count.
    cols = {c: np.array([float(r.split(",")[i]) for r in rows[1:]])
            for i, c in enumerate(rows[0].split(","))}
    assert np.all(cols["cpu_ms"] > 0.0)
    assert np.all(cols["cpu_ms"][1:] <= cols["frame_ms"][1:] + 1.0)
    assert np.mean(cols["cpu_ms"][1:] < 0.9 * cols["frame_ms"][1:]) > 0.5  # mostly asleep
    assert np.all(cols["switches"] >= 0) and np.all(cols["switches"] % 1 == 0)


@pytest.fixture
def unfrozen_heap():
    """Leave the collector as the test found it (a paced run freezes the heap)."""
    gc.unfreeze()
    yield
    gc.unfreeze()


def test_a_paced_run_freezes_the_heap_once_start_up_is_over(tmp_path: Path,
                                                           unfrozen_heap: None) -> None:
    """At ``settle_heap_s`` a real-time run collects once and freezes the survivors, so no
    later full collection walks the graph, scene and tree; unpaced runs leave the heap alone,
    and the frozen run still produces the same trajectory as an unpaced one."""
    cfg = replace(CONTROL_DEFAULTS, settle_heap_s=0.5)
    paced = run_to_files("builtin:maze", GRAPH, tmp_path / "paced", budget=TESTS,
                         autopilot=True, seconds=1.0, realtime=True, control_config=cfg)
    frozen = gc.get_freeze_count()
    assert frozen > 10_000  # the graph's, scene's and planner's objects at least
    gc.unfreeze()
    plain = run_to_files("builtin:maze", GRAPH, tmp_path / "plain", budget=TESTS,
                         autopilot=True, seconds=1.0, control_config=cfg)
    assert gc.get_freeze_count() == 0
    assert paced["frames"] == plain["frames"]
    assert ((tmp_path / "paced" / "trajectory.csv").read_bytes()
            == (tmp_path / "plain" / "trajectory.csv").read_bytes())


def test_the_heap_settler_settles_once_and_reset_lets_old_cycles_go(unfrozen_heap: None) -> None:
    """The settler freezes the first time its clock reaches ``after_s`` and never again;
    ``reset`` (a new scene) unfreezes, so a reference cycle left from before is collected."""

    class Node:
        pass

    a, b = Node(), Node()
    a.other, b.other = b, a
    gone = weakref.ref(a)
    never = HeapSettler(None)
    assert not never.update(1e9) and gc.get_freeze_count() == 0
    h = HeapSettler(2.0)
    assert not h.update(1.9) and not h.done
    assert h.update(2.0) and h.done and h.frozen == gc.get_freeze_count() > 0
    assert not h.update(3.0)
    del a, b
    gc.collect()
    assert gone() is not None  # frozen: the collector does not look at it
    h.reset()
    assert gc.get_freeze_count() == 0 and not h.done
    gc.collect()
    assert gone() is None


def test_a_failed_streamed_run_leaves_the_folder_as_it_was(tmp_path: Path) -> None:
    """An error in the middle of a run (here from the progress callback) leaves the earlier
    outputs untouched and no temporary file behind."""
    out = tmp_path / "run"
    run_to_files("builtin:maze", GRAPH, out, budget=TESTS, autopilot=True, seconds=2.0)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def boom(frame: int, total: int) -> None:
        if frame > 40:
            raise InputError("stopped")

    with pytest.raises(InputError, match="stopped"):
        run_to_files("builtin:maze", GRAPH, out, budget=TESTS, autopilot=True, seconds=5.0,
                     force=True, progress=boom)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_drained_driver_keeps_counting_recorded_frames(tmp_path: Path) -> None:
    """Draining the driver's rows and records mid-run does not restart the command log's
    frame numbers and times (they count from where recording started)."""
    s = run_to_files("builtin:maze", GRAPH, tmp_path, budget=TESTS, autopilot=True,
                     seconds=3.0)
    recs = read_commands(tmp_path / "commands.jsonl")
    assert [r.frame for r in recs] == list(range(s["frames"]))
    assert recs[-1].t == pytest.approx((s["frames"] - 1) / 30)


def test_run_roam_needs_the_autopilot(tmp_path: Path, cli) -> None:
    log = tmp_path / "c.jsonl"
    log.write_text('{"frame": 0, "t": 0, "command": [0, 1]}\n', encoding="utf-8")
    r = cli("run", "--scene", "builtin:maze", "--commands", str(log), "--roam",
            "--out", str(tmp_path / "o"))
    assert r.code == 2
    assert r.err.strip().splitlines() == ["error: --roam needs --autopilot (it gives the "
                                          "autopilot its goals)"]
    assert not (tmp_path / "o").exists()


def _soak(kind: str, out: Path, seconds: float, *extra: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "soak.py"), kind, "--seconds", str(seconds),
         "--sample-s", "2", "--out", str(out), *extra],
        env=env, capture_output=True, text=True, timeout=600, check=False,
    )


def _check_soak_outputs(out: Path, kind: str) -> dict:
    rss = (out / "rss.csv").read_text(encoding="utf-8").splitlines()
    assert rss[0] == "t_s,rss_mb,load1"
    samples = [tuple(float(v) for v in line.split(",")) for line in rss[1:]]
    assert len(samples) >= 3
    assert all(m > 20.0 for _, m, _ in samples[1:])  # a Python with numpy is resident
    assert [t for t, _, _ in samples] == sorted(t for t, _, _ in samples)
    v = json.loads((out / "verdict.json").read_text(encoding="utf-8"))
    assert v["kind"] == kind
    assert v["samples"] == len(samples)
    assert v["frames"] > 100
    assert v["frame_p50_ms"] <= v["frame_p99_ms"] <= v["frame_max_ms"]
    assert v["collisions"] == 0 and v["collisions_ok"] is True
    assert isinstance(v["frames_ok"], bool)
    assert v["frame_limit_ms"] == pytest.approx(2e3 / 30)
    late = v["late_cpu_over_limit"] + v["late_preempted"] + v["late_waited"]
    assert late == v["frames_over_limit"]
    assert 0.0 < v["frame_cpu_p99_ms"] <= v["frame_cpu_max_ms"]
    assert (out / "soak.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return v


def _soak_module():
    spec = importlib.util.spec_from_file_location("soak", ROOT / "benchmarks" / "soak.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("soak", mod)  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_late_frames_are_sorted_by_what_the_thread_did() -> None:
    """A late frame whose thread computed past the limit is its own; one that computed less
    and lost its core is preempted; one that did neither waited. Start-up is left out."""
    soak = _soak_module()
    clock = np.array([1.0, 6.0, 7.0, 8.0, 9.0, 10.0])
    frame = np.array([90.0, 70.0, 80.0, 75.0, 30.0, 33.0])
    cpu = np.array([85.0, 68.0, 20.0, 10.0, 29.0, 20.0])
    switches = np.array([0, 0, 3, 0, 1, 0])
    v = soak.late_causes(clock, frame, cpu, switches, 2e3 / 30)
    assert (v["late_cpu_over_limit"], v["late_preempted"], v["late_waited"]) == (1, 1, 1)
    assert v["late_cpu_ms"] == [68.0, 20.0, 10.0] and v["late_switches"] == [0, 3, 0]
    assert v["frame_cpu_max_ms"] == 68.0
    assert v["frames_preempted_pct"] == pytest.approx(40.0)


def test_soak_driver_samples_memory_and_checks_a_short_run(tmp_path: Path) -> None:
    """A 20-second soak of ``run --roam --realtime``: memory samples, the frame log, the
    verdict's fields and the plot are produced (the verdict itself is reported, not
    asserted: it depends on the machine)."""
    r = _soak("run", tmp_path, 20, "--scene", "builtin:open", "--budget-tests", "150")
    assert r.returncode == 0, r.stderr
    v = _check_soak_outputs(tmp_path, "run")
    assert "memory:" in r.stdout and "frames:" in r.stdout and "collisions: PASS" in r.stdout
    assert v["roam"]["goals_set"] >= 1
    assert "frames_over_limit_without_player" in v


@pytest.mark.skipif(shutil.which("Xvfb") is None or shutil.which("xdotool") is None,
                    reason="needs Xvfb and xdotool")
def test_soak_driver_plays_in_a_virtual_display_with_scripted_keys(tmp_path: Path) -> None:
    """A 25-second soak of ``play`` under Xvfb with random keys: the same outputs, and the
    keys moved the avatar (the frame log's root positions change)."""
    pytest.importorskip("panda3d")
    r = _soak("play", tmp_path, 25, "--scene", "builtin:open")
    assert r.returncode == 0, r.stderr + (tmp_path / "command.log").read_text()
    _check_soak_outputs(tmp_path, "play")
    rows = (tmp_path / "play_frames.csv").read_text(encoding="utf-8").splitlines()[1:]
    xz = np.array([[float(v) for v in row.split(",")[4:6]] for row in rows])
    assert np.ptp(xz, axis=0).max() > 0.5
