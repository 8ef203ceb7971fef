"""Tests of the collision query (motiontree.scene.collision): kernel against the oracle,
geometry of the frame boxes, touching and overhead boxes, bounds, grid and heading invariance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from numba import njit

from motiontree.motion.clip import ClipSet, to_world
from motiontree.scene.collision import (
    CollisionWorld,
    boxes_overlap,
    clip_is_free,
    clip_octagons,
    clipset_kernel_args,
    feasible_batch,
    feasible_batch_numpy,
    frame_aabbs_world,
    sample_free_poses,
)
from strategies import clip_sets, ground_poses, obstacle_boxes, random_walk_clip

BOUNDS = np.array([-4.0, -4.0, 4.0, 4.0])
N_POSES = 8


@st.composite
def candidates(draw: st.DrawFn, clipset: ClipSet, n: int = N_POSES, **kw: object) -> tuple:
    """Clip indices ``(n,)`` and poses ``(n, 3)`` for ``clipset``."""
    clips = np.array(draw(st.lists(st.integers(0, clipset.n_clips - 1), min_size=n, max_size=n)))
    return clips, draw(ground_poses(n, **kw))


def all_frames_in_bounds(clipset: ClipSet, clip: int, pose: np.ndarray, bounds: np.ndarray):
    fb = frame_aabbs_world(clipset, clip, pose)
    return bool(
        np.all(fb[:, 0] >= bounds[0])
        and np.all(fb[:, 2] >= bounds[1])
        and np.all(fb[:, 3] <= bounds[2])
        and np.all(fb[:, 5] <= bounds[3])
    )


@given(clip_sets(), obstacle_boxes(), st.data())
def test_kernel_matches_numpy_oracle(clipset, boxes, data):
    """The grid-accelerated kernel answers exactly like the brute-force oracle."""
    clips, poses = data.draw(candidates(clipset))
    world = CollisionWorld(boxes, BOUNDS)
    got = feasible_batch(world, clipset, clips, poses)
    want = feasible_batch_numpy(boxes, BOUNDS, clipset, clips, poses)
    np.testing.assert_array_equal(got, want)


@given(clip_sets(), obstacle_boxes(max_boxes=20), st.data())
def test_cell_size_does_not_change_answers(clipset, boxes, data):
    """Tiny, coarse and automatic grid cells give the same answers."""
    clips, poses = data.draw(candidates(clipset))
    cell = data.draw(st.floats(0.05, 3.0))
    answers = [
        feasible_batch(CollisionWorld(boxes, BOUNDS, cell_m), clipset, clips, poses)
        for cell_m in (None, cell, 9.0)
    ]
    np.testing.assert_array_equal(answers[0], answers[1])
    np.testing.assert_array_equal(answers[0], answers[2])


@given(clip_sets(), st.data())
def test_frame_boxes_are_aabbs_of_rotated_joints(clipset, data):
    """Rotating the hull gives the AABB of the explicitly rotated joints plus the margin."""
    c = data.draw(st.integers(0, clipset.n_clips - 1))
    pose = data.draw(ground_poses(1))[0]
    got = frame_aabbs_world(clipset, c, pose)
    joints = to_world(clipset.clips[c].positions.astype(np.float64), pose)
    m = clipset.margin_xz
    assert got.shape == (clipset.clips[c].n_frames, 6)
    # Hull vertices are rounded to 1e-9 m when the clip set is built.
    np.testing.assert_allclose(got[:, 0], joints[..., 0].min(axis=1) - m, atol=1e-8)
    np.testing.assert_allclose(got[:, 3], joints[..., 0].max(axis=1) + m, atol=1e-8)
    np.testing.assert_allclose(got[:, 2], joints[..., 2].min(axis=1) - m, atol=1e-8)
    np.testing.assert_allclose(got[:, 5], joints[..., 2].max(axis=1) + m, atol=1e-8)
    np.testing.assert_array_equal(got[:, [1, 4]], clipset.clips[c].aabb[:, [1, 4]])


@given(clip_sets(), st.data())
def test_octagon_encloses_every_frame(clipset, data):
    """The broad phase's rotated octagon box contains every rotated frame box of its clip."""
    c = data.draw(st.integers(0, clipset.n_clips - 1))
    pose = data.draw(ground_poses(1))[0]
    poly = to_world(np.insert(clip_octagons(clipset.clip_hull)[c], 1, 0.0, axis=1), pose)
    frames = frame_aabbs_world(clipset, c, pose)
    m = clipset.margin_xz
    assert np.all(poly[:, 0].min() - m <= frames[:, 0])
    assert np.all(poly[:, 2].min() - m <= frames[:, 2])
    assert np.all(poly[:, 0].max() + m >= frames[:, 3])
    assert np.all(poly[:, 2].max() + m >= frames[:, 5])


