"""Does look-ahead help? Every planner steered by the same simulated user over benchmark maps.

Glossary:
- Axes and units: +Y up, ground y = 0, metres, seconds, radians (degrees only in the CSVs'
  ``*_deg`` columns). A Moving AI cell ``(col, row)`` is the ground square ``[col c, (col + 1)
  c) x [row c, (row + 1) c)`` for the cell size ``c`` (``cell_m``), as ``read_movingai_map``.
- Problem: one ``.scen`` line: start and goal cells and the optimal octile path length in
  cells (times ``cell_m``: metres). The avatar starts at the start cell's centre facing along
  the first step of an optimal grid path, and reaches the goal when its root enters the circle
  of half a cell around the goal cell's centre.
- Optimal time: optimal length in metres over the walking speed, the ground speed of the
  graph's plain walk clip (``metrics.walk_speed``; 1.32 m/s for the built-in ``walk``).
- Planners (``PLANNERS``): ``canned`` (a fixed table from command to clip, no look-ahead),
  ``greedy`` (the best feasible next clip), ``fmt0`` ... ``fmt4`` (the feasible motion tree
  with exploration strategy 0-4); see ``baselines``. Every planner is driven by the same frame
  loop (``run_headless``) and the same autopilot with the same seed per problem.
- Statistics for ``fmt3``/``fmt4``: per problem, ``ChoiceStats`` counted from the ``fmt1``
  runs on the other problems of the same evaluation (leave one out), on a grid of one map
  cell; the evaluated problem's own run never feeds its statistics.
- Problem choice: problems whose optimal time exceeds ``time_limit_s / time_slack`` are
  skipped (they could not be finished at a realistic pace); of the rest, ``problems`` are
  taken evenly over the buckets (several per bucket round-robin when there are fewer buckets
  than problems), one drawn with the seed inside each bucket.
- Determinism: with a test-count budget every run, and so every row, is a function of the
  inputs and the seed alone, whatever the number of worker processes.
"""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from motiontree.control.config import CONTROL_DEFAULTS
from motiontree.errors import InputError
from motiontree.experiments.baselines import greedy_config, make_canned
from motiontree.experiments.metrics import (
    METRICS_DEFAULTS,
    MetricsConfig,
    crouch_clip_names,
    problem_metrics,
    walk_speed,
)

PLANNERS: tuple[str, ...] = ("canned", "greedy", "fmt0", "fmt1", "fmt2", "fmt3", "fmt4")
_STATS_PLANNERS = ("fmt3", "fmt4")
_STATS_SOURCE = "fmt1"

RESULT_COLUMNS: tuple[str, ...] = (
    "map", "cell_m", "problem", "bucket", "start_col", "start_row", "goal_col", "goal_row",
    "optimal_cells", "optimal_m", "optimal_time_s", "planner", "seed", "reached",
    "time_to_goal_s", "time_ratio", "sim_s", "forced_stops", "stops_per_min", "hold_frames",
    "collision_frames", "out_of_bounds_frames", "adherence_deg", "adherence_frames",
    "latency_median_s", "command_changes", "changes_answered", "crouch_frac",
    "path_length_m", "mean_tree_size", "tests_total", "wall_s", "error",
)
SUMMARY_COLUMNS: tuple[str, ...] = (
    "planner", "problems", "reached", "success_rate", "median_time_ratio",
    "median_time_ratio_common", "common_problems", "stops_per_min", "forced_stops",
    "hold_frames", "collision_frames", "out_of_bounds_frames", "adherence_deg",
    "latency_median_s", "changes_answered_frac", "crouch_frac", "mean_tree_size", "wall_s",
)
OUTPUT_FILES = ("results.csv", "summary.csv", "evaluation.json", "success.png",
                "time_ratio.png")


