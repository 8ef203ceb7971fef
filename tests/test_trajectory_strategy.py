"""Strategy 5: trajectory matching to a horizon in seconds over a graph of decision points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motiontree.control.runner import run_headless
from motiontree.graph.builtin import builtin_graph
from motiontree.graph.segments import segment_graph
from motiontree.planner import Planner, PlannerConfig, TestBudget
from motiontree.planner import kernels as K
from motiontree.scene import load_scene
from motiontree.scene.collision import CollisionWorld, feasible_batch_numpy
from strategies import room_scenes


@pytest.fixture(scope="module")
def segmented():
    return segment_graph(builtin_graph())


@pytest.fixture(scope="module")
def open_world():
    scene = load_scene("builtin:open")
    return scene, CollisionWorld(scene.boxes, scene.bounds)


def _planner(segmented, open_world, **cfg) -> Planner:
    scene, world = open_world
    g = segmented.graph
    p = Planner(g, world, PlannerConfig(**cfg), strategy="trajectory")
    p.reset(g.names.index("walk@0"), np.asarray(scene.start, dtype=np.float64))
    p.set_command(np.array([0.0, 1.0]))
    return p


def _alive(p: Planner) -> np.ndarray:
    return np.flatnonzero(p.arrays["flags"][: p.meta[K.M_HWM]] & K.ALIVE)


def test_growth_stops_at_the_horizon_in_seconds(segmented, open_world):
    """No node ending at or past the horizon below the root's end is expanded, and with room
    to grow the tree reaches it."""
    p = _planner(segmented, open_world, horizon_s=2.0)
    p.grow(TestBudget(20_000))
    a = p.arrays
    nodes = _alive(p)
    ahead = a["tend"][nodes] - a["tend"][p.root]
    expanded = (a["flags"][nodes] & K.EXPANDED) > 0
    assert ahead.max() >= 2.0 - 1e-6
    assert np.all(ahead[expanded] < 2.0)


def test_exits_grow_only_near_the_root(segmented, open_world):
    """Without coarse nodes: an exit child hangs only under a node ending within the fine
    horizon; further out the tree follows continuations and clip ends, and such nodes are
    marked partial."""
    p = _planner(segmented, open_world, horizon_s=3.0, fine_s=0.5, coarse=False)
    p.grow(TestBudget(20_000))
    a = p.arrays
    edge_cost = segmented.graph.edge_cost
    exit_into = np.zeros(segmented.graph.n_clips, dtype=bool)
    exit_into[segmented.graph.succ[edge_cost > 0]] = True
    nodes = _alive(p)
    t_root = a["tend"][p.root]
    partial = 0
    for k in nodes:
        par = a["parent"][k]
        if par >= 0 and exit_into[a["clip"][k]]:
            assert a["tend"][par] - t_root < 0.5
        if a["flags"][k] & K.PARTIAL:
            partial += 1
            assert a["tend"][k] - t_root >= 0.5
    assert partial > 0


def test_a_node_on_the_desired_path_outranks_one_off_it(segmented, open_world):
    """Among the root's children, the log priority is highest for the clip whose end lies
    nearest the desired trajectory (walking on toward the key beats turning away)."""
    p = _planner(segmented, open_world, horizon_s=2.0, coarse=False)
    p.grow(TestBudget(1))  # expands the root only
    a = p.arrays
    kids = []
    c = a["child"][p.root]
    while c >= 0:
        kids.append(int(c))
        c = a["sib"][c]
    names = [segmented.graph.names[a["clip"][k]] for k in kids]
    best = kids[int(np.argmax(a["logp"][kids]))]
    assert len(kids) >= 3
    assert names[kids.index(best)].startswith("walk@")  # straight on: the key points ahead


def test_choice_is_proven_free_far_enough_ahead(segmented, open_world):
    """The chosen child's subtree holds an open leaf at least ``safe_s`` ahead whenever any
    child's does."""
    p = _planner(segmented, open_world, horizon_s=3.0, safe_s=1.0)
    p.grow(TestBudget(5_000))
    out_child = np.empty(64, dtype=np.int64)
    out_score = np.empty(64, dtype=np.float64)
    out_reach = np.empty(64, dtype=np.float64)
    m = K.branch_reach(p._tree, out_child, out_score, out_reach)
    chosen = p.best_child()
    reach = dict(zip(out_child[:m].tolist(), out_reach[:m].tolist(), strict=True))
    assert max(reach.values()) >= 1.0
    assert reach[chosen] >= 1.0


