"""The responsiveness experiment: scripted key and stick changes, their metrics and plot."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

from motiontree.experiments import responsiveness
from motiontree.experiments.metrics import (
    METRICS_DEFAULTS,
    foot_contacts,
    lateral_offset,
    shown_slides,
    transition_frames,
)
from motiontree.experiments.responsiveness import (
    PATH_COLUMNS,
    RESPONSIVENESS_DEFAULTS,
    desired_path,
    plot_paths,
    run_responsiveness,
    summarise,
    sweep_metrics,
    trial_commands,
    trial_metrics,
    write_rows,
)
from motiontree.graph import load_graph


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


def test_lateral_overshoot_of_a_known_turn():
    """The walk on along +Z before the turn is the distance past the new line along +X; a path
    that stays on the line has none."""
    traj = _walk_then_turn(1.5)
    m = trial_metrics(traj, 1.0, math.radians(30.0))
    k0 = 30
    z_end = traj["root_z"][-1] - traj["root_z"][k0]
    assert m["lateral_m"] == pytest.approx(z_end, abs=1e-9)
    assert m["lateral_m"] >= m["overshoot_m"]
    straight = {"root_x": np.arange(10.0), "root_z": np.zeros(10)}
    assert lateral_offset(straight, 0, 10, (1.0, 0.0)) == 0.0
    assert lateral_offset(straight, 0, 10, (0.0, 2.0)) == pytest.approx(9.0)


def _sweep_traj(lag_s: float, dt: float = 1.0 / 30.0) -> dict[str, np.ndarray]:
    """A stick turning from +Z at 90 deg/s from 1 s for 2 s, and a heading that follows it
    exactly ``lag_s`` late."""
    t = np.arange(0.0, 5.0, dt)
    stick = np.radians(90.0) * np.clip(t - 1.0, 0.0, 2.0)
    heading = np.radians(90.0) * np.clip(t - 1.0 - lag_s, 0.0, 2.0)
    return {"t": t, "heading": heading, "command_x": np.sin(stick), "command_z": np.cos(stick),
            "root_x": np.zeros_like(t), "root_z": np.zeros_like(t),
            "clip": np.array(["walk"] * len(t), dtype=object)}


def test_sweep_error_and_lag_of_a_heading_that_follows_late():
    """A heading 0.5 s behind a stick turning 90 deg/s is 45 degrees off at most, on average a
    little less (it starts level), and the best alignment is the 0.5 s shift."""
    m = sweep_metrics(_sweep_traj(0.5), 30, 2.0, 1.5)
    assert m["sweep_lag_s"] == pytest.approx(0.5, abs=1e-9)
    assert m["sweep_max_deg"] == pytest.approx(45.0, abs=1e-6)
    assert 35.0 < m["sweep_mean_deg"] < 45.0
    exact = sweep_metrics(_sweep_traj(0.0), 30, 2.0, 1.5)
    assert exact["sweep_lag_s"] == 0.0 and exact["sweep_max_deg"] == pytest.approx(0.0, abs=1e-9)


def test_sweep_commands_turn_the_stick_steadily_then_stay():
    """A sweep is a stick (no keys) pushed up, turning at the configured rate after the change
    for the configured time, unit length throughout."""
    cfg = RESPONSIVENESS_DEFAULTS
    log = trial_commands("sweep", 3.0, -1.0, cfg)
    assert all(r.keys == () for r in log)
    ang = np.array([math.atan2(*r.command) for r in log])
    t = np.array([r.t for r in log])
    assert np.allclose(ang[t < 3.0], 0.0)
    mid = (t > 3.0) & (t < 3.0 + cfg.sweep_s)
    rate = np.diff(np.unwrap(ang[mid])) / np.diff(t[mid])
    assert np.allclose(rate, -math.radians(cfg.sweep_rate_deg_s))
    assert np.allclose(np.hypot(*np.array([r.command for r in log]).T), 1.0)
    end = -math.radians(cfg.sweep_rate_deg_s * cfg.sweep_s)
    assert log[-1].command == pytest.approx((math.sin(end), math.cos(end)), abs=1e-9)


def test_desired_path_walks_each_frames_direction_from_the_change():
    """From the root at the change, at the given speed along the command: a key gives a
    straight line, nothing is desired before the change."""
    traj = _walk_then_turn(1.5)
    want = desired_path(traj, 30, 2.0)
    assert np.isnan(want[:30]).all()
    assert want[30] == pytest.approx([traj["root_x"][30], traj["root_z"][30]])
    dt = traj["t"][1] - traj["t"][0]
    assert want[-1, 0] - want[30, 0] == pytest.approx(2.0 * dt * (len(want) - 31))
    assert np.allclose(want[30:, 1], traj["root_z"][30])


def test_jumps_inside_a_clip_are_transitions_when_the_clock_is_known():
    """A clip clock that skips ahead is a transition, one that moves on by a frame or wraps from
    the clip's end to its start is not; holds are not; without a clock only names count."""
    clips = np.array(["walk"] * 8 + ["turn"] * 2, dtype=object)
    clock = np.array([0, 1, 2, 9, 10, 11, 0.5, 1.5, 0, 1], dtype=float)
    hold = np.zeros(10, dtype=bool)
    got = transition_frames(clips, clock, hold, {"walk": 11.5, "turn": 40})
    assert got.tolist() == [3, 8]
    assert transition_frames(clips).tolist() == [8]
    hold[3] = True
    assert transition_frames(clips, clock, hold, {"walk": 11.5}).tolist() == [8]