@dataclass(frozen=True)
class EvaluateConfig:
    """Every default of ``motiontree evaluate``."""

    # A Moving AI map draws a doorway or maze corridor as one cell; at 2.5 m it fits a walking
    # person with room for the graph's walking turns (the built-in 90 degree walking turn
    # shifts 1.6 m sideways). See docs/EVALUATION.md for the 2.0 m comparison.
    cell_m: float = 2.5
    problems: int = 20
    planners: tuple[str, ...] = PLANNERS
    graph: str = "builtin:default"
    # Tests per frame; None with budget_ms None: the frame's spare time.
    budget_tests: int | None = CONTROL_DEFAULTS.tests_per_frame
    budget_ms: float | None = None
    interval_ms: float = CONTROL_DEFAULTS.interval_s * 1e3
    time_limit_s: float = 90.0
    # Problems whose optimal time exceeds time_limit_s / time_slack are skipped.
    time_slack: float = 2.5
    workers: int = 1
    seed: int = 0
    metrics: MetricsConfig = field(default=METRICS_DEFAULTS)


EVALUATE_DEFAULTS = EvaluateConfig()


# --------------------------------------------------------------------------- inputs


def parse_planners(text: str | Sequence[str]) -> tuple[str, ...]:
    """Planner names from ``"canned,greedy,fmt1"`` (or a sequence); ``InputError`` for an
    unknown or repeated one."""
    names = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    names = [s for s in names if s]
    if not names:
        raise InputError(f"no planner given (choose from {', '.join(PLANNERS)})")
    for n in names:
        if n not in PLANNERS:
            raise InputError(f"unknown planner {n!r} (choose from {', '.join(PLANNERS)})")
    if len(set(names)) != len(names):
        raise InputError(f"a planner is named twice in {','.join(names)}")
    return tuple(names)


def check_scen_fits_map(problems: Sequence[Any], grid: Any, scen_path: str) -> None:
    """``InputError`` when a problem is for another map size or starts or ends on a wall."""
    for p in problems:
        if (p.width, p.height) != (grid.width, grid.height):
            raise InputError(f"this problem is for a {p.width} x {p.height} map, but the map is "
                             f"{grid.width} x {grid.height}", scen_path, p.line)
        for label, c, r in (("start", p.start_col, p.start_row), ("goal", p.goal_col, p.goal_row)):
            if not grid.is_free(c, r):
                raise InputError(f"the {label} cell ({c}, {r}) is blocked in the map", scen_path,
                                 p.line)


def select_problems(
    problems: Sequence[Any],
    *,
    count: int | None,
    bucket: int | None,
    cell_m: float,
    walk_speed_mps: float,
    time_limit_s: float,
    time_slack: float,
    seed: int,
) -> tuple[list[Any], int]:
    """The problems to evaluate and how many were skipped as too long (see the glossary).

    ``bucket``: only that bucket's problems (all of them, or ``count`` of them). ``count``
    ``None`` with a bucket means all.
    """
    longest_s = time_limit_s / time_slack
    pool = [p for p in problems if bucket is None or p.bucket == bucket]
    ok = [p for p in pool if p.optimal_length * cell_m / walk_speed_mps <= longest_s + 1e-9]
    skipped = len(pool) - len(ok)
    if count is None:
        return ok, skipped
    if count <= 0 or not ok:
        return [], skipped
    rng = np.random.default_rng(seed)
    by_bucket: dict[int, list[Any]] = {}
    for p in ok:
        by_bucket.setdefault(p.bucket, []).append(p)
    for members in by_bucket.values():
        rng.shuffle(members)  # type: ignore[arg-type]
    keys = sorted(by_bucket)
    chosen: list[Any] = []
    rounds = 0
    while len(chosen) < min(count, len(ok)):
        left = [b for b in keys if len(by_bucket[b]) > rounds]
        need = min(count, len(ok)) - len(chosen)
        if len(left) > need:
            # Evenly spaced over the buckets still holding problems, ends included.
            idx = np.unique(np.round(np.linspace(0, len(left) - 1, need)).astype(int))
            left = [left[i] for i in idx]
        chosen.extend(by_bucket[b][rounds] for b in left)
        rounds += 1
    chosen.sort(key=lambda p: (p.bucket, p.line))
    return chosen, skipped


def _grid_graph(blocked: np.ndarray) -> sparse.csr_matrix:
    """Octile step costs between free cells (straight 1, diagonal sqrt 2, no corner cutting)
    as a sparse ``(H W, H W)`` matrix; cell ``(row, col)`` is node ``row W + col``."""
    h, w = blocked.shape
    free = ~blocked
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    costs: list[np.ndarray] = []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = free[r0:r1, c0:c1]
        b = free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ok = a & b
        if dr and dc:
            ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        rr, cc = np.nonzero(ok)
        src = (rr + r0) * w + (cc + c0)
        dst = (rr + r0 + dr) * w + (cc + c0 + dc)
        cost = math.sqrt(2.0) if dr and dc else 1.0
        rows += [src, dst]
        cols += [dst, src]
        costs += [np.full(len(src), cost), np.full(len(src), cost)]
    n = h * w
    return sparse.csr_matrix((np.concatenate(costs), (np.concatenate(rows),
                              np.concatenate(cols))), shape=(n, n))


