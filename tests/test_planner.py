"""The feasible motion tree: invariants under random use, budgets, strategies, selection."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from motiontree.errors import InputError
from motiontree.motion.clip import pose_compose
from motiontree.planner import (
    BYTES_PER_NODE,
    ChoiceStats,
    Deadline,
    Planner,
    PlannerConfig,
    SelectStatus,
    TestBudget,
)
from motiontree.planner import kernels as K
from motiontree.scene.collision import CollisionWorld, feasible_batch_numpy
from strategies import obstacle_boxes, toy_graph, toy_graphs

BOUNDS = np.array([-6.0, -6.0, 6.0, 6.0])


def open_world(boxes: np.ndarray | None = None) -> CollisionWorld:
    return CollisionWorld(np.zeros((0, 6)) if boxes is None else boxes, BOUNDS)


def check_tree(planner: Planner, graph, world: CollisionWorld) -> None:
    """Every invariant the planner promises, checked from its arrays with the numpy oracle."""
    snap = planner.snapshot()
    assert snap.size == planner.size, "every alive node is reachable from the root"
    assert planner.size <= planner.config.max_nodes
    cs = graph.clipset
    free = feasible_batch_numpy(
        world.boxes, world.bounds, cs, snap.clip.astype(np.int64), snap.pose
    )
    assert free.all(), "every alive node is collision-free in every frame"
    kids = np.flatnonzero(snap.parent >= 0)
    par = snap.parent[kids]
    for k, p in zip(kids, par, strict=True):
        assert snap.clip[k] in graph.successors(int(snap.clip[p])), "parent-child pairs are edges"
    expect = pose_compose(snap.pose[par], cs.end_pose[snap.clip[par]])
    np.testing.assert_allclose(snap.pose[kids, :2], expect[:, :2], atol=1e-3)
    dh = np.angle(np.exp(1j * (snap.pose[kids, 2] - expect[:, 2])))
    np.testing.assert_allclose(dh, 0.0, atol=1e-4)
    np.testing.assert_array_equal(snap.depth[kids], snap.depth[par] + 1)
    ends = pose_compose(snap.pose, cs.end_pose[snap.clip])[:, :2]
    np.testing.assert_allclose(snap.end, ends, atol=1e-3)
    assert snap.depth[0] == 0 and snap.parent[0] == -1
    assert snap.depth.max() <= planner.config.max_depth


def test_parameter_layouts_name_every_slot_once() -> None:
    """The ``fpar`` and ``meta`` index lists cover their arrays with no gap and no slot twice,
    and the planner allocates exactly that many."""
    assert sorted(K.FPAR_LAYOUT) == list(range(K.N_FPAR))
    assert sorted(K.META_LAYOUT) == list(range(K.N_META))
    p = Planner(toy_graph(), open_world(), PlannerConfig(max_nodes=10))
    assert p.fpar.shape == (K.N_FPAR,) and p.meta.shape == (K.N_META,)


def test_bytes_per_node_within_target() -> None:
    """The node storage (fields, heap entry, cut-off queue) stays at or under 64 bytes."""
    assert BYTES_PER_NODE <= 64
    p = Planner(toy_graph(), open_world(), PlannerConfig(max_nodes=1000))
    used = sum(a.nbytes for a in p.arrays.values())
    assert used == 1000 * BYTES_PER_NODE


@given(
    graph=toy_graphs(),
    boxes=obstacle_boxes(half_extent_m=5.0, max_boxes=6),
    ops=st.lists(
        st.tuples(
            st.sampled_from(["grow", "command", "select"]),
            st.integers(0, 400),
            st.floats(-math.pi, math.pi),
        ),
        min_size=1,
        max_size=25,
    ),
    strategy=st.sampled_from([0, 1, 2, 4]),
    cap=st.integers(20, 400),
)
@settings(max_examples=40)
def test_tree_invariants_under_random_use(graph, boxes, ops, strategy, cap) -> None:
    """Whatever is grown, commanded and selected, the tree stays feasible and well formed."""
    world = open_world(boxes)
    stats = ChoiceStats.from_choices([], graph.clipset.names, BOUNDS)
    planner = Planner(graph, world, PlannerConfig(max_nodes=cap, max_depth=4), strategy, stats)
    assume(planner.is_free(0, np.zeros(3)))  # else reset refuses it (tested separately)
    planner.reset(0, np.zeros(3))
    for op, n, angle in ops:
        if op == "grow":
            planner.grow(TestBudget(n))
        elif op == "command":
            planner.set_command(np.array([math.sin(angle), math.cos(angle)]) * (n > 50))
        else:
            sel = planner.select_next()
            if sel.status is not SelectStatus.HOLD:
                assert planner.root_clip == sel.clip
                np.testing.assert_allclose(planner.root_pose, sel.pose, atol=1e-5)
        check_tree(planner, graph, world)


def test_reset_refuses_a_colliding_start() -> None:
    """The root must be feasible too."""
    world = open_world(np.array([[-1.0, 0.0, -1.0, 1.0, 2.0, 1.0]]))
    planner = Planner(toy_graph(), world)
    with pytest.raises(ValueError, match="collides"):
        planner.reset(0, np.zeros(3))


def test_nothing_feasible_terminates_and_holds() -> None:
    """Walking up to a wall with nothing feasible after: growth ends at once and selection holds."""
    # The walk ends at z = 1 with its last frame clear of the wall at z = 1.15; from there
    # every clip, idle included (its feet reach 0.1 m ahead, plus the body margin), collides.
    world = open_world(np.array([[-6.0, 0.0, 1.15, 6.0, 3.0, 1.5]]))
    for budget in (TestBudget(10_000), Deadline(0.01)):
        planner = Planner(toy_graph(), world, strategy=1)
        planner.reset(1, np.zeros(3))
        planner.set_command(np.array([0.0, 1.0]))
        report = planner.grow(budget)
        assert report.reason == "empty"
        assert report.tests == 4
        assert planner.size == 1
        sel = planner.select_next()
        assert sel.status is SelectStatus.HOLD
        assert sel.clip == 1
        assert planner.select_next().status is SelectStatus.HOLD, "asking again is safe"


def test_fallback_to_idle_when_the_root_has_no_child() -> None:
    """A walk into a wall with no feasible successor falls back to a feasible idle clip."""
    clips = toy_graph().clipset.clips
    from strategies import ToyGraph

    graph = ToyGraph(list(clips), [[1], [1], [1], [1]])  # after walking, only walking
    wall = np.array([[-3.0, 0.0, 1.3, 3.0, 3.0, 1.5]])
    world = open_world(wall)
    planner = Planner(graph, world)
    planner.reset(0, np.array([0.0, 0.0, 0.0]))
    sel = planner.select_next()  # idle -> walk: fine, ends at z = 1
    assert sel.status is SelectStatus.OK and sel.clip == 1
    sel = planner.select_next()  # walk -> walk would hit the wall at z = 1.3
    assert sel.status is SelectStatus.FALLBACK and sel.clip == 0
    assert planner.size == 1


class FakeClock:
    """Advances by ``step_s`` every time it is read."""

    def __init__(self, step_s: float) -> None:
        self.t = 0.0
        self.step_s = step_s

    def __call__(self) -> float:
        self.t += self.step_s
        return self.t


def test_fake_clock_deadline_stops_growth() -> None:
    """With a fake clock, growth stops at the deadline; the overrun is at most one clock step."""
    planner = Planner(toy_graph(), open_world(), PlannerConfig(max_nodes=50_000, max_depth=20))
    planner.reset(0, np.zeros(3))
    clock = FakeClock(1e-4)
    report = planner.grow(Deadline(1e-3, clock=clock))
    assert report.reason == "budget"
    assert 0.0 <= report.overrun_s <= 1e-4 + 1e-12
    assert report.time_s == pytest.approx(1e-3 + report.overrun_s)
    reads = round(clock.t / 1e-4)
    assert reads <= 1e-3 / 1e-4 + 2, "the clock is read once per chunk, and chunks are bounded"


def test_zero_budget_grows_nothing() -> None:
    planner = Planner(toy_graph(), open_world())
    planner.reset(1, np.zeros(3))
    assert planner.grow(TestBudget(0)).tests == 0
    assert planner.size == 1


def test_test_budget_is_deterministic() -> None:
    """Two planners given the same inputs build the same tree, array for array."""
    trees = []
    for _ in range(2):
        p = Planner(toy_graph(), open_world(np.array([[1.0, 0, 2, 2, 2, 3]])), strategy=1)
        p.reset(0, np.zeros(3))
        for i in range(6):
            p.set_command(np.array([math.sin(i), math.cos(i)]))
            p.grow(TestBudget(150))
            p.select_next()
        trees.append(p.snapshot())
    np.testing.assert_array_equal(trees[0].clip, trees[1].clip)
    np.testing.assert_array_equal(trees[0].pose, trees[1].pose)


def test_breadth_first_fills_each_depth_before_the_next() -> None:
    """Type 0 completes depth d before any node of depth d + 1 is expanded."""
    planner = Planner(toy_graph(), open_world(), strategy=0)
    planner.reset(0, np.zeros(3))
    planner.grow(TestBudget(4 + 16 + 8))  # root, all of depth 1, two nodes of depth 2
    snap = planner.snapshot()
    counts = np.bincount(snap.depth)
    assert counts.tolist() == [1, 4, 16, 8]
    expanded_depth2 = snap.expanded & (snap.depth == 2)
    assert expanded_depth2.sum() == 2 and snap.expanded[snap.depth == 1].all()


def test_command_matching_grows_toward_the_command() -> None:
    """Type 1 with a command to the left (+X) grows left-turning branches first and deepest."""
    planner = Planner(toy_graph(), open_world(), strategy=1)
    planner.reset(1, np.zeros(3))  # walking along +Z
    planner.set_command(np.array([1.0, 0.0]))
    planner.grow(TestBudget(200))
    snap = planner.snapshot()
    left = snap.end[:, 0] > 0.5
    right = snap.end[:, 0] < -0.5
    assert left.sum() > 3 * max(1, right.sum())
    assert snap.depth[left].max() > snap.depth[right].max()
    sel = planner.select_next()
    assert planner.clipset.names[sel.clip] == "left"


def test_resorting_follows_a_changed_command_and_fixed_does_not() -> None:
    """After the command flips, type 1 grows toward the new side; type 2 keeps the old order."""
    grown = {}
    for strategy in (1, 2):
        planner = Planner(toy_graph(), open_world(), strategy=strategy)
        planner.reset(1, np.zeros(3))
        planner.set_command(np.array([1.0, 0.0]))
        planner.grow(TestBudget(100))
        planner.set_command(np.array([-1.0, 0.0]))
        before = planner.snapshot()
        planner.grow(TestBudget(100))
        after = planner.snapshot()
        new = np.setdiff1d(after.node, before.node)
        ends = planner.arrays["end"][new]
        grown[strategy] = (ends[:, 0] < 0).mean()
    assert grown[1] > 0.8
    assert grown[2] < 0.5


def test_stay_command_prefers_staying_clips() -> None:
    """With no key held, the idle clip is chosen and grown first."""
    planner = Planner(toy_graph(), open_world(), strategy=1)
    planner.reset(0, np.zeros(3))
    planner.set_command(np.zeros(2))
    planner.grow(TestBudget(60))
    snap = planner.snapshot()
    assert (snap.clip[snap.depth == 3] == 0).any()
    assert planner.select_next().clip == 0


def test_statistics_strategy_follows_recorded_choices() -> None:
    """Type 3 grows the clips that recorded runs chose, whatever the command."""
    graph = toy_graph()
    grid = [(x, z) for x in np.linspace(-5, 5, 11) for z in np.linspace(-5, 5, 11)]
    records = [(x, z, parent, "right") for x, z in grid for parent in ("walk", "right")]
    stats = ChoiceStats.from_choices(records, graph.clipset.names, BOUNDS, cell_m=2.0)
    planner = Planner(graph, open_world(), strategy=3, stats=stats)
    planner.reset(1, np.zeros(3))
    planner.set_command(np.array([1.0, 0.0]))  # left: ignored by type 3
    planner.grow(TestBudget(24))  # the root and five more expansions
    snap = planner.snapshot()
    grown = snap.expanded & (snap.depth >= 1)
    assert grown.sum() == 5
    assert (snap.clip[grown] == 3).all(), "the recorded choice is the one expanded"
    assert planner.clipset.names[planner.select_next(force_clip=None).clip] == "left", (
        "selection still follows the command"
    )


def test_statistics_needed_for_types_3_and_4() -> None:
    with pytest.raises(InputError, match="statistics"):
        Planner(toy_graph(), open_world(), strategy=3)


def test_stats_round_trip(tmp_path) -> None:
    """Statistics saved to JSON load back with the same counts; bad files are one-line errors."""
    graph = toy_graph()
    stats = ChoiceStats.from_choices(
        [(1.0, 2.0, "walk", "left"), (1.2, 2.1, "left", "walk")], graph.clipset.names, BOUNDS
    )
    path = tmp_path / "stats.json"
    stats.save(path)
    back = ChoiceStats.load(path)
    np.testing.assert_array_equal(back.trans_counts, stats.trans_counts)
    np.testing.assert_array_equal(back.cell_counts, stats.cell_counts)
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(InputError, match="bad.json"):
        ChoiceStats.load(tmp_path / "bad.json")


def test_reroot_frees_siblings_and_keeps_the_branch() -> None:
    """After selection only the chosen branch remains, and its nodes are all still there."""
    planner = Planner(toy_graph(), open_world(), strategy=0)
    planner.reset(0, np.zeros(3))
    planner.grow(TestBudget(84))  # depths 1-3 complete
    before = planner.snapshot()
    nodes, scores = planner.branch_scores()
    best = int(nodes[np.argmax(scores)])
    keep = set()
    stack = [best]
    while stack:
        k = stack.pop()
        keep.add(k)
        stack += [int(i) for i in before.node[before.parent == np.flatnonzero(before.node == k)[0]]]
    planner.select_next()
    after = planner.snapshot()
    assert set(after.node.tolist()) == keep
    assert planner.size == len(keep)


def test_capacity_cap_stops_growth() -> None:
    planner = Planner(toy_graph(), open_world(), PlannerConfig(max_nodes=50, max_depth=10))
    planner.reset(0, np.zeros(3))
    report = planner.grow(TestBudget(10_000))
    assert report.reason == "full"
    assert planner.size <= 50


def test_unknown_strategy_is_an_input_error() -> None:
    with pytest.raises(InputError, match="unknown strategy"):
        Planner(toy_graph(), open_world(), strategy=9)


def test_refresh_spread_over_deadlines_equals_a_full_refresh() -> None:
    """A large tree's re-sort can take several short deadlines; growth waits for it, and the
    tree then grows exactly as after a refresh done in one go."""
    snaps = []
    for spread in (False, True):
        planner = Planner(toy_graph(), open_world(), PlannerConfig(max_depth=8), strategy=1)
        planner.reset(0, np.zeros(3))
        planner.set_command(np.array([0.0, 1.0]))
        planner.grow(TestBudget(3000))
        planner.set_command(np.array([1.0, 0.0]))
        if spread:
            waits = 0
            while planner._walk[0] != -1:  # noqa: SLF001  (the refresh cursor)
                report = planner.grow(Deadline(2e-4, clock=FakeClock(1e-4)))
                assert report.tests == 0, "no growth before the re-sort is complete"
                waits += 1
            assert waits > 1
        planner.grow(TestBudget(500))
        snaps.append(planner.snapshot())
    np.testing.assert_array_equal(snaps[0].node, snaps[1].node)
    np.testing.assert_array_equal(snaps[0].clip, snaps[1].clip)
    np.testing.assert_array_equal(snaps[0].growth_priority, snaps[1].growth_priority)


def _expected_scores(snap, planner: Planner, best_only: bool) -> list[float]:
    """Branch scores from the snapshot's command priorities, by the documented formula."""
    w = planner.config.depth_weight
    out = []
    for c in np.flatnonzero(snap.parent == 0):
        inside = np.zeros(snap.size, dtype=bool)
        inside[c] = True
        for i in range(c + 1, snap.size):  # pre-order: the subtree is the run below c
            if snap.depth[i] <= snap.depth[c]:
                break
            inside[i] = True
        total = 0.0
        for d in range(1, int(snap.depth[inside].max()) + 1):
            p = snap.priority[inside & (snap.depth == d)]
            total += w ** (d - 1) * (p.max() if best_only else p.sum())
        out.append(total)
    return out


