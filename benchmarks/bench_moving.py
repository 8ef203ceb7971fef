"""Candidates per second of the time-aware collision query with 0, 10 and 100 moving boxes.

Scene: the built-in maze (20 x 20 m, 2 m corridors). Moving boxes: cart-sized boxes
(0.5 to 1.5 m on a side, 1 m high) on random paths of two to four keys inside the floor, 2 to
8 s apart, loop or ping-pong. Clips: the built-in library. Candidates: poses uniform over the
free floor with uniform headings, start times uniform over [0, 60) s. One row also adds timed
boxes: ten other avatars' committed second of frames (300 boxes) near the candidates.
Columns: the kernel (one core), the static kernel on the same candidates for reference, the
numpy oracle on a share, the fraction feasible and whether kernel and oracle agreed.
Run: ``python benchmarks/bench_moving.py [--n N] [--seed S]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from motiontree.motion.clip import ClipSet
from motiontree.motion.library import builtin_clips
from motiontree.scene import builtin_scene
from motiontree.scene.collision import (
    CollisionWorld,
    clipset_kernel_args,
    feasible_batch_kernel,
    frame_aabbs_world,
    sample_free_poses,
)
from motiontree.scene.moving import MODES, NO_MOVING, MovingBoxes
from motiontree.scene.timed import (
    TimedBoxes,
    TimedWorld,
    feasible_at,
    feasible_at_kernel,
    feasible_at_numpy,
)

REPEATS = 5
NUMPY_SHARE = 0.01


def random_moving(rng: np.random.Generator, n: int, bounds: np.ndarray) -> MovingBoxes:
    """``n`` cart-sized boxes on random paths inside ``bounds (4,)`` (see the docstring)."""
    if n == 0:
        return NO_MOVING
    paths = []
    for _ in range(n):
        size = np.array([rng.uniform(0.5, 1.5), 1.0, rng.uniform(0.5, 1.5)])
        k = int(rng.integers(2, 5))
        times = np.cumsum(np.concatenate(([rng.uniform(0.0, 5.0)], rng.uniform(2.0, 8.0, k - 1))))
        x = rng.uniform(bounds[0], bounds[2] - size[0], k)
        z = rng.uniform(bounds[1], bounds[3] - size[2], k)
        mins = np.column_stack((x, np.zeros(k), z))
        paths.append((size, times, mins, MODES[int(rng.integers(2))]))
    return MovingBoxes.from_paths(paths)


def random_timed(rng: np.random.Generator, clipset: ClipSet, poses: np.ndarray,
                 t0: np.ndarray, n_avatars: int = 10) -> TimedBoxes:
    """Ten avatars' next 30 frames (their frame boxes of a random clip) near random candidates,
    starting at those candidates' start times."""
    parts = []
    for a in range(n_avatars):
        i = int(rng.integers(len(poses)))
        c = int(rng.integers(clipset.n_clips))
        fb = frame_aabbs_world(clipset, c, poses[i])[:30]
        parts.append(TimedBoxes.from_frames(fb, float(t0[i]) + 0.1 * a, clipset.fps))
    return TimedBoxes(np.concatenate([p.boxes for p in parts]),
                      np.concatenate([p.t_start for p in parts]),
                      np.concatenate([p.t_end for p in parts]))


def _median_rate(fn, n: int) -> float:
    times = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return n / float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="candidates per row")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    scene = builtin_scene("maze")
    static = CollisionWorld(scene.boxes, scene.bounds)
    cs = ClipSet.from_clips(builtin_clips())
    poses = sample_free_poses(static, args.n, rng)
    clips = rng.integers(0, cs.n_clips, size=args.n)
    t0 = rng.uniform(0.0, 60.0, size=args.n)
    cargs = clipset_kernel_args(cs)
    wargs = static.kernel_args()
    out = np.empty(args.n, dtype=np.bool_)
    sc = static.new_scratch()
    feasible_batch_kernel(clips[:1], poses[:1], out[:1], *cargs, *wargs, sc)
    static_rate = _median_rate(
        lambda: feasible_batch_kernel(clips, poses, out, *cargs, *wargs, sc), args.n)
    print(f"scene: builtin:maze, {static.n_boxes} static boxes; clips: built-in, {cs.n_clips} "
          f"clips, {cs.n_frames.mean():.0f} frames on average; {args.n:,} candidates per row")
    print(f"{'moving':>6} {'timed':>5} {'kernel/s':>11} {'static/s':>11} {'ratio':>5} "
          f"{'numpy/s':>8} {'feasible':>8} {'agree':>5}")
    rows = [(0, False), (10, False), (100, False), (10, True)]
    for n_moving, with_timed in rows:
        moving = random_moving(rng, n_moving, scene.bounds)
        timed = random_timed(rng, cs, poses, t0) if with_timed else None
        world = TimedWorld(static, moving, timed)
        feasible_at(world, cs, clips[:1], poses[:1], t0[:1])  # compile / load the cache
        w, m, tm = world.kernel_args()
        scratch = world.new_scratch()
        rate = _median_rate(lambda w=w, m=m, tm=tm, scratch=scratch: feasible_at_kernel(
            clips, poses, t0, out, cs.fps, cargs, w, m, tm, scratch), args.n)
        share = max(1, int(args.n * NUMPY_SHARE))
        t = time.perf_counter()
        ref = feasible_at_numpy(static.boxes, static.bounds, moving, world.timed, cs,
                                clips[:share], poses[:share], t0[:share])
        numpy_rate = share / (time.perf_counter() - t)
        agree = np.array_equal(ref, out[:share])
        print(f"{n_moving:6d} {world.timed.n_boxes:5d} {rate:11,.0f} {static_rate:11,.0f} "
              f"{rate / static_rate:5.2f} {numpy_rate:8,.0f} {out.mean():8.3f} "
              f"{'yes' if agree else 'NO':>5}")


if __name__ == "__main__":
    main()
