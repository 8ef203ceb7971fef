"""Tests of the time-aware collision query (motiontree.scene.timed): kernel against the numpy
oracle, static boxes as one-key paths, hand-made moving and timed cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from motiontree.motion.clip import ClipSet
from motiontree.scene.collision import (
    CollisionWorld,
    clipset_kernel_args,
    feasible_batch,
    frame_aabbs_world,
)
from motiontree.scene.moving import NO_MOVING, MovingBoxes
from motiontree.scene.timed import (
    TimedBoxes,
    TimedWorld,
    clip_is_free_at,
    feasible_at,
    feasible_at_numpy,
)
from strategies import (
    clip_sets,
    ground_poses,
    make_clip_from_positions,
    moving_paths,
    obstacle_boxes,
    random_walk_clip,
    timed_box_sets,
)

BOUNDS = np.array([-4.0, -4.0, 4.0, 4.0])
N_POSES = 8


@st.composite
def timed_candidates(draw: st.DrawFn, clipset: ClipSet, n: int = N_POSES) -> tuple:
    """Clip indices ``(n,)``, poses ``(n, 3)`` and start times ``(n,)`` (often on frames)."""
    clips = np.array(draw(st.lists(st.integers(0, clipset.n_clips - 1), min_size=n, max_size=n)))
    t0 = st.one_of(st.integers(-150, 300).map(lambda v: v / 30),
                   st.floats(-5.0, 10.0, allow_nan=False))
    return clips, draw(ground_poses(n)), np.array([draw(t0) for _ in range(n)])


@given(clip_sets(), obstacle_boxes(max_boxes=6), moving_paths(), timed_box_sets(), st.data())
def test_kernel_matches_numpy_oracle(clipset, boxes, moving, timed, data):
    """The kernel with its broad phases answers exactly like the brute-force oracle."""
    clips, poses, t0 = data.draw(timed_candidates(clipset))
    world = TimedWorld(CollisionWorld(boxes, BOUNDS), moving, timed)
    got = feasible_at(world, clipset, clips, poses, t0)
    want = feasible_at_numpy(boxes, BOUNDS, moving, timed, clipset, clips, poses, t0)
    np.testing.assert_array_equal(got, want)


@given(clip_sets(), obstacle_boxes(max_boxes=4), moving_paths(), timed_box_sets(), st.data())
def test_single_candidate_kernel_matches_the_batch(clipset, boxes, moving, timed, data):
    """``clip_is_free_at`` (the bundles, one candidate, what a compiled planner calls) answers
    like the batch, reusing one scratch buffer across calls."""
    clips, poses, t0 = data.draw(timed_candidates(clipset))
    world = TimedWorld(CollisionWorld(boxes, BOUNDS), moving, timed)
    want = feasible_at(world, clipset, clips, poses, t0)
    cargs = clipset_kernel_args(clipset)
    wargs, margs, targs = world.kernel_args()
    scratch = world.new_scratch()
    got = [clip_is_free_at(int(c), *p, float(t), clipset.fps, cargs, wargs, margs, targs, scratch)
           for c, p, t in zip(clips, poses, t0, strict=True)]
    np.testing.assert_array_equal(got, want)


@given(clip_sets(max_frames=40), moving_paths(max_boxes=10, max_keys=6, max_step_s=0.5),
       st.data())
def test_kernel_matches_oracle_with_many_keys(clipset, moving, data):
    """Quick zigzag paths (several keys passed inside one clip's window, where the swept box
    must include them) still agree with the oracle."""
    clips, poses, t0 = data.draw(timed_candidates(clipset))
    world = TimedWorld(CollisionWorld(np.zeros((0, 6)), BOUNDS), moving)
    got = feasible_at(world, clipset, clips, poses, t0)
    want = feasible_at_numpy(np.zeros((0, 6)), BOUNDS, moving, TimedBoxes.empty(), clipset,
                             clips, poses, t0)
    np.testing.assert_array_equal(got, want)


@given(clip_sets(), obstacle_boxes(), st.data())
def test_static_box_is_a_one_key_path(clipset, boxes, data):
    """Static boxes given as one-key moving boxes (any mode, any start time) give exactly the
    static query's answer, which is also what the timed query says with no moving boxes."""
    clips, poses, t0 = data.draw(timed_candidates(clipset))
    mode = data.draw(st.sampled_from(["loop", "ping-pong"]))
    key_t = data.draw(st.floats(-10.0, 10.0, allow_nan=False))
    still = MovingBoxes.from_paths(
        [(b[3:] - b[:3], [key_t], [b[:3]], mode) for b in boxes if np.all(b[3:] > b[:3])])
    solid = boxes[np.all(boxes[:, 3:] > boxes[:, :3], axis=1)]
    want = feasible_batch(CollisionWorld(solid, BOUNDS), clipset, clips, poses)
    as_moving = TimedWorld(CollisionWorld(np.zeros((0, 6)), BOUNDS), still)
    np.testing.assert_array_equal(feasible_at(as_moving, clipset, clips, poses, t0), want)
    static = TimedWorld(CollisionWorld(solid, BOUNDS), NO_MOVING)
    np.testing.assert_array_equal(feasible_at(static, clipset, clips, poses, t0), want)


