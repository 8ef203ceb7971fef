"""Candidates per second of the collision query: the numba kernel against its numpy oracle.

A candidate is a clip index and a ground pose ``(x, z, heading)`` (metres, radians; +Y up,
heading 0 faces +Z). Poses are drawn uniformly over the free floor with uniform headings
(``sample_free_poses``), the kind a planner expands from.
"""

from __future__ import annotations

import time

import numpy as np

from motiontree.motion.clip import ClipSet
from motiontree.scene.collision import (
    CollisionWorld,
    boxes_overlap,
    clip_octagons,
    clipset_kernel_args,
    feasible_batch,
    feasible_batch_kernel,
    feasible_batch_numpy,
    sample_free_poses,
)


def benchmark_kernel(
    clipset: ClipSet,
    world: CollisionWorld,
    n: int,
    rng: np.random.Generator,
    repeats: int = 5,
    numpy_fraction: float = 0.02,
) -> dict[str, float]:
    """Time the kernel (one core) and the numpy oracle on ``n`` random free-pose candidates.

    Returns ``kernel_per_s`` and ``numpy_per_s`` (median candidates per second over
    ``repeats`` runs; the oracle runs on a ``numpy_fraction`` share, ``repeats // 2`` times),
    ``feasible_fraction``, ``in_bounds_fraction`` (feasible with no boxes),
    ``broad_free_fraction`` (candidates whose whole-clip box meets no box) and ``agree`` (1.0
    when kernel and oracle answered alike on the oracle's share).
    """
    poses = sample_free_poses(world, n, rng)
    clips = rng.integers(0, clipset.n_clips, size=n)
    feasible_batch(world, clipset, clips[:1], poses[:1])  # compile or load the cache
    cargs = clipset_kernel_args(clipset)
    wargs = world.kernel_args()
    scratch = world.new_scratch()
    out = np.empty(n, dtype=np.bool_)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        feasible_batch_kernel(clips, poses, out, cargs, wargs, scratch)
        times.append(time.perf_counter() - t0)
    kernel_per_s = n / float(np.median(times))

    m = max(1, int(n * numpy_fraction))
    np_times = []
    ref = np.empty(0, dtype=np.bool_)
    for _ in range(max(1, repeats // 2)):
        t0 = time.perf_counter()
        ref = feasible_batch_numpy(world.boxes, world.bounds, clipset, clips[:m], poses[:m])
        np_times.append(time.perf_counter() - t0)
    numpy_per_s = m / float(np.median(np_times))

    empty = CollisionWorld(np.zeros((0, 6)), world.bounds)
    no_box = feasible_batch(empty, clipset, clips, poses)
    return {
        "n": float(n),
        "kernel_per_s": kernel_per_s,
        "numpy_per_s": numpy_per_s,
        "feasible_fraction": float(out.mean()),
        "in_bounds_fraction": float(no_box.mean()),
        "broad_free_fraction": broad_free_fraction(world, clipset, clips, poses),
        "agree": float(np.array_equal(ref, out[:m])),
    }


def broad_free_fraction(
    world: CollisionWorld,
    clipset: ClipSet,
    clips: np.ndarray,
    poses: np.ndarray,
    max_candidates: int = 2000,
) -> float:
    """Share of candidates (the first ``max_candidates`` of ``clips (N,) int64`` at
    ``poses (N, 3)`` float64) whose padded whole-clip box overlaps no obstacle: those the
    kernel answers without a narrow phase. Plain numpy."""
    if world.n_boxes == 0:
        return 1.0
    clips = clips[:max_candidates]
    poses = poses[:max_candidates]
    cs, sn = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    poly = clip_octagons(clipset.clip_hull)
    hx = poly[clips, :, 0]
    hz = poly[clips, :, 1]
    wx = poses[:, 0, None] + hx * cs[:, None] + hz * sn[:, None]
    wz = poses[:, 1, None] - hx * sn[:, None] + hz * cs[:, None]
    m = clipset.margin_xz
    cb = np.column_stack(
        (
            wx.min(axis=1) - m,
            clipset.clip_y[clips, 0],
            wz.min(axis=1) - m,
            wx.max(axis=1) + m,
            clipset.clip_y[clips, 1],
            wz.max(axis=1) + m,
        )
    )
    return float(1.0 - boxes_overlap(cb, world.boxes).any(axis=1).mean())
