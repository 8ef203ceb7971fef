"""Motion matching: the database, the search backends, the controller in the frame loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from motiontree.control import ControlConfig
from motiontree.control.budget import BudgetSpec
from motiontree.control.playback import Playback
from motiontree.control.runner import run_headless, trajectory_collisions
from motiontree.graph import load_graph
from motiontree.matching import (
    FEATURE_GROUPS,
    MATCHING_DEFAULTS,
    KDTreeSearch,
    MatchingConfig,
    bench_matching,
    database_build,
    make_mm,
    make_mm_blind,
    search_brute,
    search_brute_numpy,
)
from motiontree.matching.search import make_search
from motiontree.motion.clip import clip_origin_pose, pose_compose
from motiontree.planner import InterruptingPlanner, MotionPlanner, SelectStatus
from motiontree.scene import load_scene
from motiontree.scene.collision import CollisionWorld, frame_aabbs_world

GRAPH = load_graph("builtin:default")
FAST = ControlConfig(draw_joints=False)
BUDGET = BudgetSpec(tests=200)


# -- the search ------------------------------------------------------------------------------


@st.composite
def search_cases(draw):
    """Small-integer rows (exact costs, so ties are exact), with repeated rows and a mask."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(1, 300))
    d = draw(st.integers(1, 12))
    span = draw(st.integers(1, 4))
    feats = rng.integers(-span, span + 1, size=(n, d)).astype(np.float64)
    if n > 2:  # ties: copy some rows over later ones
        k = int(rng.integers(1, n))
        feats[rng.integers(0, n, size=k)] = feats[rng.integers(0, n, size=k)]
    query = rng.integers(-span, span + 1, size=d).astype(np.float64)
    allowed = rng.random(n) < draw(st.sampled_from([1.0, 0.7, 0.1, 0.0]))
    return feats, query, allowed


@given(search_cases())
def test_kernel_and_kdtree_return_the_true_nearest_allowed_row_lowest_index_on_ties(case):
    """Both backends give the numpy oracle's row and cost: the least-cost allowed row, the
    lowest index among equal costs, (-1, inf) when nothing is allowed."""
    feats, query, allowed = case
    want = search_brute_numpy(feats, query, allowed)
    costs = np.where(allowed, np.sum((feats - query) ** 2, axis=1), np.inf)
    if want[0] >= 0:
        assert want[0] == int(np.flatnonzero(costs == costs.min())[0])
    kd = KDTreeSearch(feats, first_k=2)
    for got in (search_brute(feats, query, allowed), kd(query, allowed)):
        assert int(got[0]) == want[0]
        assert float(got[1]) == want[1]


def test_unknown_search_backend_is_refused():
    """A backend name that does not exist is a ValueError naming the choices."""
    with pytest.raises(ValueError, match="brute, kdtree or auto"):
        make_search(np.zeros((3, 2)), "ball")


# -- the database ----------------------------------------------------------------------------


def test_database_has_one_row_per_clip_frame_in_clip_order():
    """Rows run over every clip's frames in order; row(c, f) inverts (row_clip, row_frame)."""
    db = database_build(GRAPH)
    cs = GRAPH.clipset
    assert db.n_rows == int(cs.n_frames.sum()) and db.n_features == 27
    for c in range(cs.n_clips):
        for f in (0, int(cs.n_frames[c]) - 1):
            r = db.row(c, f)
            assert (db.row_clip[r], db.row_frame[r]) == (c, f)


