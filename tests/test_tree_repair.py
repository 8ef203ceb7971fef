"""Tests of tree repair (kernels.repair via Planner.repair and set_moving): the repaired tree
is the tree the same tests would keep from scratch (numpy oracle), under Hypothesis."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from motiontree.graph import load_graph
from motiontree.planner import Planner, PlannerConfig, TestBudget
from motiontree.planner.fmt import surviving_nodes_numpy
from motiontree.scene.collision import CollisionWorld
from motiontree.scene.moving import NO_MOVING, MovingBoxes
from motiontree.scene.timed import TimedBoxes, TimedWorld
from strategies import moving_paths, timed_box_sets

BOUNDS = np.array([-8.0, -8.0, 8.0, 8.0])
WALLS = np.array([[2.0, 0.0, 1.0, 2.5, 2.0, 4.0]])
GRAPH = load_graph("builtin:default")


def alive(planner: Planner) -> np.ndarray:
    return np.sort(planner.snapshot().node)


def grown(world: TimedWorld, t_root: float, heading: float, tests: int) -> Planner:
    p = Planner(GRAPH, world, PlannerConfig(max_depth=3, max_nodes=5000))
    p.reset(0, np.array([0.0, 0.0, heading]), t_root)
    p.set_command(np.array([np.sin(heading), np.cos(heading)]))
    p.grow(TestBudget(tests))
    return p


def concat(a: TimedBoxes, b: TimedBoxes) -> TimedBoxes:
    return TimedBoxes(np.concatenate([a.boxes, b.boxes]), np.concatenate([a.t_start, b.t_start]),
                      np.concatenate([a.t_end, b.t_end]))


@settings(max_examples=40)
@given(timed_box_sets(max_boxes=4), timed_box_sets(max_boxes=6), moving_paths(max_boxes=2),
       st.integers(-30, 60).map(lambda v: v / 30), st.sampled_from([0.0, 0.7, -2.0]),
       st.integers(200, 1500))
def test_repair_keeps_what_a_fresh_test_would_keep(before, added, moving, t_root, heading,
                                                    tests):
    """New timed boxes, then repair over their window and boxes: the alive nodes are exactly
    those the oracle keeps testing every node from scratch against the new world."""
    world = TimedWorld(CollisionWorld(WALLS, BOUNDS), moving, before)
    try:
        p = grown(world, t_root, heading, tests)
    except ValueError:
        assume(False)  # the root itself is hit: no tree to repair
    now = concat(before, added)
    p.set_timed(now)
    lo = float(added.t_start.min()) if added.n_boxes else 0.0
    hi = float(added.t_end.max()) if added.n_boxes else 0.0
    report = p.repair(added.boxes, lo, hi)
    want = surviving_nodes_numpy(p, WALLS, BOUNDS, moving, now)
    np.testing.assert_array_equal(alive(p), want)
    assert report.rechecked <= report.visited
    assert p.size == len(want)


def test_repair_prunes_a_blocked_branch_and_rechecks_only_near_nodes():
    """A wall that appears ahead for a second frees the branches that walk into it then, and
    re-tests only nodes whose clip box and time meet it."""
    world = TimedWorld(CollisionWorld(np.zeros((0, 6)), BOUNDS), NO_MOVING, TimedBoxes.empty())
    p = grown(world, 0.0, 0.0, 20_000)
    n0 = p.size
    wall = TimedBoxes(np.array([[-3.0, 0.0, 0.9, 3.0, 2.0, 1.2]]), np.array([1.0]),
                      np.array([3.0]))
    p.set_timed(wall)
    report = p.repair(wall.boxes, 1.0, 3.0)
    assert report.freed > 0
    assert p.size == n0 - report.freed
    assert report.rechecked < report.visited
    np.testing.assert_array_equal(alive(p), surviving_nodes_numpy(p, np.zeros((0, 6)), BOUNDS,
                                                                  NO_MOVING, wall))
    # The same wall far in the future touches nothing already there.
    later = TimedBoxes(wall.boxes, np.array([50.0]), np.array([51.0]))
    p.set_timed(concat(wall, later))
    again = p.repair(later.boxes, 50.0, 51.0)
    assert again.rechecked == 0 and again.freed == 0


def test_set_moving_repairs_against_the_new_schedule():
    """Setting a cart's schedule prunes the nodes its new path hits, as the oracle says."""
    world = TimedWorld(CollisionWorld(WALLS, BOUNDS))
    p = grown(world, 0.0, 0.0, 20_000)
    cart = MovingBoxes.from_paths([((0.8, 1.0, 0.8), [0.0, 2.0],
                                    [(-3.0, 0.0, 2.0), (3.0, 0.0, 2.0)], "ping-pong")])
    n0 = p.size
    report = p.set_moving(cart)
    assert report.freed > 0 and p.size < n0
    np.testing.assert_array_equal(alive(p), surviving_nodes_numpy(p, WALLS, BOUNDS, cart,
                                                                  TimedBoxes.empty()))


def test_repair_needs_a_timed_world():
    """A planner over a static CollisionWorld refuses timed boxes and repairs."""
    p = Planner(GRAPH, CollisionWorld(WALLS, BOUNDS), PlannerConfig(max_depth=2))
    p.reset(0, np.zeros(3))
    with pytest.raises(ValueError, match="TimedWorld"):
        p.set_timed(TimedBoxes.empty())
    with pytest.raises(ValueError, match="nothing to repair"):
        p.repair(np.zeros((0, 6)))
