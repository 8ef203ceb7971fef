"""End-to-end growth of the feasible motion tree: tests and nodes per second, and how far
wall-clock budgets are overshot, beside a loop that only reads the clock."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from motiontree.planner.budget import Deadline, TestBudget
from motiontree.planner.config import PlannerConfig
from motiontree.planner.fmt import Planner
from motiontree.scene.collision import CollisionWorld, sample_free_poses


def spin_overruns(deadline_s: float, frames: int) -> np.ndarray:
    """Overruns ``(frames,)`` in ms of a loop that does nothing but read the clock until a
    deadline: the floor this machine (its scheduler, a virtual machine's stolen time) puts
    under any wall-clock budget, to read the planner's overruns against."""
    out = np.empty(frames)
    for i in range(frames):
        deadline = time.perf_counter() + deadline_s
        now = time.perf_counter()
        while now < deadline:
            now = time.perf_counter()
        out[i] = (now - deadline) * 1000.0
    return out


def growth_rates(
    graph: Any,
    world: CollisionWorld,
    rng: np.random.Generator,
    trees: int,
    tests_per_tree: int,
    max_depth: int,
    deadline_ms: float,
    deadline_frames: int,
    start_poses: int = 400,
    max_tree_nodes: int = 60_000,
) -> tuple[float, float, np.ndarray]:
    """Median tests/s and nodes/s of ``trees`` fresh trees (strategy 1, each from an idle clip
    at a free pose under a random command) grown by ``tests_per_tree`` tests, and the overruns
    ``(deadline_frames,)`` in ms of ``deadline_ms`` wall-clock budgets on one growing tree
    (re-rooted every 30 frames, restarted when it gets stuck or passes ``max_tree_nodes``).

    ``graph`` is a ``MotionGraph``. Raises ``RuntimeError`` when the sampled start poses run
    out before a free one is found."""
    cs = graph.clipset
    idle = int(cs.tagged("idle")[0]) if len(cs.tagged("idle")) else 0
    starts = list(sample_free_poses(world, start_poses, rng))
    planner = Planner(graph, world, PlannerConfig(max_depth=max_depth), strategy=1)

    def fresh_tree() -> None:
        while starts:
            pose = starts.pop()
            if planner.is_free(idle, pose):
                planner.reset(idle, pose)
                angle = rng.uniform(-math.pi, math.pi)
                planner.set_command(np.array([math.sin(angle), math.cos(angle)]))
                return
        raise RuntimeError("no free start pose for the benchmark")

    fresh_tree()
    planner.grow(TestBudget(2000))  # compile or load the kernels outside the timing
    rates, node_rates = [], []
    for _ in range(trees):
        fresh_tree()
        t0 = time.perf_counter()
        report = planner.grow(TestBudget(tests_per_tree))
        dt = time.perf_counter() - t0
        rates.append(report.tests / dt)
        node_rates.append(report.nodes_added / dt)
    overruns = []
    fresh_tree()
    for frame in range(deadline_frames):
        report = planner.grow(Deadline(deadline_ms / 1000.0))
        overruns.append(report.overrun_s * 1000.0)
        if report.reason != "budget" or frame % 30 == 29:
            if planner.select_next().status.value != "ok" or planner.size > max_tree_nodes:
                fresh_tree()
    return float(np.median(rates)), float(np.median(node_rates)), np.array(overruns)
