"""The experiments: navigation replay, clip sequences from trajectories, the commands end to end
on tiny configurations, their CSVs and plots, and the one-line errors for bad input."""

from __future__ import annotations

import csv
import json
import math
import sys

import numpy as np
import pytest
from hypothesis import given, settings

from motiontree.cli import main
from motiontree.control import BudgetSpec, run_headless, write_run
from motiontree.errors import InputError
from motiontree.experiments.config import PositionsConfig
from motiontree.experiments.figures import plot_tree_size
from motiontree.experiments.navigation import (
    FrameBudget,
    choices_from_trajectory,
    clip_path_from_trajectory,
    navigation_from_run,
    replay,
)
from motiontree.experiments.positions import free_ahead_m, spread
from motiontree.experiments.tree_size import COLUMNS, read_tree_size_csv
from motiontree.graph import load_graph
from motiontree.planner import ChoiceStats, Deadline, TestBudget
from motiontree.scene import Scene, load_scene
from strategies import builtin_clip_chains, frame_budget_args

GRAPH = load_graph("builtin:default")
MAZE = load_scene("builtin:maze")
OPEN = load_scene("builtin:open")


def _csv(path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        rows = list(r)
        return list(r.fieldnames or []), rows


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A short autopilot navigation through the maze (8 s), saved as 'motiontree run' does."""
    folder = tmp_path_factory.mktemp("rec")
    run = run_headless(MAZE, GRAPH, 1, BudgetSpec(tests=200), autopilot=True, seconds=8.0)
    write_run(run, folder)
    return folder, run


@pytest.fixture(scope="module")
def stats_file(recording, tmp_path_factory):
    """Choice statistics of the short recording, written by 'experiment record-stats'."""
    folder, _ = recording
    out = tmp_path_factory.mktemp("stats") / "stats.json"
    mp = pytest.MonkeyPatch()
    mp.setattr(sys, "argv", ["motiontree", "experiment", "record-stats", str(folder),
                             "--scene", "builtin:maze", "--out", str(out)])
    try:
        main()
    except SystemExit as exc:
        assert not exc.code
    finally:
        mp.undo()
    return out


# -- navigation -----------------------------------------------------------------------------


def test_clip_sequence_and_choices_are_read_back_from_a_trajectory(recording):
    """The clip column of a run's trajectory gives back its exact clip sequence and choices."""
    _, run = recording
    assert clip_path_from_trajectory(run.trajectory, GRAPH.clipset) == run.clip_path
    got = choices_from_trajectory(run.trajectory, GRAPH.clipset)
    assert [c[2:] for c in got] == [c[2:] for c in run.choices]
    for (x, z, _, _), (x0, z0, _, _) in zip(got, run.choices, strict=True):
        assert math.hypot(x - x0, z - z0) < 0.1


@settings(max_examples=12, deadline=None)
@given(builtin_clip_chains(max_len=6))
def test_repeated_clips_are_restored_from_run_durations(chain):
    """A forced clip sequence, repeats included (walk, walk), is played as given and comes back
    from the trajectory's clip column, which shows no change between two plays of one clip."""
    seconds = sum(GRAPH.clipset.n_frames[GRAPH.clipset.index(c)] for c in chain) / 30.0 + 0.5
    run = run_headless(OPEN, GRAPH, 0, BudgetSpec(tests=0), commands=[_rec(0, 0.0),
                       _rec(1, seconds)], seconds=seconds, clip_path=chain, stop_at_goal=False)
    assert clip_path_from_trajectory(run.trajectory, GRAPH.clipset) == run.clip_path
    # A forced clip that would leave the floor is replaced by a stop: the chain plays up to it.
    kept = len(chain) - run.summary["forced_stops"]
    assert kept > 0 and run.clip_path[:kept] == chain[:kept]


def _rec(frame: int, t: float):
    from motiontree.control import CommandRecord

    return CommandRecord(frame, t, (0.0, 0.0))


@settings(max_examples=60, deadline=None)
@given(frame_budget_args())
def test_frame_budget_grants_tests_in_proportion_to_the_spare_time(args):
    """A tests budget is the rounded rate times the spare time; a wall budget is a deadline of
    the spare time less the frame's other work, never negative."""
    interval, render, rate = args
    b = FrameBudget("tests", interval, render, rate)
    got = b.for_frame(0.5)
    assert isinstance(got, TestBudget)
    assert got.tests == round(rate * (interval - render))
    w = FrameBudget("wall", interval, render)
    d = w.for_frame(1e-3)
    assert isinstance(d, Deadline)
    assert d.seconds == pytest.approx(max(0.0, (interval - render) * 1e-3 - 1e-3))
    assert w.for_frame(10.0).seconds == 0.0


def test_path_replay_travels_the_recorded_path_under_every_strategy(recording, stats_file):
    """In path mode every strategy plays the recorded clips from the same poses, whatever its
    budget; the tree sizes differ but the root track does not."""
    _, run = recording
    nav = navigation_from_run(run, "test")
    stats = ChoiceStats.load(stats_file)
    tracks = []
    for s in (0, 1, 3):
        res = replay(MAZE, GRAPH, nav, strategy=s, budget=FrameBudget("tests", 30.0, 5.0, 2.0),
                     stats=stats if s == 3 else None)
        assert res.path_kept and res.frames > 0 and res.tree_size.min() >= 1
        tracks.append(res.root)
    for tr in tracks[1:]:
        assert np.array_equal(tr, tracks[0])
    assert len(tracks[0]) == int(math.floor(run.commands[-1].t / 0.03 + 1e-9)) + 1


def test_a_run_of_the_default_strategy_replays_on_its_decision_points():
    """A run steered by strategy 5 plays the graph's segments; replaying its recorded clips
    with strategy 5 finds those segments (the replay cuts the graph as the run did) and
    travels the same root track."""
    from motiontree.control import BudgetSpec, run_headless

    run = run_headless(MAZE, GRAPH, 5, BudgetSpec(interval_s=0.03, tests=60), autopilot=True,
                       seconds=4.0)
    assert any("@" in c for c in run.trajectory["clip"])  # segments were played
    nav = navigation_from_run(run, "test")
    res = replay(MAZE, GRAPH, nav, strategy=5, budget=FrameBudget("tests", 30.0, 0.0, 2.0))
    assert res.path_kept and res.frames > 0
    n = min(len(res.root), len(run.trajectory["root_x"]))
    np.testing.assert_allclose(res.root[:n, 0], run.trajectory["root_x"][:n], atol=1e-9)


def test_a_bigger_budget_never_keeps_a_smaller_breadth_first_tree(recording):
    """Breadth-first growth with more tests per frame holds at least as many nodes each frame
    (same path, same re-rooting)."""
    _, run = recording
    nav = navigation_from_run(run, "test")
    small = replay(MAZE, GRAPH, nav, strategy=0, budget=FrameBudget("tests", 20.0, 5.0, 1.0))
    big = replay(MAZE, GRAPH, nav, strategy=0, budget=FrameBudget("tests", 20.0, 5.0, 4.0))
    assert np.all(big.tree_size >= small.tree_size)
    assert big.tree_size.mean() > small.tree_size.mean()


def test_free_ahead_stops_at_a_box_across_the_way():
    """The floor ahead ends a person's radius before a box across the line of walking."""
    scene = Scene("t", [[-5.0, 0.0, 5.0, 5.0, 2.0, 6.0]], ("wall",), (0.0, 0.0, 0.0),
                  (0.0, -5.0, 1.0), (), (-10.0, -10.0, 10.0, 10.0))
    assert free_ahead_m(scene, 0.0, 0.0, 0.0) == pytest.approx(4.65, abs=0.051)
    assert free_ahead_m(scene, 0.0, 0.0, math.pi) == pytest.approx(9.65, abs=0.051)


def test_spread_tells_a_tree_along_the_command_from_an_even_one():
    """Positions strung along the command are all ahead with no bearing spread; a ring of
    positions is half ahead with a spread near 1."""
    root = np.array([0.0, 1.0, 0.0, 0.0])
    line = np.column_stack((np.zeros(20), np.linspace(1.0, 8.0, 20)))
    s = spread(line, root, np.array([0.0, 1.0]), np.ones(20, dtype=np.int32))
    assert s["share_ahead"] == 1.0 and s["bearing_spread"] < 1e-9
    a = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    ring = np.column_stack((np.sin(a), np.cos(a))) * 3.0
    s = spread(ring, root, np.array([0.0, 1.0]), np.ones(40, dtype=np.int32))
    assert 0.4 <= s["share_ahead"] <= 0.6 and s["bearing_spread"] > 0.95


# -- the commands ---------------------------------------------------------------------------


def test_tree_size_command_writes_csv_config_and_plot(recording, stats_file, tmp_path, cli):
    """Two strategies at two intervals in path mode, calibrated tests budget: the promised
    columns, one row per pair, sizes and frames above zero, the config and the plot."""
    folder, run = recording
    out = tmp_path / "ts"
    code, stdout, err = cli("experiment", "tree-size", "--commands",
                            str(folder / "commands.jsonl"), "--strategies", "0,3",
                            "--intervals", "20,40", "--stats", str(stats_file), "--out",
                            str(out))
    assert code == 0, err
    header, rows = _csv(out / "tree_size.csv")
    assert tuple(header[:7]) == ("strategy", "interval_ms", "mode", "budget", "mean_tree_size",
                                 "std_tree_size", "frames")
    assert tuple(header) == COLUMNS
    assert {(r["strategy"], float(r["interval_ms"])) for r in rows} == {
        ("0", 20.0), ("0", 40.0), ("3", 20.0), ("3", 40.0)}
    for r in rows:
        assert r["mode"] == "path" and r["budget"] == "tests"
        assert float(r["mean_tree_size"]) > 0 and float(r["std_tree_size"]) >= 0
        assert 0.0 <= float(r["kept_at_reroot"]) <= 1.0
        frames = int(r["frames"])
        assert frames == int(math.floor(run.commands[-1].t / (float(r["interval_ms"]) / 1e3)
                                        + 1e-9)) + 1
        assert int(r["tests_per_frame"]) == round(float(r["tests_per_ms"]) * (
            float(r["interval_ms"]) - 5.0))
    cfg = json.loads((out / "tree_size.json").read_text())
    assert cfg["calibration"]["measured"]["tests_per_ms"] > 0
    assert cfg["tests_per_ms"] == pytest.approx(float(rows[0]["tests_per_ms"]))
    assert cfg["machine"]["nproc"] >= 1 and cfg["machine"]["python"].startswith("3.")
    assert cfg["statistics"]["file"] == str(stats_file)
    assert (out / "tree_size.png").stat().st_size > 5000
    assert "mean tree size" in stdout


def test_tree_size_closed_wall_mode_runs(recording, tmp_path, cli):
    """Closed replay under wall-clock budgets gives one row per strategy and interval."""
    folder, _ = recording
    out = tmp_path / "tw"
    code, _, err = cli("experiment", "tree-size", "--commands",
                       str(folder / "commands.jsonl"), "--strategies", "1,2", "--intervals",
                       "10,15", "--mode", "closed", "--budget", "wall", "--out", str(out))
    assert code == 0, err
    rows = read_tree_size_csv(out / "tree_size.csv")
    assert len(rows) == 4
    assert all(r["mode"] == "closed" and r["budget"] == "wall" for r in rows)
    assert all(r["mean_tree_size"] > 0 and r["frames"] > 0 for r in rows)
    assert (out / "tree_size.png").is_file()


def test_record_stats_output_loads_with_the_choices_of_the_runs(recording, stats_file):
    """The statistics file holds every clip choice of the trajectory it was made from."""
    _, run = recording
    stats = ChoiceStats.load(stats_file)
    assert stats.n_choices == len(run.choices) > 0
    assert stats.clip_names == GRAPH.clipset.names
    cfg = json.loads(stats_file.with_name("stats.config.json").read_text())
    assert cfg["choices"] == len(run.choices)


def test_positions_command_writes_one_tree_per_strategy(recording, tmp_path, cli):
    """At a given frame every strategy's tree is written, rooted where the avatar is."""
    folder, _ = recording
    out = tmp_path / "pos"
    code, _, err = cli("experiment", "positions", "--commands",
                       str(folder / "commands.jsonl"), "--strategies", "0,1", "--frame", "60",
                       "--tests-per-ms", "5", "--out", str(out))
    assert code == 0, err
    _, rows = _csv(out / "positions.csv")
    assert {r["strategy"] for r in rows} == {"0", "1"}
    for s in ("0", "1"):
        mine = [r for r in rows if r["strategy"] == s]
        assert sum(r["depth"] == "0" for r in mine) == 1 and len(mine) > 1
        assert all(r["frame"] == "60" for r in mine)
    info = json.loads((out / "positions.json").read_text())["chosen"]
    assert info["frame"] == 60 and set(info["sizes"]) == {"breadth-first", "command"}
    assert (out / "positions.png").stat().st_size > 5000


def test_default_frame_is_in_a_straight_stretch(recording):
    """Without --frame, the chosen frame has the avatar walking on along a steady command."""
    from motiontree.experiments.positions import run_positions

    _, run = recording
    nav = navigation_from_run(run, "test")
    cfg = PositionsConfig(strategies=(0,), tests_per_ms=1.0, steady_s=1.0)
    rows, info = run_positions(MAZE, GRAPH, nav, cfg, 1.0, None)
    clip = GRAPH.clipset.clips[GRAPH.clipset.index(info["clip"])]
    assert "walk" in clip.tags and abs(clip.turn_rad) < math.radians(45)
    u = np.asarray(info["command_world"])
    h = info["root"][3]
    assert np.hypot(*u) > 0
    off = abs((h - math.atan2(u[0], u[1]) + math.pi) % (2 * math.pi) - math.pi)
    assert off <= math.radians(cfg.aligned_deg)
    assert rows and rows[0]["frame"] == info["frame"]


def test_versatile_passes_beam_block_and_table(tmp_path, cli):
    """On builtin:obstacles the avatar crouches under the beam and the table with its head
    below their undersides, and passes the knee-high block beside it with a turning clip; the
    CSV and the stills are written (matplotlib stills here)."""
    out = tmp_path / "vs"
    code, _, err = cli("experiment", "versatile", "--renderer",
                       "matplotlib", "--out", str(out))
    assert code == 0, err
    header, rows = _csv(out / "versatile.csv")
    assert tuple(header[:5]) == ("obstacle", "kind", "time", "clip", "head_height")
    by_kind = {r["kind"]: r for r in rows}
    assert set(by_kind) == {"beam", "low", "table"}
    for k in ("beam", "table"):
        r = by_kind[k]
        assert r["pass"] == "under" and r["crouched"] == "1"
        assert float(r["head_height"]) < float(r["box_min_y"])
    low = by_kind["low"]
    assert low["pass"] == "beside" and low["turned"] == "1"
    assert [r["kind"] for r in rows] == ["beam", "low", "table"]  # the route's order
    for r in rows:
        assert (out / f"still_{r['obstacle']}.png").stat().st_size > 5000
    assert (out / "versatile.png").is_file()
    cfg = json.loads((out / "versatile.json").read_text())
    assert cfg["run"]["collisions"] == 0 and cfg["run"]["reached_goal"]


def test_plot_redraws_figures_from_the_csv(tmp_path, cli):
    """'experiment plot' redraws tree_size.png from a saved tree_size.csv alone."""
    rows = [dict.fromkeys(COLUMNS, 0) for _ in range(4)]
    for r, (s, iv, m) in zip(rows, [(0, 10.0, 5.0), (0, 20.0, 9.0), (1, 10.0, 7.0),
                                    (1, 20.0, 12.0)], strict=True):
        r.update(strategy=s, interval_ms=iv, mode="path", budget="tests", mean_tree_size=m,
                 std_tree_size=1.0, frames=10, strategy_name="x", timing="real",
                 reached_goal=True, path_kept=True, frac_cutoff=0.0, frac_full=0.0)
    from motiontree.experiments.tree_size import write_rows

    write_rows(tmp_path / "tree_size.csv", rows)
    code, _, err = cli("experiment", "plot", str(tmp_path))
    assert code == 0, err
    assert (tmp_path / "tree_size.png").stat().st_size > 5000
    back = read_tree_size_csv(tmp_path / "tree_size.csv")
    assert [r["mean_tree_size"] for r in back] == [5.0, 9.0, 7.0, 12.0]


# -- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args, words",
    [
        (["tree-size", "--commands", "/nonexistent/log.jsonl"], "no such command log"),
        (["tree-size", "--strategies", "0,9"], "unknown strategy"),
        (["tree-size", "--strategies", "zig"], "unknown strategy"),
        (["tree-size", "--intervals", "10,abc"], "numbers"),
        (["tree-size", "--intervals", "3"], "render cost"),
        (["tree-size", "--mode", "sideways"], "unknown mode"),
        (["tree-size", "--budget", "cash"], "unknown budget"),
        (["positions", "--commands", "/nonexistent/log.jsonl"], "no such command log"),
        (["positions", "--strategies", "7"], "unknown strategy"),
        (["versatile", "--renderer", "crayon"], "unknown renderer"),
        (["record-stats", "/nonexistent/trajectory.csv"], "no such trajectory"),
        (["record-stats"], "give trajectory files"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, words, tmp_path, cli):
    """Bad arguments and missing files give one 'error:' line and exit code 2."""
    out = tmp_path / ("o.json" if args[0] == "record-stats" else "o")
    code, _, err = cli("experiment", *args, "--out", str(out))
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and words in lines[0]


def test_path_mode_without_a_trajectory_is_refused(recording, tmp_path, cli):
    """A command log with no trajectory beside it cannot drive a path replay."""
    folder, _ = recording
    log = tmp_path / "alone.jsonl"
    log.write_text((folder / "commands.jsonl").read_text())
    code, _, err = cli("experiment", "tree-size", "--commands", str(log),
                       "--strategies", "0", "--intervals", "20", "--out", str(tmp_path / "o"))
    assert code == 2 and "--mode closed" in err and len(err.strip().splitlines()) == 1


def test_tree_size_table_without_the_columns_is_refused(tmp_path):
    """Reading a CSV that is not a tree-size table names the file and the columns it needs."""
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="x.csv.*mean_tree_size"):
        read_tree_size_csv(p)
    with pytest.raises(InputError):
        plot_tree_size(p, tmp_path / "x.png")