def _union(frames: np.ndarray) -> np.ndarray:
    return np.concatenate((frames[:, :3].min(axis=0), frames[:, 3:].max(axis=0)))


@given(clip_sets(), st.data(), st.sampled_from(["-x", "+x", "-z", "+z", "+y"]))
def test_touching_boxes_do_not_collide_but_overlapping_ones_do(clipset, data, side):
    """A box touching the outermost frame box is free; pushed 1 micron in, it collides."""
    c = data.draw(st.integers(0, clipset.n_clips - 1))
    pose = data.draw(ground_poses(1, half_extent_m=1.0))[0]
    u = _union(frame_aabbs_world(clipset, c, pose))
    big = 10.0
    axis = {"x": 0, "y": 1, "z": 2}[side[1]]
    box = np.array([-big, 0.0, -big, big, big, big])
    if side[0] == "+":
        box[axis] = u[axis + 3]
    else:
        box[axis + 3] = u[axis]
    bounds = np.array([-big, -big, big, big])
    world_touch = CollisionWorld(box[None], bounds)
    assert feasible_batch(world_touch, clipset, np.array([c]), pose[None])[0]
    pushed = box.copy()
    pushed[axis if side[0] == "+" else axis + 3] += -1e-6 if side[0] == "+" else 1e-6
    world_hit = CollisionWorld(pushed[None], bounds)
    assert not feasible_batch(world_hit, clipset, np.array([c]), pose[None])[0]
    assert not feasible_batch_numpy(pushed[None], bounds, clipset, np.array([c]), pose[None])[0]


@given(clip_sets(), st.data())
def test_bounds_touching_is_inside_and_a_micron_less_is_out(clipset, data):
    """Bounds equal to the frames' ground extent are fine; shrunk on one side, they are left."""
    c = data.draw(st.integers(0, clipset.n_clips - 1))
    pose = data.draw(ground_poses(1))[0]
    u = _union(frame_aabbs_world(clipset, c, pose))
    tight = np.array([u[0], u[2], u[3], u[5]])
    empty = np.zeros((0, 6))
    assert feasible_batch(CollisionWorld(empty, tight), clipset, np.array([c]), pose[None])[0]
    k = data.draw(st.integers(0, 3))
    shrunk = tight.copy()
    shrunk[k] += 1e-6 if k < 2 else -1e-6
    assume(shrunk[0] < shrunk[2] and shrunk[1] < shrunk[3])
    assert not feasible_batch(CollisionWorld(empty, shrunk), clipset, np.array([c]), pose[None])[0]


@given(clip_sets(), st.data(), st.floats(0.0, 1.0))
def test_box_above_the_head_does_not_collide(clipset, data, gap):
    """A slab over the whole floor starting at or above the top of the avatar never collides;
    lowered below the top of some frame it does."""
    clips, poses = data.draw(candidates(clipset, half_extent_m=1.0))
    top = max(clipset.clip_y[c, 1] for c in clips)
    slab = np.array([[-5.0, top + gap, -5.0, 5.0, top + gap + 1.0, 5.0]])
    world = CollisionWorld(slab, np.array([-5.0, -5.0, 5.0, 5.0]))
    assert feasible_batch(world, clipset, clips, poses).all()
    low = slab.copy()
    low[0, 1] = top - 0.01
    hit = feasible_batch(CollisionWorld(low, world.bounds), clipset, clips, poses)
    assert not hit[np.array([clipset.clip_y[c, 1] for c in clips]) == top].any()


@given(clip_sets(), st.data())
def test_zero_boxes_collide_only_by_leaving_bounds(clipset, data):
    """With no obstacles a candidate is feasible exactly when every frame stays in bounds."""
    clips, poses = data.draw(candidates(clipset, half_extent_m=5.0))
    got = feasible_batch(CollisionWorld(np.zeros((0, 6)), BOUNDS), clipset, clips, poses)
    want = [all_frames_in_bounds(clipset, c, p, BOUNDS) for c, p in zip(clips, poses, strict=True)]
    np.testing.assert_array_equal(got, want)


def _quarter_turn(points_xz: np.ndarray) -> np.ndarray:
    """Ground points ``(..., 2)`` turned by +90 degrees of heading: (x, z) -> (z, -x)."""
    return np.stack((points_xz[..., 1], -points_xz[..., 0]), axis=-1)


def _turn_boxes(boxes: np.ndarray) -> np.ndarray:
    out = boxes.copy()
    out[:, 0], out[:, 3] = boxes[:, 2], boxes[:, 5]
    out[:, 2], out[:, 5] = -boxes[:, 3], -boxes[:, 0]
    return out