@pytest.fixture(scope="module")
def walker() -> ClipSet:
    """One 30-frame clip at 30 fps, walking forward about 1 m in +Z from the origin."""
    rng = np.random.default_rng(3)
    clip = random_walk_clip(rng, "walk", 30, 4)
    return ClipSet.from_clips([clip])


def _sweep_box(walker: ClipSet, pose: np.ndarray) -> np.ndarray:
    fb = frame_aabbs_world(walker, 0, pose)
    return np.concatenate((fb[:, :3].min(axis=0), fb[:, 3:].max(axis=0)))


def test_a_box_crossing_the_path_blocks_only_when_it_is_there(walker):
    """A cart sliding across the clip's swept area blocks starts that put the avatar there when
    the cart passes, and not starts long before or after (a loop path with a 20 s period)."""
    pose = np.array([0.0, 0.0, 0.0])
    sweep = _sweep_box(walker, pose)
    z_mid = 0.5 * (sweep[2] + sweep[5])
    size = (0.5, 1.0, 0.2)
    # At t = 10 s the cart's x range [-0.25, 0.25] is in the middle of the clip's path.
    moving = MovingBoxes.from_paths([(size, [0.0, 10.0, 20.0],
                                      [(-20.25, 0.0, z_mid - 0.1), (-0.25, 0.0, z_mid - 0.1),
                                       (19.75, 0.0, z_mid - 0.1)], "loop")])
    world = TimedWorld(CollisionWorld(np.zeros((0, 6)), [-30.0, -30.0, 30.0, 30.0]), moving)
    starts = np.array([0.0, 5.0, 9.5, 10.0, 15.0, 29.5])
    got = feasible_at(world, walker, np.zeros(6, dtype=np.int64), np.tile(pose, (6, 1)), starts)
    assert got.tolist() == [True, True, False, False, True, False]


def test_ping_pong_door_blocks_when_closed(walker):
    """A door that is open for 2 s, closes, stays closed 2 s and reopens (ping-pong) blocks a
    walk through its frame only while it is shut or moving."""
    pose = np.array([0.0, 0.0, 0.0])
    sweep = _sweep_box(walker, pose)
    z = 0.5 * (sweep[2] + sweep[5])
    open_min = (sweep[3] + 0.5, 0.0, z)
    shut_min = (sweep[0] - 0.1, 0.0, z)
    width = sweep[3] - sweep[0] + 0.2
    moving = MovingBoxes.from_paths([((width, 2.2, 0.1), [0.0, 2.0, 4.0, 6.0],
                                      [open_min, open_min, shut_min, shut_min], "ping-pong")])
    world = TimedWorld(CollisionWorld(np.zeros((0, 6)), [-30.0, -30.0, 30.0, 30.0]), moving)
    # Period 12 s: open [0, 2] and [10, 12], closed [4, 8].
    starts = np.array([0.0, 5.0, 10.5, 12.0, 17.0])
    got = feasible_at(world, walker, np.zeros(5, dtype=np.int64), np.tile(pose, (5, 1)), starts)
    assert got.tolist() == [True, False, True, True, False]
    want = feasible_at_numpy(np.zeros((0, 6)), world.world.bounds, moving, TimedBoxes.empty(),
                             walker, np.zeros(5, dtype=np.int64), np.tile(pose, (5, 1)), starts)
    np.testing.assert_array_equal(got, want)


