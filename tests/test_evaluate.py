"""``motiontree evaluate``: metrics on hand-made runs, baselines, problem choice, the command."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given

from motiontree.control import CommandRecord, run_headless, trajectory_collisions
from motiontree.errors import InputError
from motiontree.experiments.baselines import (
    CannedPlanner,
    ClipFacts,
    boundary_class,
    canned_choice,
    command_class,
    greedy_config,
    make_canned,
)
from motiontree.experiments.evaluate import (
    RESULT_COLUMNS,
    SUMMARY_COLUMNS,
    EvaluateConfig,
    check_scen_fits_map,
    evaluate,
    first_step_headings,
    parse_planners,
    select_problems,
    summarise,
)
from motiontree.experiments.evaluate.planners import planner_run_kwargs
from motiontree.experiments.metrics import (
    clip_slides,
    command_adherence,
    crouch_fraction,
    foot_contacts,
    held_mask,
    problem_metrics,
    response_latencies,
    stalled_seconds,
    time_to_goal,
    walk_speed,
)
from motiontree.graph import load_graph
from motiontree.matching import MATCHING_DEFAULTS
from motiontree.planner import Planner, PlannerConfig, SelectStatus
from motiontree.scene import Scene
from motiontree.scene.collision import CollisionWorld
from motiontree.scene.formats import ScenProblem, read_movingai_grid, read_scen
from strategies import aabb_rows_and_boxes, toy_graph

GRAPH = load_graph("builtin:default")
DT = 1.0 / 30.0


def _traj(n: int, *, x=None, z=None, heading=None, cmd=None, forced=None, clip=None,
          aabb=None) -> dict[str, np.ndarray]:
    """A trajectory of ``n`` frames at 30 fps; unspecified columns are zeros."""
    t = np.arange(n) * DT
    zeros = np.zeros(n)
    cmd = np.zeros((n, 2)) if cmd is None else np.asarray(cmd, dtype=float)
    box = np.tile([-0.3, 0.0, -0.3, 0.3, 1.8, 0.3], (n, 1)) if aabb is None else np.asarray(aabb)
    out = {
        "frame": np.arange(n), "t": t,
        "clip": np.array(["walk"] * n if clip is None else clip, dtype=object),
        "root_x": zeros.copy() if x is None else np.asarray(x, float), "root_y": zeros + 1.0,
        "root_z": zeros.copy() if z is None else np.asarray(z, float),
        "heading": zeros.copy() if heading is None else np.asarray(heading, float),
        "tree_size": np.ones(n, dtype=np.int64), "camera": np.array(["c"] * n, dtype=object),
        "command_x": cmd[:, 0], "command_z": cmd[:, 1], "tests": np.zeros(n, dtype=np.int64),
        "forced_stop": np.zeros(n, dtype=np.int64) if forced is None else np.asarray(forced),
        "hold": np.zeros(n, dtype=np.int64),
    }
    for i, a in enumerate("xyz"):
        out[f"aabb_min_{a}"] = box[:, i].astype(float)
        out[f"aabb_max_{a}"] = box[:, 3 + i].astype(float)
    return out


# --------------------------------------------------------------------------- metrics


def test_adherence_is_the_angle_between_command_and_motion():
    """Walking straight along +Z with the key held 30 degrees off gives 30 degrees; frames with
    no key, or standing still, do not count."""
    n = 90
    z = np.concatenate((np.zeros(30), 1.3 * DT * np.arange(60)))  # stands 1 s, then walks
    cmd = np.tile([math.sin(math.radians(30)), math.cos(math.radians(30))], (n, 1))
    cmd[80:] = 0.0  # key released for the last frames
    traj = _traj(n, z=z, cmd=cmd)
    angle, frames = command_adherence(traj)
    assert angle == pytest.approx(30.0, abs=1e-9)
    # Standing frames (more than the 0.25 s window before the walk starts) and released
    # frames are left out.
    assert 0 < frames < 80 - 30 + 8
    assert command_adherence(_traj(n, z=z))[1] == 0  # no key at all: nothing to measure


def test_adherence_of_walking_against_the_key_is_180_degrees():
    """Walking along -X while the key points +X is the worst adherence."""
    n = 40
    traj = _traj(n, x=-1.0 * DT * np.arange(n), cmd=np.tile([1.0, 0.0], (n, 1)))
    assert command_adherence(traj)[0] == pytest.approx(180.0)


def test_latency_counts_until_the_heading_is_within_30_degrees():
    """A key turning the wish from +Z to +X at 1 s, answered by a turn of 110 deg/s from 1 s:
    the heading is within 30 degrees of +X from the first frame at or past 60/110 s later."""
    n = 120
    t = np.arange(n) * DT
    cmd = np.tile([0.0, 1.0], (n, 1))
    cmd[30:] = [1.0, 0.0]
    heading = np.radians(np.clip((t - 1.0) * 110.0, 0.0, 90.0))
    lat = response_latencies(_traj(n, heading=heading, cmd=cmd))
    # The key pressed at frame 0 agrees with the heading already: no response needed.
    assert lat.changes == 1 and list(lat.change_frames) == [30]
    first = int(np.ceil((1.0 + 60.0 / 110.0) * 30.0))
    assert lat.median_s == pytest.approx((first - 30) * DT)
    assert lat.answered == 1


def test_decision_latency_and_overshoot_of_a_change():
    """Walking +Z at 1 m/s, a key to +X at 1 s, a turning clip from 1.5 s that turns 90 deg/s:
    the motion changes 0.5 s after the key, and the root walks on 0.5 m and then along the
    arc until the heading is within 30 degrees of the key."""
    n = 120
    t = np.arange(n) * DT
    cmd = np.tile([0.0, 1.0], (n, 1))
    cmd[30:] = [1.0, 0.0]
    heading = np.radians(np.clip((t - 1.5) * 90.0, 0.0, 90.0))
    x, z = np.zeros(n), np.zeros(n)
    for k in range(1, n):
        x[k] = x[k - 1] + DT * math.sin(heading[k - 1])
        z[k] = z[k - 1] + DT * math.cos(heading[k - 1])
    clip = np.where(t >= 1.5, "walk_left_90", "walk")
    lat = response_latencies(_traj(n, x=x, z=z, heading=heading, cmd=cmd, clip=clip))
    assert list(lat.change_frames) == [30]
    assert lat.decision_median_s == pytest.approx(0.5, abs=1e-9)
    turned = 30 + int(np.flatnonzero(np.abs(heading[30:] - math.pi / 2)
                                     <= math.radians(30.0))[0])
    assert lat.overshoot_median_m == pytest.approx(z[turned] - z[30], abs=1e-9)
    assert 0.5 < lat.overshoot_median_m < 0.5 + 2.0 / 3.0


def test_no_motion_change_before_the_next_key_has_no_decision_latency():
    """A key replaced before the clip changes leaves no decision latency."""
    n = 60
    cmd = np.tile([1.0, 0.0], (n, 1))
    cmd[30:] = [-1.0, 0.0]
    lat = response_latencies(_traj(n, cmd=cmd))
    assert lat.changes == 2 and np.isnan(lat.decision_s).all()
    assert math.isnan(lat.decision_median_s)


def test_clip_slides_recompute_each_clip_end_switch_and_skip_early_ones():
    """A switch at the old clip's end gets graph build's slide of that clip pair, the same for
    every switch of that pair; a switch after the old clip played less than its length gets
    none."""
    cs = GRAPH.clipset
    n_start = int(cs.n_frames[cs.index("walk_start")])
    n_walk = int(cs.n_frames[cs.index("walk")])
    clip = (["walk_start"] * n_start + ["walk"] * n_walk + ["walk_stop"] * 10
            + ["walk_start"] * 5 + ["walk"] * 3)
    traj = _traj(len(clip), clip=clip)
    cache: dict[tuple[str, str], float] = {}
    got = clip_slides(traj, cs, foot_contacts(cs), cache)
    assert len(got) == 4
    assert np.isfinite(got[:2]).all() and 0.0 <= got[0] < 0.05
    assert set(cache) == {("walk_start", "walk"), ("walk", "walk_stop")}
    assert np.isnan(got[2:]).all()  # walk_stop and walk_start left after 10 and 5 frames


def test_on_a_baked_graph_the_recomputed_slide_is_the_slide_of_the_frames_shown():
    """A run of the default tree on a graph in segments: the slide ``clip_slides`` recomputes
    per transition (``baked``: the transition segments played as they are) equals, within a
    few millimetres, the slide of the joint positions the run showed around it; re-blending
    the baked segments as whole clips (``baked=False``) would add slide the player never
    shows."""
    from motiontree.control import ControlConfig, run_headless
    from motiontree.experiments.metrics import shown_slides, transition_frames
    from motiontree.graph import load_graph

    seg = load_graph("builtin:default-segments")
    assert seg.baked
    joints: list[np.ndarray] = []
    res = run_headless("builtin:obstacles", seg, 5, autopilot=True, seconds=12,
                       control_config=ControlConfig(draw_joints=True),
                       on_frame=lambda _k, st: joints.append(st.joints.copy()))
    traj = res.trajectory
    feet = foot_contacts(seg.clipset)
    frames = transition_frames([str(c) for c in traj["clip"]])
    assert len(frames) >= 5
    shown = shown_slides(np.array(joints), frames, feet)
    baked = clip_slides(traj, seg.clipset, feet, baked=True)
    ok = np.isfinite(baked)
    assert ok.sum() >= 5
    assert np.abs(baked[ok] - shown[ok]).max() < 0.005
    reblended = clip_slides(traj, seg.clipset, feet, baked=False)
    assert np.nanmean(reblended) > np.mean(baked[ok])


def test_summary_weights_the_slide_by_transitions_and_takes_medians_of_the_rest():
    rows = [{"planner": "p", "problem": i, "reached": True, "sim_s": 10.0, "forced_stops": 0,
             "adherence_deg": 10.0, "adherence_frames": 5, "command_changes": 1,
             "changes_answered": 1, "crouch_frac": 0.0, "mean_tree_size": 1.0, "wall_s": 1.0,
             "time_ratio": 1.0, "hold_frames": 0, "collision_frames": 0,
             "out_of_bounds_frames": 0, "latency_median_s": 0.5, "stalled_s": 0.0,
             "decision_median_s": d, "overshoot_median_m": o, "slide_cm": sl,
             "slide_max_cm": mx, "slide_transitions": k}
            for i, (d, o, sl, mx, k) in enumerate([(0.2, 1.0, 1.0, 2.0, 3), (0.4, 2.0, 3.0, 5.0, 1),
                                                  (math.nan, 3.0, math.nan, math.nan, 0)])]
    s = summarise(rows)[0]
    assert s["decision_median_s"] == pytest.approx(0.3)
    assert s["overshoot_median_m"] == pytest.approx(2.0)
    assert s["slide_cm"] == pytest.approx((3 * 1.0 + 1 * 3.0) / 4)
    assert s["slide_max_cm"] == 5.0 and s["slide_transitions"] == 4


def test_a_change_superseded_before_the_answer_has_no_latency():
    """A key held too briefly for the avatar to turn toward it, then another key: the first
    change stays unanswered, the second one is measured from its own frame."""
    n = 150
    cmd = np.tile([0.0, 1.0], (n, 1))
    cmd[30:45] = [-1.0, 0.0]  # -X for half a second, never reached
    cmd[45:] = [1.0, 0.0]  # then +X
    heading = np.zeros(n)
    heading[75:] = math.radians(80.0)  # the avatar faces near +X from frame 75
    lat = response_latencies(_traj(n, heading=heading, cmd=cmd))
    assert list(lat.change_frames) == [30, 45]
    assert np.isnan(lat.latency_s[0])
    assert lat.latency_s[1] == pytest.approx(30 * DT)
    assert lat.median_s == pytest.approx(30 * DT) and lat.answered == 1


def test_a_released_key_ends_the_wait():
    """Releasing the key before the heading arrives leaves the change unanswered, and pressing
    the same key again is a new change."""
    n = 100
    cmd = np.tile([1.0, 0.0], (n, 1))
    cmd[20:40] = 0.0
    heading = np.zeros(n)
    heading[60:] = math.radians(90.0)
    lat = response_latencies(_traj(n, heading=heading, cmd=cmd))
    assert list(lat.change_frames) == [0, 40]
    assert np.isnan(lat.latency_s[0]) and lat.latency_s[1] == pytest.approx(20 * DT)


def test_forced_stops_hold_and_crouch_are_counted_from_the_rows():
    """Two forced stops in 3 s are 40 stops a minute; a third of the frames in a crouch clip is
    a crouch use of one third."""
    n = 91  # t from 0 to 3 s
    forced = np.zeros(n, dtype=np.int64)
    forced[[10, 50]] = 1
    clips = ["walk"] * 61 + ["crouch_walk"] * 30
    traj = _traj(n, forced=forced, clip=clips)
    m = problem_metrics(traj, None, goal=(100.0, 100.0, 1.0), boxes=np.zeros((0, 6)),
                        bounds=np.array([-10.0, -10.0, 10.0, 10.0]), optimal_m=10.0,
                        walk_speed_mps=1.25, crouch_clips={"crouch_walk"})
    assert m["forced_stops"] == 2
    assert m["stops_per_min"] == pytest.approx(40.0)
    assert m["crouch_frac"] == pytest.approx(30 / 91)
    assert not m["reached"] and math.isnan(m["time_ratio"])
    assert m["optimal_time_s"] == pytest.approx(8.0)


def test_time_to_goal_and_time_ratio():
    """The first frame inside the goal circle (rim included) gives the time; the ratio divides
    it by optimal length over walking speed."""
    n = 60
    x = 0.1 * np.arange(n)  # 3 m/s
    traj = _traj(n, x=x)
    assert time_to_goal(traj, (4.0, 0.0, 0.5)) == pytest.approx(35 * DT)
    m = problem_metrics(traj, None, goal=(4.0, 0.0, 0.5), boxes=np.zeros((0, 6)),
                        bounds=np.array([-1.0, -1.0, 10.0, 1.0]), optimal_m=3.5,
                        walk_speed_mps=1.4, crouch_clips=())
    assert m["reached"] and m["time_ratio"] == pytest.approx((35 * DT) / 2.5)


def test_a_known_collision_and_a_touch():
    """An AABB sharing volume with a box collides; one touching its face does not; one past
    the floor's edge is out of bounds."""
    aabb = np.array([
        [0.0, 0.0, 0.0, 1.0, 1.8, 1.0],  # overlaps the box
        [2.0, 0.0, 0.0, 3.0, 1.8, 1.0],  # touches the box's +x face at x = 2
        [5.0, 0.0, 0.0, 6.5, 1.8, 1.0],  # leaves the floor at x = 6
        [5.0, 1.5, 0.0, 6.0, 1.8, 1.0],
    ])
    boxes = np.array([[0.5, 0.0, 0.5, 2.0, 1.0, 2.0]])
    traj = _traj(4, aabb=aabb)
    hit, out = trajectory_collisions(traj, boxes, np.array([-1.0, -1.0, 6.0, 6.0]))
    assert hit.tolist() == [True, False, False, False]
    assert out.tolist() == [False, False, True, False]


