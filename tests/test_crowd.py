"""Tests of the crowd (motiontree.crowd): what avatars publish, the commit rule, avatars walking
head on never overlapping (checked from the trajectories alone), the scheduler's shares and
deterministic runs."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motiontree.crowd import (
    CROWD_DEFAULTS,
    Board,
    Crowd,
    FrameShares,
    commitment_boxes,
    hold_meets_moving,
    split_tests,
    urgency_order,
)
from motiontree.graph import load_graph
from motiontree.planner import Deadline, TestBudget
from motiontree.scene import load_scene
from motiontree.scene.collision import CollisionWorld, frame_aabbs_world
from motiontree.scene.moving import MovingBoxes
from motiontree.scene.timed import TimedWorld, crowd_collisions

CORRIDOR = str(Path(__file__).parent / "data" / "corridor.txt")
GRAPH = load_graph("builtin:default")


def walk_clip() -> int:
    return GRAPH.clipset.index("walk")


@given(st.integers(1, 12), st.floats(-5.0, 60.0, allow_nan=False), st.integers(0, 11))
def test_published_boxes_cover_every_frame_at_its_time(chunk, t0, clip):
    """Each frame box of the committed clip lies inside a published box valid over the whole
    time the frame is shown, and the last frame stays reserved long after the clip ends."""
    from motiontree.crowd import CrowdConfig

    cs = GRAPH.clipset
    frames = frame_aabbs_world(cs, clip, np.array([1.0, 2.0, 0.3]))
    pub = commitment_boxes(frames, t0, cs.fps, CrowdConfig(chunk_frames=chunk))
    for f, fb in enumerate(frames):
        for t in (t0 + f / cs.fps, t0 + (f + 0.999) / cs.fps):
            live = (pub.t_start <= t) & (t < pub.t_end)
            inside = np.all(pub.boxes[:, :3] <= fb[:3], axis=1) & np.all(
                fb[3:] <= pub.boxes[:, 3:], axis=1)
            assert np.any(live & inside)
    t_late = t0 + len(frames) / cs.fps + 1000.0
    live = (pub.t_start <= t_late) & (t_late < pub.t_end)
    assert np.any(live & np.all(pub.boxes == frames[-1], axis=1))


@given(st.integers(1, 90), st.integers(1, 12), st.integers(0, 2**32 - 1))
def test_published_boxes_are_the_chunks_of_frames_they_cover(n, chunk, seed):
    """Chunk ``i`` of a commitment bounds frames ``i * chunk`` to ``(i + 1) * chunk``
    inclusive (the last one up to the clip's end), exactly as a frame-by-frame loop finds;
    the extra last row is the last frame."""
    from motiontree.crowd import CrowdConfig

    rng = np.random.default_rng(seed)
    lo = rng.normal(size=(n, 3)) * 5.0
    frames = np.hstack([lo, lo + rng.uniform(0.1, 2.0, size=(n, 3))])
    pub = commitment_boxes(frames, 0.0, 30.0, CrowdConfig(chunk_frames=chunk))
    starts = range(0, n, chunk)
    want = [np.concatenate([frames[s : s + chunk + 1, :3].min(axis=0),
                            frames[s : s + chunk + 1, 3:].max(axis=0)]) for s in starts]
    assert np.array_equal(pub.boxes, np.vstack([*want, frames[-1]]))


def board(n: int, moving: MovingBoxes | None = None) -> Board:
    scene = load_scene(CORRIDOR)
    world = TimedWorld(CollisionWorld(scene.boxes, scene.bounds),
                       moving if moving is not None else scene.moving)
    return Board(n, world, GRAPH.clipset)


def test_an_avatar_may_not_walk_into_another_ones_commitment():
    """Avatar 1 may not commit to a walk through where avatar 0 stands reserved, nor end its
    clip where avatar 0's committed walk passes later; far apart both may commit."""
    b = board(2)
    w = walk_clip()
    idle = GRAPH.clipset.index("idle")
    b.commit(0, idle, np.array([10.0, 4.5, 0.0]), 0.0)  # reserved there from 1 s on, for good
    assert not b.may_commit(1, w, np.array([8.8, 4.5, math.pi / 2]), 5.0)
    assert b.may_commit(1, w, np.array([3.0, 4.5, math.pi / 2]), 5.0)
    # Avatar 1 standing in the way of avatar 0's walk, which was committed first.
    b.commit(0, w, np.array([8.0, 4.5, math.pi / 2]), 0.0)
    walk_end = frame_aabbs_world(GRAPH.clipset, w, np.array([8.0, 4.5, math.pi / 2]))[-1]
    x_mid = 0.5 * (walk_end[0] + walk_end[3])
    assert not b.may_commit(1, idle, np.array([x_mid + 0.2, 4.5, -math.pi / 2]), 0.0)
    assert b.may_commit(1, idle, np.array([x_mid + 4.0, 4.5, -math.pi / 2]), 0.0)


def test_a_reservation_in_a_moving_box_path_is_refused():
    """A stand-still reservation a cart will run over within the horizon is a collision."""
    cart = MovingBoxes.from_paths([((0.8, 1.0, 0.8), [0.0, 4.0],
                                    [(2.0, 0.0, 4.1), (20.0, 0.0, 4.1)], "ping-pong")])
    box = np.array([9.7, 0.0, 4.2, 10.3, 1.8, 4.8])
    assert hold_meets_moving(box, 0.0, cart, 30.0, 20.0)
    assert not hold_meets_moving(box + np.array([0, 0, 2.0, 0, 0, 2.0]), 0.0, cart, 30.0, 20.0)


def head_on(offset_m: float, seconds: float) -> Crowd:
    starts = np.array([[2.5, 4.5, math.pi / 2], [23.5, 4.5 + offset_m, -math.pi / 2]])
    goals = np.array([[23.5, 4.5], [2.5, 4.5]])
    crowd = Crowd(load_scene(CORRIDOR), GRAPH, 2, np.random.default_rng(0), starts=starts,
                  goals=goals)
    crowd.run(seconds, tests=400)
    return crowd


@pytest.mark.parametrize("offset_m", [0.0, 0.4])
def test_two_avatars_walking_head_on_never_overlap(offset_m):
    """Two avatars sent to each other's end of a corridor meet in it and never overlap in any
    frame (checked from their trajectories alone), nor touch a wall."""
    crowd = head_on(offset_m, 30.0)
    trajs = crowd.trajectories()
    cc = crowd_collisions(trajs)
    assert cc.n_avatars == 0
    s = crowd.summary(trajs)
    assert s["collisions"]["walls"] == 0 and s["collisions"]["out_of_bounds"] == 0
    a, b = trajs
    gap = np.hypot(a["root_x"] - b["root_x"], a["root_z"] - b["root_z"])
    assert gap.min() < 2.5  # they did meet
    assert a["root_x"].max() > 10.0 and b["root_x"].min() < 16.0  # both walked into it


def test_an_avatar_that_stays_at_its_goal_counts_it_once():
    """Without new goals an avatar that arrives stays, and its goal counts once, not once
    for every frame it stands there."""
    starts = np.array([[2.5, 4.5, math.pi / 2]])
    crowd = Crowd(load_scene(CORRIDOR), GRAPH, 1, np.random.default_rng(0), starts=starts,
                  goals=np.array([[5.5, 4.5]]), config=replace(CROWD_DEFAULTS, new_goals=False))
    crowd.run(20.0, tests=200)
    tr = crowd.trajectories()[0]
    at_goal = np.hypot(tr["root_x"] - 5.5, tr["root_z"] - 4.5) <= crowd.scene.goal[2]
    assert at_goal.sum() > 30  # it arrived and stood there for a second at least
    assert crowd.summary()["goals_reached_per_avatar"] == [1]


def test_urgency_order_puts_the_soonest_clip_end_first():
    """Soonest clip end first, then the thinner tree, then the lower index."""
    assert urgency_order([0.5, 0.1, 0.1, 0.3], [10, 7, 3, 1]) == [2, 1, 3, 0]
    assert urgency_order([0.2, 0.2], [5, 5]) == [0, 1]


@given(st.integers(0, 10_000), st.integers(1, 300))
def test_test_shares_split_the_frame_budget(total, n):
    """The shares add up to the frame's budget, differ by at most one, larger first."""
    s = split_tests(total, n)
    assert s.sum() == total and s.max() - s.min() <= 1
    assert np.all(np.diff(s) <= 0)


def test_time_shares_pass_unused_time_on():
    """Each avatar gets an equal share of what is left of the frame; time one leaves unused
    goes to those after it (a fake clock)."""
    now = [0.0]
    shares = FrameShares(4, seconds=0.008, clock=lambda: now[0])
    first = shares.next_budget()
    assert isinstance(first, Deadline) and first.seconds == pytest.approx(0.002)
    now[0] = 0.0005  # the first avatar used only a quarter of its share
    assert shares.next_budget().seconds == pytest.approx(0.0075 / 3)
    now[0] = 0.009  # over the frame: nothing left
    assert shares.next_budget().seconds == 0.0
    tests = FrameShares(3, tests=10)
    assert [tests.next_budget() for _ in range(3)] == [TestBudget(4), TestBudget(3),
                                                      TestBudget(3)]
    with pytest.raises(IndexError):
        tests.next_budget()


def test_crowd_runs_with_test_budgets_are_deterministic():
    """The same seed and test budget give the same trajectories to the bit."""
    runs = []
    for _ in range(2):
        c = Crowd(load_scene("builtin:maze"), GRAPH, 4, np.random.default_rng(3))
        c.run(4.0, tests=600)
        runs.append(c.trajectories())
    for ta, tb in zip(*runs, strict=True):
        for col in ta:
            np.testing.assert_array_equal(ta[col], tb[col], err_msg=col)


def test_stalled_rows_are_asked_to_move_but_held_up():
    """A row is stalled when a key is held and the root moved less than the threshold over the
    lag; standing still with no key, or walking, is not."""
    from motiontree.crowd.sim import stalled

    n = 12
    x = np.concatenate([np.zeros(6), np.arange(6) * 0.5])
    cmd = np.concatenate([np.ones(3), np.zeros(3), np.ones(6)])
    tr = {"root_x": x, "root_z": np.zeros(n), "command_x": cmd, "command_z": np.zeros(n)}
    got = stalled(tr, 2, 0.5)
    want = np.zeros(n, dtype=bool)
    want[2] = True  # held a key for two rows without moving
    want[6] = True  # the key pressed again: the root has not moved yet (row 7 moved 0.5 m)
    np.testing.assert_array_equal(got, want)


def test_the_frame_s_near_table_is_every_avatar_s_neighbour_search():
    """The neighbours found for all avatars at once (and updated when one commits) are those
    ``Board.near`` finds for each avatar alone round its root."""
    crowd = Crowd(load_scene("builtin:maze"), GRAPH, 6, np.random.default_rng(2))
    reach = crowd.config.reach_m

    def near_one(a: int) -> np.ndarray:
        x, z = crowd.avatars[a].planner.root_pose[:2]
        return crowd.board.near(a, np.array([x - reach, -np.inf, z - reach, x + reach, np.inf,
                                             z + reach]))

    pairs = 0
    for _ in range(40):
        crowd.step(FrameShares(6, tests=600))
        crowd._near_rows()
        for a in range(6):
            np.testing.assert_array_equal(np.flatnonzero(crowd._near[a]), near_one(a))
        pairs += int(crowd._near.sum())
    assert pairs > 0
    # Avatar 0 commits to a walk far away: whoever had it near must look again.
    had = crowd._near[:, 0].copy()
    assert had.any()
    crowd.board.commit(0, walk_clip(), np.array([1e3, 1e3, 0.0]), crowd.frame * crowd.dt)
    crowd._stale[:] = False
    crowd._near_column(0)
    for a in range(6):
        np.testing.assert_array_equal(np.flatnonzero(crowd._near[a]), near_one(a))
    np.testing.assert_array_equal(crowd._stale, had)


def test_joined_commitments_are_the_boxes_one_after_the_other():
    """``TimedBoxes.concat`` gives what the checked constructor gives for the joined arrays,
    read-only, and an empty list gives no box."""
    from motiontree.scene.timed import TimedBoxes

    cs = GRAPH.clipset
    parts = [commitment_boxes(frame_aabbs_world(cs, walk_clip(), np.array([x, 0.0, 0.3])),
                              t, cs.fps) for x, t in ((0.0, 0.0), (3.0, 1.5), (6.0, 2.0))]
    got = TimedBoxes.concat(parts)
    want = TimedBoxes(np.concatenate([p.boxes for p in parts]),
                      np.concatenate([p.t_start for p in parts]),
                      np.concatenate([p.t_end for p in parts]))
    for name in ("boxes", "t_start", "t_end"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        assert not getattr(got, name).flags.writeable
    assert TimedBoxes.concat([]).n_boxes == 0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 5), min_size=0, max_size=8, unique=True), st.integers(0, 2**31))
