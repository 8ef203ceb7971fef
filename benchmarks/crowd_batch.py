"""A batch of crowd runs: collision frames, goals reached, forced stops, held frames and where
crowds jam, per scene, with deterministic test budgets.

    python benchmarks/crowd_batch.py --scenes builtin:maze,builtin:doors --runs 10 \\
        --avatars 8 --seconds 60 --out runs.jsonl [--scen FILE.scen]

A scene spec ending in ``corridor.txt`` sends half the avatars head on into the other half; a
Moving AI ``.map`` whose map ``--scen`` names takes its starts and goals from that file, run
``k`` from problem ``k * avatars`` on; other scenes get random starts and goals. Every run is
one JSON line (its summary) as soon as it ends, so a batch cut short keeps what it did.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np

from motiontree.crowd.goals import problem_poses, scen_problems
from motiontree.crowd.output import run_crowd
from motiontree.graph import load_graph
from motiontree.scene import load_scene


def head_on_groups(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Starts and goals for tests/data/corridor.txt: half the avatars in the west room sent to
    the east room, half the other way, places drawn from five spots per room."""
    west = np.array([[2.0, 2.0], [2.0, 4.5], [2.0, 7.0], [4.5, 3.0], [4.5, 6.0]])
    east = west * np.array([-1.0, 1.0]) + np.array([26.0, 0.0])
    ws, es = rng.permutation(len(west)), rng.permutation(len(east))
    starts, goals = [], []
    for a in range(n):
        k = a // 2
        if a % 2 == 0:
            starts.append([*west[ws[k]], np.pi / 2])
            goals.append(east[es[k]])
        else:
            starts.append([*east[es[k]], -np.pi / 2])
            goals.append(west[ws[k]])
    return np.array(starts), np.array(goals)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", required=True, help="comma-separated scene specs")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--avatars", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--tests", type=int, default=100, help="tests per avatar per frame")
    ap.add_argument("--out", required=True, help="JSON lines, one summary per run")
    ap.add_argument("--scen", help="Moving AI .scen file for the .map scene it names")
    args = ap.parse_args()
    graph = load_graph("builtin:default")
    print("| scene | runs | avatar-seconds | collision frames | goals reached | goals per "
          "avatar-minute | forced stops | held frames (%) | stalled frames (%) | worst jam cell "
          "(avatar-frames) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with open(args.out, "a", encoding="utf-8") as f:
        for spec in args.scenes.split(","):
            scene = load_scene(spec)
            problems = None
            if args.scen and spec.endswith(".map"):
                listed = scen_problems(args.scen, scene)
                if listed[0].map_name == spec.replace("\\", "/").rsplit("/", 1)[-1]:
                    assert scene.cell_m is not None
                    ps, pg = problem_poses(listed, scene.cell_m, float(scene.goal[2]))
                    problems = (ps, pg[:, :2])
            rows = []
            for seed in range(args.first_seed, args.first_seed + args.runs):
                starts = goals = None
                shifted = None
                if spec.endswith("corridor.txt"):
                    starts, goals = head_on_groups(args.avatars, np.random.default_rng(seed))
                elif problems is not None:
                    k = -seed * args.avatars
                    shifted = (np.roll(problems[0], k, axis=0), np.roll(problems[1], k, axis=0))
                run = run_crowd(scene, graph, args.avatars, args.seconds,
                                tests=args.tests * args.avatars, seed=seed, starts=starts,
                                goals=goals, problems=shifted)
                s = run.summary
                s["scene"] = spec
                if shifted is not None:
                    s["scen"] = args.scen
                s.pop("goals_reached_per_avatar", None)
                f.write(json.dumps(s) + "\n")
                f.flush()
                rows.append(s)
            av_s = sum(r["avatars"] * r["sim_seconds"] for r in rows)
            frames = sum(r["avatars"] * r["frames"] for r in rows)
            jam: Counter[tuple[float, float]] = Counter()
            for r in rows:
                for j in r["jams"]:
                    jam[(j["x"], j["z"])] += j["avatar_frames"]
            worst = jam.most_common(1)
            where = (f"({worst[0][0][0]:.0f}, {worst[0][0][1]:.0f}) m: {worst[0][1]}"
                     if worst else "-")
            held = sum(r["hold_frames"] for r in rows)
            stall = sum(r["stalled_frames"] for r in rows)
            goals = sum(r["goals_reached"] for r in rows)
            print(f"| {spec} | {len(rows)} | {av_s:.0f} | "
                  f"{sum(r['collision_frames'] for r in rows)} | {goals} | "
                  f"{60.0 * goals / av_s:.2f} | {sum(r['forced_stops'] for r in rows)} | "
                  f"{held} ({100.0 * held / frames:.1f}) | "
                  f"{stall} ({100.0 * stall / frames:.1f}) | {where} |", flush=True)


if __name__ == "__main__":
    main()