def _clearance(clipset, boxes, bounds, c, pose) -> float:
    """Smallest distance any frame box is from flipping its answer against a box or bounds."""
    fb = frame_aabbs_world(clipset, c, pose)
    edges = [
        np.abs(fb[:, 0] - bounds[0]),
        np.abs(fb[:, 2] - bounds[1]),
        np.abs(bounds[2] - fb[:, 3]),
        np.abs(bounds[3] - fb[:, 5]),
    ]
    if len(boxes):
        gaps = np.maximum(
            fb[:, None, :3] - boxes[None, :, 3:], boxes[None, :, :3] - fb[:, None, 3:]
        )
        edges.append(np.abs(gaps.max(axis=2)).ravel())
    return float(min(e.min() for e in edges))


@given(clip_sets(lattice=False), obstacle_boxes(lattice=False), st.data(), st.integers(1, 3))
def test_turning_scene_and_pose_together_keeps_the_answer(clipset, boxes, data, quarters):
    """Rotating obstacles, bounds and pose by the same multiple of 90 degrees about the origin
    changes no answer (away from exact touching, where rounding may decide)."""
    clips, poses = data.draw(candidates(clipset))
    keep = [
        _clearance(clipset, boxes, BOUNDS, c, p) > 1e-9 for c, p in zip(clips, poses, strict=True)
    ]
    assume(any(keep))
    clips, poses = clips[keep], poses[keep]
    before = feasible_batch(CollisionWorld(boxes, BOUNDS), clipset, clips, poses)
    t_boxes, t_poses = boxes, poses.copy()
    for _ in range(quarters):
        t_boxes = _turn_boxes(t_boxes)
        t_poses[:, :2] = _quarter_turn(t_poses[:, :2])
        t_poses[:, 2] += math.pi / 2
    after = feasible_batch(CollisionWorld(t_boxes, BOUNDS), clipset, clips, t_poses)
    np.testing.assert_array_equal(before, after)


def _cells(lo: float, hi: float, origin: float, cell: float, n: int) -> range:
    """Cells a coordinate range falls in: ``floor((v - origin) * (1 / cell))``, clamped."""
    inv = 1.0 / cell
    a = min(max(math.floor((lo - origin) * inv), 0), n - 1)
    b = min(max(math.floor((hi - origin) * inv), 0), n - 1)
    return range(a, b + 1)


@given(obstacle_boxes(max_boxes=20), st.floats(0.2, 3.0), st.data())
def test_grid_finds_every_box_a_query_overlaps(boxes, cell, data):
    """CSR layout is well formed, lists a box at most once per cell, only near its footprint,
    and the cells of any query rectangle list every box overlapping it."""
    world = CollisionWorld(boxes, BOUNDS, cell)
    nx, nz = (int(v) for v in world.grid_shape)
    ox, oz = world.grid_origin
    g = world.grid_cell
    assert world.cell_start.shape == (nx * nz + 1,)
    assert world.cell_start[0] == 0 and world.cell_start[-1] == len(world.cell_items)
    assert np.all(np.diff(world.cell_start) >= 0)
    tol = 1e-9
    for cell_id in range(nx * nz):
        ix, iz = divmod(cell_id, nz)
        listed = world.cell_items[world.cell_start[cell_id] : world.cell_start[cell_id + 1]]
        assert len(set(listed.tolist())) == len(listed)
        lo_x = -np.inf if ix == 0 else ox + ix * g - tol
        hi_x = np.inf if ix == nx - 1 else ox + (ix + 1) * g + tol
        lo_z = -np.inf if iz == 0 else oz + iz * g - tol
        hi_z = np.inf if iz == nz - 1 else oz + (iz + 1) * g + tol
        b = boxes[listed]
        assert np.all((b[:, 0] <= hi_x) & (b[:, 3] >= lo_x) & (b[:, 2] <= hi_z) & (b[:, 5] >= lo_z))
    coord = st.floats(-5.0, 5.0, allow_nan=False)
    for _ in range(5):
        qx = sorted((data.draw(coord), data.draw(coord)))
        qz = sorted((data.draw(coord), data.draw(coord)))
        found: set[int] = set()
        for ix in _cells(qx[0], qx[1], ox, g, nx):
            for iz in _cells(qz[0], qz[1], oz, g, nz):
                cid = ix * nz + iz
                found |= set(world.cell_items[world.cell_start[cid] : world.cell_start[cid + 1]])
        hit = (
            (boxes[:, 0] < qx[1])
            & (qx[0] < boxes[:, 3])
            & (boxes[:, 2] < qz[1])
            & (qz[0] < boxes[:, 5])
        )
        assert set(np.flatnonzero(hit).tolist()) <= found


