"""One run of an evaluation: one planner on one problem, in this process or a worker's.

Glossary:
- Job: one problem under one planner with the autopilot's seed (and the choice statistics for
  fmt3/fmt4); with a test-count budget its row of ``results.csv`` is a function of the job and
  the setup alone.
- Setup: what every job of an evaluation shares (map, cell size, graph, budget, time limit).
- Context: the map's scene and grid and the graph with its per-graph facts, built from a
  setup once (``load_context``) and shared with every worker once (``executors``); a run
  given no context builds one per process (``_context``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from motiontree.errors import InputError
from motiontree.experiments.evaluate.planners import MATCHING_PLANNERS, planner_run_kwargs
from motiontree.experiments.evaluate.problems import problem_scene
from motiontree.experiments.metrics import (
    MetricsConfig,
    crouch_clip_names,
    foot_contacts,
    problem_metrics,
    walk_speed,
)


@dataclass(frozen=True)
class Job:
    """One problem under one planner (what a worker process runs)."""

    index: int  # position of the problem in the evaluation
    problem: Any  # ScenProblem
    heading_rad: float
    planner: str
    seed: int  # the autopilot's seed, the same for every planner on this problem
    stats: Any = None  # ChoiceStats for fmt3 / fmt4


@dataclass(frozen=True)
class Setup:
    """What every run of one evaluation shares (small: paths and numbers)."""

    map_path: str
    cell_m: float
    graph: str
    budget_tests: int | None
    budget_ms: float | None
    interval_ms: float
    time_limit_s: float
    metrics: MetricsConfig
    # Wall-clock limit of one run (None: none); a run past it becomes a ``timeout:`` row.
    wall_limit_s: float | None = None


_CONTEXT: dict[str, Any] = {}


def load_context(setup: Setup) -> dict[str, Any]:
    """A new context for ``setup``: the scene and grid of its map at its cell size, its graph,
    the graph's walking speed and clip and its crouch clips (see the glossary)."""
    from motiontree.graph import load_graph
    from motiontree.scene.formats import read_movingai_grid, read_movingai_map

    graph = load_graph(setup.graph)
    speed, walk_clip = walk_speed(graph.clipset)
    return {
        "key": context_key(setup),
        "scene": read_movingai_map(setup.map_path, setup.cell_m),
        "grid": read_movingai_grid(setup.map_path),
        "graph": graph,
        "walk_speed": speed,
        "walk_clip": walk_clip,
        "crouch": crouch_clip_names(graph.clipset),
        "feet": foot_contacts(graph.clipset),
        "slides": {},  # foot slide per (old, new) clip pair, filled as runs meet them
    }


def context_key(setup: Setup) -> tuple[str, float, str]:
    """What a context depends on: the map, the cell size and the graph."""
    return (setup.map_path, setup.cell_m, setup.graph)


def _context(setup: Setup) -> dict[str, Any]:
    """The context of ``setup``, built once per process."""
    if _CONTEXT.get("key") != context_key(setup):
        ctx = load_context(setup)
        _CONTEXT.clear()
        _CONTEXT.update(ctx)
    return _CONTEXT


def _database(ctx: dict[str, Any]) -> Any:
    """The motion matching database of the context's graph, built once per process (it
    depends on the graph and the features alone, not on the obstacles or ``blind``)."""
    if "database" not in ctx:
        from motiontree.matching import MATCHING_DEFAULTS, database_build

        ctx["database"] = database_build(ctx["graph"], MATCHING_DEFAULTS)
    return ctx["database"]


def _played(ctx: dict[str, Any], planner: str) -> dict[str, Any]:
    """Facts of the graph a planner plays, built once per process: the context's graph, or
    for a planner on decision points (strategy 5) that graph's segments (clip set, crouching
    clip names, foot contacts, slide cache)."""
    from motiontree.planner import get_strategy

    if not (planner.startswith("fmt") and get_strategy(int(planner[3:])).timed):
        return {"clipset": ctx["graph"].clipset, "crouch": ctx["crouch"], "feet": ctx["feet"],
                "slides": ctx["slides"], "baked": ctx["graph"].baked}
    if "segments" not in ctx:
        from motiontree.graph.segments import with_decision_points

        seg = with_decision_points(ctx["graph"])
        cs = seg.clipset
        ctx["segments"] = {"clipset": cs, "crouch": crouch_clip_names(cs),
                           "feet": foot_contacts(cs), "slides": {}, "baked": seg.baked}
    return dict(ctx["segments"])