def test_trajectory_features_are_the_future_root_in_the_frames_ground_frame():
    """Inside a clip, the trajectory features are root_track[f + k] seen from root_track[f];
    past the end they continue through the continuation placed at the end pose."""
    db = database_build(GRAPH)
    cs = GRAPH.clipset
    walk = cs.index("walk_left_90")
    tr = cs.clips[walk].root_track
    f = 2  # the last future sample, 30 frames on, is still inside the 33-frame turn
    for j, k in enumerate(MATCHING_DEFAULTS.future_frames):
        d = tr[f + k, :2] - tr[f, :2]
        h = tr[f, 2]
        local = (d[0] * math.cos(h) - d[1] * math.sin(h), d[0] * math.sin(h) + d[1] * math.cos(h))
        assert np.allclose(db.raw[db.row(walk, f), 2 * j : 2 * j + 2], local)
        dh = tr[f + k, 2] - h
        assert np.allclose(db.raw[db.row(walk, f), 6 + 2 * j : 8 + 2 * j],
                           (math.sin(dh), math.cos(dh)))
    # the last frame: 10 frames on is frame 9 of the continuation, placed at the end pose
    last = int(cs.n_frames[walk]) - 1
    nxt = int(db.continuation[walk])
    assert nxt in set(GRAPH.successors(walk).tolist())
    end = cs.end_pose[walk]
    fut = pose_compose(end, cs.clips[nxt].root_track[9])
    d = fut[:2] - tr[last, :2]
    h = tr[last, 2]
    local = (d[0] * math.cos(h) - d[1] * math.sin(h), d[0] * math.sin(h) + d[1] * math.cos(h))
    assert np.allclose(db.raw[db.row(walk, last), 0:2], local)


def test_each_group_is_normalised_to_its_weight():
    """After normalisation every column has mean 0 and each group's mean column deviation
    equals the group's weight (so weights, not units, set the balance)."""
    cfg = MatchingConfig(weight_traj_dir=3.0, weight_hip_vel=0.5)
    db = database_build(GRAPH, cfg)
    assert np.allclose(db.features.mean(axis=0), 0.0, atol=1e-9)
    col = 0
    for (_, width), w in zip(FEATURE_GROUPS, cfg.weights(), strict=True):
        assert math.isclose(float(db.features[:, col : col + width].std(axis=0).mean()), w,
                            rel_tol=1e-9)
        col += width


def test_bench_reports_sizes_and_timings():
    """bench_matching names the database size and a positive time per backend."""
    got = bench_matching(GRAPH, n_queries=20)
    assert got["frames"] == int(GRAPH.clipset.n_frames.sum()) and got["features"] == 27
    assert got["default_backend"] == "brute"
    assert all(got[k] > 0 for k in ("brute_us", "kdtree_us", "default_us"))


# -- playback with a start frame -------------------------------------------------------------


def test_playback_start_frame_shows_that_frame_at_the_given_pose():
    """Starting at frame s puts frame s's root at the pose given; the clip's origin is where
    its frame 0 would be, and the shown frame is s."""
    cs = GRAPH.clipset
    pb = Playback(cs)
    c = cs.index("walk_left_90")
    pose = np.array([3.0, -1.0, 0.7])
    pb.start(c, pose, 0.0, blend=False, start_frame=17)
    s = pb.sample()
    assert s.frame == 17 and np.allclose(s.ground, pose)
    assert np.allclose(pb.pose, clip_origin_pose(cs, c, 17, pose))
    with pytest.raises(ValueError, match="start frame"):
        pb.start(c, pose, start_frame=int(cs.n_frames[c]))


def test_a_jump_mid_clip_keeps_the_drawn_pose_and_its_velocity():
    """Switching from walk (mid-clip) to walk_right_30 at frame 7: the drawn local pose right
    after the switch is the old one, its joints turning at the old rate; the root height moves
    at the old rate, or at the new clip's when the offset would first grow (Bollo's hold)."""
    cs = GRAPH.clipset
    pb = Playback(cs, blend_frames=6.0)
    pb.start(cs.index("walk"), np.zeros(3), 0.0, blend=False)
    pb.advance(10.25)
    eps = 1e-4
    before, y_before = pb.shown_local_pose()
    pb.tau -= eps
    earlier, y_earlier = pb.shown_local_pose()
    pb.tau += eps
    pb.start(cs.index("walk_right_30"), pb.sample().ground, 0.0, start_frame=7,
             leave_at=pb.tau)
    at, y_at = pb.shown_local_pose()
    pb.advance(eps)
    after, y_after = pb.shown_local_pose()
    dots = np.abs(np.sum(at * before, axis=1))
    assert np.allclose(dots, 1.0, atol=1e-9) and math.isclose(y_at, y_before, abs_tol=1e-9)
    # extrapolate the old pose one step on: q_old(t + eps) ~ q_old(t) * (q_earlier^-1 q_old)
    step_old = np.abs(np.sum(after * before, axis=1))
    step_ref = np.abs(np.sum(before * earlier, axis=1))
    assert np.allclose(1 - step_old, 1 - step_ref, atol=1e-7)
    plain = Playback(cs)
    plain.start(cs.index("walk_right_30"), np.zeros(3), 0.0, blend=False, start_frame=7)
    _, y7 = plain.shown_local_pose()
    plain.advance(eps)
    _, y7b = plain.shown_local_pose()
    rate = (y_after - y_at) / eps
    old_rate, new_rate = (y_before - y_earlier) / eps, (y7b - y7) / eps
    offset_grows = (y_before - y7) * (old_rate - new_rate) > 0
    assert math.isclose(rate, new_rate if offset_grows else old_rate, abs_tol=1e-3)


