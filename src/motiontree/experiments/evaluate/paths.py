"""One problem of an evaluation run again with its trajectories kept, to look at the paths.

Glossary:
- The problem is named by its ``.scen`` line (``results.csv``'s ``problem`` column). It is
  chosen, seeded and headed exactly as the evaluation with the same configuration did
  (``plan_evaluation``), so with a test-count budget each run repeats that evaluation's row.
- Planners: any of ``PLANNERS`` but the statistics ones (fmt3, fmt4), whose leave-one-out
  statistics need the whole evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.errors import InputError
from motiontree.experiments.evaluate.config import EVALUATE_DEFAULTS, STATS_PLANNERS, EvaluateConfig
from motiontree.experiments.evaluate.runs import Job, Setup, run_problem


@dataclass(frozen=True)
class ProblemPaths:
    """The runs of one problem: its scene and each planner's trajectory columns."""

    problem: Any  # ScenProblem
    scene: Any  # Scene with the problem's start and goal
    trajectories: dict[str, dict[str, np.ndarray]]  # planner -> TRAJECTORY_COLUMNS arrays
    summaries: dict[str, dict[str, Any]]  # planner -> run_headless summary


def problem_paths(
    map_path: str | Path,
    scen_path: str | Path,
    line: int,
    config: EvaluateConfig = EVALUATE_DEFAULTS,
) -> ProblemPaths:
    """Run ``config.planners`` on the problem of ``.scen`` line ``line`` as the evaluation with
    ``config`` chose it (see the glossary). ``InputError`` when that evaluation did not choose
    the line or a planner needs statistics."""
    from motiontree.experiments.evaluate.running import plan_evaluation

    bad = [n for n in config.planners if n in STATS_PLANNERS]
    if bad:
        raise InputError(f"{', '.join(bad)} need the whole evaluation's statistics; choose "
                         "other planners")
    plan = plan_evaluation(map_path, scen_path, config)
    lines = [p.line for p in plan.problems]
    if line not in lines:
        raise InputError(f"line {line} is not one of this evaluation's problems (they are "
                         f"{', '.join(map(str, lines))})", str(scen_path))
    k = lines.index(line)
    setup = Setup(plan.map_path, config.cell_m, config.graph, config.budget_tests,
                  config.budget_ms, config.interval_ms, config.time_limit_s, config.metrics)
    trajectories: dict[str, dict[str, np.ndarray]] = {}
    summaries: dict[str, dict[str, Any]] = {}
    scene = None
    for name in plan.planners:
        job = Job(k, plan.problems[k], plan.headings_rad[k], name, plan.seeds[k])
        scene, result = run_problem(setup, job)
        trajectories[name] = result.trajectory
        summaries[name] = result.summary
    return ProblemPaths(plan.problems[k], scene, trajectories, summaries)
