"""Every default of ``motiontree evaluate``, the planners it compares and its file columns.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from motiontree.control.config import CONTROL_DEFAULTS
from motiontree.experiments.evaluate.planners import PLANNERS
from motiontree.experiments.metrics import (
    METRICS_DEFAULTS,
    MetricsConfig,
)

STATS_PLANNERS = ("fmt3", "fmt4")  # the planners that need choice statistics
STATS_SOURCE = "fmt1"  # the planner whose runs the statistics are counted from

RESULT_COLUMNS: tuple[str, ...] = (
    "map", "cell_m", "problem", "bucket", "start_col", "start_row", "goal_col", "goal_row",
    "optimal_cells", "optimal_m", "optimal_time_s", "planner", "seed", "reached",
    "time_to_goal_s", "time_ratio", "sim_s", "forced_stops", "stops_per_min", "hold_frames",
    "collision_frames", "out_of_bounds_frames", "adherence_deg", "adherence_frames",
    "latency_median_s", "command_changes", "changes_answered", "crouch_frac", "stalled_s",
    "decision_median_s", "overshoot_median_m", "slide_cm", "slide_max_cm", "slide_transitions",
    "path_length_m", "mean_tree_size", "tests_total", "wall_s", "error",
)
SUMMARY_COLUMNS: tuple[str, ...] = (
    "planner", "problems", "reached", "success_rate", "median_time_ratio",
    "median_time_ratio_common", "common_problems", "stops_per_min", "forced_stops",
    "hold_frames", "collision_frames", "out_of_bounds_frames", "adherence_deg",
    "latency_median_s", "changes_answered_frac", "crouch_frac", "stalled_s",
    "decision_median_s", "overshoot_median_m", "slide_cm", "slide_max_cm", "slide_transitions",
    "mean_tree_size", "wall_s",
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
    # Wall-clock seconds a run may take beyond its simulated time limit before it is stopped
    # and counted as a hang (a run at these budgets runs faster than real time).
    timeout_margin_s: float = 30.0
    # Problems whose optimal time exceeds time_limit_s / time_slack are skipped.
    time_slack: float = 2.5
    workers: int = 1
    seed: int = 0
    metrics: MetricsConfig = field(default=METRICS_DEFAULTS)


EVALUATE_DEFAULTS = EvaluateConfig()
