"""Tests of the time-aware tree (planner.fmt with a TimedWorld): static worlds unchanged, nodes
tested at their times against the numpy oracle, the root's clock from the frame loop."""

from __future__ import annotations

import numpy as np
import pytest

from motiontree.control.runner import run_headless
from motiontree.graph import load_graph
from motiontree.planner import Planner, PlannerConfig, TestBudget
from motiontree.planner.fmt import TreeSnapshot
from motiontree.scene.collision import CollisionWorld
from motiontree.scene.moving import NO_MOVING, MovingBoxes
from motiontree.scene.timed import TimedBoxes, TimedWorld, feasible_at_numpy

BOUNDS = np.array([-12.0, -12.0, 12.0, 12.0])
PILLARS = np.array([[1.0, 0.0, 3.0, 1.6, 2.0, 3.6], [-2.5, 0.0, -1.0, -2.0, 2.0, 1.0]])


@pytest.fixture(scope="module")
def graph():
    return load_graph("builtin:default")


def exhaust(planner: Planner, t_root: float = 0.0) -> TreeSnapshot:
    """The whole tree to depth 3 from an idle root at the origin started at ``t_root``."""
    planner.reset(0, np.zeros(3), t_root)
    planner.set_command(np.array([0.3, 1.0]))
    planner.grow(TestBudget(1_000_000))
    return planner.snapshot()


def paths(snap: TreeSnapshot) -> dict[tuple[int, ...], np.ndarray]:
    """Every node by the clips from the root down to it, with its start pose."""
    out: dict[tuple[int, ...], np.ndarray] = {}
    keys: list[tuple[int, ...]] = []
    for i in range(snap.size):
        key = (int(snap.clip[i]),) if snap.parent[i] < 0 else keys[snap.parent[i]] + (
            int(snap.clip[i]),)
        keys.append(key)
        out[key] = snap.pose[i]
    return out


def config() -> PlannerConfig:
    return PlannerConfig(max_depth=3, max_nodes=20_000)


def test_static_world_gives_the_same_tree_as_before(graph):
    """A TimedWorld with nothing moving grows the very tree of the static CollisionWorld."""
    world = CollisionWorld(PILLARS, BOUNDS)
    a = Planner(graph, world, config())
    b = Planner(graph, TimedWorld(world), config())
    for p in (a, b):
        p.reset(0, np.zeros(3))
        p.set_command(np.array([1.0, 0.5]))
        p.grow(TestBudget(3000))
    sa, sb = a.snapshot(), b.snapshot()
    assert sa.size > 50
    for field in ("node", "clip", "pose", "end", "depth", "parent", "growth_priority"):
        np.testing.assert_array_equal(getattr(sa, field), getattr(sb, field))
    assert not a.timed and b.timed


def test_static_run_is_bit_identical_with_a_timed_planner(graph):
    """A headless run of a static scene gives the same trajectory whether the tree tests in
    time or not (the frame loop's clock changes nothing where nothing moves)."""
    def timed(g, w):  # noqa: ANN001, ANN202
        return Planner(g, TimedWorld(w), PlannerConfig())

    plain = run_headless("builtin:maze", graph, 1, autopilot=True, seconds=6.0)
    clocked = run_headless("builtin:maze", graph, autopilot=True, seconds=6.0,
                           planner_factory=timed)
    for col, v in plain.trajectory.items():
        np.testing.assert_array_equal(v, clocked.trajectory[col], err_msg=col)


def _filtered(graph, static: dict, moving: MovingBoxes, timed: TimedBoxes,
              t_root: float) -> set[tuple[int, ...]]:
    """The static tree's paths whose every node is free at its start time (numpy oracle)."""
    cs = graph.clipset
    dur = cs.n_frames / cs.fps
    ok: set[tuple[int, ...]] = set()
    for key in sorted(static, key=len):
        if len(key) > 1 and key[:-1] not in ok:
            continue
        t0 = t_root + sum(float(dur[c]) for c in key[:-1])
        free = feasible_at_numpy(PILLARS, BOUNDS, moving, timed, cs, np.array([key[-1]]),
                                 static[key][None, :], t0)
        if free[0]:
            ok.add(key)
    return ok


@pytest.mark.parametrize("t_root", [0.0, 2.5])
def test_timed_tree_is_the_static_tree_filtered_by_time(graph, t_root):
    """Every node is tested at the time its clip would start: the tree grown against a moving
    cart and a timed wall is exactly the static tree with the nodes the oracle finds hit at
    their times (and everything below them) removed."""
    cart = MovingBoxes.from_paths([((0.8, 1.0, 0.8), [t_root, t_root + 3.0],
                                    [(-4.0, 0.0, 1.5), (4.0, 0.0, 1.5)], "ping-pong")])
    wall = TimedBoxes(np.array([[-6.0, 0.0, 3.0, 6.0, 2.0, 3.4]]), np.array([t_root + 1.5]),
                      np.array([t_root + 3.0]))
    world = CollisionWorld(PILLARS, BOUNDS)
    static = paths(exhaust(Planner(graph, world, config(), strategy=0)))
    timed = paths(exhaust(Planner(graph, TimedWorld(world, cart, wall), config(), strategy=0),
                          t_root))
    want = _filtered(graph, static, cart, wall, t_root)
    assert len(want) < len(static)  # the cart and the wall do cut the tree
    assert set(timed) == want
    for key in timed:
        np.testing.assert_array_equal(timed[key], static[key])


def test_a_root_that_starts_late_drops_its_children(graph):
    """Children tested for a root that started at t are stale once the loop says it started
    later (the avatar held its pose): the tree goes back to its root alone; the same time
    again keeps it."""
    p = Planner(graph, TimedWorld(CollisionWorld(PILLARS, BOUNDS), NO_MOVING,
                                  TimedBoxes.empty()), config())
    snap = exhaust(p, 1.0)
    assert snap.size > 10
    p.set_root_time(1.0 + 1e-5)
    assert p.size == snap.size
    p.set_root_time(1.4)
    assert p.size == 1
    assert p.root_start_s == pytest.approx(1.4)
    assert p.grow(TestBudget(50)).nodes_added > 0


def test_controller_tells_the_planner_when_each_clip_started(graph):
    """In a run, the planner's root start is the simulation time the shown clip started."""
    from motiontree.control import Controller
    from motiontree.scene import load_scene

    scene = load_scene("builtin:maze")
    world = CollisionWorld(scene.boxes, scene.bounds)
    planner = Planner(graph, TimedWorld(world), PlannerConfig())
    ctrl = Controller(graph, scene, planner)
    starts = []
    for _ in range(200):
        st = ctrl.step(np.array([0.0, 1.0]), TestBudget(100), 1.0 / 30.0)
        if st.clip_changed:
            starts.append((st.t, planner.root_start_s, ctrl.playback.tau))
    assert len(starts) >= 3
    for t, start, tau in starts:
        assert start == pytest.approx(t - tau / 30.0, abs=1e-9)