def first_step_headings(grid: Any, problems: Sequence[Any]) -> list[float]:
    """Per problem, the heading (radians) of the first step of an optimal octile grid path from
    start to goal; ties go to the step closest to the straight line to the goal. A problem whose
    start is its goal faces +Z."""
    if not problems:
        return []
    blocked = np.asarray(grid.blocked, dtype=bool)
    h, w = blocked.shape
    graph = _grid_graph(blocked)
    goals = sorted({p.goal_row * w + p.goal_col for p in problems})
    dist = csgraph.dijkstra(graph, directed=False, indices=goals)
    row_of = {g: i for i, g in enumerate(goals)}
    out = []
    for p in problems:
        d = dist[row_of[p.goal_row * w + p.goal_col]]
        sr, sc = p.start_row, p.start_col
        if (sr, sc) == (p.goal_row, p.goal_col) or not np.isfinite(d[sr * w + sc]):
            out.append(math.atan2(p.goal_col - sc, p.goal_row - sr) if (sr, sc) != (
                p.goal_row, p.goal_col) else 0.0)
            continue
        straight = math.atan2(p.goal_col - sc, p.goal_row - sr)
        best: tuple[float, float, float] | None = None
        nbr = graph.getrow(sr * w + sc)
        for node, cost in zip(nbr.indices.tolist(), nbr.data.tolist(), strict=True):
            total = cost + d[node]
            r, c = divmod(node, w)
            heading = math.atan2(c - sc, r - sr)
            off = abs(math.remainder(heading - straight, 2.0 * math.pi))
            key = (round(total, 6), off, heading)
            if best is None or key < best:
                best = key
        out.append(best[2] if best is not None else straight)
    return out


# --------------------------------------------------------------------------- one run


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
class _Setup:
    """What every run of one evaluation shares; sent once to each worker."""

    map_path: str
    cell_m: float
    graph: str
    budget_tests: int | None
    budget_ms: float | None
    interval_ms: float
    time_limit_s: float
    metrics: MetricsConfig


_CONTEXT: dict[str, Any] = {}


def _context(setup: _Setup) -> dict[str, Any]:
    """The scene, grid, graph and per-graph facts, built once per process."""
    key = (setup.map_path, setup.cell_m, setup.graph)
    if _CONTEXT.get("key") != key:
        from motiontree.graph import load_graph
        from motiontree.scene.formats import read_movingai_grid, read_movingai_map

        graph = load_graph(setup.graph)
        speed, walk_clip = walk_speed(graph.clipset)
        _CONTEXT.clear()
        _CONTEXT.update(
            key=key,
            scene=read_movingai_map(setup.map_path, setup.cell_m),
            grid=read_movingai_grid(setup.map_path),
            graph=graph,
            walk_speed=speed,
            walk_clip=walk_clip,
            crouch=crouch_clip_names(graph.clipset),
        )
    return _CONTEXT


def _init_worker(setup: _Setup) -> None:
    _context(setup)


def problem_scene(base: Any, problem: Any, heading_rad: float, cell_m: float) -> Any:
    """The map's scene with the avatar at the problem's start facing ``heading_rad`` and the
    goal circle (half a cell) at its goal; validated."""
    from motiontree.scene.formats import problem_start_goal
    from motiontree.scene.model import check_scene

    start, goal = problem_start_goal(problem, cell_m)
    start[2] = heading_rad
    return check_scene(base.with_start_goal(start, goal))


def _budget(setup: _Setup) -> Any:
    from motiontree.control import BudgetSpec

    return BudgetSpec(
        interval_s=setup.interval_ms / 1e3,
        tests=setup.budget_tests,
        budget_s=None if setup.budget_ms is None else setup.budget_ms / 1e3,
    )


