"""Crowd scaling: ms per frame (wall and this process's CPU) for crowds of N avatars on a Moving
AI room map, each avatar granted a fixed number of tests per frame; the avatars one core runs at
30 fps; what the frame is spent on (trees, autopilots, repairs).

    python benchmarks/bench_crowd.py [--map PATH] [--avatars 10,30,100] [--seconds 10]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from motiontree.crowd import Crowd, FrameShares
from motiontree.graph import load_graph
from motiontree.scene import load_scene

DEFAULT_MAP = Path("/work/shared/data/movingai/room-32-32-4.map")


def measure(scene, graph, n: int, seconds: float, tests_per_avatar: int) -> dict:  # noqa: ANN001
    crowd = Crowd(scene, graph, n, np.random.default_rng(0))
    crowd.step(FrameShares(n, tests=tests_per_avatar * n))  # compile or load the kernels
    frames = int(seconds * 30)
    ap_s = 0.0
    for av in crowd.avatars:  # time the autopilots apart: they stand in for a player's keys
        src = av.driver.source
        orig = src.command

        def timed(t, c, orig=orig):  # noqa: ANN001, ANN202
            nonlocal ap_s
            t0 = time.process_time()
            out = orig(t, c)
            ap_s += time.process_time() - t0
            return out

        src.command = timed
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(frames):
        crowd.step(FrameShares(n, tests=tests_per_avatar * n))
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    s = crowd.summary()
    return {
        "avatars": n, "wall_ms": 1e3 * wall / frames, "cpu_ms": 1e3 * cpu / frames,
        "autopilot_ms": 1e3 * ap_s / frames, "repair_us": s["repair_us_mean"],
        "rechecked": s["rechecked_per_repair"], "repairs_per_frame": s["repairs"] / frames,
        "collision_frames": s["collision_frames"], "tree": s["mean_tree_size"],
    }


def repair_cost(scene, graph, repeats: int = 200, tree_tests: int = 30_000) -> dict:  # noqa: ANN001
    """CPU microseconds per repair of a grown tree (re-grown every 20 repairs) against one
    neighbour's new commitment: a walk placed 1 to 6 m from the root, at a random heading,
    starting within the tree's first 3 s."""
    from motiontree.crowd import commitment_boxes
    from motiontree.planner import Planner, PlannerConfig, TestBudget
    from motiontree.scene.collision import CollisionWorld, frame_aabbs_world, sample_free_poses
    from motiontree.scene.timed import TimedWorld

    rng = np.random.default_rng(0)
    world = TimedWorld(CollisionWorld(scene.boxes, scene.bounds), scene.moving)
    cs = graph.clipset
    walk = cs.index("walk")
    planner = Planner(graph, world, PlannerConfig(max_nodes=8192))
    poses = iter(sample_free_poses(world.world, 5000, rng))
    us, rechecked, visited, freed, size = [], [], [], [], []
    for i in range(repeats):
        if i % 20 == 0:
            while True:
                pose = next(poses)
                if planner.is_free(0, pose, 0.0):
                    break
            planner.reset(0, pose, 0.0)
            planner.set_command(np.array([np.sin(pose[2]), np.cos(pose[2])]))
            planner.grow(TestBudget(tree_tests))
        size.append(planner.size)
        d, a = rng.uniform(1.0, 6.0), rng.uniform(-np.pi, np.pi)
        at = np.array([pose[0] + d * np.sin(a), pose[1] + d * np.cos(a), rng.uniform(-3, 3)])
        boxes = commitment_boxes(frame_aabbs_world(cs, walk, at), rng.uniform(0.0, 3.0), cs.fps)
        planner.set_timed(boxes)
        t0 = time.process_time()
        rep = planner.repair(boxes.boxes, float(boxes.t_start.min()), float(boxes.t_end.max()))
        us.append(1e6 * (time.process_time() - t0))
        rechecked.append(rep.rechecked)
        visited.append(rep.visited)
        freed.append(rep.freed)
    return {"us": float(np.mean(us)), "us_p90": float(np.percentile(us, 90)),
            "rechecked": float(np.mean(rechecked)), "visited": float(np.mean(visited)),
            "freed": float(np.mean(freed)), "tree": float(np.mean(size))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(DEFAULT_MAP))
    ap.add_argument("--avatars", default="10,30,100")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--tests", type=int, default=100, help="tests per avatar per frame")
    ap.add_argument("--repair-only", action="store_true")
    args = ap.parse_args()
    scene, graph = load_scene(args.map), load_graph("builtin:default")
    rc = repair_cost(scene, graph)
    print(f"repair: {rc['us']:.0f} us CPU per repair (p90 {rc['us_p90']:.0f}), "
          f"{rc['rechecked']:.1f} nodes re-checked of {rc['visited']:.0f} alive, "
          f"{rc['freed']:.1f} freed (trees of {rc['tree']:.0f} nodes)", flush=True)
    if args.repair_only:
        return
    print("| avatars | wall ms/frame | cpu ms/frame | autopilots ms | repair us | re-checked "
          "| repairs/frame | tree | collisions |")
    print("|---|---|---|---|---|---|---|---|---|")
    per_avatar = []
    for n in (int(v) for v in args.avatars.split(",")):
        r = measure(scene, graph, n, args.seconds, args.tests)
        per_avatar.append((r["cpu_ms"] - r["autopilot_ms"]) / n)
        print(f"| {n} | {r['wall_ms']:.1f} | {r['cpu_ms']:.1f} | {r['autopilot_ms']:.1f} | "
              f"{r['repair_us']:.0f} | {r['rechecked']:.1f} | {r['repairs_per_frame']:.2f} | "
              f"{r['tree']:.0f} | {r['collision_frames']} |", flush=True)
    ms = float(np.median(per_avatar))
    print(f"avatars per core at 30 fps without the autopilots: {1000.0 / 30.0 / ms:.0f} "
          f"({ms:.2f} ms per avatar per frame at {args.tests} tests)")


if __name__ == "__main__":
    main()
