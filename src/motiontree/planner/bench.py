"""``motiontree bench``: how fast the collision kernel and the tree growth run on this machine.

Speed is measured here, never in pass/fail tests. Each figure is a median over repeats on one
core (numba kernels run single-threaded), taken in one run so ratios between them are fair on
a shared, noisy machine.

Figures per scene:
- ``kernel_tests_per_s``: candidates (clip, pose) per second through the numba kernel alone;
- ``oracle_tests_per_s``: the same work through the brute-force numpy oracle;
- ``tests_per_s`` and ``nodes_per_s``: end-to-end growth with strategy bookkeeping (the
  command-matching strategy, re-sorting every frame), trees grown from free poses;
- ``overrun_p50_ms`` / ``overrun_p99_ms``: how far wall-clock budgets are overshot, beside
  ``idle_loop_overrun_p99_ms``, the same for a loop that only reads the clock (on a shared
  virtual machine stolen time alone can stall a process for milliseconds);
- ``bytes_per_node``: memory per node of capacity.
"""

from __future__ import annotations

import math
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.planner.budget import Deadline, TestBudget
from motiontree.planner.config import PlannerConfig
from motiontree.planner.fmt import BYTES_PER_NODE, Planner
from motiontree.scene.collision import CollisionWorld, benchmark_kernel, sample_free_poses

LARGE_MAP = Path(__file__).resolve().parents[4] / "shared" / "data" / "movingai" / "8room_000.map"


@dataclass(frozen=True)
class BenchConfig:
    """Sizes of the benchmark's work."""

    kernel_candidates: int = 200_000
    growth_trees: int = 12  # fresh trees grown per strategy
    growth_tests: int = 40_000  # tests per tree
    growth_max_depth: int = 12  # deep enough that growth is not cut short on open floors
    deadline_ms: float = 5.0  # wall-clock budget per frame in the overrun measurement
    deadline_frames: int = 300
    large_map_cell_m: float = 1.5
    seed: int = 0


def generated_room_map(size: int = 512, room: int = 32, rng_seed: int = 0) -> str:
    """A Moving AI style room map (``size`` x ``size`` cells, rooms of ``room`` cells with one
    door per wall), for machines without the benchmark data."""
    rng = np.random.default_rng(rng_seed)
    grid = np.full((size, size), ".", dtype="<U1")
    grid[::room, :] = "@"
    grid[:, ::room] = "@"
    for r in range(0, size, room):
        for c in range(0, size, room):
            grid[r, c + 1 + rng.integers(room - 2)] = "."
            grid[r + 1 + rng.integers(room - 2), c] = "."
    rows = ["".join(row) for row in grid]
    body = "\n".join(rows)
    return f"type octile\nheight {size}\nwidth {size}\nmap\n{body}\n"


def _scenes(cfg: BenchConfig, tmp_dir: Path, large_map: Path | None) -> list[tuple[str, Any]]:
    from motiontree.scene import load_scene

    path = large_map or LARGE_MAP
    if not path.is_file():
        path = tmp_dir / "generated-room-512.map"
        path.write_text(generated_room_map())
    return [
        ("builtin:maze", load_scene("builtin:maze")),
        (path.name, load_scene(str(path), cell_m=cfg.large_map_cell_m)),
    ]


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


def _growth(graph: Any, world: CollisionWorld, cfg: BenchConfig, rng: np.random.Generator):
    """End-to-end growth rate and wall-clock overruns on ``world``."""
    cs = graph.clipset
    idle = int(cs.tagged("idle")[0]) if len(cs.tagged("idle")) else 0
    starts = [p for p in sample_free_poses(world, 400, rng)]
    planner = Planner(graph, world, PlannerConfig(max_depth=cfg.growth_max_depth), strategy=1)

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
    for _ in range(cfg.growth_trees):
        fresh_tree()
        t0 = time.perf_counter()
        report = planner.grow(TestBudget(cfg.growth_tests))
        dt = time.perf_counter() - t0
        rates.append(report.tests / dt)
        node_rates.append(report.nodes_added / dt)
    overruns = []
    fresh_tree()
    for frame in range(cfg.deadline_frames):
        report = planner.grow(Deadline(cfg.deadline_ms / 1000.0))
        overruns.append(report.overrun_s * 1000.0)
        if report.reason != "budget" or frame % 30 == 29:
            if planner.select_next().status.value != "ok" or planner.size > 60_000:
                fresh_tree()
    return float(np.median(rates)), float(np.median(node_rates)), np.array(overruns)


def run_bench(
    cfg: BenchConfig = BenchConfig(),
    graph_spec: str = "builtin:default",
    large_map: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run every measurement; returns one JSON-ready dict (``scenes`` lists per-scene figures,
    the top level repeats the large map's, the harder case). ``large_map`` is a 512 x 512
    Moving AI map; by default the benchmark data's room map, else a generated one."""
    import tempfile

    from motiontree.graph import load_graph

    graph = load_graph(graph_spec)
    rng = np.random.default_rng(cfg.seed)
    out: dict[str, Any] = {
        "library": graph_spec,
        "clips": graph.clipset.n_clips,
        "bytes_per_node": BYTES_PER_NODE,
        "machine": f"{platform.machine()} {platform.python_implementation()} "
        f"{platform.python_version()}",
        "scenes": [],
    }
    with tempfile.TemporaryDirectory() as tmp:
        for name, scene in _scenes(cfg, Path(tmp), large_map):
            if progress:
                progress(f"{name}: collision kernel")
            world = CollisionWorld(scene.boxes, scene.bounds)
            k = benchmark_kernel(graph.clipset, world, cfg.kernel_candidates, rng)
            if progress:
                progress(f"{name}: tree growth")
            tests_per_s, nodes_per_s, overruns = _growth(graph, world, cfg, rng)
            spin = spin_overruns(cfg.deadline_ms / 1000.0, cfg.deadline_frames)
            out["scenes"].append(
                {
                    "scene": name,
                    "boxes": int(scene.boxes.shape[0]),
                    "kernel_tests_per_s": k["kernel_per_s"],
                    "oracle_tests_per_s": k["numpy_per_s"],
                    "kernel_agrees_with_oracle": bool(k["agree"] == 1.0),
                    "feasible_fraction": k["feasible_fraction"],
                    "tests_per_s": tests_per_s,
                    "nodes_per_s": nodes_per_s,
                    "overrun_p50_ms": float(np.percentile(overruns, 50)),
                    "overrun_p99_ms": float(np.percentile(overruns, 99)),
                    "overrun_max_ms": float(overruns.max()),
                    "deadline_ms": cfg.deadline_ms,
                    "idle_loop_overrun_p99_ms": float(np.percentile(spin, 99)),
                    "idle_loop_overrun_max_ms": float(spin.max()),
                }
            )
    large = out["scenes"][-1]
    for key in (
        "scene",
        "kernel_tests_per_s",
        "oracle_tests_per_s",
        "tests_per_s",
        "nodes_per_s",
        "overrun_p50_ms",
        "overrun_p99_ms",
    ):
        out[key] = large[key]
    return out
