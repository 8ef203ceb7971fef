"""Tests of ``motiontree crowd``: outputs, determinism with test budgets, collisions recounted
from the CSV alone, and one-line errors for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import Cli
from motiontree.control.runner import trajectory_collisions
from motiontree.crowd.output import read_crowd_trajectories
from motiontree.scene import load_scene
from motiontree.scene.timed import crowd_collisions

CORRIDOR = str(Path(__file__).parent / "data" / "corridor.txt")
_RUN = ("crowd", "--scene", "builtin:doors", "--avatars", "3", "--seconds", "3",
        "--budget-tests", "500")


def test_crowd_writes_a_csv_and_a_summary_that_agree(cli: Cli, tmp_path: Path):
    """The summary's collision counts are what the trajectories alone say."""
    res = cli(*_RUN, "--out", str(tmp_path))
    assert res.code == 0, res.err
    s = json.loads((tmp_path / "summary.json").read_text())
    trajs = read_crowd_trajectories(tmp_path / "trajectory.csv")
    assert len(trajs) == 3 and s["avatars"] == 3
    assert all(len(tr["frame"]) == s["frames"] for tr in trajs)
    scene = load_scene("builtin:doors")
    cc = crowd_collisions(trajs, scene.moving)
    walls = sum(int(trajectory_collisions(tr, scene.boxes, scene.bounds)[0].sum())
                for tr in trajs)
    assert s["collisions"] == {"walls": walls, "out_of_bounds": 0, "moving": cc.n_moving,
                               "avatars": cc.n_avatars}
    assert s["collision_frames"] == 0
    assert {"goals_reached", "forced_stops", "ms_per_frame", "repairs"} <= set(s)


def test_crowd_runs_with_test_budgets_replay_exactly(cli: Cli, tmp_path: Path):
    """Two runs with the same seed and test budget write the same trajectory file."""
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        assert cli(*_RUN, "--seed", "5", "--out", str(out)).code == 0
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()


@pytest.mark.parametrize(("extra", "message"), [
    (("--avatars", "0"), "--avatars must be between 1"),
    (("--budget-ms", "5"), "choose one budget"),
    (("--seconds", "-1"), "--seconds"),
    (("--seed", "-3"), "--seed"),
    (("--strategy", "sideways"), "unknown strategy 'sideways'"),
])
def test_bad_options_are_one_line_errors(cli: Cli, tmp_path: Path, extra, message):
    """Bad options print one ``error:`` line and exit with code 2."""
    res = cli(*_RUN, *extra, "--out", str(tmp_path / "o"))
    assert res.code == 2
    lines = res.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]


def test_a_crowd_steers_with_the_strategy_asked_for(cli: Cli, tmp_path: Path):
    """``--strategy`` reaches every tree: the summary names it and the graph played (the
    trajectory strategy plays the graph's decision points), and its runs replay exactly and
    differ from the default strategy's."""
    runs = {}
    for name in ("trajectory", "trajectory", "1"):
        out = tmp_path / f"{name}-{len(runs)}"
        res = cli(*_RUN, "--strategy", name, "--out", str(out))
        assert res.code == 0, res.err
        runs[len(runs)] = (json.loads((out / "summary.json").read_text()),
                           (out / "trajectory.csv").read_bytes())
    (s5, t5), (s5b, t5b), (s1, t1) = runs.values()
    assert s5["strategy"] == "trajectory" and s1["strategy"] == "command"
    assert s5["graph"] == "builtin:default-segments" and s1["graph"] == "builtin:default"
    assert t5 == t5b and t5 != t1
    assert s5["collision_frames"] == 0


def test_existing_outputs_need_force(cli: Cli, tmp_path: Path):
    """A second run into the same folder is refused without --force, then replaces with it."""
    assert cli(*_RUN, "--out", str(tmp_path)).code == 0
    res = cli(*_RUN, "--out", str(tmp_path))
    assert res.code == 2 and "use --force" in res.err
    assert cli(*_RUN, "--out", str(tmp_path), "--force").code == 0


def test_a_scene_too_small_for_the_crowd_is_a_one_line_error(cli: Cli, tmp_path: Path):
    """More avatars than the floor holds apart: one error line naming the problem."""
    res = cli("crowd", "--scene", CORRIDOR, "--avatars", "400", "--seconds", "1",
              "--out", str(tmp_path))
    assert res.code == 2
    assert res.err.startswith("error: ") and "no free start" in res.err
    assert not (tmp_path / "summary.json").exists()