# -- the controller --------------------------------------------------------------------------


def _world(scene: str):
    sc = load_scene(scene)
    return sc, CollisionWorld(sc.boxes, sc.bounds)


def test_mm_satisfies_the_interrupting_protocol_with_its_names():
    """Both factories give an InterruptingPlanner named mm / mm-blind of size 1 once reset."""
    sc, world = _world("builtin:open")
    for make, name in ((make_mm, "mm"), (make_mm_blind, "mm-blind")):
        p = make(GRAPH, world)
        assert isinstance(p, MotionPlanner) and isinstance(p, InterruptingPlanner)
        assert p.name == name
        p.reset(0, np.asarray(sc.start, dtype=np.float64))
        assert p.size == 1


def _run(scene: str, factory, seconds: float = 60.0):
    return run_headless(scene, GRAPH, budget=BUDGET, autopilot=True, seconds=seconds,
                        control_config=FAST, planner_factory=factory)


@pytest.mark.parametrize("scene", ["builtin:maze", "builtin:open"])
def test_mm_runs_replay_bit_for_bit(scene):
    """Two autopilot runs with mm and a test budget give the same trajectory to the bit."""
    a, b = _run(scene, make_mm), _run(scene, make_mm)
    assert a.summary["strategy_name"] == "mm"
    assert a.trajectory.keys() == b.trajectory.keys()
    for k in a.trajectory:
        assert np.array_equal(a.trajectory[k], b.trajectory[k]), k
    assert a.clips_played == b.clips_played


def test_mm_crosses_the_maze_without_a_collision_frame_and_blind_mm_collides():
    """With the obstacle rule mm reaches the maze's goal and no shown frame overlaps a box or
    leaves the floor; plain motion matching (mm-blind) walks through walls on the way."""
    sc = load_scene("builtin:maze")
    mm = _run("builtin:maze", make_mm)
    hit, out = trajectory_collisions(mm.trajectory, sc.boxes, sc.bounds)
    assert mm.summary["reached_goal"]
    assert not hit.any() and not out.any()
    blind = _run("builtin:maze", make_mm_blind)
    assert blind.summary["strategy_name"] == "mm-blind"
    assert blind.summary["collisions"] > 0


def test_jumps_start_mid_clip_with_the_shown_frames_box():
    """mm starts clips at frames other than 0, and every frame's box is the shown frame's box
    of the clip placed where that frame's selection put it."""
    from motiontree.control.controller import Controller
    from motiontree.planner import TestBudget

    sc, world = _world("builtin:maze")
    ctrl = Controller(GRAPH, sc, make_mm(GRAPH, world), FAST)
    cs = GRAPH.clipset
    origin = np.asarray(sc.start, dtype=np.float64)
    mid = 0
    rng = np.random.default_rng(3)
    cmd = np.array([1.0, 0.0])
    for k in range(600):
        if k % 60 == 0:
            a = rng.uniform(-math.pi, math.pi)
            cmd = np.array([math.cos(a), math.sin(a)])
        st_ = ctrl.step(cmd, TestBudget(0), 1 / 30)
        sel = st_.selection
        if sel is not None and st_.started and sel.status is not SelectStatus.HOLD:
            origin = clip_origin_pose(cs, sel.clip, sel.frame, sel.pose)
            mid += sel.frame > 0
        want = frame_aabbs_world(cs, st_.clip, origin)[st_.clip_frame]
        assert np.array_equal(st_.aabb, want)
    assert mid > 0