def test_selection_mode_scores_all_nodes_or_the_best_per_depth() -> None:
    """``selection="sum"`` scores a branch by all its nodes' path priorities per depth,
    "best" by the best node's; on a full three-level tree the two differ."""
    scores = {}
    for mode in ("sum", "best"):
        planner = Planner(toy_graph(), open_world(), PlannerConfig(selection=mode), strategy=0)
        planner.reset(1, np.zeros(3))
        planner.set_command(np.array([1.0, 0.0]))
        planner.grow(TestBudget(84))  # depths 1-3 complete
        nodes, got = planner.branch_scores()
        snap = planner.snapshot()
        np.testing.assert_array_equal(nodes, snap.node[snap.parent == 0])
        want = _expected_scores(snap, planner, best_only=mode == "best")
        np.testing.assert_allclose(got, want, rtol=1e-9)
        scores[mode] = got
    assert np.all(scores["sum"] > scores["best"]), "several nodes per depth add up"


@pytest.mark.parametrize("weight", [0.0, 0.25, 0.5])
def test_progress_weight_lowers_a_clip_that_stops(weight) -> None:
    """After a walk along the command, stopping (idle) and walking on point the same way from
    the root, so the paper's rule ranks them alike; the progress weight ``w`` scales the
    stopping clip's base priority by ``1 - w`` and leaves the walking one's whole."""
    planner = Planner(toy_graph(), open_world(), PlannerConfig(progress_weight=weight))
    planner.reset(1, np.zeros(3))  # walking 1 m along +Z
    planner.set_command(np.array([0.0, 1.0]))
    planner.grow(TestBudget(4))
    snap = planner.snapshot()
    # A child of the root has the root's log priority of 0 plus the log of its own base.
    base = np.exp(planner.arrays["logp"][snap.node].astype(np.float64))
    kids = snap.parent == 0
    idle = base[kids & (snap.clip == 0)][0]
    walk = base[kids & (snap.clip == 1)][0]
    g_hi = planner.config.g_hi  # straight along the command
    assert walk == pytest.approx(g_hi, rel=1e-6)
    assert idle == pytest.approx(g_hi * (1.0 - weight), rel=1e-6)


def test_a_tree_copy_of_a_clip_tree_reads_as_the_tree_did() -> None:
    """The copy of a command-matching tree gives the snapshot of the moment it was taken,
    after the planner has grown toward another command and chosen a clip."""
    planner = Planner(toy_graph(), open_world(), strategy=1)
    planner.reset(1, np.zeros(3))
    planner.set_command(np.array([1.0, 0.0]))
    planner.grow(TestBudget(150))
    now = planner.snapshot()
    copy = planner.tree_copy()
    planner.set_command(np.array([-1.0, 0.0]))
    planner.grow(TestBudget(150))
    planner.select_next()
    later = copy.snapshot()
    for field in ("node", "clip", "pose", "depth", "parent", "priority", "growth_priority",
                  "on_best_branch"):
        np.testing.assert_array_equal(getattr(later, field), getattr(now, field), err_msg=field)
    assert now.on_best_branch.any()