def run_job(setup: _Setup, job: Job) -> tuple[dict[str, Any], list[tuple[float, float, str, str]]]:
    """Run one job; returns its results row and the run's clip choices (for statistics)."""
    from motiontree.control import ControlConfig, run_headless
    from motiontree.planner import PlannerConfig

    ctx = _context(setup)
    p = job.problem
    optimal_m = p.optimal_length * setup.cell_m
    row: dict[str, Any] = {
        "map": Path(setup.map_path).name, "cell_m": setup.cell_m, "problem": p.line,
        "bucket": p.bucket, "start_col": p.start_col, "start_row": p.start_row,
        "goal_col": p.goal_col, "goal_row": p.goal_row, "optimal_cells": p.optimal_length,
        "optimal_m": optimal_m, "planner": job.planner, "seed": job.seed,
    }
    kwargs: dict[str, Any] = {}
    if job.planner == "canned":
        kwargs["planner_factory"] = make_canned
    elif job.planner == "greedy":
        kwargs.update(strategy=1, planner_config=greedy_config(PlannerConfig()))
    else:
        kwargs.update(strategy=int(job.planner.removeprefix("fmt")), stats=job.stats)
    try:
        scene = problem_scene(ctx["scene"], p, job.heading_rad, setup.cell_m)
        result = run_headless(
            scene, ctx["graph"], budget=_budget(setup), autopilot=True,
            seconds=setup.time_limit_s, seed=job.seed,
            control_config=ControlConfig(draw_joints=False), **kwargs,
        )
    except InputError as exc:
        row.update(reached=False, error=str(exc))
        return row, []
    m = problem_metrics(
        result.trajectory, result.commands, goal=scene.goal, boxes=scene.boxes,
        bounds=scene.bounds, optimal_m=optimal_m, walk_speed_mps=ctx["walk_speed"],
        crouch_clips=ctx["crouch"], config=setup.metrics,
    )
    s = result.summary
    row.update(m)
    row.update(
        path_length_m=s["path_length_m"], mean_tree_size=s["mean_tree_size"],
        tests_total=s["tests_total"], wall_s=s["wall_s"], error="",
    )
    return row, list(result.choices)


# --------------------------------------------------------------------------- evaluation


@dataclass(frozen=True)
class Evaluation:
    """Everything an evaluation produced."""

    rows: list[dict[str, Any]]  # RESULT_COLUMNS, one per problem and planner
    summary: list[dict[str, Any]]  # SUMMARY_COLUMNS, one per planner
    info: dict[str, Any]  # what was run: inputs, walking speed, problems, skipped


def _leave_one_out_stats(
    choices: dict[int, list[tuple[float, float, str, str]]], index: int, clip_names: Sequence[str],
    bounds: Sequence[float], cell_m: float,
) -> Any:
    from motiontree.planner import ChoiceStats

    records = [c for i, cs in sorted(choices.items()) if i != index for c in cs]
    return ChoiceStats.from_choices(records, clip_names, bounds, cell_m=cell_m)


def _run_jobs(setup: _Setup, jobs: list[Job], workers: int,
              done: Callable[[], None]) -> list[tuple[dict[str, Any], list[Any]]]:
    """Results of ``jobs`` in their order, over ``workers`` processes (1: in this process)."""
    if workers <= 1 or len(jobs) <= 1:
        out = []
        for j in jobs:
            out.append(run_job(setup, j))
            done()
        return out
    results: dict[int, tuple[dict[str, Any], list[Any]]] = {}
    # Spawned workers start clean (no inherited threads); numba loads its cached kernels.
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(setup,)) as pool:
        pending: dict[Future[Any], int] = {pool.submit(run_job, setup, j): k
                                           for k, j in enumerate(jobs)}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                results[pending.pop(f)] = f.result()
                done()
    return [results[k] for k in range(len(jobs))]


def _warm_up(setup: _Setup, job: Job) -> None:
    """One short run per planner kind in this process, so numba's cache is written once
    before the workers load it."""
    short = replace(setup, time_limit_s=0.5)
    for planner in ("canned", "fmt1"):
        run_job(short, replace(job, planner=planner))