def test_foot_slide_is_zero_for_planted_feet_and_the_travel_for_a_sliding_one():
    """The shown slide of a switch is graph build's measure over the frames around it: feet
    that stay put give 0, a planted foot pushed 1 cm a frame gives that travel."""
    clipset = load_graph("builtin:default").clipset
    contacts = foot_contacts(clipset)
    assert len(contacts.feet) >= 2
    pose = np.asarray(clipset.clips[clipset.index("idle")].positions[0], dtype=np.float64)
    joints = np.repeat(pose[None], 20, axis=0)
    assert shown_slides(joints, np.array([10]), contacts).tolist() == [0.0]
    slid = joints.copy()
    i = int(np.argmin(pose[contacts.feet, 1] - contacts.contact_y))
    assert pose[contacts.feet[i], 1] < contacts.contact_y[i]  # planted while idle
    slid[:, contacts.feet[i], 0] += 0.01 * np.arange(20)
    got = shown_slides(slid, np.array([10]), contacts)[0]
    # Frames k - 1 to k + slide_frames: slide_frames + 1 steps of 1 cm.
    assert got == pytest.approx(0.01 * (METRICS_DEFAULTS.slide_frames + 1))


def test_experiment_runs_every_change_without_collision(tmp_path):
    """A small run on both scenes: one trial per change for the tree and motion matching;
    every key change is answered by motion matching on the open floor, nobody collides, foot
    slide is measured, and the paths plot."""
    cfg = replace(RESPONSIVENESS_DEFAULTS, trials=1, follow_s=2.5)
    rows, paths = run_responsiveness(cfg, controllers=(("fmt1", "builtin:default"),
                                                       ("mm", "builtin:default")))
    assert len(rows) == 16 and all(r["collisions"] == 0 for r in rows)
    assert all(r["slide_cm"] is None or 0.0 <= r["slide_cm"] <= r["slide_max_cm"] for r in rows)
    assert any(r["transitions"] > 0 for r in rows)
    sweeps = [r for r in rows if r["kind"] == "sweep"]
    assert all(r["sweep_mean_deg"] is not None and r["turn_s"] is None for r in sweeps)
    summary = summarise(rows)
    assert {(s["scene"], s["controller"], s["kind"]) for s in summary} == {
        (sc, c, k) for sc in cfg.scenes for c in ("fmt1", "mm")
        for k in ("walk90", "walk180", "stand90", "sweep")
    }
    assert all(s["unanswered"] == 0 for s in summary
               if s["controller"] == "mm" and s["scene"] == "builtin:open")
    write_rows(paths, tmp_path / "paths.csv", PATH_COLUMNS)
    figs = plot_paths(tmp_path / "paths.csv", tmp_path)
    assert sorted(p.name for p in figs) == ["paths_corridor.png", "paths_open.png"]


def test_cli_writes_the_tables(cli, tmp_path, monkeypatch):
    """The command runs the table of controllers on the scenes given, writes the CSVs and a
    plot per scene, and answers bad input with one error line."""
    monkeypatch.setattr(responsiveness, "CONTROLLERS", (("canned", "builtin:default"),))
    code, out, err = cli("experiment", "responsiveness", "--trials", "1", "--scene",
                         "builtin:open", "--out", str(tmp_path / "r"))
    assert code == 0, err
    rows = list(csv.DictReader(open(tmp_path / "r" / "summary.csv")))
    assert {(r["scene"], r["controller"]) for r in rows} == {("builtin:open", "canned")}
    assert {r["kind"] for r in rows} == {"walk90", "walk180", "stand90", "sweep"}
    assert (tmp_path / "r" / "paths_open.png").is_file()
    code, _, err = cli("experiment", "responsiveness", "--trials", "1", "--out",
                       str(tmp_path / "r"))
    assert code == 2 and "use --force" in err
    code, _, err = cli("experiment", "responsiveness", "--trials", "0", "--out",
                       str(tmp_path / "s"))
    assert code == 2 and err.startswith("error:")
    code, _, err = cli("experiment", "responsiveness", "--scene", "builtin:castle", "--out",
                       str(tmp_path / "t"))
    assert code == 2 and err.startswith("error:") and "castle" in err
