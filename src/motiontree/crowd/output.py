"""A crowd run as files: one trajectory CSV with an avatar column, and a summary JSON.

Glossary: the CSV has ``avatar`` then ``TRAJECTORY_COLUMNS`` (``control.driver``), one row per
avatar and frame, world space, metres, seconds, radians. Both files are written completely
before either replaces an earlier one (``motiontree.io.replacing``).
"""

from __future__ import annotations

import csv
import gc
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.control.driver import TRAJECTORY_COLUMNS
from motiontree.control.heap import HeapSettler
from motiontree.control.runner import check_output_dir
from motiontree.crowd.config import CROWD_DEFAULTS, CrowdConfig
from motiontree.crowd.sim import Crowd
from motiontree.errors import InputError
from motiontree.graph import MotionGraph
from motiontree.io import replacing
from motiontree.planner.strategies import get_strategy
from motiontree.scene import Scene

CROWD_FILES = ("trajectory.csv", "summary.json")


@dataclass(frozen=True, eq=False)
class CrowdRun:
    """What ``run_crowd`` produced: per-avatar trajectories and the summary."""

    trajectories: list[dict[str, np.ndarray]]
    summary: dict[str, Any]


def run_crowd(scene: Scene, graph: MotionGraph, n_avatars: int, seconds: float, *,
              tests: int | None = None, budget_ms: float | None = None, seed: int = 0,
              interval_s: float = 1.0 / 30.0, config: CrowdConfig = CROWD_DEFAULTS,
              starts: np.ndarray | None = None, goals: np.ndarray | None = None,
              problems: tuple[np.ndarray, np.ndarray] | None = None,
              strategy: int | str = 1,
              progress: Callable[[int, int], None] | None = None) -> CrowdRun:
    """Place ``n_avatars`` in ``scene`` (at ``starts (N, 3)`` with first goals ``goals (N, 2)``
    when given, at the starts of ``problems`` (starts ``(P, 3)``, goals ``(P, 2)``, see
    ``Crowd``) when given, else at random ones from ``seed``) and run them for
    ``seconds`` with a frame budget of ``tests`` tests or ``budget_ms`` milliseconds (one of
    them) shared by the scheduler, every tree exploring with ``strategy`` (default 1, the
    paper's command matching; a timed one plays the graph's decision points); collisions in
    the summary come from the trajectories."""
    if (tests is None) == (budget_ms is None):
        raise ValueError("give the frame a test budget or a time budget (exactly one)")
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    crowd = Crowd(scene, graph, n_avatars, np.random.default_rng(seed), interval_s=interval_s,
                  config=config, starts=starts, goals=goals, problems=problems,
                  strategy=strategy)
    place_s = time.perf_counter() - wall0
    place_cpu_s = time.process_time() - cpu0
    frames = int(math.floor(seconds / interval_s + 1e-9)) + 1
    from motiontree.crowd.scheduler import FrameShares

    # Full garbage collections kept out of the frames as a paced loop keeps them
    # (``control.heap``); the heap is unfrozen again when the run is over.
    settler = HeapSettler(crowd.control_config.settle_heap_s)
    cpu1 = time.process_time()
    try:
        for k in range(frames):
            crowd.step(FrameShares(n_avatars, tests=tests,
                                   seconds=None if budget_ms is None else budget_ms / 1e3))
            settler.update((k + 1) * interval_s)
            if progress is not None:
                progress(k + 1, frames)
    finally:
        if settler.done:
            gc.unfreeze()
    run_cpu_s = time.process_time() - cpu1
    trajs = crowd.trajectories()
    summary = crowd.summary(trajs)
    summary.update({
        "seed": seed,
        "budget": ({"kind": "tests", "tests_per_frame": tests} if tests is not None
                   else {"kind": "fixed_time", "budget_ms": budget_ms}),
        "interval_ms": 1e3 * interval_s,
        "strategy": get_strategy(strategy).name,
        "graph": crowd.graph.source or crowd.graph.name,
        "place_s": place_s,
        "place_cpu_s": place_cpu_s,
        "cpu_ms_per_frame": 1e3 * run_cpu_s / frames,
        "problems_skipped": crowd.problems_skipped,
        "wall_s": time.perf_counter() - wall0,
    })
    return CrowdRun(trajs, summary)


def check_crowd_dir(out_dir: str | Path, force: bool = False) -> list[Path]:
    """The output paths in ``out_dir`` if a crowd run may write them, else ``InputError`` (the
    checks of a single run's outputs, ``control.runner.check_output_dir``)."""
    return check_output_dir(out_dir, force, names=CROWD_FILES)


def write_crowd(run: CrowdRun, out_dir: str | Path, force: bool = False) -> list[Path]:
    """Write ``trajectory.csv`` and ``summary.json`` into ``out_dir`` (created if needed)."""
    targets = check_crowd_dir(out_dir, force)
    try:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror or exc}", str(out_dir)) from None
    with replacing(targets, force) as (traj_path, summary_path):
        with open(traj_path, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(("avatar", *TRAJECTORY_COLUMNS))
            for a, tr in enumerate(run.trajectories):
                cols = [tr[c] for c in TRAJECTORY_COLUMNS]
                for row in zip(*cols, strict=True):
                    w.writerow([a] + [repr(float(v)) if isinstance(v, float | np.floating)
                                      else v for v in row])
        summary_path.write_text(json.dumps(run.summary, indent=2) + "\n", encoding="utf-8")
    return targets


def read_crowd_trajectories(path: str | Path) -> list[dict[str, np.ndarray]]:
    """Per-avatar columns of a crowd ``trajectory.csv`` (``InputError`` when malformed)."""
    from motiontree.control.runner import read_trajectory

    whole = read_trajectory(path)
    if "avatar" not in whole:
        raise InputError("missing column: avatar", str(path), 1)
    ids = whole["avatar"].astype(np.int64)
    return [{c: v[ids == a] for c, v in whole.items() if c != "avatar"}
            for a in range(int(ids.max()) + 1 if len(ids) else 0)]