@dataclass(frozen=True)
class EvaluationPlan:
    """The problems an evaluation will run, chosen and checked before anything runs."""

    map_path: str
    scen_path: str
    config: EvaluateConfig
    planners: tuple[str, ...]
    bucket: int | None
    count: int | None
    problems: list[Any]  # ScenProblem, in evaluation order
    headings_rad: list[float]  # start heading per problem
    seeds: list[int]  # autopilot seed per problem
    skipped: int  # problems left out as too long
    walk_speed_mps: float
    walk_clip: str
    clip_names: tuple[str, ...]

    @property
    def stats_needed(self) -> bool:
        return any(n in _STATS_PLANNERS for n in self.planners)

    @property
    def runs(self) -> int:
        """Headless runs this plan makes (fmt1 runs for statistics included)."""
        extra = self.stats_needed and _STATS_SOURCE not in self.planners
        return len(self.problems) * (len(self.planners) + int(extra))


def plan_evaluation(
    map_path: str | Path,
    scen_path: str | Path,
    config: EvaluateConfig = EVALUATE_DEFAULTS,
    *,
    bucket: int | None = None,
    count: int | None = None,
) -> EvaluationPlan:
    """Read and check the inputs and choose the problems (see the glossary); nothing runs.

    ``count`` (default ``config.problems``; with ``bucket``, default all of that bucket) and
    ``bucket`` choose the problems. ``InputError`` for unreadable inputs, a scenario of another
    map, an empty bucket or no problem short enough for the time limit.
    """
    from motiontree.graph import load_graph
    from motiontree.scene.formats import read_movingai_grid, read_scen

    planners = parse_planners(config.planners)
    for label, v in (("cell size", config.cell_m), ("time limit", config.time_limit_s),
                     ("time slack", config.time_slack)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"the {label} must be a positive number, got {v}")
    grid = read_movingai_grid(map_path)
    problems = read_scen(scen_path)
    if not problems:
        raise InputError("the scenario file has no problems", str(scen_path))
    check_scen_fits_map(problems, grid, str(scen_path))
    graph = load_graph(config.graph)
    speed, walk_clip = walk_speed(graph.clipset)
    if count is None and bucket is None:
        count = config.problems
    if bucket is not None and not any(p.bucket == bucket for p in problems):
        have = sorted({p.bucket for p in problems})
        raise InputError(f"no problem in bucket {bucket} (buckets {have[0]}-{have[-1]})",
                         str(scen_path))
    chosen, skipped = select_problems(
        problems, count=count, bucket=bucket, cell_m=config.cell_m, walk_speed_mps=speed,
        time_limit_s=config.time_limit_s, time_slack=config.time_slack, seed=config.seed,
    )
    if not chosen:
        raise InputError(
            f"no problem is short enough: every candidate's optimal time exceeds "
            f"{config.time_limit_s / config.time_slack:.1f} s (the time limit "
            f"{config.time_limit_s:g} s / {config.time_slack:g}); raise --time-limit or use "
            "a smaller --cell", str(scen_path))
    seeds = [int(np.random.SeedSequence([config.seed, p.line]).generate_state(1)[0] >> 1)
             for p in chosen]
    return EvaluationPlan(
        str(map_path), str(scen_path), config, planners, bucket, count, chosen,
        first_step_headings(grid, chosen), seeds, skipped, speed, walk_clip,
        tuple(graph.clipset.names),
    )


