"""Future root positions held in the tree at one frame, per strategy (the paper's Fig. 10).

Glossary:
- Axes: +Y up, ground points ``(x, z)`` in metres, headings in radians (0 faces +Z).
- Every strategy replays the recorded navigation in ``path`` mode (the recorded clips forced),
  so at frame ``N`` each avatar stands at the same place; the tree it holds then is read with
  ``Planner.snapshot``. A node's future root position is where its clip ends (``end``).
- Default frame: the avatar walks on (a walking clip turning by less than 45 degrees), the
  command has pointed the same way for at least ``steady_s`` and the heading agrees with it
  within ``aligned_deg``; among such frames the one with the most free floor straight ahead.
- CSV columns (``COLUMNS``): one row per tree node and strategy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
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
from motiontree.experiments.config import PositionsConfig
from motiontree.experiments.navigation import FrameBudget, Navigation, ReplayResult, replay
from motiontree.experiments.tree_size import planner_config, write_rows
from motiontree.graph import MotionGraph, load_graph
from motiontree.motion.clip import ClipSet
from motiontree.planner import ChoiceStats, Planner, get_strategy
from motiontree.scene import Scene, load_scene

COLUMNS: tuple[str, ...] = (
    "strategy", "strategy_name", "frame", "t", "node", "parent", "depth", "clip",
    "start_x", "start_z", "end_x", "end_z", "expanded", "on_best_branch",
)
# Boxes lower than this stop a walking person (the head of a standing avatar is about 1.75 m).
_BLOCKING_Y_M = 1.8
_PERSON_RADIUS_M = 0.35


def free_ahead_m(scene: Scene, x: float, z: float, heading: float, max_m: float = 12.0) -> float:
    """Metres of floor straight ahead of ground point ``(x, z)`` along ``heading`` before a box
    a walking person would hit (or the floor's edge), sampled every 5 cm."""
    boxes = np.asarray(scene.boxes, dtype=np.float64)
    boxes = boxes[boxes[:, 1] < _BLOCKING_Y_M]
    r = _PERSON_RADIUS_M
    d = np.arange(0.0, max_m, 0.05)
    px = x + d * math.sin(heading)
    pz = z + d * math.cos(heading)
    b = scene.bounds
    blocked = (px < b[0] + r) | (px > b[2] - r) | (pz < b[1] + r) | (pz > b[3] - r)
    if len(boxes):
        inside = (
            (px[:, None] > boxes[None, :, 0] - r) & (px[:, None] < boxes[None, :, 3] + r)
            & (pz[:, None] > boxes[None, :, 2] - r) & (pz[:, None] < boxes[None, :, 5] + r)
        )
        blocked |= inside.any(axis=1)
    hit = np.flatnonzero(blocked)
    return float(d[hit[0]]) if len(hit) else float(max_m)


def default_frame(scene: Scene, clipset: ClipSet, res: ReplayResult, cfg: PositionsConfig,
                  interval_ms: float) -> int:
    """The frame of ``res`` that fits the default (see the module glossary); ``InputError``
    when the navigation never walks straight on for long enough."""
    # Walking on: a walking clip that turns by less than 45 degrees (a straight step, or the
    # gentle zig-zag of slight turns), not a start or a stop.
    straight = {c.name for c in clipset.clips if "walk" in c.tags and "start" not in c.tags
                and "stop" not in c.tags and abs(c.turn_rad) < math.radians(45.0)}
    cmd = res.command_world
    norm = np.hypot(cmd[:, 0], cmd[:, 1])
    steady_frames = int(math.ceil(cfg.steady_s / (interval_ms / 1e3)))
    best, best_free = -1, -1.0
    since = 0
    for k in range(res.frames):
        same = k > 0 and norm[k] > 0 and np.allclose(cmd[k], cmd[k - 1], atol=1e-9)
        since = since + 1 if same else 0
        if since < steady_frames or res.clip[k] not in straight:
            continue
        h = float(res.root[k, 3])
        want = math.atan2(cmd[k, 0], cmd[k, 1])
        off = abs((h - want + math.pi) % (2 * math.pi) - math.pi)
        if off > math.radians(cfg.aligned_deg):
            continue
        free = free_ahead_m(scene, float(res.root[k, 0]), float(res.root[k, 2]), h)
        if free > best_free + 1e-9:
            best, best_free = k, free
    if best < 0:
        raise InputError(f"the navigation never walks straight on for {cfg.steady_s:g} s; "
                         "give --frame")
    return best


def spread(end: np.ndarray, root: np.ndarray, command: np.ndarray,
           depth: np.ndarray) -> dict[str, float]:
    """How the future positions ``end (n, 2)`` (metres) lie around the avatar ``root (4,)``
    (x, y, z, heading) relative to the world ``command (2,)``: the share of nodes ahead of the
    avatar along the command, their mean distance along it and across it (metres), the mean
    and largest depth, and the circular spread of their bearings (0: all one way, 1: even)."""
    d = end - np.array([root[0], root[2]])
    u = np.asarray(command, dtype=np.float64)
    if float(np.hypot(*u)) < 1e-9:
        u = np.array([math.sin(root[3]), math.cos(root[3])])
    u = u / float(np.hypot(*u))
    along = d @ u
    across = d[:, 0] * u[1] - d[:, 1] * u[0]
    far = np.hypot(d[:, 0], d[:, 1]) > 0.25
    ang = np.arctan2(d[far, 0], d[far, 1])
    r = float(np.hypot(np.cos(ang).mean(), np.sin(ang).mean())) if far.any() else 1.0
    return {
        "share_ahead": float(np.mean(along > 0.25)),
        "mean_along_m": float(along.mean()),
        "mean_abs_across_m": float(np.abs(across).mean()),
        "mean_depth": float(depth.mean()),
        "max_depth": int(depth.max()),
        "bearing_spread": 1.0 - r,
    }


def run_positions(
    scene: Scene, graph: MotionGraph, navigation: Navigation, cfg: PositionsConfig,
    tests_per_ms: float | None, stats: ChoiceStats | None,
    on_run: Callable[[int, int, str], None] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Node rows (``COLUMNS``) of every strategy's tree at the chosen frame, and what was
    chosen (frame, time, root pose, tree sizes) for the configuration file."""
    for s in cfg.strategies:
        if get_strategy(s).needs_stats and stats is None:
            raise InputError("strategies 3 and 4 need choice statistics")
    budget = FrameBudget(cfg.budget, cfg.interval_ms, cfg.render_ms,
                         tests_per_ms if cfg.budget == "tests" else None)
    pc = planner_config(cfg)
    frame = cfg.frame
    total = len(cfg.strategies) + (1 if frame is None else 0)
    done = 0
    if frame is None:
        if on_run is not None:
            on_run(done, total, "finding a straight corridor")
        probe = replay(scene, graph, navigation, strategy=0, budget=FrameBudget(
            "tests", cfg.interval_ms, cfg.render_ms, 1e-3), mode="path", planner_config=pc)
        frame = default_frame(scene, graph.clipset, probe, cfg, cfg.interval_ms)
        done += 1
    if frame < 0:
        raise InputError(f"--frame must be >= 0, got {frame}")
    rows: list[dict[str, Any]] = []
    info: dict[str, Any] = {"frame": frame, "sizes": {}}
    for s in cfg.strategies:
        strat = get_strategy(s)
        if on_run is not None:
            on_run(done, total, f"type {strat.number} to frame {frame}")
        res = replay(scene, graph, navigation, strategy=strat.number, budget=budget, mode="path",
                     planner_config=pc, stats=stats if strat.needs_stats else None,
                     stop_frame=frame, stop_at_goal=False)
        if res.frames <= frame:
            raise InputError(f"frame {frame} lies past the end of the navigation "
                             f"({res.frames} frames at {cfg.interval_ms:g} ms)")
        planner = res.controller.planner
        assert isinstance(planner, Planner)  # replay grows the tree
        snap = planner.snapshot()
        info["t"] = float(res.t[-1])
        info["root"] = [float(v) for v in res.root[-1]]
        info["clip"] = str(res.clip[-1])
        info["command_world"] = [float(v) for v in res.command_world[-1]]
        info["sizes"][strat.name] = snap.size
        info.setdefault("spread", {})[strat.name] = spread(snap.end, res.root[-1],
                                                          res.command_world[-1], snap.depth)
        names = graph.clipset.names
        for i in range(snap.size):
            rows.append({
                "strategy": strat.number, "strategy_name": strat.name, "frame": frame,
                "t": float(res.t[-1]), "node": i, "parent": int(snap.parent[i]),
                "depth": int(snap.depth[i]), "clip": names[int(snap.clip[i])],
                "start_x": float(snap.pose[i, 0]), "start_z": float(snap.pose[i, 1]),
                "end_x": float(snap.end[i, 0]), "end_z": float(snap.end[i, 1]),
                "expanded": int(snap.expanded[i]), "on_best_branch": int(snap.on_best_branch[i]),
            })
        done += 1
    if on_run is not None:
        on_run(total, total, "done")
    return rows, info


OUTPUTS = ("positions.csv", "positions.json", "positions.png")


def positions_experiment(
    scene_spec: str, graph_spec: str, cfg: PositionsConfig, out_dir: str | Path, *,
    commands: str | Path | None = None, trajectory: str | Path | None = None,
    stats_path: str | Path | None = None, force: bool = False,
    on_run: Callable[[int, int, str], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """The whole experiment: ``positions.csv``, ``positions.json`` (resolved configuration and
    the chosen frame) and ``positions.png`` in ``out_dir``."""
    # matplotlib (through figures) loads only when a figure is drawn
    from motiontree.experiments.figures import plot_positions

    if not cfg.strategies:
        raise InputError("give at least one strategy")
    for s in cfg.strategies:
        get_strategy(s)
    if cfg.budget not in ("tests", "wall"):
        raise InputError(f"unknown budget {cfg.budget!r}; choose tests or wall")
    if not (cfg.render_ms < cfg.interval_ms <= 100.0):
        raise InputError(f"frame interval {cfg.interval_ms:g} ms must lie above the render "
                         f"cost ({cfg.render_ms:g} ms) and at most 100 ms")
    if commands is not None and not Path(commands).is_file():
        raise InputError("no such command log", str(commands))
    out = check_outputs(out_dir, OUTPUTS, force)
    scene = load_scene(scene_spec)
    graph = load_graph(graph_spec)
    if on_run is not None:
        on_run(0, 1, "recording the navigation" if commands is None else "reading the log")
    nav, nav_info = resolve_navigation(scene, graph, out, commands=commands,
                                       trajectory=trajectory, need_path=True, seed=cfg.seed,
                                       progress=progress)
    stats, stats_info = resolve_stats(scene, graph, out, cfg.strategies, stats_path=stats_path,
                                      seed=cfg.seed, progress=progress)
    rate, rate_info = resolve_rate(scene, graph, nav, cfg.budget, cfg.tests_per_ms)
    rows, info = run_positions(scene, graph, nav, cfg, rate, stats, on_run)
    paths = [out / n for n in OUTPUTS]
    write_rows(paths[0], rows, COLUMNS)
    doc = {
        "experiment": "positions", "scene": scene_spec, "graph": graph_spec, "config": cfg,
        "chosen": info, "tests_per_ms": rate, "calibration": rate_info,
        "planner": planner_config(cfg), "navigation": nav_info, "statistics": stats_info,
        "outputs": [str(p) for p in paths],
    }
    write_config(paths[1], doc)
    plot_positions(paths[0], scene, paths[2], info)
    return {"rows": rows, "info": info, "paths": paths, "config": doc}