@given(aabb_rows_and_boxes())
def test_collision_check_agrees_with_a_brute_force_loop(case):
    """The independent check flags exactly the frames a loop over every frame and box finds
    (open-interval overlap)."""
    cols, boxes = case
    bounds = np.array([0.5, 0.5, 5.0, 5.0])
    ours = trajectory_collisions(cols, boxes, bounds)
    for i in range(len(ours[0])):
        lo = [cols[f"aabb_min_{a}"][i] for a in "xyz"]
        hi = [cols[f"aabb_max_{a}"][i] for a in "xyz"]
        brute = any(all(lo[k] < b[3 + k] and b[k] < hi[k] for k in range(3)) for b in boxes)
        assert ours[0][i] == brute


def test_held_frames_come_from_the_command_log():
    """A key counts as held where the log has keys and the planner got a direction."""
    traj = _traj(3, cmd=[[0.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    recs = [CommandRecord(0, 0.0, (0.0, 1.0), ("up",)), CommandRecord(1, DT, (0.0, 0.0), ()),
            CommandRecord(2, 2 * DT, (0.0, 0.0), ())]
    assert held_mask(traj, recs).tolist() == [True, False, False]
    assert held_mask(traj).tolist() == [True, True, False]
    assert crouch_fraction(_traj(0), {"x"}) == 0.0


def test_walk_speed_is_the_builtin_walk_clip():
    """The built-in graph walks at its walk clip's speed (1.452 m in 33 frames at 30 fps)."""
    speed, name = walk_speed(GRAPH.clipset)
    assert name == "walk"
    i = GRAPH.clipset.index("walk")
    ep = GRAPH.clipset.end_pose[i]
    assert speed == pytest.approx(math.hypot(ep[0], ep[1]) * 30.0 / GRAPH.clipset.n_frames[i])
    assert 1.2 < speed < 1.45


# --------------------------------------------------------------------------- baselines


@pytest.mark.parametrize(
    ("root", "deg", "want"),
    [("idle", None, "idle"), ("idle", 5.0, "walk_start"), ("idle", 80.0, "turn_left_90"),
     ("idle", -170.0, "turn_right_90"), ("walk", None, "walk_stop"), ("walk", 0.0, "walk"),
     ("walk", 25.0, "walk_left_30"), ("walk", -40.0, "walk_right_30"),
     ("walk_start", 100.0, "walk_left_90"), ("walk", -120.0, "walk_right_90"),
     ("crouch_idle", None, "crouch_idle"), ("crouch_walk", 10.0, "stand_up")],
)
def test_canned_table_on_the_builtin_graph(root, deg, want):
    """The canned table picks by boundary class, command class, tags and turn angles."""
    facts = ClipFacts.of(GRAPH.clipset)
    r = GRAPH.clipset.index(root)
    rel = None if deg is None else math.radians(deg)
    got = canned_choice(facts, GRAPH.successors(r), rel, GRAPH.successors)
    assert GRAPH.clipset.names[got] == want


def test_canned_table_works_on_a_graph_with_other_names():
    """On a toy graph (idle, walk, 45-degree arcs) the table finds its clips by tags and turns."""
    g = toy_graph()
    facts = ClipFacts.of(g.clipset)
    names = g.clipset.names
    assert boundary_class(facts, g.successors(1)) == "standing"
    assert names[canned_choice(facts, g.successors(1), None, g.successors)] == "idle"
    assert names[canned_choice(facts, g.successors(1), 0.1, g.successors)] == "walk"
    # No clip turns in place here: the closest moving turn stands in.
    assert names[canned_choice(facts, g.successors(1), 1.4, g.successors)] == "left"
    assert names[canned_choice(facts, g.successors(1), -1.4, g.successors)] == "right"
    assert [command_class(a) for a in (None, 0.1, 0.8, 2.0, 3.0)] == [
        "rest", "ahead", "slight", "turn", "behind"]


def _wall_scene(gap_m: float) -> Scene:
    """A wall across +Z, ``gap_m`` in front of an avatar at the origin facing +Z."""
    boxes = np.array([[-5.0, 0.0, gap_m, 5.0, 2.5, gap_m + 0.5]])
    return Scene(name="wall", boxes=boxes, kinds=("wall",), start=np.array([0.0, 0.0, 0.0]),
                 goal=np.array([0.0, -4.0, 0.5]), cameras=(),
                 bounds=np.array([-6.0, -6.0, 6.0, 6.0]))


def test_canned_stops_at_a_wall_instead_of_colliding():
    """Walking into a wall with the canned table ends in forced stops (idle), never in a
    collision; the planner interface behaves like the tree's."""
    scene = _wall_scene(3.0)
    planner = CannedPlanner(GRAPH, CollisionWorld(scene.boxes, scene.bounds))
    idle = GRAPH.clipset.index("idle")
    planner.reset(idle, scene.start)
    planner.set_command(np.array([0.0, 1.0]))
    seen = []
    for _ in range(8):
        sel = planner.select_next()
        seen.append((GRAPH.clipset.names[sel.clip], sel.status))
    assert seen[0] == ("walk_start", SelectStatus.OK)
    assert ("idle", SelectStatus.FALLBACK) in seen
    assert planner.size == 1 and planner.grow(None).tests == 0  # type: ignore[arg-type]
    assert planner.snapshot().size == 1
    with pytest.raises(ValueError):
        planner.reset(idle, np.array([0.0, 3.2, 0.0]))  # inside the wall


def test_canned_and_greedy_drive_the_same_frame_loop_without_collisions():
    """Through ``run_headless`` the canned table hits the wall as forced stops and the greedy
    planner keeps a one-clip tree; neither collides."""
    scene = _wall_scene(4.0)
    recs = [CommandRecord(k, k * DT, (0.0, 1.0), ("up",)) for k in range(180)]
    canned = run_headless(scene, GRAPH, commands=recs, seconds=6.0, planner_factory=make_canned)
    assert canned.summary["strategy_name"] == "canned" and canned.summary["strategy"] is None
    assert canned.summary["forced_stops"] >= 1
    greedy = run_headless(scene, GRAPH, 1, commands=recs, seconds=6.0,
                          planner_config=greedy_config())
    assert greedy.summary["max_tree_size"] <= 1 + max(
        len(GRAPH.successors(c)) for c in range(GRAPH.clipset.n_clips))
    for r in (canned, greedy):
        hit, out = trajectory_collisions(r.trajectory, scene.boxes, scene.bounds)
        assert not hit.any() and not out.any()


def test_greedy_is_the_planner_looking_one_clip_ahead():
    """The greedy baseline's tree holds the root and its feasible successors, nothing deeper."""
    scene = _wall_scene(10.0)
    p = Planner(GRAPH, CollisionWorld(scene.boxes, scene.bounds), greedy_config())
    walk = GRAPH.clipset.index("walk")
    p.reset(walk, scene.start)
    p.set_command(np.array([0.0, 1.0]))
    from motiontree.planner import TestBudget

    p.grow(TestBudget(10_000))
    snap = p.snapshot()
    assert snap.depth.max() == 1 and snap.size == 1 + len(GRAPH.successors(walk))
    assert GRAPH.clipset.names[p.select_next().clip] == "walk"


# --------------------------------------------------------------------------- problems


def _problem(line: int, bucket: int, length: float, start=(1, 1), goal=(2, 1)) -> ScenProblem:
    return ScenProblem(bucket, "m.map", 8, 6, start[0], start[1], goal[0], goal[1], length, line)


def test_problem_choice_spreads_over_buckets_and_skips_long_ones():
    """Problems come evenly from the buckets; ones too long for the time limit are skipped;
    the same seed gives the same choice."""
    probs = [_problem(10 * b + k, b, 4.0 * b + k) for b in range(10) for k in range(3)]
    kw = dict(cell_m=1.0, walk_speed_mps=1.0, time_limit_s=50.0, time_slack=2.5)
    chosen, skipped = select_problems(probs, count=4, bucket=None, seed=3, **kw)
    # 20 s at 1 m/s: lengths up to 20 cells (buckets 0-5, bucket 5 only its first problem).
    assert skipped == sum(p.optimal_length > 20.0 for p in probs)
    assert sorted({p.bucket for p in chosen}) == [0, 2, 3, 5]
    assert chosen == select_problems(probs, count=4, bucket=None, seed=3, **kw)[0]
    many, _ = select_problems(probs, count=14, bucket=None, seed=3, **kw)
    assert len(many) == 14
    assert len({p.line for p in many}) == len(many)
    only, _ = select_problems(probs, count=None, bucket=2, seed=0, **kw)
    assert [p.bucket for p in only] == [2, 2, 2]


def test_first_step_follows_an_optimal_grid_path(tmp_path):
    """Facing the goal would face a wall here; the first optimal step goes round it."""
    path = tmp_path / "u.map"
    path.write_text("type octile\nheight 4\nwidth 5\nmap\n.....\n.@@@.\n.@.@.\n.....\n")
    grid = read_movingai_grid(path)
    # From (2, 2) inside the U the only way out is down (+Z), although the goal lies above.
    heading = first_step_headings(grid, [_problem(1, 0, 7.0, start=(2, 2), goal=(2, 0))])[0]
    assert heading == pytest.approx(0.0)
    # Two equally short ways round the wall (along row 0 or down column 0): the one closer
    # to the straight line to the goal wins, +X.
    h2 = first_step_headings(grid, [_problem(2, 0, 7.0, start=(0, 0), goal=(4, 3))])[0]
    assert h2 == pytest.approx(math.pi / 2)


def test_planner_names_and_scenario_checks(tmp_path):
    """Unknown planners and scenarios of another map are one-line input errors."""
    assert parse_planners("canned, fmt1") == ("canned", "fmt1")
    with pytest.raises(InputError, match="unknown planner 'fmt9'"):
        parse_planners("fmt9")
    with pytest.raises(InputError, match="named twice"):
        parse_planners("fmt1,fmt1")
    _write_tiny(tmp_path)
    grid = read_movingai_grid(tmp_path / "tiny.map")
    with pytest.raises(InputError, match="for a 9 x 6 map"):
        check_scen_fits_map([ScenProblem(0, "x", 9, 6, 1, 1, 2, 1, 1.0, 3)], grid, "s.scen")
    with pytest.raises(InputError, match="blocked"):
        check_scen_fits_map([ScenProblem(0, "x", 8, 6, 0, 0, 2, 1, 1.0, 3)], grid, "s.scen")


# --------------------------------------------------------------------------- end to end


_TINY_MAP = """type octile
height 6
width 8
map
@@@@@@@@
@......@
@.@@@@.@
@......@
@......@
@@@@@@@@
"""
_TINY_SCEN = ("version 1\n"
              "0\ttiny.map\t8\t6\t1\t1\t6\t1\t5.00000000\n"
              "1\ttiny.map\t8\t6\t1\t4\t6\t3\t5.41421356\n")


def _write_tiny(folder):
    (folder / "tiny.map").write_text(_TINY_MAP)
    (folder / "tiny.scen").write_text(_TINY_SCEN)
    return folder / "tiny.map", folder / "tiny.scen"


def _rows(path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_cli_evaluates_two_problems_end_to_end(tmp_path, cli):
    """'motiontree evaluate' runs every named planner on both problems of a small map, writes
    the results, the summary and the plots, and refuses to overwrite them without --force."""
    map_path, scen_path = _write_tiny(tmp_path)
    out = tmp_path / "out"
    args = ["evaluate", "--map", str(map_path), "--scen", str(scen_path), "--problems", "2",
            "--planners", "canned,greedy,fmt1,fmt3", "--time-limit", "40", "--out", str(out)]
    code, stdout, err = cli(*args)
    assert code == 0, err
    rows = _rows(out / "results.csv")
    assert tuple(rows[0]) == RESULT_COLUMNS
    assert [(r["problem"], r["planner"]) for r in rows] == [
        (p, n) for p in ("2", "3") for n in ("canned", "greedy", "fmt1", "fmt3")]
    for r in rows:
        assert r["error"] == "" and r["collision_frames"] == "0"
        assert r["out_of_bounds_frames"] == "0"
    fmt1 = [r for r in rows if r["planner"] == "fmt1"]
    assert all(r["reached"] == "true" for r in fmt1)
    assert all(float(r["time_ratio"]) > 0.5 for r in fmt1)
    summary = _rows(out / "summary.csv")
    assert tuple(summary[0]) == SUMMARY_COLUMNS
    assert [s["planner"] for s in summary] == ["canned", "greedy", "fmt1", "fmt3"]
    for name in ("success.png", "time_ratio.png", "evaluation.json"):
        assert (out / name).stat().st_size > 0
    assert "fmt1" in stdout and "walking speed 1.32 m/s" in err
    code, _, err = cli(*args)
    assert code == 2 and err.startswith("error:") and "--force" in err
    assert len(err.strip().splitlines()) == 1
    # Several evaluations side by side, from their CSVs alone.
    code, _, err = cli("evaluate-plots", str(out / "results.csv"),
                       str(out / "results.csv"), "--prefix", str(tmp_path / "both"))
    assert code == 0, err
    from PIL import Image

    for name in ("both_success.png", "both_time_ratio.png"):
        with Image.open(tmp_path / name) as img:
            assert img.mode == "P"  # 256 colours, as every figure of the docs


def test_evaluation_is_deterministic_whatever_the_worker_count(tmp_path):
    """With a test budget the rows repeat exactly, in one process or over two."""
    map_path, scen_path = _write_tiny(tmp_path)
    cfg = EvaluateConfig(planners=("canned", "fmt1"), time_limit_s=40.0, seed=5)
    a = evaluate(map_path, scen_path, cfg, count=2)
    b = evaluate(map_path, scen_path, EvaluateConfig(**{**cfg.__dict__, "workers": 2}), count=2)

    def strip(rows):  # wall-clock time aside; nan compares unequal to itself
        return [{k: repr(v) for k, v in r.items() if k != "wall_s"} for r in rows]

    assert strip(a.rows) == strip(b.rows)
    assert a.info["problems"] == [2, 3]
    s = summarise(a.rows)
    assert [r["planner"] for r in s] == ["canned", "fmt1"]
    assert s[1]["success_rate"] == 1.0


def test_cli_input_errors_are_one_line(tmp_path, cli):
    """A missing map, an unknown planner, an empty bucket: 'error: ...' and exit code 2."""
    map_path, scen_path = _write_tiny(tmp_path)
    base = ["evaluate", "--map", str(map_path), "--scen", str(scen_path), "--out",
            str(tmp_path / "o")]
    for extra, words in (
        (["--planners", "fmt7"], "unknown planner"),
        (["--bucket", "9"], "no problem in bucket 9"),
        (["--budget-tests", "5", "--budget-ms", "2"], "choose one budget"),
        (["--time-limit", "5"], "no problem is short enough"),
    ):
        code, _, err = cli(*base, *extra)
        assert code == 2 and err.startswith("error:") and words in err, err
        assert len(err.strip().splitlines()) == 1
    code, _, err = cli("evaluate", "--map", str(tmp_path / "no.map"),
                       "--scen", str(scen_path), "--out", str(tmp_path / "o"))
    assert code == 2 and "no such file" in err


def test_a_benchmark_maze_problem_pair(shared_data, tmp_path):
    """Two real maze problems (Moving AI maze-32-32-2 at 1.25 m cells, 2.5 m corridors): no
    planner collides, lengths are the scenario's in metres, times are no faster than walking
    the optimal path allows (the goal circle saves at most half a cell)."""
    d = shared_data / "movingai"
    cfg = EvaluateConfig(cell_m=1.25, planners=("canned", "fmt1"), time_limit_s=45.0)
    ev = evaluate(d / "maze-32-32-2.map", d / "maze-32-32-2-random-1.scen", cfg, count=2)
    assert len(ev.rows) == 4
    # The tree reaches both goals (a test-count budget: the runs repeat exactly), so the time
    # check below has rows to check.
    assert all(r["reached"] for r in ev.rows if r["planner"] == "fmt1")
    scen = {p.line: p for p in read_scen(d / "maze-32-32-2-random-1.scen")}
    for r in ev.rows:
        assert r["collision_frames"] == 0 and r["out_of_bounds_frames"] == 0
        assert r["optimal_m"] == pytest.approx(1.25 * scen[r["problem"]].optimal_length)
        if r["reached"]:
            slack_s = 0.5 * 1.25 / ev.info["walk_speed_mps"]
            assert r["time_to_goal_s"] >= r["optimal_time_s"] - slack_s - 1e-9
    assert ev.info["walk_clip"] == "walk"


# --------------------------------------------------------------------------- motion matching


def test_planner_registry_names_every_controller():
    """The registry holds the tree, the baselines and both motion matching controllers; every
    name selects a planner of that name in the frame loop."""
    from motiontree.experiments.evaluate import PLANNERS

    assert PLANNERS == ("canned", "greedy", "fmt0", "fmt1", "fmt2", "fmt3", "fmt4", "fmt5",
                        "mm", "mm-blind")
    assert EvaluateConfig().planners == PLANNERS
    assert parse_planners("mm, mm-blind") == ("mm", "mm-blind")
    for name, want in (("mm", "mm"), ("mm-blind", "mm-blind"), ("canned", "canned"),
                       ("fmt5", "trajectory"), ("fmt1", "command")):
        kw = planner_run_kwargs(name)
        res = run_headless("builtin:open", GRAPH, autopilot=True, seconds=1.0, **kw)
        assert res.summary["strategy_name"] == want
    with pytest.raises(ValueError, match="unknown planner 'mm2'"):
        planner_run_kwargs("mm2")


def test_cli_evaluates_motion_matching_beside_the_tree(tmp_path, cli):
    """'evaluate --planners mm,mm-blind,fmt1' prints a row for each and records every
    planner's full configuration in evaluation.json; mm-blind's collision frames are the
    independent checker's count on its trajectory, as everyone's."""
    map_path, scen_path = _write_tiny(tmp_path)
    out = tmp_path / "out"
    code, stdout, err = cli("evaluate", "--map", str(map_path), "--scen", str(scen_path),
                            "--problems", "2", "--planners", "mm,mm-blind,fmt1",
                            "--time-limit", "40", "--out", str(out))
    assert code == 0, err
    lines = [ln.split() for ln in stdout.splitlines()]
    assert [ln[0] for ln in lines if ln and ln[0] in ("mm", "mm-blind", "fmt1")] == [
        "mm", "mm-blind", "fmt1"]
    rows = _rows(out / "results.csv")
    assert [r["planner"] for r in rows] == ["mm", "mm-blind", "fmt1"] * 2
    info = json.loads((out / "evaluation.json").read_text())
    cfgs = info["planner_configs"]
    assert set(cfgs) == {"mm", "mm-blind", "fmt1"}
    assert cfgs["mm"]["MatchingConfig"]["blind"] is False
    assert cfgs["mm-blind"]["MatchingConfig"]["blind"] is True
    assert cfgs["mm"]["MatchingConfig"]["horizon_s"] == MATCHING_DEFAULTS.horizon_s
    assert cfgs["fmt1"]["PlannerConfig"]["max_depth"] == PlannerConfig().max_depth
    assert cfgs["fmt1"]["strategy"] == 1
    assert info["shared_configs"]["ControlConfig"]["tests_per_frame"] == 200
    for r in rows:
        assert r["error"] == ""
        if r["planner"] != "mm-blind":
            assert r["collision_frames"] == "0"


def test_mm_blind_collisions_come_from_its_trajectory():
    """Held straight into a wall, mm-blind reports no forced stop (it sees no obstacle), yet
    its collision frames are the checker's count on the rows it played, and positive; mm
    with its obstacle rule never collides there."""
    scene = _wall_scene(3.0)
    recs = [CommandRecord(k, k * DT, (0.0, 1.0), ("up",)) for k in range(180)]
    counts = {}
    for name in ("mm-blind", "mm"):
        res = run_headless(scene, GRAPH, commands=recs, stop_at_goal=False,
                           **planner_run_kwargs(name))
        hit, _ = trajectory_collisions(res.trajectory, scene.boxes, scene.bounds)
        m = problem_metrics(res.trajectory, res.commands, goal=scene.goal, boxes=scene.boxes,
                            bounds=scene.bounds, optimal_m=4.0, walk_speed_mps=1.32,
                            crouch_clips=frozenset())
        assert m["collision_frames"] == int(hit.sum())
        assert m["forced_stops"] == int(res.trajectory["forced_stop"].sum())
        counts[name] = (m["collision_frames"], m["forced_stops"])
    assert counts["mm-blind"][0] > 0 and counts["mm-blind"][1] == 0
    assert counts["mm"][0] == 0


def test_evaluate_paths_repeats_the_evaluations_runs(tmp_path, cli):
    """'evaluate-paths' runs a problem again with the evaluation's seed and heading: its runs
    give the evaluation's rows (same time to goal, same collision frames), and it draws them;
    a line the evaluation did not choose, or fmt3, is a one-line error."""
    from motiontree.experiments.evaluate.paths import problem_paths

    map_path, scen_path = _write_tiny(tmp_path)
    cfg = EvaluateConfig(planners=("mm", "fmt1"), time_limit_s=40.0)
    ev = evaluate(map_path, scen_path, cfg, count=2)
    pp = problem_paths(map_path, scen_path, 3, replace(cfg, problems=2))
    for r in (r for r in ev.rows if r["problem"] == 3):
        s = pp.summaries[r["planner"]]
        assert s["reached_goal"] == r["reached"]
        assert s["time_to_goal_s"] == pytest.approx(r["time_to_goal_s"])
        hit, _ = trajectory_collisions(pp.trajectories[r["planner"]], pp.scene.boxes,
                                  pp.scene.bounds)
        assert int(hit.sum()) == r["collision_frames"]
    out = tmp_path / "paths.png"
    base = ["evaluate-paths", "--map", str(map_path), "--scen", str(scen_path),
            "--problems", "2"]
    code, _, err = cli(*base, "--problem", "3", "--planners", "mm,fmt1", "--out", str(out))
    assert code == 0, err
    assert out.stat().st_size > 0 and "mm: " in err and "fmt1: " in err
    for extra, words in ((["--problem", "7"], "line 7 is not one of"),
                         (["--problem", "3", "--planners", "fmt3"], "statistics")):
        code, _, err = cli(*base, *extra, "--out", str(tmp_path / "x.png"))
        assert code == 2 and err.startswith("error:") and words in err, err


def test_stalled_seconds_count_a_held_key_that_gets_nowhere():
    """A root that walks for 4 s and then circles a 0.8 m loop for 8 s with the key held is
    stalled (within 1 m of where it was 5 s before) from 9 s at the latest, and from 8 s at
    the earliest, when the walk's last metre leaves the window; walking on or releasing the
    key is no stall."""
    dt = 1.0 / 30.0
    t = np.arange(0.0, 12.0, dt)
    walking = t < 4.0
    ang = (t - 4.0) * 2.0
    x = np.where(walking, 0.0, 0.4 * np.sin(ang))
    z = np.where(walking, t, 4.0 + 0.4 * (1.0 - np.cos(ang)))
    traj = {"t": t, "root_x": x, "root_z": z}
    held = np.ones(len(t), dtype=bool)
    stalled = stalled_seconds(traj, held)
    assert 3.0 - 0.2 <= stalled <= 3.0 + 1.0 + 0.2
    assert stalled_seconds(traj, np.zeros(len(t), dtype=bool)) == 0.0
    straight = {"t": t, "root_x": np.zeros(len(t)), "root_z": t * 1.0}
    assert stalled_seconds(straight, held) == 0.0
