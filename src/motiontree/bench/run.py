"""``motiontree bench``: how fast the collision kernel and the tree growth run on this machine.

Each figure is a median over repeats on one core (numba kernels run single-threaded), taken
in one run so ratios between them are fair on a shared, noisy machine.

Scenes: ``builtin:maze``, and a large 512 x 512 Moving AI map at ``large_map_cell_m`` cells:
the one passed (``motiontree bench --map PATH``, e.g. the benchmark data's ``8room_000.map``)
or, without one, a generated map of rooms of the same size (the result says which).

Figures per scene:
- ``kernel_tests_per_s``: candidates (clip, pose) per second through the numba kernel alone;
- ``oracle_tests_per_s``: the same work through the brute-force numpy oracle;
- ``tests_per_s`` and ``nodes_per_s``: end-to-end growth with strategy bookkeeping (the
  command-matching strategy, re-sorting every frame), trees grown from free poses;
- ``overrun_p50_ms`` / ``overrun_p99_ms``: how far wall-clock budgets are overshot, beside
  ``idle_loop_overrun_p99_ms``, the same for a loop that only reads the clock (on a shared
  virtual machine stolen time alone can stall a process for milliseconds);
- ``bytes_per_node``: memory per node of capacity.

``crowd`` gives a crowd's CPU milliseconds per frame on the built-in maze, per avatar, and the
avatars one core steps at 30 fps at that budget (``bench.crowd``).

``default_tree`` runs the default planner (strategy 5 on decision points) in the frame loop on
``tree_scene`` under wall-clock budgets of 5, 10 and 20 ms per frame: why each frame's growth
stopped (budget or horizon), the tree's size and the tests per frame (``bench.tree``).

``matching`` lists the motion matching search figures (``bench.matching``) of the built-in
database and, when the graph benchmarked is another, of that graph's.
"""

from __future__ import annotations

import platform
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.bench.collision import benchmark_kernel
from motiontree.bench.crowd import crowd_section
from motiontree.bench.growth import growth_rates, spin_overruns
from motiontree.bench.matching import matching_section
from motiontree.bench.tree import tree_budget_section
from motiontree.errors import InputError
from motiontree.planner.fmt import BYTES_PER_NODE
from motiontree.scene.collision import CollisionWorld

GENERATED_MAP_NAME = "generated-room-512.map"


@dataclass(frozen=True)
class BenchConfig:
    """Sizes of the benchmark's work."""

    kernel_candidates: int = 200_000
    kernel_repeats: int = 5
    oracle_fraction: float = 0.02  # share of the candidates the numpy oracle is timed on
    growth_trees: int = 12  # fresh trees grown per scene
    growth_tests: int = 40_000  # tests per tree
    growth_max_depth: int = 12  # deep enough that growth is not cut short on open floors
    deadline_ms: float = 5.0  # wall-clock budget per frame in the overrun measurement
    deadline_frames: int = 300
    matching_queries: int = 500  # queries timed per motion matching search backend
    large_map_cell_m: float = 1.5
    generated_map_cells: int = 512
    generated_room_cells: int = 32
    crowd_avatars: int = 10  # the crowd figures: avatars on the built-in maze,
    crowd_frames: int = 150  # frames timed,
    crowd_tests: int = 100  # and tests per avatar per frame
    # The default tree in the frame loop (``bench.tree``): scene, budgets, simulated seconds.
    tree_scene: str = "builtin:obstacles"
    tree_budgets_ms: tuple[float, ...] = (5.0, 10.0, 20.0)
    tree_seconds: float = 20.0
    seed: int = 0


QUICK = BenchConfig(
    kernel_candidates=20_000, growth_trees=3, growth_tests=10_000, deadline_frames=60,
    matching_queries=100, crowd_frames=30, tree_seconds=3.0,
)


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
    body = "\n".join("".join(row) for row in grid)
    return f"type octile\nheight {size}\nwidth {size}\nmap\n{body}\n"


def _scenes(cfg: BenchConfig, tmp_dir: Path, large_map: Path | None) -> list[tuple[str, Any]]:
    from motiontree.scene import load_scene

    if large_map is None:
        path = tmp_dir / GENERATED_MAP_NAME
        path.write_text(
            generated_room_map(cfg.generated_map_cells, cfg.generated_room_cells, cfg.seed)
        )
    elif not large_map.is_file():
        raise InputError("no such map file", str(large_map))
    else:
        path = large_map
    return [
        ("builtin:maze", load_scene("builtin:maze")),
        (path.name, load_scene(str(path), cell_m=cfg.large_map_cell_m)),
    ]


def run_bench(
    cfg: BenchConfig = BenchConfig(),
    graph_spec: str = "builtin:default",
    large_map: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run every measurement; returns one JSON-ready dict (``scenes`` lists per-scene figures,
    the top level repeats the large map's, the harder case, and ``large_map`` names the map
    file used, or ``"generated"``). ``InputError`` when ``large_map`` is not a readable map."""
    from motiontree.graph import load_graph

    graph = load_graph(graph_spec)
    rng = np.random.default_rng(cfg.seed)
    out: dict[str, Any] = {
        "library": graph_spec,
        "clips": graph.clipset.n_clips,
        "bytes_per_node": BYTES_PER_NODE,
        "machine": f"{platform.machine()} {platform.python_implementation()} "
        f"{platform.python_version()}",
        "large_map": "generated" if large_map is None else str(large_map),
        "scenes": [],
    }
    with tempfile.TemporaryDirectory() as tmp:
        for name, scene in _scenes(cfg, Path(tmp), large_map):
            if progress:
                progress(f"{name}: collision kernel")
            world = CollisionWorld(scene.boxes, scene.bounds)
            k = benchmark_kernel(
                graph.clipset,
                world,
                cfg.kernel_candidates,
                rng,
                repeats=cfg.kernel_repeats,
                numpy_fraction=cfg.oracle_fraction,
            )
            if progress:
                progress(f"{name}: tree growth")
            tests_per_s, nodes_per_s, overruns = growth_rates(
                graph,
                world,
                rng,
                trees=cfg.growth_trees,
                tests_per_tree=cfg.growth_tests,
                max_depth=cfg.growth_max_depth,
                deadline_ms=cfg.deadline_ms,
                deadline_frames=cfg.deadline_frames,
            )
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
    out["matching"] = matching_section(graph_spec, cfg.matching_queries, progress, cfg.seed)
    if progress:
        progress("crowd")
    out["crowd"] = crowd_section(graph, cfg.crowd_avatars, cfg.crowd_frames, cfg.crowd_tests,
                                 cfg.seed)
    if progress:
        progress("default tree under wall-clock budgets")
    out["default_tree"] = tree_budget_section(graph, cfg.tree_scene, cfg.tree_budgets_ms,
                                              cfg.tree_seconds, cfg.seed)
    return out
