"""Strategy 5: trajectory matching to a horizon in seconds over a graph of decision points."""

from __future__ import annotations

import numpy as np
import pytest

from motiontree.control.runner import run_headless
from motiontree.graph.builtin import builtin_graph
from motiontree.graph.segments import segment_graph
from motiontree.planner import Planner, PlannerConfig, TestBudget
from motiontree.planner import kernels as K
from motiontree.scene import load_scene
from motiontree.scene.collision import CollisionWorld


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
    """An exit child hangs only under a node ending within the fine horizon; further out the
    tree follows continuations and clip ends, and such nodes are marked partial."""
    p = _planner(segmented, open_world, horizon_s=3.0, fine_s=0.5)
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
    p = _planner(segmented, open_world, horizon_s=2.0)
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
