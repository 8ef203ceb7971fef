"""A batch of crowd runs: collision frames, goals reached, forced stops, held frames and where
crowds jam, per scene, with deterministic test budgets.

    python benchmarks/crowd_batch.py --scenes builtin:maze,builtin:doors --runs 10 \\
        --avatars 8 --seconds 60 --out runs.jsonl [--scen FILE.scen]

    python benchmarks/crowd_batch.py --summarize runs.jsonl [more.jsonl ...]
    python benchmarks/crowd_batch.py --summarize docs/data/crowd_campaign.jsonl.gz

A scene spec ending in ``corridor.txt`` sends half the avatars head on into the other half; a
Moving AI ``.map`` whose map ``--scen`` names takes its starts and goals from that file, run
``k`` from problem ``k * avatars`` on; other scenes get random starts and goals. Every run is
one JSON line (its summary) as soon as it ends, so a batch cut short keeps what it did.
"""

from __future__ import annotations

import argparse
import gzip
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


TABLE_HEAD = ("| scene | runs | avatar-minutes | collision frames | goals reached | goals per "
              "avatar-minute | forced stops | held frames (%) | stalled frames (%) | worst jam "
              "cells, 2 m (avatar-frames stalled, held or stopped) | CPU ms per frame |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|")


def table_row(spec: str, rows: list[dict]) -> str:
    """One scene's line of the batch table from its runs' summaries."""
    av_s = sum(r["avatars"] * r["sim_seconds"] for r in rows)
    frames = sum(r["avatars"] * r["frames"] for r in rows)
    jam: Counter[tuple[float, float]] = Counter()
    for r in rows:
        for j in r["jams"]:
            jam[(j["x"], j["z"])] += j["avatar_frames"]
    where = "; ".join(f"x {x:.0f}-{x + 2:.0f}, z {z:.0f}-{z + 2:.0f}: {n}"
                      for (x, z), n in jam.most_common(2)) or "-"
    held = sum(r["hold_frames"] for r in rows)
    stall = sum(r["stalled_frames"] for r in rows)
    goals = sum(r["goals_reached"] for r in rows)
    cpu = [r["cpu_ms_per_frame"] for r in rows if "cpu_ms_per_frame" in r]
    cpu_text = f"{float(np.median(cpu)):.1f}" if cpu else "-"
    return (f"| {spec} | {len(rows)} | {av_s / 60.0:.0f} | "
            f"{sum(r['collision_frames'] for r in rows)} | {goals} | "
            f"{60.0 * goals / av_s:.2f} | {sum(r['forced_stops'] for r in rows)} | "
            f"{held} ({100.0 * held / frames:.1f}) | {stall} ({100.0 * stall / frames:.1f}) | "
            f"{where} | {cpu_text} |")


def summarize(paths: list[str]) -> None:
    """Print the batch table of every run in the JSON lines files ``paths``, per scene (and
    strategy, when not the default)."""
    by_scene: dict[str, list[dict]] = {}
    for path in paths:
        # The campaign's rows are kept compressed (docs/data/crowd_campaign.jsonl.gz).
        opener = gzip.open if path.endswith(".gz") else open
        with opener(path, "rt", encoding="utf-8") as f:
            for line in f:
                if line.strip():
                    r = json.loads(line)
                    # Runs of another strategy than the default (command) form their own row.
                    label = r["scene"]
                    if r.get("strategy", "command") != "command":
                        label += f" ({r['strategy']})"
                    by_scene.setdefault(label, []).append(r)
    print(TABLE_HEAD)
    for spec, rows in by_scene.items():
        print(table_row(spec, rows))
    every = [r for rows in by_scene.values() for r in rows]
    print(f"{len(every)} runs, {sum(r['avatars'] * r['sim_seconds'] for r in every) / 60:.0f} "
          f"avatar-minutes, {sum(r['collision_frames'] for r in every)} collision frames")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", help="comma-separated scene specs")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--avatars", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--tests", type=int, default=100, help="tests per avatar per frame")
    ap.add_argument("--strategy", default="1", help="every tree's strategy (number or name)")
    ap.add_argument("--out", help="JSON lines, one summary per run")
    ap.add_argument("--scen", help="Moving AI .scen file for the .map scene it names")
    ap.add_argument("--summarize", nargs="+", metavar="JSONL",
                    help="print the table of the runs in these files and stop")
    args = ap.parse_args()
    if args.summarize:
        summarize(args.summarize)
        return
    if not args.scenes or not args.out:
        ap.error("--scenes and --out are needed to run a batch")
    graph = load_graph("builtin:default")
    print(TABLE_HEAD)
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
                                goals=goals, problems=shifted, strategy=args.strategy)
                s = run.summary
                s["scene"] = spec
                if shifted is not None:
                    s["scen"] = args.scen
                s.pop("goals_reached_per_avatar", None)
                f.write(json.dumps(s) + "\n")
                f.flush()
                rows.append(s)
            print(table_row(spec, rows), flush=True)


if __name__ == "__main__":
    main()
