"""Crowd scaling: ms per frame (wall and this process's CPU) for crowds of N avatars on a Moving
AI room map, each avatar granted a fixed number of tests per frame; the avatars one core runs at
30 fps; what the frame is spent on (trees, autopilots, repairs).

    python benchmarks/bench_crowd.py [--map PATH] [--avatars 10,30,100,300] [--seconds 5] \
        [--csv OUT.csv]
    python benchmarks/bench_crowd.py --plot BEFORE.csv=before AFTER.csv=after \
        [--figure docs/figures/crowd_scaling.png]

Frame times are medians of this process's CPU time per frame (a loaded machine's waiting is not
counted), all sizes in one run.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from motiontree.control.driver import AutopilotCommands
from motiontree.crowd import Crowd, FrameShares
from motiontree.graph import load_graph
from motiontree.scene import load_scene

DEFAULT_MAP = Path("/work/shared/data/movingai/room-32-32-4.map")


def measure(scene, graph, n: int, frames: int, tests_per_avatar: int,  # noqa: ANN001
            warm_frames: int = 45) -> dict:
    """CPU milliseconds of each of ``frames`` frames of an ``n``-avatar crowd (after
    ``warm_frames`` frames, so every kernel a frame can call is compiled or loaded), and of the
    autopilots' share of each (they stand in for players' keys, so they are timed apart)."""
    crowd = Crowd(scene, graph, n, np.random.default_rng(0))
    for _ in range(warm_frames):
        crowd.step(FrameShares(n, tests=tests_per_avatar * n))
    ap_s = [0.0]
    orig = AutopilotCommands.command

    def timed(self, t, c):  # noqa: ANN001, ANN202
        t0 = time.process_time()
        out = orig(self, t, c)
        ap_s[0] += time.process_time() - t0
        return out

    cpu_ms, ap_ms = [], []
    AutopilotCommands.command = timed  # type: ignore[method-assign]
    try:
        wall0 = time.perf_counter()
        for _ in range(frames):
            ap_s[0] = 0.0
            c0 = time.process_time()
            crowd.step(FrameShares(n, tests=tests_per_avatar * n))
            cpu_ms.append(1e3 * (time.process_time() - c0))
            ap_ms.append(1e3 * ap_s[0])
        wall = time.perf_counter() - wall0
    finally:
        AutopilotCommands.command = orig  # type: ignore[method-assign]
    s = crowd.summary()
    cpu, ap = np.array(cpu_ms), np.array(ap_ms)
    return {
        "avatars": n, "frames": frames, "wall_ms": 1e3 * wall / frames,
        "cpu_ms": float(np.median(cpu)), "cpu_ms_mean": float(cpu.mean()),
        "cpu_ms_p90": float(np.percentile(cpu, 90)),
        "autopilot_ms": float(np.median(ap)),
        "without_autopilot_ms": float(np.median(cpu - ap)),
        "repair_us": s["repair_us_mean"], "rechecked": s["rechecked_per_repair"],
        "repairs_per_frame": s["repairs"] / max(1, s["frames"]),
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
        if i == 0:
            continue  # the first repair may compile the kernel
        us.append(1e6 * (time.process_time() - t0))
        rechecked.append(rep.rechecked)
        visited.append(rep.visited)
        freed.append(rep.freed)
    return {"us": float(np.mean(us)), "us_p90": float(np.percentile(us, 90)),
            "rechecked": float(np.mean(rechecked)), "visited": float(np.mean(visited)),
            "freed": float(np.mean(freed)), "tree": float(np.mean(size))}


COLUMNS = ("avatars", "frames", "wall_ms", "cpu_ms", "cpu_ms_mean", "cpu_ms_p90", "autopilot_ms",
           "without_autopilot_ms", "repair_us", "rechecked", "repairs_per_frame",
           "collision_frames", "tree")


def plot(csv_paths: list[str], labels: list[str], out: str) -> None:
    """CPU ms per frame against avatars, one line per CSV (with and without the autopilots),
    and the 33.3 ms of a 30 fps frame."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for path, label in zip(csv_paths, labels, strict=True):
        with open(path, encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        n = [int(r["avatars"]) for r in rows]
        line = ax.plot(n, [float(r["cpu_ms"]) for r in rows], "o-", label=f"{label}: all")[0]
        ax.plot(n, [float(r["without_autopilot_ms"]) for r in rows], "s--",
                color=line.get_color(), label=f"{label}: without the autopilots")
    ax.axhline(1000.0 / 30.0, color="grey", lw=0.8)
    ax.text(10, 1000.0 / 30.0 * 1.05, "30 fps (33.3 ms)", color="grey", fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks([10, 30, 100, 300])
    ax.set_yticks([3, 10, 30, 100, 300])
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(ScalarFormatter())
        axis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("avatars")
    ax.set_ylabel("CPU ms per frame (median)")
    ax.set_title("Crowd on room-32-32-4, 100 tests per avatar per frame")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(DEFAULT_MAP))
    ap.add_argument("--avatars", default="10,30,100,300")
    ap.add_argument("--seconds", type=float, default=5.0, help="measured, after 1.5 s")
    ap.add_argument("--csv", help="write the table here too")
    ap.add_argument("--plot", nargs="+", metavar="CSV[=LABEL]",
                    help="draw the scaling plot from these tables to --figure and stop")
    ap.add_argument("--figure", default="docs/figures/crowd_scaling.png")
    ap.add_argument("--tests", type=int, default=100, help="tests per avatar per frame")
    ap.add_argument("--repair-only", action="store_true")
    args = ap.parse_args()
    if args.plot:
        parts = [p.split("=", 1) for p in args.plot]
        plot([p[0] for p in parts], [p[1] if len(p) > 1 else Path(p[0]).stem for p in parts],
             args.figure)
        return
    scene, graph = load_scene(args.map), load_graph("builtin:default")
    rc = repair_cost(scene, graph)
    print(f"repair: {rc['us']:.0f} us CPU per repair (p90 {rc['us_p90']:.0f}), "
          f"{rc['rechecked']:.1f} nodes re-checked of {rc['visited']:.0f} alive, "
          f"{rc['freed']:.1f} freed (trees of {rc['tree']:.0f} nodes)", flush=True)
    if args.repair_only:
        return
    print("| avatars | CPU ms/frame (median) | p90 | of it autopilots | without autopilots "
          "| per avatar without | wall ms/frame | repairs/frame | repair us | tree | collisions |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for n in (int(v) for v in args.avatars.split(",")):
        r = measure(scene, graph, n, int(round(args.seconds * 30)), args.tests)
        rows.append(r)
        print(f"| {n} | {r['cpu_ms']:.1f} | {r['cpu_ms_p90']:.1f} | {r['autopilot_ms']:.1f} | "
              f"{r['without_autopilot_ms']:.1f} | {r['without_autopilot_ms'] / n:.3f} | "
              f"{r['wall_ms']:.1f} | {r['repairs_per_frame']:.2f} | {r['repair_us']:.0f} | "
              f"{r['tree']:.0f} | {r['collision_frames']} |", flush=True)
        if args.csv:
            with open(args.csv, "w", newline="", encoding="utf-8") as f:
                w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
                w.writeheader()
                w.writerows(rows)
    for key, what in (("cpu_ms", "with"), ("without_autopilot_ms", "without")):
        ms = float(np.median([r[key] / r["avatars"] for r in rows]))
        print(f"avatars per core at 30 fps {what} the autopilots: {1000.0 / 30.0 / ms:.0f} "
              f"({ms:.3f} ms per avatar per frame, median over the sizes, {args.tests} tests)")


if __name__ == "__main__":
    main()
