"""Candidates per second of the collision query: numba kernel versus the numpy oracle.

Scenes: (a) a 20 x 20 m maze of 2 m corridors (walls and a few low beams, about 100 boxes),
(b) a 512 x 512 m map of 1 m cells, about a tenth of them blocked (about 26k boxes).
Clips: a synthetic walking-like set of 12 clips x 30 frames x 25 joints (straight, run,
turns, side steps, crouch, stand) at 30 fps, and the built-in library. Poses are uniform over
the free floor with uniform headings.
Run: ``python benchmarks/bench_collision.py [--n N] [--seed S] [--clips synthetic|builtin|both]``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from motiontree.bench.collision import benchmark_kernel
from motiontree.motion.clip import DEFAULT_MARGINS, Clip, ClipSet
from motiontree.motion.library import builtin_clips
from motiontree.scene.collision import CollisionWorld

FPS = 30.0
N_FRAMES = 30

# Standing pose in the body frame (x left, y up, z forward), metres, and which joints swing
# with the left (+1) or right (-1) step, in metres of forward travel at full stride.
_BODY = [
    ("hips", (0.0, 0.95, 0.0), 0.0),
    ("spine", (0.0, 1.05, 0.0), 0.0),
    ("spine1", (0.0, 1.2, 0.0), 0.0),
    ("chest", (0.0, 1.35, 0.0), 0.0),
    ("neck", (0.0, 1.5, 0.0), 0.0),
    ("head", (0.0, 1.62, 0.02), 0.0),
    ("head_end", (0.0, 1.74, 0.02), 0.0),
    ("l_clavicle", (0.08, 1.42, 0.0), 0.0),
    ("l_shoulder", (0.18, 1.44, 0.0), 0.0),
    ("l_elbow", (0.21, 1.17, 0.0), -0.10),
    ("l_wrist", (0.23, 0.92, 0.02), -0.20),
    ("l_hand_end", (0.24, 0.82, 0.03), -0.22),
    ("r_clavicle", (-0.08, 1.42, 0.0), 0.0),
    ("r_shoulder", (-0.18, 1.44, 0.0), 0.0),
    ("r_elbow", (-0.21, 1.17, 0.0), 0.10),
    ("r_wrist", (-0.23, 0.92, 0.02), 0.20),
    ("r_hand_end", (-0.24, 0.82, 0.03), 0.22),
    ("l_hip", (0.1, 0.92, 0.0), 0.05),
    ("l_knee", (0.1, 0.5, 0.03), 0.20),
    ("l_ankle", (0.1, 0.08, 0.0), 0.35),
    ("l_toe", (0.1, 0.02, 0.15), 0.35),
    ("r_hip", (-0.1, 0.92, 0.0), -0.05),
    ("r_knee", (-0.1, 0.5, 0.03), -0.20),
    ("r_ankle", (-0.1, 0.08, 0.0), -0.35),
    ("r_toe", (-0.1, 0.02, 0.15), -0.35),
]

# name, forward speed m/s, side speed m/s, turn over the clip (degrees), crouch factor
_CLIPS = [
    ("walk", 1.4, 0.0, 0.0, 1.0),
    ("run", 3.2, 0.0, 0.0, 1.0),
    ("turn_l30", 1.3, 0.0, 30.0, 1.0),
    ("turn_r30", 1.3, 0.0, -30.0, 1.0),
    ("turn_l60", 1.1, 0.0, 60.0, 1.0),
    ("turn_r60", 1.1, 0.0, -60.0, 1.0),
    ("turn_l90", 0.8, 0.0, 90.0, 1.0),
    ("turn_r90", 0.8, 0.0, -90.0, 1.0),
    ("side_l", 0.2, 0.8, 0.0, 1.0),
    ("side_r", 0.2, -0.8, 0.0, 1.0),
    ("crouch_walk", 0.9, 0.0, 0.0, 0.62),
    ("stand", 0.0, 0.0, 0.0, 1.0),
]


def walking_clipset() -> ClipSet:
    """Twelve synthetic walking-like clips of 30 frames x 25 joints."""
    names = tuple(n for n, _, _ in _BODY)
    body = np.array([p for _, p, _ in _BODY])
    swing = np.array([s for _, _, s in _BODY])
    clips = []
    for name, fwd, side, turn_deg, crouch in _CLIPS:
        t = np.arange(N_FRAMES + 1) / FPS
        heading = math.radians(turn_deg) * t / (N_FRAMES / FPS)
        c, s = np.cos(heading), np.sin(heading)
        vx = side * c + fwd * s
        vz = -side * s + fwd * c
        rx = np.concatenate(([0.0], np.cumsum(vx[:-1]) / FPS))
        rz = np.concatenate(([0.0], np.cumsum(vz[:-1]) / FPS))
        stride = min(1.0, (abs(fwd) + abs(side)) / 1.4)
        phase = np.sin(2 * math.pi * t[:N_FRAMES] / 1.0)[:, None]
        bx = np.broadcast_to(body[None, :, 0], (N_FRAMES, len(body)))
        bz = body[None, :, 2] + stride * swing[None, :] * phase
        pos = np.empty((N_FRAMES, len(body), 3))
        cf, sf = c[:N_FRAMES, None], s[:N_FRAMES, None]
        pos[..., 0] = rx[:N_FRAMES, None] + bx * cf + bz * sf
        pos[..., 1] = body[None, :, 1] * crouch
        pos[..., 2] = rz[:N_FRAMES, None] - bx * sf + bz * cf
        clips.append(_clip(name, names, pos, np.array([rx[-1], rz[-1], heading[-1]])))
    return ClipSet.from_clips(clips)


def _clip(name: str, joints: tuple[str, ...], pos: np.ndarray, end_pose: np.ndarray) -> Clip:
    f, j = pos.shape[:2]
    m = DEFAULT_MARGINS
    lo, hi = pos.min(axis=1), pos.max(axis=1)
    lo[:, [0, 2]] -= m.side_m
    hi[:, [0, 2]] += m.side_m
    lo[:, 1] = np.maximum(lo[:, 1] - m.bottom_m, 0.0)
    hi[:, 1] += m.top_m
    rot = np.zeros((f, j, 4))
    rot[..., 0] = 1.0
    heading = np.linspace(0.0, end_pose[2], f, endpoint=False)
    return Clip(
        name=name,
        fps=FPS,
        joint_names=joints,
        parents=np.arange(-1, j - 1, dtype=np.int64),
        positions=pos.astype(np.float32),
        rotations=rot,
        translations=np.zeros((f, j, 3)),
        root_track=np.column_stack((pos[:, 0, 0], pos[:, 0, 2], heading)),
        end_pose=end_pose,
        aabb=np.concatenate((lo, hi), axis=1),
        source="synthetic",
    )


def maze_scene(rng: np.random.Generator, n: int = 10, corridor_m: float = 2.0) -> CollisionWorld:
    """A perfect maze of ``n x n`` corridors (depth-first carving) plus a few low beams."""
    wall = 0.2
    right = np.ones((n, n), dtype=bool)  # wall on the +x side of cell (i, j)
    up = np.ones((n, n), dtype=bool)  # wall on the +z side
    seen = np.zeros((n, n), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    while stack:
        i, j = stack[-1]
        nbrs = [
            (a, b)
            for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1))
            if 0 <= a < n and 0 <= b < n and not seen[a, b]
        ]
        if not nbrs:
            stack.pop()
            continue
        a, b = nbrs[rng.integers(len(nbrs))]
        if a != i:
            right[min(a, i), j] = False
        else:
            up[i, min(b, j)] = False
        seen[a, b] = True
        stack.append((a, b))
    h, size = 2.5, n * corridor_m
    boxes = [
        (-wall, 0, -wall, 0, h, size + wall),
        (size, 0, -wall, size + wall, h, size + wall),
        (0, 0, -wall, size, h, 0),
        (0, 0, size, size, h, size + wall),
    ]
    for i in range(n):
        for j in range(n):
            x, z = i * corridor_m, j * corridor_m
            if right[i, j] and i < n - 1:
                boxes.append(
                    (x + corridor_m - wall / 2, 0, z, x + corridor_m + wall / 2, h, z + corridor_m)
                )
            if up[i, j] and j < n - 1:
                boxes.append(
                    (x, 0, z + corridor_m - wall / 2, x + corridor_m, h, z + corridor_m + wall / 2)
                )
    for _ in range(15):
        i, j = rng.integers(n, size=2)
        x, z = i * corridor_m, j * corridor_m
        boxes.append((x, 1.25, z + 0.8, x + corridor_m, 1.5, z + 1.2))
    return CollisionWorld(
        np.array(boxes, dtype=np.float64), np.array([-wall, -wall, size + wall, size + wall])
    )


def random_map_scene(
    rng: np.random.Generator, n: int = 512, density: float = 0.1
) -> CollisionWorld:
    """``n x n`` cells of 1 m, each blocked with probability ``density`` (a few as low beams)."""
    ij = np.argwhere(rng.random((n, n)) < density).astype(np.float64)
    top = np.where(rng.random(len(ij)) < 0.1, 1.5, 2.5)
    bottom = np.where(top < 2.0, 1.2, 0.0)
    boxes = np.column_stack((ij[:, 0], bottom, ij[:, 1], ij[:, 0] + 1, top, ij[:, 1] + 1))
    return CollisionWorld(boxes, np.array([0.0, 0.0, float(n), float(n)]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200_000, help="candidates per scene")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--clips", choices=("synthetic", "builtin", "both"), default="both")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    clipsets = {}
    if args.clips in ("synthetic", "both"):
        clipsets["synthetic"] = walking_clipset()
    if args.clips in ("builtin", "both"):
        clipsets["builtin"] = ClipSet.from_clips(builtin_clips())
    scenes = {"maze 20x20 m": maze_scene(rng), "random 512x512": random_map_scene(rng)}
    for label, cs in clipsets.items():
        print(
            f"clips: {label}, {cs.n_clips} clips, {cs.n_frames.mean():.0f} frames on average, "
            f"{len(cs.clips[0].joint_names)} joints, hull K={cs.hull.shape[1]}, "
            f"clip hull K2={cs.clip_hull.shape[1]}"
        )
    header = (
        f"{'clips':9} {'scene':16} {'boxes':>6} {'cell m':>6} {'kernel/s':>11} {'numpy/s':>8} "
        f"{'speedup':>7} {'feasible':>8} {'broad-free':>10} {'agree':>5}"
    )
    print(header)
    for label, cs in clipsets.items():
        for name, world in scenes.items():
            r = benchmark_kernel(cs, world, args.n, rng)
            print(
                f"{label:9} {name:16} {world.n_boxes:6d} {world.grid_cell:6.2f} "
                f"{r['kernel_per_s']:11,.0f} {r['numpy_per_s']:8,.0f} "
                f"{r['kernel_per_s'] / r['numpy_per_s']:7.0f} {r['feasible_fraction']:8.2f} "
                f"{r['broad_free_fraction']:10.2f} {'yes' if r['agree'] == 1.0 else 'NO':>5}"
            )


if __name__ == "__main__":
    main()