@given(st.integers(0, 2**32 - 1), st.floats(0.0, 2.0))
def test_backends_agree_with_the_oracle_on_the_builtin_database(seed, noise):
    """Queries near real rows: the kernel and the k-d tree return the oracle's row."""
    db = database_build(GRAPH)
    rng = np.random.default_rng(seed)
    q = db.features[rng.integers(0, db.n_rows)] + rng.normal(scale=noise, size=db.n_features)
    allowed = rng.random(db.n_rows) < 0.8
    want = search_brute_numpy(db.features, q, allowed)
    for got in (search_brute(db.features, q, allowed), KDTreeSearch(db.features)(q, allowed)):
        assert int(got[0]) == want[0] and math.isclose(float(got[1]), want[1], rel_tol=1e-9)


def test_boxed_in_mm_never_walks_into_the_walls_and_blind_mm_does():
    """Walls 0.8 m around the start on every side and the key held forward: mm only plays
    what is free for the next 0.5 s (turning, stopping, or a forced stop), so no shown frame
    touches a wall; mm-blind walks on into the wall ahead."""
    from types import SimpleNamespace

    from motiontree.control.controller import Controller
    from motiontree.planner import TestBudget

    x, z, d, t = 10.0, 10.0, 0.8, 0.3
    boxes = np.array([
        [x - d - t, 0.0, z - d - t, x + d + t, 2.0, z - d],
        [x - d - t, 0.0, z + d, x + d + t, 2.0, z + d + t],
        [x - d - t, 0.0, z - d, x - d, 2.0, z + d],
        [x + d, 0.0, z - d, x + d + t, 2.0, z + d],
    ])
    bounds = np.array([0.0, 0.0, 20.0, 20.0])
    scene = SimpleNamespace(start=np.array([x, z, 0.0]), cameras=[], boxes=boxes,
                            bounds=bounds, source="boxed")
    world = CollisionWorld(boxes, bounds)
    for make, collides in ((make_mm, False), (make_mm_blind, True)):
        ctrl = Controller(GRAPH, scene, make(GRAPH, world), FAST)
        hits = 0
        for _ in range(240):
            s = ctrl.step(np.array([0.0, 1.0]), TestBudget(0), 1 / 30)
            lo, hi = s.aabb[:3], s.aabb[3:]
            hits += bool(np.any(np.all((lo < boxes[:, 3:]) & (boxes[:, :3] < hi), axis=1)))
        assert (hits > 0) == collides


def _reselections(config: MatchingConfig, frames: int = 900) -> int:
    """Jumps (and clip-end choices) to a row shown within the config's history, on the maze
    with the autopilot."""
    from motiontree.control.autopilot import Autopilot
    from motiontree.control.config import AUTOPILOT_DEFAULTS
    from motiontree.control.controller import Controller
    from motiontree.control.input import keys_to_command
    from motiontree.matching import MatchingPlanner
    from motiontree.planner import TestBudget

    sc, world = _world("builtin:maze")
    ctrl = Controller(GRAPH, sc, MatchingPlanner(GRAPH, world, config), FAST)
    pilot = Autopilot(sc, AUTOPILOT_DEFAULTS, np.random.default_rng(2))
    last_shown: dict[tuple[int, int], int] = {}
    bad = 0
    for k in range(frames):
        dec = pilot.decide(k / 30, ctrl.ground_pose[:2], ctrl.rig.active_yaw)
        s = ctrl.step(keys_to_command(dec.keys), TestBudget(0), 1 / 30)
        sel = s.selection
        if s.clip_changed and sel is not None and sel.status is SelectStatus.OK:
            seen = last_shown.get((sel.clip, sel.frame))
            bad += seen is not None and k - seen <= MATCHING_DEFAULTS.reselect_history_frames
        elif not s.clip_changed:
            last_shown[(s.clip, s.clip_frame)] = k
    return bad


def test_rows_shown_in_the_last_two_seconds_are_not_chosen_again():
    """With the reselect history no selection goes back to a frame shown in the last 60
    frames; without it the avatar does go back (it loops at a wall corner of the maze)."""
    from dataclasses import replace

    assert _reselections(MATCHING_DEFAULTS) == 0
    assert _reselections(replace(MATCHING_DEFAULTS, reselect_history_frames=0)) > 0