def test_boxes_overlap_is_strict_and_symmetric():
    """Open intervals must meet on every axis: touching faces and edges do not count, a flat
    sheet cutting through the interior does, one lying on a face does not."""
    a = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]])
    b = np.array(
        [
            [0.5, 0.5, 0.5, 2.0, 2.0, 2.0],  # overlaps
            [1.0, 0.0, 0.0, 2.0, 1.0, 1.0],  # touches a face
            [1.0, 1.0, 0.0, 2.0, 2.0, 1.0],  # touches an edge
            [0.2, 0.5, 0.2, 0.8, 0.5, 0.8],  # flat sheet through the interior
            [0.2, 1.0, 0.2, 0.8, 1.0, 0.8],  # flat sheet on the top face
            [0.0, 0.0, 0.0, 1.0, 1.0, 1.0],  # identical
            [0.1, 0.1, 0.1, 0.2, 0.2, 0.2],  # contained
        ]
    )
    got = boxes_overlap(a, b)
    np.testing.assert_array_equal(got, [[True, False, False, True, False, True, True]])
    np.testing.assert_array_equal(boxes_overlap(b, a), got.T)
    assert boxes_overlap(a, np.zeros((0, 6))).shape == (1, 0)


@njit(cache=True)
def _count_free_in_njit(clips, poses, clip_arrays, world_arrays, scratch):
    n = 0
    for i in range(clips.shape[0]):
        if clip_is_free(
            clips[i], poses[i, 0], poses[i, 1], poses[i, 2], clip_arrays, world_arrays, scratch
        ):
            n += 1
    return n


def test_kernel_is_callable_from_other_njit_code():
    """A compiled loop elsewhere (the planner's) can call ``clip_is_free`` with the documented
    arguments and a scratch buffer reused across calls."""
    rng = np.random.default_rng(3)
    clipset = ClipSet.from_clips([random_walk_clip(rng, f"c{i}", 20, 10) for i in range(3)])
    lo = rng.uniform(-4, 4, (30, 3))
    lo[:, 1] = 0.0
    boxes = np.hstack((lo, lo + rng.uniform(0.1, 1.0, (30, 3))))
    world = CollisionWorld(boxes, BOUNDS)
    clips = rng.integers(0, 3, 500)
    poses = np.column_stack((rng.uniform(-4, 4, (500, 2)), rng.uniform(-3, 3, 500)))
    n = _count_free_in_njit(
        clips, poses, clipset_kernel_args(clipset), world.kernel_args(), world.new_scratch()
    )
    want = feasible_batch_numpy(boxes, BOUNDS, clipset, clips, poses)
    assert n == int(want.sum())
    assert 0 < n < 500


def test_bad_inputs_raise_value_errors():
    """Malformed boxes, bounds, cells, poses and clip indices are refused with a message."""
    rng = np.random.default_rng(0)
    clipset = ClipSet.from_clips([random_walk_clip(rng, "a", 5, 4)])
    with pytest.raises(ValueError, match="shape"):
        CollisionWorld(np.zeros((2, 5)), BOUNDS)
    with pytest.raises(ValueError, match="minimum above"):
        CollisionWorld(np.array([[1.0, 0, 0, 0, 1, 1]]), BOUNDS)
    with pytest.raises(ValueError, match="bounds"):
        CollisionWorld(np.zeros((0, 6)), np.array([1.0, 0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="cell_m"):
        CollisionWorld(np.zeros((0, 6)), BOUNDS, cell_m=0.0)
    world = CollisionWorld(np.zeros((0, 6)), BOUNDS)
    with pytest.raises(ValueError, match="clip indices"):
        feasible_batch(world, clipset, np.array([1]), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="poses"):
        feasible_batch(world, clipset, np.array([0, 0]), np.zeros((1, 3)))


def test_huge_floor_caps_the_number_of_cells():
    """A kilometre-wide floor with a tiny requested cell gets coarser cells, not a huge grid."""
    world = CollisionWorld(np.zeros((0, 6)), np.array([0.0, 0.0, 1e4, 1e4]), cell_m=0.01)
    assert int(np.prod(world.grid_shape)) <= 4_100_000
    assert world.grid_cell > 0.01


def test_sample_free_poses_avoid_low_boxes():
    """Sampled poses lie in bounds and never inside a box that reaches below body height;
    a fully covered floor is reported."""
    rng = np.random.default_rng(1)
    boxes = np.array([[-4.0, 0.0, -4.0, 0.0, 2.0, 4.0], [0.0, 2.5, -4.0, 4.0, 3.0, 4.0]])
    world = CollisionWorld(boxes, BOUNDS)
    poses = sample_free_poses(world, 200, rng)
    assert poses.shape == (200, 3)
    assert np.all(poses[:, 0] >= 0.0) and np.all(poses[:, 0] <= 4.0)
    assert np.all(np.abs(poses[:, 1]) <= 4.0)
    covered = CollisionWorld(np.array([[-5.0, 0.0, -5.0, 5.0, 2.0, 5.0]]), BOUNDS)
    with pytest.raises(ValueError, match="covered"):
        sample_free_poses(covered, 10, rng)