def run_evaluation(plan: EvaluationPlan,
                   progress: Callable[[int, int], None] | None = None) -> Evaluation:
    """Run every planner of ``plan`` on its problems; ``progress(done, total)`` after each run.

    fmt1 runs first (with the other planners) so that fmt3 and fmt4 get their leave-one-out
    statistics from it.
    """
    config = plan.config
    setup = _Setup(plan.map_path, config.cell_m, config.graph, config.budget_tests,
                   config.budget_ms, config.interval_ms, config.time_limit_s, config.metrics)
    first = [n for n in plan.planners if n not in _STATS_PLANNERS]
    if plan.stats_needed and _STATS_SOURCE not in first:
        first.append(_STATS_SOURCE)
    second = [n for n in plan.planners if n in _STATS_PLANNERS]
    total = plan.runs
    finished = 0

    def done() -> None:
        nonlocal finished
        finished += 1
        if progress is not None:
            progress(finished, total)

    def jobs_for(names: Sequence[str], stats: Callable[[int], Any]) -> list[Job]:
        return [Job(i, p, plan.headings_rad[i], n, plan.seeds[i],
                    stats(i) if n in _STATS_PLANNERS else None)
                for i, p in enumerate(plan.problems) for n in names]

    if progress is not None:
        progress(0, total)
    jobs1 = jobs_for(first, lambda i: None)
    if config.workers > 1 and len(jobs1) > 1:
        _warm_up(setup, jobs1[0])
    out1 = _run_jobs(setup, jobs1, config.workers, done)
    choices = {j.index: ch for j, (_, ch) in zip(jobs1, out1, strict=True)
               if j.planner == _STATS_SOURCE}
    out2: list[tuple[dict[str, Any], list[Any]]] = []
    jobs2: list[Job] = []
    if second:
        from motiontree.scene.formats import read_movingai_map

        bounds = read_movingai_map(plan.map_path, config.cell_m).bounds.tolist()
        jobs2 = jobs_for(second, lambda i: _leave_one_out_stats(
            choices, i, plan.clip_names, bounds, config.cell_m))
        out2 = _run_jobs(setup, jobs2, config.workers, done)
    order = {n: k for k, n in enumerate(plan.planners)}
    rows = [r for j, (r, _) in zip(jobs1 + jobs2, out1 + out2, strict=True)
            if j.planner in order]
    position = {p.line: k for k, p in enumerate(plan.problems)}
    rows.sort(key=lambda r: (position[r["problem"]], order[r["planner"]]))
    rows = [{c: r.get(c, "" if c == "error" else math.nan) for c in RESULT_COLUMNS}
            for r in rows]
    n = len(plan.problems)
    info = {
        "map": plan.map_path,
        "scen": plan.scen_path,
        "config": _config_dict(config),
        "bucket": plan.bucket,
        "count": plan.count,
        "walk_speed_mps": plan.walk_speed_mps,
        "walk_clip": plan.walk_clip,
        "problems": [p.line for p in plan.problems],
        "skipped_too_long": plan.skipped,
        "longest_optimal_time_s": config.time_limit_s / config.time_slack,
        "stats": ("fmt3/fmt4: ChoiceStats per problem from the fmt1 runs on the other "
                  f"{n - 1} evaluated problems, {config.cell_m:g} m cells"
                  if plan.stats_needed else None),
        "deterministic": config.budget_tests is not None,
    }
    return Evaluation(rows, summarise(rows, plan.planners), info)


