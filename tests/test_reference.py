"""The compiled planner against the plain-Python reference tree (motiontree.planner.reference),
step by step on random small scenes, graphs, commands and budgets: the same nodes (slots,
clips, poses, parents, depths, priorities), the same growth reports and the same selections."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from motiontree.planner import ChoiceStats, Planner, PlannerConfig, TestBudget
from motiontree.planner.reference import ReferenceTree
from motiontree.scene.collision import CollisionWorld
from strategies import obstacle_boxes, toy_graph, toy_graphs

BOUNDS = np.array([-6.0, -6.0, 6.0, 6.0])


@st.composite
def choice_records(draw: st.DrawFn, names: tuple[str, ...]) -> list[tuple]:
    """Recorded choices ``(x, z, parent clip, chosen clip)`` over the floor."""
    coord = st.floats(-6.0, 6.0, allow_nan=False)
    name = st.sampled_from(names)
    return draw(st.lists(st.tuples(coord, coord, name, name), max_size=30))


def assert_same_tree(planner: Planner, ref: ReferenceTree) -> None:
    """Node for node (pre-order, by slot), the planner's arrays equal the reference's."""
    snap = planner.snapshot()
    order = ref.preorder()
    np.testing.assert_array_equal(snap.node, order, err_msg="slots in pre-order")
    nodes = [ref.nodes[k] for k in order]
    pos = {k: i for i, k in enumerate(order)}
    np.testing.assert_array_equal(snap.clip, [n["clip"] for n in nodes])
    np.testing.assert_array_equal(
        snap.parent, [pos[n["parent"]] if n["parent"] >= 0 else -1 for n in nodes]
    )
    root_depth = ref.nodes[ref.root]["depth"]
    np.testing.assert_array_equal(snap.depth, [n["depth"] - root_depth for n in nodes])
    np.testing.assert_array_equal(snap.pose, np.array([n["pose"] for n in nodes], np.float64))
    np.testing.assert_array_equal(snap.end, np.array([n["end"] for n in nodes], np.float64))
    np.testing.assert_array_equal(snap.expanded, [n["expanded"] for n in nodes])
    a = planner.arrays
    np.testing.assert_array_equal(a["logp"][snap.node], [n["logp"] for n in nodes])
    np.testing.assert_array_equal(a["base"][snap.node], [n["base"] for n in nodes])
    np.testing.assert_array_equal(snap.priority, [ref.command_priority(k) for k in order])
    kids, scores = planner.branch_scores()
    want = ref.branch_scores()
    np.testing.assert_array_equal(kids, [c for c, _ in want])
    # Powers of the depth weight: the kernel multiplies, Python calls pow; a last-bit matter.
    np.testing.assert_allclose(scores, [s for _, s in want], rtol=1e-12, atol=0.0)


OPS = st.lists(
    st.tuples(
        st.sampled_from(["grow", "grow", "command", "select"]),
        st.integers(0, 300),
        st.floats(-math.pi, math.pi),
    ),
    min_size=1,
    max_size=20,
)


@given(
    graph=toy_graphs(),
    boxes=obstacle_boxes(half_extent_m=5.0, max_boxes=6),
    ops=OPS,
    strategy=st.integers(0, 4),
    cap=st.integers(8, 400),
    max_depth=st.integers(1, 4),
    selection=st.sampled_from(["best", "sum"]),
    progress_weight=st.sampled_from([0.0, 0.5, 0.9]),
    depth_weight=st.sampled_from([0.5, 0.95, 1.0]),
    data=st.data(),
)
@settings(max_examples=60, deadline=None)
def test_planner_equals_the_reference_step_by_step(
    graph, boxes, ops, strategy, cap, max_depth, selection, progress_weight, depth_weight, data
) -> None:
    """Whatever is grown, commanded and selected, the compiled tree and the reference agree."""
    world = CollisionWorld(boxes, BOUNDS)
    names = graph.clipset.names
    stats = ChoiceStats.from_choices(data.draw(choice_records(names)), names, BOUNDS)
    config = PlannerConfig(
        max_nodes=cap,
        max_depth=max_depth,
        selection=selection,
        progress_weight=progress_weight,
        depth_weight=depth_weight,
    )
    planner = Planner(graph, world, config, strategy, stats)
    ref = ReferenceTree(graph, world, config, strategy, stats)
    assume(planner.is_free(0, np.zeros(3)))
    assert ref.is_free(0, np.zeros(3))
    planner.reset(0, np.zeros(3))
    ref.reset(0, np.zeros(3))
    assert_same_tree(planner, ref)
    for op, n, angle in ops:
        if op == "grow":
            report = planner.grow(TestBudget(n))
            assert (report.tests, report.nodes_added, report.reason) == ref.grow(n)
        elif op == "command":
            u = np.array([math.sin(angle), math.cos(angle)]) * (n > 60)
            planner.set_command(u)
            ref.set_command(u)
        else:
            sel = planner.select_next()
            clip, pose, status = ref.select_next()
            assert (sel.clip, sel.status.value) == (clip, status)
            np.testing.assert_array_equal(sel.pose, pose)
        assert_same_tree(planner, ref)


def test_reference_grows_breadth_first_level_by_level() -> None:
    """The reference on its own: breadth-first completes depth 1 before depth 2 (a check that
    the oracle itself means what the planner promises, not only what the planner does)."""
    world = CollisionWorld(np.zeros((0, 6)), BOUNDS)
    ref = ReferenceTree(toy_graph(), world, PlannerConfig(), 0)
    ref.reset(0, np.zeros(3))
    assert ref.grow(4 + 16 + 8) == (28, 28, "budget")
    depths = [ref.nodes[k]["depth"] for k in ref.preorder()]
    assert np.bincount(depths).tolist() == [1, 4, 16, 8]