def test_the_board_joins_commitments_as_they_were_published(ids, seed):
    """``Board.others`` gives, for any avatars in any order, their published boxes one after
    the other, exactly as the commitments were made (clips of different lengths, recommitted
    over shorter and longer ones), read-only."""
    from motiontree.scene.timed import TimedBoxes

    rng = np.random.default_rng(seed)
    crowd = Crowd(load_scene("builtin:maze"), GRAPH, 6, np.random.default_rng(2))
    board = crowd.board
    cs = GRAPH.clipset
    for a in rng.integers(0, 6, size=10):
        clip = int(rng.integers(0, cs.n_clips))
        board.commit(int(a), clip, np.array([*rng.uniform(0, 10, 2), rng.uniform(-3, 3)]),
                     float(rng.uniform(0, 5)))
    got = board.others(np.array(ids, dtype=np.int64))
    want = TimedBoxes.concat([board.published[i] for i in ids])
    for name in ("boxes", "t_start", "t_end"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        assert not getattr(got, name).flags.writeable


def test_out_of_time_only_avatars_that_choose_catch_up_with_their_neighbours():
    """Once a time budget's frame is used up, an avatar whose clip goes on neither grows nor
    brings its tree up to date with its neighbours (it stays due); one whose clip ends is
    brought up to date first. A frame with a test budget brings every avatar up to date."""
    now = [0.0]
    crowd = Crowd(load_scene("builtin:maze"), GRAPH, 6, np.random.default_rng(2))
    for _ in range(30):
        crowd.step(FrameShares(6, tests=600))
    assert FrameShares(6, seconds=0.0, clock=lambda: now[0]).out_of_time
    assert not FrameShares(6, tests=6).out_of_time
    synced: list[int] = []
    sync = crowd._sync

    def watched(av):  # noqa: ANN001, ANN202
        synced.append(av.index)
        return sync(av)

    crowd._sync = watched  # type: ignore[method-assign]
    put_off = chose = 0
    for _ in range(90):
        t = crowd.frame * crowd.dt
        choosing = {a for a, av in enumerate(crowd.avatars) if crowd._chooses(av, t)}
        synced.clear()
        crowd.step(FrameShares(6, seconds=0.0, clock=lambda: now[0]))
        assert set(synced) == choosing
        assert all(av.driver.last.report.tests == 0 for av in crowd.avatars)
        put_off += 6 - len(choosing)
        chose += sum(1 for av in crowd.avatars if av.driver.last.started)
    assert put_off > 0 and chose > 0
    synced.clear()
    crowd.step(FrameShares(6, tests=600))
    assert sorted(synced) == list(range(6))


def test_a_crowd_run_freezes_the_heap_after_start_up_and_unfreezes_it_after():
    """``run_crowd`` keeps full collections out of its frames from ``settle_heap_s`` on (the
    survivors frozen, as a paced loop does) and leaves the collector as it found it."""
    import gc

    from motiontree.crowd.output import run_crowd

    gc.unfreeze()
    frozen: list[int] = []
    real_step = Crowd.step

    def step(self, shares):  # noqa: ANN001, ANN202
        frozen.append(gc.get_freeze_count())
        return real_step(self, shares)

    Crowd.step = step  # type: ignore[method-assign]
    try:
        run_crowd(load_scene("builtin:maze"), GRAPH, 2, 4.0, tests=200)
    finally:
        Crowd.step = real_step  # type: ignore[method-assign]
    settle = int(round(3.0 * 30))
    assert frozen[:settle] == [0] * settle and min(frozen[settle + 1:]) > 10_000
    assert gc.get_freeze_count() == 0
