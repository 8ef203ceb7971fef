"""Tree size against frame interval (the paper's Fig. 9), one replay per strategy and interval.

Glossary:
- A run replays the recorded navigation (``navigation.replay``) under one strategy at one frame
  interval; the tree size is the number of alive nodes after each frame's growth, and the run
  reports its mean and standard deviation over the frames.
- ``frac_cutoff``: share of frames whose growth stopped because every leaf sat at the depth
  cut-off (``PlannerConfig.max_depth``) or was a dead end; ``frac_full``: share stopped by the
  node capacity (``PlannerConfig.max_nodes``). Either one near 1 means the tree size measures
  the limit, not the strategy.
- ``kept_at_reroot``: mean share of the tree that survives a clip change (the chosen child's
  subtree over the whole tree): a strategy that grows the branch that will be chosen keeps
  more of its work, which is what makes one tree larger than another under the same budget.
- CSV columns (``COLUMNS``): the first seven are the ones Fig. 9 needs; the rest say under what
  budget and limits the numbers were made.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.errors import InputError
from motiontree.experiments.common import (
    check_outputs,
    resolve_navigation,
    resolve_rate,
    resolve_stats,
    write_config,
)
from motiontree.experiments.config import TreeSizeConfig
from motiontree.experiments.navigation import FrameBudget, Navigation, replay
from motiontree.graph import MotionGraph, load_graph
from motiontree.io import replacing
from motiontree.planner import ChoiceStats, PlannerConfig, get_strategy
from motiontree.scene import Scene, load_scene

COLUMNS: tuple[str, ...] = (
    "strategy", "interval_ms", "mode", "budget", "mean_tree_size", "std_tree_size", "frames",
    "strategy_name", "timing", "render_ms", "tests_per_ms", "tests_per_frame", "mean_tests",
    "max_tree_size", "frac_cutoff", "frac_full", "kept_at_reroot", "max_depth", "max_nodes",
    "reached_goal", "forced_stops", "path_kept", "wall_s",
)
_INT = {"strategy", "frames", "tests_per_frame", "max_tree_size", "max_depth", "max_nodes",
        "forced_stops"}
_STR = {"mode", "budget", "strategy_name", "timing"}
_BOOL = {"reached_goal", "path_kept"}


def check_config(cfg: TreeSizeConfig) -> None:
    """``InputError`` for a configuration no run could follow."""
    if not cfg.strategies:
        raise InputError("give at least one strategy")
    for s in cfg.strategies:
        get_strategy(s)
    if not cfg.intervals_ms:
        raise InputError("give at least one frame interval")
    for iv in cfg.intervals_ms:
        if not (cfg.render_ms < iv <= cfg.max_interval_ms):
            raise InputError(f"frame interval {iv:g} ms must lie above the render cost "
                             f"({cfg.render_ms:g} ms) and at most {cfg.max_interval_ms:g} ms")
    if cfg.mode not in ("path", "closed"):
        raise InputError(f"unknown mode {cfg.mode!r}; choose path or closed")
    if cfg.budget not in ("tests", "wall"):
        raise InputError(f"unknown budget {cfg.budget!r}; choose tests or wall")
    if cfg.timing not in ("real", "frame-locked"):
        raise InputError(f"unknown timing {cfg.timing!r}; choose real or frame-locked")
    if cfg.max_depth < 1 or cfg.max_nodes < 2:
        raise InputError("the depth cut-off must be at least 1 and the capacity at least 2")


def planner_config(cfg: TreeSizeConfig | Any) -> PlannerConfig:
    """The planner defaults with the experiment's cut-off and capacity."""
    return replace(PlannerConfig(), max_depth=cfg.max_depth, max_nodes=cfg.max_nodes)