def test_turnaround_inside_the_window_blocks(walker):
    """A box that is far away at both ends of the clip's time window but swings through the
    clip's path in between (a ping-pong turnaround at 0.5 s) blocks it."""
    pose = np.array([0.0, 0.0, 0.0])
    sweep = _sweep_box(walker, pose)
    lo = (sweep[0], 0.0, sweep[2])
    moving = MovingBoxes.from_paths([((0.3, 2.0, 0.3), [0.0, 0.5], [(12.0, 0.0, 12.0), lo],
                                      "ping-pong")])
    world = TimedWorld(CollisionWorld(np.zeros((0, 6)), [-30.0, -30.0, 30.0, 30.0]), moving)
    got = feasible_at(world, walker, np.zeros(2, dtype=np.int64), np.tile(pose, (2, 1)),
                      np.array([0.0, 10.0]))
    assert got.tolist() == [False, False]


def test_timed_boxes_count_only_in_their_interval():
    """A timed box over a standing avatar blocks exactly the starts that put a frame inside
    ``[t_start, t_end)``: a frame at exactly ``t_start`` is blocked, one at exactly ``t_end``
    is not (8 frames at 32 fps, so every frame time is exact)."""
    still = np.tile([[0.0, 0.9, 0.0], [0.0, 1.7, 0.1]], (8, 1, 1))
    standing = ClipSet.from_clips([make_clip_from_positions("stand", still, np.zeros(3), 32.0)])
    pose = np.zeros(3)
    fb = frame_aabbs_world(standing, 0, pose)
    timed = TimedBoxes(fb[:1], np.array([1.0]), np.array([2.0]))
    world = TimedWorld(CollisionWorld(np.zeros((0, 6)), [-30.0, -30.0, 30.0, 30.0]), NO_MOVING,
                       timed)
    starts = np.array([1.0 - 7 / 32, 1.0 - 8 / 32, 2.0, 2.0 - 1 / 32, 1.5, -5.0])
    one = np.zeros(len(starts), dtype=np.int64)
    got = feasible_at(world, standing, one, np.tile(pose, (len(starts), 1)), starts)
    assert got.tolist() == [False, True, True, False, False, True]


def test_timed_boxes_from_frames_cover_consecutive_intervals():
    """``from_frames`` gives frame f the interval [t0 + f / fps, t0 + (f + 1) / fps)."""
    boxes = np.tile([0.0, 0.0, 0.0, 1.0, 1.0, 1.0], (3, 1))
    tb = TimedBoxes.from_frames(boxes, 2.0, 30.0)
    np.testing.assert_array_equal(tb.t_start, 2.0 + np.arange(3) / 30.0)
    np.testing.assert_array_equal(tb.t_end, 2.0 + np.arange(1, 4) / 30.0)
    with pytest.raises(ValueError, match="ends before"):
        TimedBoxes(boxes[:1], np.array([1.0]), np.array([0.5]))
    with pytest.raises(ValueError, match="finite"):
        TimedBoxes(boxes[:1], np.array([np.nan]), np.array([0.5]))


def test_bad_start_times_raise(walker):
    """Start times that are not finite are refused with ValueError."""
    world = TimedWorld(CollisionWorld(np.zeros((0, 6)), BOUNDS))
    with pytest.raises(ValueError, match="finite"):
        feasible_at(world, walker, np.zeros(1, dtype=np.int64), np.zeros((1, 3)), np.inf)


def test_timed_world_swaps_timed_boxes_and_refuses_bad_paths(walker):
    """``with_timed`` keeps the static and moving parts and answers with the new timed boxes;
    a moving box whose key times do not increase is refused with ValueError."""
    pose = np.zeros((1, 3))
    fb = frame_aabbs_world(walker, 0, pose[0])
    world = TimedWorld(CollisionWorld(np.zeros((0, 6)), [-30.0, -30.0, 30.0, 30.0]))
    blocked = world.with_timed(TimedBoxes(fb[:1], np.array([0.0]), np.array([1.0])))
    one = np.zeros(1, dtype=np.int64)
    assert feasible_at(world, walker, one, pose, 0.0).tolist() == [True]
    assert feasible_at(blocked, walker, one, pose, 0.0).tolist() == [False]
    assert blocked.world is world.world and world.timed.n_boxes == 0
    bad = MovingBoxes.from_paths([((1.0, 1.0, 1.0), [1.0, 1.0], [(0, 0, 0), (1, 0, 0)], "loop")])
    with pytest.raises(ValueError, match="key times must increase"):
        TimedWorld(world.world, bad)
