"""The responsiveness experiment: scripted key changes and the latency metrics."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

from motiontree.experiments.responsiveness import (
    RESPONSIVENESS_DEFAULTS,
    run_responsiveness,
    summarise,
    trial_commands,
    trial_metrics,
)


def _walk_then_turn(turn_at: float, dt: float = 1.0 / 30.0) -> dict[str, np.ndarray]:
    """An avatar walking +Z at 1 m/s that starts a left turn to +X at ``turn_at`` s, turning
    90 degrees per second, with the key to +X pressed at 1 s; clips change at ``turn_at``."""
    t = np.arange(0.0, 4.0, dt)
    heading = np.clip((t - turn_at), 0.0, 1.0) * (math.pi / 2)
    x = np.zeros_like(t)
    z = np.zeros_like(t)
    for k in range(1, len(t)):
        x[k] = x[k - 1] + dt * math.sin(heading[k - 1])
        z[k] = z[k - 1] + dt * math.cos(heading[k - 1])
    pressed = t >= 1.0
    return {
        "t": t, "root_x": x, "root_z": z, "heading": heading,
        "command_x": np.where(pressed, 1.0, 0.0), "command_z": np.where(pressed, 0.0, 1.0),
        "clip": np.where(t >= turn_at, "walk_left_90@0", "walk@12"),
    }


def test_metrics_of_a_known_turn():
    """Decision latency is the wait until the motion changes, turn latency until the heading is
    within 30 degrees of the key, overshoot the walk on along the old heading meanwhile."""
    m = trial_metrics(_walk_then_turn(1.5), 1.0, math.radians(30.0))
    assert m["decision_s"] == pytest.approx(0.5, abs=1e-9)
    # Within 30 degrees of +X after turning 60 degrees: 2/3 s into the turn.
    assert m["turn_s"] == pytest.approx(0.5 + 2.0 / 3.0, abs=1.0 / 30.0 + 1e-9)
    assert 0.5 < m["overshoot_m"] < 0.5 + 2.0 / 3.0


def test_segment_names_count_as_their_clip():
    """Going on from one segment of a clip to the next is not a decision."""
    traj = _walk_then_turn(2.0)
    traj["clip"] = np.where(traj["t"] < 1.4, "walk@12", np.where(traj["t"] < 2.0, "walk@18",
                                                                      "walk_left_90@3<walk@24"))
    assert trial_metrics(traj, 1.0, math.radians(30.0))["decision_s"] == pytest.approx(1.0)


def test_trial_commands_hold_the_key_then_change():
    cfg = RESPONSIVENESS_DEFAULTS
    log = trial_commands("walk90", 3.0, -1.0, cfg)
    assert log[0].command == (0.0, 1.0) and log[-1].command == (-1.0, 0.0)
    assert all(r.command == (0.0, 1.0) for r in log if r.t < 3.0)
    stand = trial_commands("stand90", 3.0, 1.0, cfg)
    assert stand[0].command == (0.0, 0.0) and stand[-1].keys == ("right",)
    with pytest.raises(ValueError, match="unknown change"):
        trial_commands("moonwalk", 3.0, 1.0, cfg)


def test_experiment_runs_every_change_without_collision():
    """A small run: one trial per change for the tree and motion matching; every turn of the
    motion matching controller is answered, and nobody collides."""
    cfg = replace(RESPONSIVENESS_DEFAULTS, trials=1, follow_s=3.0)
    rows = run_responsiveness(cfg, controllers=(("fmt1", "builtin:default"),
                                                ("mm", "builtin:default")))
    assert len(rows) == 6 and all(r["collisions"] == 0 for r in rows)
    summary = summarise(rows)
    assert {(s["controller"], s["kind"]) for s in summary} == {
        (c, k) for c in ("fmt1", "mm") for k in ("walk90", "walk180", "stand90")
    }
    assert all(s["unanswered"] == 0 for s in summary if s["controller"] == "mm")


def test_cli_writes_the_tables(cli, tmp_path):
    code, out, err = cli("experiment", "responsiveness", "--trials", "1", "--out",
                         str(tmp_path / "r"))
    assert code == 0, err
    rows = list(csv.DictReader(open(tmp_path / "r" / "summary.csv")))
    assert {r["controller"] for r in rows} == {"canned", "greedy", "fmt1", "mm", "fmt5"}
    code, _, err = cli("experiment", "responsiveness", "--trials", "1", "--out",
                       str(tmp_path / "r"))
    assert code == 2 and "use --force" in err
    code, _, err = cli("experiment", "responsiveness", "--trials", "0", "--out",
                       str(tmp_path / "s"))
    assert code == 2 and err.startswith("error:")
