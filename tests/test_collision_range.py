"""Tests of the frame-range collision query (``clip_range_is_free``, ``range_is_free``) and of
``clip_origin_pose``, which places a clip by the pose of one of its later frames."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from motiontree.motion.clip import ClipSet, clip_origin_pose, pose_compose
from motiontree.scene.collision import (
    CollisionWorld,
    feasible_batch,
    frame_aabbs_world,
    range_free_numpy,
    range_is_free,
)
from strategies import (
    arc_clip,
    clip_sets,
    frame_ranges,
    ground_poses,
    obstacle_boxes,
    random_walk_clip,
)

BOUNDS = np.array([-4.0, -4.0, 4.0, 4.0])


@given(clip_sets(), obstacle_boxes(), st.data())
def test_range_kernel_matches_numpy_oracle(clipset, boxes, data):
    """The grid-accelerated range query answers exactly like the brute-force range oracle."""
    c, f0, f1 = data.draw(frame_ranges(clipset))
    pose = data.draw(ground_poses(1))[0]
    world = CollisionWorld(boxes, BOUNDS, data.draw(st.sampled_from([None, 0.3, 9.0])))
    got = range_is_free(world, clipset, c, f0, f1, pose)
    assert got == range_free_numpy(boxes, BOUNDS, clipset, c, f0, f1, pose)


@given(clip_sets(), obstacle_boxes(), st.data())
def test_whole_range_equals_the_clip_query(clipset, boxes, data):
    """Frames ``[0, F)`` are free exactly when the whole-clip query says the clip is free."""
    c = data.draw(st.integers(0, clipset.n_clips - 1))
    pose = data.draw(ground_poses(1))[0]
    world = CollisionWorld(boxes, BOUNDS)
    whole = feasible_batch(world, clipset, np.array([c]), pose[None])[0]
    assert range_is_free(world, clipset, c, 0, int(clipset.n_frames[c]), pose) == whole


@given(clip_sets(), obstacle_boxes(), st.data())
def test_a_range_is_free_iff_each_of_its_frames_is(clipset, boxes, data):
    """The range answer is the conjunction of one-frame answers: frames outside the range,
    however badly they collide, never decide it."""
    c, f0, f1 = data.draw(frame_ranges(clipset))
    pose = data.draw(ground_poses(1))[0]
    world = CollisionWorld(boxes, BOUNDS)
    each = [range_is_free(world, clipset, c, f, f + 1, pose) for f in range(f0, f1)]
    assert range_is_free(world, clipset, c, f0, f1, pose) == all(each)


def test_a_box_at_the_last_frame_blocks_only_ranges_holding_it():
    """A sliver that only the last frame's box reaches (the clip walks on along +Z) blocks the
    ranges containing that frame and no other: the broad phase sees the whole clip, the narrow
    phase decides."""
    clipset = ClipSet.from_clips([arc_clip("walk", 1.0, 0.0, n_frames=10)])
    pose = np.array([0.5, -1.0, 0.0])
    fb = frame_aabbs_world(clipset, 0, pose)
    k = 9
    z = fb[k, 5] - 1e-3
    assert np.all(fb[:k, 5] < z)
    world = CollisionWorld(np.array([[-4.0, 0.0, z, 4.0, 3.0, 4.0]]), BOUNDS)
    assert not range_is_free(world, clipset, 0, k, k + 1, pose)
    assert not range_is_free(world, clipset, 0, 0, 10, pose)
    assert range_is_free(world, clipset, 0, 0, k, pose)
    assert range_is_free(world, clipset, 0, 3, k, pose)


def test_range_arguments_are_checked():
    """Empty, reversed or out-of-clip ranges, bad clip indices and poses are ValueErrors."""
    rng = np.random.default_rng(0)
    clipset = ClipSet.from_clips([random_walk_clip(rng, "a", 5, 4)])
    world = CollisionWorld(np.zeros((0, 6)), BOUNDS)
    pose = np.zeros(3)
    for f0, f1 in ((2, 2), (3, 1), (-1, 2), (0, 6)):
        with pytest.raises(ValueError, match="frame range"):
            range_is_free(world, clipset, 0, f0, f1, pose)
    with pytest.raises(ValueError, match="clip index"):
        range_is_free(world, clipset, 1, 0, 1, pose)
    with pytest.raises(ValueError, match="shape"):
        range_is_free(world, clipset, 0, 0, 1, np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        range_free_numpy(world.boxes, BOUNDS, clipset, 0, 0, 1, np.array([0.0, math.nan, 0.0]))


@given(clip_sets(), st.data())
def test_origin_pose_round_trips_through_pose_compose(clipset, data):
    """Placing the origin found for frame ``f`` and composing frame ``f``'s root track gives
    back the ground pose asked for; frame 0 of a clip is its origin."""
    c = data.draw(st.integers(0, clipset.n_clips - 1))
    f = data.draw(st.integers(0, int(clipset.n_frames[c])))
    ground = data.draw(ground_poses(1))[0]
    origin = clip_origin_pose(clipset, c, f, ground)
    clip = clipset.clips[c]
    track = clip.root_track[f] if f < clip.n_frames else clip.end_pose
    np.testing.assert_allclose(pose_compose(origin, track), ground, atol=1e-9)
    np.testing.assert_allclose(clip_origin_pose(clipset, c, 0, origin), origin, atol=1e-12)


def test_origin_pose_of_a_turned_walk():
    """A clip whose frame 1 root stands 1 m ahead turned by 90 degrees: with frame 1 at the
    origin facing +X, the clip started 1 m behind (toward -Z of that frame), facing +Z."""
    rng = np.random.default_rng(1)
    clip = random_walk_clip(rng, "t", 3, 3)
    track = clip.root_track.copy()
    track[1] = (0.0, 1.0, math.pi / 2)
    turned = type(clip)(**{**clip.__dict__, "root_track": track})
    clipset = ClipSet.from_clips([turned])
    got = clip_origin_pose(clipset, 0, 1, np.array([0.0, 0.0, math.pi / 2]))
    np.testing.assert_allclose(got, [0.0, -1.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="frame 4"):
        clip_origin_pose(clipset, 0, 4, np.zeros(3))
    with pytest.raises(ValueError, match="clip index"):
        clip_origin_pose(clipset, 2, 0, np.zeros(3))