def run_one(
    scene: Scene, graph: MotionGraph, navigation: Navigation, cfg: TreeSizeConfig, strategy: int,
    interval_ms: float, tests_per_ms: float | None, stats: ChoiceStats | None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """One replay; its CSV row (see ``COLUMNS``)."""
    strat = get_strategy(strategy)
    budget = FrameBudget(cfg.budget, interval_ms, cfg.render_ms,
                         tests_per_ms if cfg.budget == "tests" else None)
    t0 = time.perf_counter()
    res = replay(scene, graph, navigation, strategy=strat.number, budget=budget, mode=cfg.mode,
                 timing=cfg.timing, planner_config=planner_config(cfg),
                 stats=stats if strat.needs_stats else None, progress=progress)
    wall = time.perf_counter() - t0
    sizes = res.tree_size.astype(np.float64)
    if cfg.budget == "wall":
        grow_ms = float(res.grow_s.sum()) * 1e3
        rate = float(res.tests.sum()) / grow_ms if grow_ms > 0 else 0.0
    else:
        rate = float(tests_per_ms or 0.0)
    return {
        "strategy": strat.number,
        "interval_ms": float(interval_ms),
        "mode": cfg.mode,
        "budget": cfg.budget,
        "mean_tree_size": float(sizes.mean()),
        "std_tree_size": float(sizes.std()),
        "frames": res.frames,
        "strategy_name": strat.name,
        "timing": cfg.timing,
        "render_ms": float(cfg.render_ms),
        "tests_per_ms": rate,
        "tests_per_frame": budget.tests_per_frame if cfg.budget == "tests" else -1,
        "mean_tests": float(res.tests.mean()),
        "max_tree_size": int(res.tree_size.max()),
        "frac_cutoff": float(np.mean(res.reason == 1)),
        "frac_full": float(np.mean(res.reason == 2)),
        "kept_at_reroot": res.kept_at_reroot(),
        "max_depth": cfg.max_depth,
        "max_nodes": cfg.max_nodes,
        "reached_goal": bool(res.reached_goal),
        "forced_stops": res.forced_stops,
        "path_kept": bool(res.path_kept),
        "wall_s": wall,
    }


def run_tree_size(
    scene: Scene, graph: MotionGraph, navigation: Navigation, cfg: TreeSizeConfig,
    tests_per_ms: float | None, stats: ChoiceStats | None,
    on_run: Callable[[int, int, str], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Every (strategy, interval) replay of ``cfg``; rows in strategy-then-interval order.

    ``on_run(done, total, label)`` is called before each replay.
    """
    check_config(cfg)
    if cfg.budget == "tests" and tests_per_ms is None:
        raise InputError("a test budget needs tests per millisecond (calibrate or give one)")
    if any(get_strategy(s).needs_stats for s in cfg.strategies) and stats is None:
        raise InputError("strategies 3 and 4 need choice statistics")
    jobs = [(s, iv) for s in cfg.strategies for iv in cfg.intervals_ms]
    rows = []
    for i, (s, iv) in enumerate(jobs):
        if on_run is not None:
            on_run(i, len(jobs), f"type {s} at {iv:g} ms")
        rows.append(run_one(scene, graph, navigation, cfg, s, iv, tests_per_ms, stats, progress))
    if on_run is not None:
        on_run(len(jobs), len(jobs), "done")
    return rows


def write_rows(path: str | Path, rows: Sequence[dict[str, Any]],
               columns: Sequence[str] = COLUMNS) -> None:
    """Write ``rows`` as CSV with ``columns`` in that order (floats at full precision),
    atomically, replacing a regular file (the experiment checked ``--force`` before)."""
    with replacing([path], force=True) as (tmp,), open(tmp, "w", newline="",
                                                      encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([repr(float(r[c])) if isinstance(r[c], float) else r[c] for c in columns])


def read_tree_size_csv(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a ``tree_size.csv``, typed; ``InputError`` naming the file when malformed."""
    p = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise InputError(f"cannot read the tree-size table ({exc})", p) from None
    need = COLUMNS[:7]
    if not rows or any(c not in rows[0] for c in need):
        raise InputError(f"not a tree-size table (needs columns {', '.join(need)})", p)
    out = []
    for ln, r in enumerate(rows, start=2):
        row: dict[str, Any] = {}
        try:
            for c, v in r.items():
                if c in _STR:
                    row[c] = v
                elif c in _BOOL:
                    row[c] = v == "True"
                elif c in _INT:
                    row[c] = int(v)
                else:
                    row[c] = float(v)
        except (TypeError, ValueError):
            raise InputError(f"column {c!r} holds {v!r}, not a number", p, ln) from None
        out.append(row)
    return out


OUTPUTS = ("tree_size.csv", "tree_size.json", "tree_size.png")


def tree_size_experiment(
    scene_spec: str, graph_spec: str, cfg: TreeSizeConfig, out_dir: str | Path, *,
    commands: str | Path | None = None, trajectory: str | Path | None = None,
    stats_path: str | Path | None = None, force: bool = False,
    on_run: Callable[[int, int, str], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """The whole experiment: navigation, statistics, calibration, the replays, then
    ``tree_size.csv``, the resolved configuration ``tree_size.json`` and ``tree_size.png`` in
    ``out_dir``. Returns ``{"rows", "paths", "config"}``."""
    # figures imports this module (a cycle) and matplotlib: loaded only when drawing
    from motiontree.experiments.figures import plot_tree_size

    check_config(cfg)
    if commands is not None and not Path(commands).is_file():
        raise InputError("no such command log", str(commands))
    out = check_outputs(out_dir, OUTPUTS, force)
    scene = load_scene(scene_spec)
    graph = load_graph(graph_spec)
    if on_run is not None:
        on_run(0, 1, "recording the navigation" if commands is None else "reading the log")
    nav, nav_info = resolve_navigation(scene, graph, out, commands=commands,
                                       trajectory=trajectory, need_path=cfg.mode == "path",
                                       seed=cfg.seed, progress=progress)
    if on_run is not None and stats_path is None:
        on_run(0, 1, "recording runs for the statistics")
    stats, stats_info = resolve_stats(scene, graph, out, cfg.strategies, stats_path=stats_path,
                                      seed=cfg.seed, progress=progress)
    if on_run is not None and cfg.budget == "tests" and cfg.tests_per_ms is None:
        on_run(0, 1, "calibrating tests per millisecond")
    rate, rate_info = resolve_rate(scene, graph, nav, cfg.budget, cfg.tests_per_ms)
    rows = run_tree_size(scene, graph, nav, cfg, rate, stats, on_run, progress)
    paths = [out / n for n in OUTPUTS]
    write_rows(paths[0], rows)
    doc = {
        "experiment": "tree-size", "scene": scene_spec, "graph": graph_spec,
        "config": cfg, "tests_per_ms": rate, "calibration": rate_info,
        "planner": planner_config(cfg), "navigation": nav_info, "statistics": stats_info,
        "outputs": [str(p) for p in paths],
    }
    write_config(paths[1], doc)
    plot_tree_size(paths[0], paths[2])
    return {"rows": rows, "paths": paths, "config": doc}