def test_trajectory_runs_reach_the_goal_safely_and_replay(segmented):
    """With the autopilot on the maze, strategy 5 on the segmented built-in graph reaches the
    goal with no collision frame, and a second run with the same test budget is identical."""
    runs = [
        run_headless("builtin:maze", segmented.graph, "trajectory", autopilot=True, seconds=90)
        for _ in range(2)
    ]
    s = runs[0].summary
    assert s["reached_goal"] and s["collisions"] == 0 and s["out_of_bounds"] == 0
    for col in ("root_x", "root_z", "heading", "tree_size"):
        np.testing.assert_array_equal(runs[0].trajectory[col], runs[1].trajectory[col])


def test_a_timed_strategy_needs_a_positive_horizon(segmented, open_world):
    _, world = open_world
    with pytest.raises(ValueError, match="horizon"):
        Planner(segmented.graph, world, PlannerConfig(horizon_s=0.0), strategy="trajectory")


# -- coarse nodes -------------------------------------------------------------------------


def _step32(pose: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Where a clip with end pose ``delta`` played from ``pose`` ends, rounded to float32 as
    the tree stores poses (the kernels' own arithmetic, restated)."""
    x, z, h = (float(v) for v in pose)
    c, s = math.cos(h), math.sin(h)
    px = x + delta[0] * c + delta[1] * s
    pz = z - delta[0] * s + delta[1] * c
    ph = h + delta[2]
    ph -= 2.0 * math.pi * math.floor((ph + math.pi) / (2.0 * math.pi))
    return np.array([px, pz, ph], dtype=np.float32).astype(np.float64)


def _run(graph, clip: int, coarse: bool, last: np.ndarray) -> list[int]:
    """The segments a node plays: its clip, and for a coarse node the rest of its run (to the
    run's last segment ``last[clip]``, following the continuations)."""
    out = [int(clip)]
    while coarse and out[-1] != last[int(clip)]:
        out.append(int(graph.continuation[out[-1]]))
    return out


def check_coarse_tree(p: Planner, graph, world: CollisionWorld) -> None:
    """Every node of a tree with coarse nodes: each segment it stands for is free from the pose
    the segment before it ends at; its children start where its run ends, are successors of
    the run's last segment, and add its run's time; a fine node (the root and refined nodes
    only) is never below a coarse one; no run is longer than ``coarse_max_s``."""
    a = p.arrays
    cs = graph.clipset
    dur = cs.n_frames / cs.fps
    nodes = _alive(p)
    clips, poses = [], []
    run_end: dict[int, np.ndarray] = {}
    for k in nodes:
        coarse = bool(a["flags"][k] & K.COARSE)
        pose = a["pose"][k].astype(np.float64)
        run = _run(graph, a["clip"][k], coarse, p._graph.chain_last)
        for c in run:
            clips.append(c)
            poses.append(pose)
            pose = _step32(pose, cs.end_pose[c])
        run_end[int(k)] = (pose, run[-1], float(dur[run].sum()))
        assert dur[run].sum() <= max(p.config.coarse_max_s, dur[run[0]]) + 1e-9
        np.testing.assert_allclose(a["end"][k], pose[:2], atol=1e-4)
    free = feasible_batch_numpy(
        world.boxes, world.bounds, cs, np.array(clips, dtype=np.int64), np.array(poses)
    )
    assert free.all(), "every segment a node stands for is collision-free"
    for k in nodes:
        par = int(a["parent"][k])
        if par < 0:
            assert k == p.root and not a["flags"][k] & K.COARSE
            continue
        end_pose, last, run_s = run_end[par]
        np.testing.assert_array_equal(a["pose"][k].astype(np.float64), end_pose)
        assert a["clip"][k] in graph.successors(last)
        assert a["depth"][k] == a["depth"][par] + 1
        assert a["tend"][k] - a["tend"][par] == pytest.approx(
            run_end[int(k)][2], abs=1e-3
        )
        if not a["flags"][k] & K.COARSE:
            assert not a["flags"][par] & K.COARSE, "fine nodes only under fine nodes"


@settings(max_examples=12, deadline=None)
@given(scene=room_scenes(), ops=st.lists(st.sampled_from(["grow", "select", "key"]),
                                          min_size=1, max_size=25),
       keys=st.lists(st.floats(-math.pi, math.pi), min_size=1, max_size=25))
def test_coarse_trees_keep_every_promise(segmented, scene, ops, keys):
    """Grown, re-rooted (and thus refined) and re-keyed at random in random rooms, a tree of
    coarse nodes keeps every node collision-free segment by segment and its links exact."""
    g = segmented.graph
    world = CollisionWorld(scene.boxes, scene.bounds)
    p = Planner(g, world, PlannerConfig(max_nodes=4000, horizon_s=4.0), strategy="trajectory")
    start = g.names.index("idle@0")
    if not p.is_free(start, scene.start):
        return
    p.reset(start, scene.start)
    for i, op in enumerate(ops):
        if op == "grow":
            p.grow(TestBudget(300))
        elif op == "select":
            sel = p.select_next()
            assert p.root_clip == sel.clip
        else:
            h = keys[i % len(keys)]
            p.set_command(np.array([math.sin(h), math.cos(h)]))
        check_coarse_tree(p, g, world)


def test_a_coarse_tree_keeps_decision_points_near_the_root(segmented, open_world):
    """The tree reaches its horizon, and the root's own motion keeps its decision points:
    after a re-rooting the root is one segment whose children are the rest of its motion and
    its exits; nothing below a coarse node is fine."""
    coarse = _planner(segmented, open_world, horizon_s=6.0)
    coarse.grow(TestBudget(3_000))
    a = coarse.arrays
    nodes = _alive(coarse)
    assert (a["tend"][nodes] - a["tend"][coarse.root]).max() >= 6.0 - 1e-6
    coarse.select_next()
    coarse.grow(TestBudget(3_000))
    a = coarse.arrays
    g = segmented.graph
    r = coarse.root
    assert not a["flags"][r] & K.COARSE
    kids = []
    c = a["child"][r]
    while c >= 0:
        kids.append(int(a["clip"][c]))
        c = a["sib"][c]
    cont = int(g.continuation[a["clip"][r]])
    if cont >= 0:
        assert cont in kids
        exits = g.successors(int(a["clip"][r]))
        assert set(kids) <= set(int(x) for x in exits)


def test_coarse_runs_pass_the_beam_safely():
    """On the obstacles scene (a beam to crouch under, a block, a table) the autopilot with
    strategy 5 on decision points reaches the goal with no collision frame, and a rerun with
    the same test budget is identical."""
    runs = [
        run_headless("builtin:obstacles", "builtin:default", "trajectory", autopilot=True,
                     seconds=90)
        for _ in range(2)
    ]
    s = runs[0].summary
    assert s["reached_goal"] and s["collisions"] == 0 and s["out_of_bounds"] == 0
    crouched = [c for c in runs[0].trajectory["clip"] if str(c).startswith("crouch")]
    assert crouched, "the beam is passed crouching"
    for col in ("root_x", "root_z", "heading", "tree_size"):
        np.testing.assert_array_equal(runs[0].trajectory[col], runs[1].trajectory[col])



def test_a_tree_copy_reads_as_the_tree_did_when_copied(segmented, open_world):
    """``tree_copy().snapshot()`` equals ``snapshot()`` at the time of the copy, best branch
    and priorities included, and stays so while the planner grows, turns and re-roots on."""
    p = _planner(segmented, open_world)
    p.set_command(np.array([0.0, 1.0]))
    p.grow(TestBudget(400))
    now = p.snapshot()
    copy = p.tree_copy()
    assert copy.size == p.size == now.size
    p.set_command(np.array([1.0, 0.0]))
    p.grow(TestBudget(400))
    p.select_next()
    p.grow(TestBudget(400))
    later = copy.snapshot()
    for field in ("node", "clip", "pose", "end", "depth", "parent", "priority",
                  "growth_priority", "expanded", "on_best_branch"):
        np.testing.assert_array_equal(getattr(later, field), getattr(now, field), err_msg=field)
    assert now.on_best_branch.sum() > 1
    assert not np.array_equal(p.snapshot().node, now.node)


def test_the_motion_playing_goes_on_unless_another_beats_it_by_the_bonus(segmented, open_world):
    """A child of the root that continues the motion playing scores ``keep_bonus`` more than
    its best open leaf, and only it: walking on toward +Z with the key turned 90 degrees to
    the right, a turn wins on its own score, and the walk wins once the bonus exceeds the
    gap (the tree is the same: the bonus changes no growth)."""
    g = segmented.graph

    def grown(keep_bonus: float) -> Planner:
        p = _planner(segmented, open_world, keep_bonus=keep_bonus)
        p.grow(TestBudget(3_000))
        p.set_command(np.array([-1.0, 0.0]))
        p.grow(TestBudget(400))
        return p

    plain = grown(0.0)
    nodes, raw = plain.branch_scores()
    going_on = int(g.continuation[plain.root_clip])
    clips = plain.arrays["clip"][nodes]
    on = np.flatnonzero(clips == going_on)
    assert len(on) == 1 and np.isfinite(raw[on[0]])
    best = int(np.argmax(raw))
    assert best != on[0] and "right" in g.names[clips[best]]
    gap = float(raw[best] - raw[on[0]])
    for bonus, wins in ((gap + 0.1, on[0]), (max(gap - 0.1, 0.05), best)):
        p = grown(bonus)
        n2, s2 = p.branch_scores()
        np.testing.assert_array_equal(n2, nodes)
        ok = np.isfinite(raw)
        np.testing.assert_array_equal(np.isfinite(s2), ok)
        np.testing.assert_allclose(s2[ok] - raw[ok], np.where(clips == going_on, bonus, 0.0)[ok])
        assert p.best_child() == int(nodes[wins])
