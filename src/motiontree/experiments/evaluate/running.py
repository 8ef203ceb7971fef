"""Does look-ahead help? Every planner steered by the same simulated user over benchmark maps.

Glossary:
- Axes and units: +Y up, ground y = 0, metres, seconds, radians (degrees only in the CSVs'
  ``*_deg`` columns).
- Optimal time: optimal length in metres over the walking speed, the ground speed of the
  graph's plain walk clip (``metrics.walk_speed``; 1.32 m/s for the built-in ``walk``).
- Planners (``PLANNERS``): ``canned`` (a fixed table from command to clip, no look-ahead),
  ``greedy`` (the best feasible next clip), ``fmt0`` ... ``fmt4`` (the feasible motion tree
  with exploration strategy 0-4), ``mm`` and ``mm-blind`` (motion matching with and without
  its obstacle rule); see ``planners``. ``info["planner_configs"]`` records the full
  configuration behind each name. Every planner is driven by the same frame
  loop (``run_headless``) and the same autopilot with the same seed per problem.
- Statistics for ``fmt3``/``fmt4``: per problem, ``ChoiceStats`` counted from the ``fmt1``
  runs on the other problems of the same evaluation (leave one out), on a grid of one map
  cell; the evaluated problem's own run never feeds its statistics.
- Determinism: with a test-count budget every run, and so every row, is a function of the
  inputs and the seed alone, whatever the number of worker processes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.errors import InputError
from motiontree.experiments.evaluate.config import (
    EVALUATE_DEFAULTS,
    RESULT_COLUMNS,
    STATS_PLANNERS,
    STATS_SOURCE,
    EvaluateConfig,
)
from motiontree.experiments.evaluate.executors import ClusterConfig, Executor, open_executor
from motiontree.experiments.evaluate.planners import planner_configs, shared_configs
from motiontree.experiments.evaluate.problems import (
    check_scen_fits_map,
    first_step_headings,
    parse_planners,
    select_problems,
)
from motiontree.experiments.evaluate.runs import Job, Result, Setup, run_job
from motiontree.experiments.evaluate.summary import summarise
from motiontree.experiments.metrics import (
    walk_speed,
)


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


def _run_jobs(executor: Executor, setup: Setup, shared: Any, jobs: list[Job],
              done: Callable[[], None]) -> list[Result]:
    """Results of ``jobs`` in their order, run by ``executor``."""
    tickets = {executor.submit(setup, shared, j): k for k, j in enumerate(jobs)}
    results: dict[int, Result] = {}
    for ticket, result in executor.completed():
        results[tickets[ticket]] = result
        done()
    return [results[k] for k in range(len(jobs))]


def warm_up(setup: Setup, job: Job) -> None:
    """One short run per planner kind in this process, so numba's cache is written once
    before local workers load it."""
    short = replace(setup, time_limit_s=0.5)
    for planner in ("canned", "fmt1", "mm"):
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
        return any(n in STATS_PLANNERS for n in self.planners)

    @property
    def runs(self) -> int:
        """Headless runs this plan makes (fmt1 runs for statistics included)."""
        extra = self.stats_needed and STATS_SOURCE not in self.planners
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


def plan_setup(plan: EvaluationPlan) -> Setup:
    """What every run of ``plan`` shares."""
    c = plan.config
    return Setup(plan.map_path, c.cell_m, c.graph, c.budget_tests, c.budget_ms, c.interval_ms,
                 c.time_limit_s, c.metrics, c.time_limit_s + c.timeout_margin_s)


def run_evaluation(plan: EvaluationPlan,
                   progress: Callable[[int, int], None] | None = None,
                   executor: Executor | None = None) -> Evaluation:
    """Run every planner of ``plan`` on its problems; ``progress(done, total)`` after each run.

    ``executor``: where the runs execute (``executors``); by default this process with
    ``config.workers`` 1, else a local cluster of that many processes, stopped at the end.
    fmt1 runs first (with the other planners) so that fmt3 and fmt4 get their leave-one-out
    statistics from it.
    """
    if executor is None:
        with open_executor(ClusterConfig(workers=plan.config.workers)) as ex:
            return run_evaluation(plan, progress, ex)
    config = plan.config
    setup = plan_setup(plan)
    first = [n for n in plan.planners if n not in STATS_PLANNERS]
    if plan.stats_needed and STATS_SOURCE not in first:
        first.append(STATS_SOURCE)
    second = [n for n in plan.planners if n in STATS_PLANNERS]
    total = plan.runs
    finished = 0

    def done() -> None:
        nonlocal finished
        finished += 1
        if progress is not None:
            progress(finished, total)

    def jobs_for(names: Sequence[str], stats: Callable[[int], Any]) -> list[Job]:
        return [Job(i, p, plan.headings_rad[i], n, plan.seeds[i],
                    stats(i) if n in STATS_PLANNERS else None)
                for i, p in enumerate(plan.problems) for n in names]

    if progress is not None:
        progress(0, total)
    jobs1 = jobs_for(first, lambda i: None)
    if executor.warm_cache and len(jobs1) > 1:
        warm_up(setup, jobs1[0])
    shared = executor.share(setup)
    out1 = _run_jobs(executor, setup, shared, jobs1, done)
    choices = {j.index: ch for j, (_, ch) in zip(jobs1, out1, strict=True)
               if j.planner == STATS_SOURCE}
    out2: list[Result] = []
    jobs2: list[Job] = []
    if second:
        from motiontree.scene.formats import read_movingai_map

        bounds = read_movingai_map(plan.map_path, config.cell_m).bounds.tolist()
        jobs2 = jobs_for(second, lambda i: _leave_one_out_stats(
            choices, i, plan.clip_names, bounds, config.cell_m))
        out2 = _run_jobs(executor, setup, shared, jobs2, done)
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
        "planner_configs": planner_configs(plan.planners),
        "shared_configs": shared_configs(),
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