def evaluate(
    map_path: str | Path,
    scen_path: str | Path,
    config: EvaluateConfig = EVALUATE_DEFAULTS,
    *,
    bucket: int | None = None,
    count: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Evaluation:
    """``plan_evaluation`` then ``run_evaluation``: evaluate ``config.planners`` on problems of
    ``scen_path`` over the map ``map_path``."""
    return run_evaluation(plan_evaluation(map_path, scen_path, config, bucket=bucket,
                                          count=count), progress)


def _config_dict(config: EvaluateConfig) -> dict[str, Any]:
    d = asdict(config)
    d["planners"] = list(config.planners)
    return d


# --------------------------------------------------------------------------- summaries


def _f(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _b(v: Any) -> bool:
    return v is True or str(v).strip().lower() in ("true", "1", "yes")


def _finite(rows: Sequence[dict[str, Any]], col: str) -> list[float]:
    """The finite values of column ``col``."""
    return [v for v in (_f(r[col]) for r in rows) if math.isfinite(v)]


def _median(v: Sequence[float]) -> float:
    return float(np.median(v)) if len(v) else math.nan


def summarise(rows: Sequence[dict[str, Any]],
              planners: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """One summary row per planner (``SUMMARY_COLUMNS``) from results rows (as written or as
    read back from ``results.csv``).

    Success rate: reached / problems. Median time ratio over the reached problems, and over the
    problems every planner reached (``_common``). Stops per minute: all forced stops over all
    simulated minutes. Adherence: mean over all counted frames. Latency: median of the
    per-problem medians. Crouch use: weighted by simulated time.
    """
    names = list(planners) if planners else list(dict.fromkeys(r["planner"] for r in rows))
    reached_by: dict[str, set[Any]] = {n: set() for n in names}
    for r in rows:
        if r["planner"] in reached_by and _b(r["reached"]):
            reached_by[r["planner"]].add(r["problem"])
    common = set.intersection(*reached_by.values()) if reached_by else set()
    out = []
    for n in names:
        mine = [r for r in rows if r["planner"] == n]
        if not mine:
            continue
        reached = [r for r in mine if _b(r["reached"])]
        sim_s = sum(_finite(mine, "sim_s"))
        stops = int(sum(_finite(mine, "forced_stops")))
        adh = [(_f(r["adherence_deg"]), _f(r["adherence_frames"])) for r in mine]
        adh = [(a, k) for a, k in adh if math.isfinite(a) and k > 0]
        changes = sum(_finite(mine, "command_changes"))
        answered = sum(_finite(mine, "changes_answered"))
        crouch = [(_f(r["crouch_frac"]), _f(r["sim_s"])) for r in mine]
        crouch = [(c, t) for c, t in crouch if math.isfinite(c) and math.isfinite(t)]
        crouch_t = sum(t for _, t in crouch)
        tree = _finite(mine, "mean_tree_size")
        out.append({
            "planner": n,
            "problems": len(mine),
            "reached": len(reached),
            "success_rate": len(reached) / len(mine),
            "median_time_ratio": _median(_finite(reached, "time_ratio")),
            "median_time_ratio_common": _median(
                _finite([r for r in reached if r["problem"] in common], "time_ratio")),
            "common_problems": len(common),
            "stops_per_min": stops / (sim_s / 60.0) if sim_s > 0 else 0.0,
            "forced_stops": stops,
            "hold_frames": int(sum(_finite(mine, "hold_frames"))),
            "collision_frames": int(sum(_finite(mine, "collision_frames"))),
            "out_of_bounds_frames": int(sum(_finite(mine, "out_of_bounds_frames"))),
            "adherence_deg": (sum(a * k for a, k in adh) / sum(k for _, k in adh)
                              if adh else math.nan),
            "latency_median_s": _median(_finite(mine, "latency_median_s")),
            "changes_answered_frac": answered / changes if changes else math.nan,
            "crouch_frac": sum(c * t for c, t in crouch) / crouch_t if crouch_t > 0 else 0.0,
            "mean_tree_size": float(np.mean(tree)) if tree else math.nan,
            "wall_s": sum(_finite(mine, "wall_s")),
        })
    return out


# --------------------------------------------------------------------------- files


def check_output_dir(out_dir: str | Path, force: bool = False) -> Path:
    """``out_dir`` if the evaluation may write there, else ``InputError`` (a file, or earlier
    results without ``force``)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("is not a folder", str(out))
    existing = [n for n in OUTPUT_FILES if (out / n).exists()]
    if existing and not force:
        raise InputError(f"already holds {', '.join(existing)}; use --force to replace them",
                         str(out))
    return out


def _cell(v: Any) -> Any:
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        return "" if not math.isfinite(float(v)) else repr(float(v))
    return v


def write_csv(path: str | Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> None:
    """Rows as CSV with the given columns; non-finite floats are empty fields."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell(r.get(c, "")) for c in columns])


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """Rows of a CSV written by ``write_csv`` (values as text); ``InputError`` if unreadable."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", str(path)) from None


def read_results(path: str | Path) -> list[dict[str, str]]:
    """A ``results.csv``; ``InputError`` naming a missing column."""
    rows = read_csv(path)
    if rows:
        missing = [c for c in ("planner", "problem", "reached", "time_ratio") if c not in rows[0]]
        if missing:
            raise InputError(f"not an evaluation results file (missing {', '.join(missing)})",
                             str(path), 1)
    return rows


def write_evaluation(result: Evaluation, out_dir: str | Path, force: bool = False,
                     plots: bool = True) -> list[Path]:
    """Write results.csv, summary.csv, evaluation.json and (with ``plots``) the two plots."""
    out = check_output_dir(out_dir, force)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "results.csv", out / "summary.csv", out / "evaluation.json"]
    write_csv(paths[0], result.rows, RESULT_COLUMNS)
    write_csv(paths[1], result.summary, SUMMARY_COLUMNS)
    paths[2].write_text(json.dumps(result.info, indent=2) + "\n", encoding="utf-8")
    if plots:
        from motiontree.experiments.evaluate_plots import plot_evaluation

        paths += plot_evaluation(paths[0], out)
    return paths