def _budget(setup: Setup) -> Any:
    from motiontree.control import BudgetSpec

    return BudgetSpec(
        interval_s=setup.interval_ms / 1e3,
        tests=setup.budget_tests,
        budget_s=None if setup.budget_ms is None else setup.budget_ms / 1e3,
    )


def run_problem(setup: Setup, job: Job,
                ctx: dict[str, Any] | None = None) -> tuple[Any, Any]:
    """Run one job headless; returns the problem's scene and the ``RunResult`` (trajectory,
    commands, summary). ``ctx``: the setup's context (``load_context``; built once per process
    when not given). ``InputError`` when the start is blocked for this planner."""
    from motiontree.control import ControlConfig, run_headless

    if ctx is None:
        ctx = _context(setup)
    kwargs = planner_run_kwargs(job.planner, job.stats,
                                _database(ctx) if job.planner in MATCHING_PLANNERS else None)
    scene = problem_scene(ctx["scene"], job.problem, job.heading_rad, setup.cell_m)
    result = run_headless(
        scene, ctx["graph"], budget=_budget(setup), autopilot=True,
        seconds=setup.time_limit_s, seed=job.seed,
        control_config=ControlConfig(draw_joints=False), wall_limit_s=setup.wall_limit_s,
        **kwargs,
    )
    return scene, result


Result = tuple[dict[str, Any], list[tuple[float, float, str, str]]]
"""A run's results row and its clip choices (for statistics)."""


def job_row(setup: Setup, job: Job) -> dict[str, Any]:
    """The columns of a job's row known before it runs (which problem, planner and seed)."""
    p = job.problem
    return {
        "map": Path(setup.map_path).name, "cell_m": setup.cell_m, "problem": p.line,
        "bucket": p.bucket, "start_col": p.start_col, "start_row": p.start_row,
        "goal_col": p.goal_col, "goal_row": p.goal_row, "optimal_cells": p.optimal_length,
        "optimal_m": p.optimal_length * setup.cell_m, "planner": job.planner, "seed": job.seed,
    }


def crash_row(setup: Setup, job: Job, why: str) -> Result:
    """The result of a job whose run failed unexpectedly: not reached, ``error`` saying
    ``crash: ...`` (a sweep counts these), no choices."""
    row = job_row(setup, job)
    row.update(reached=False, error=f"crash: {why}"[:500])
    return row, []


def run_job(setup: Setup, job: Job, ctx: dict[str, Any] | None = None) -> Result:
    """Run one job; returns its results row and the run's clip choices (for statistics).
    ``ctx``: as ``run_problem``. A run past ``setup.wall_limit_s`` gives a ``timeout:`` row
    (a hang, as a sweep counts it)."""
    from motiontree.control import RunTimedOut

    if ctx is None:
        ctx = _context(setup)
    row = job_row(setup, job)
    optimal_m = row["optimal_m"]
    try:
        scene, result = run_problem(setup, job, ctx)
    except InputError as exc:
        row.update(reached=False, error=str(exc))
        return row, []
    except RunTimedOut as exc:
        row.update(reached=False, wall_s=exc.limit_s, error=f"timeout: {exc}")
        return row, []
    played = _played(ctx, job.planner)
    m = problem_metrics(
        result.trajectory, result.commands, goal=scene.goal, boxes=scene.boxes,
        bounds=scene.bounds, optimal_m=optimal_m, walk_speed_mps=ctx["walk_speed"],
        crouch_clips=played["crouch"], config=setup.metrics, clipset=played["clipset"],
        contacts=played["feet"], slide_cache=played["slides"], baked=played["baked"],
    )
    s = result.summary
    row.update(m)
    row.update(
        path_length_m=s["path_length_m"], mean_tree_size=s["mean_tree_size"],
        tests_total=s["tests_total"], wall_s=s["wall_s"], error="",
    )
    return row, list(result.choices)


@dataclass
class SharedContext:
    """A context as one object: Dask scatters a plain dict value by value, under the dict's
    keys, so two maps' ``"scene"`` would overwrite each other on the workers."""

    ctx: dict[str, Any]


def run_job_guarded(setup: Setup, shared: SharedContext, job: Job) -> Result:
    """``run_job`` on a worker with a shared context: an unexpected exception becomes a crash
    row (``crash_row``) instead of failing the whole evaluation."""
    try:
        return run_job(setup, job, shared.ctx)
    except Exception as exc:  # a crash is a result to count, not a reason to stop the others
        return crash_row(setup, job, f"{type(exc).__name__}: {exc}")
