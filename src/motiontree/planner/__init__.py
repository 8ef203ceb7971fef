"""The planner: the feasible motion tree, its budgets, strategies and choice statistics."""

from motiontree.planner.budget import Budget, Deadline, TestBudget
from motiontree.planner.config import PlannerConfig
from motiontree.planner.fmt import (
    BYTES_PER_NODE,
    GrowReport,
    GrowStop,
    Planner,
    Selection,
    SelectStatus,
    TreeCopy,
    TreeSnapshot,
)
from motiontree.planner.protocol import InterruptingPlanner, MotionPlanner, TimedPlanner
from motiontree.planner.stats import ChoiceStats
from motiontree.planner.strategies import (
    DEFAULT_STRATEGY,
    STRATEGIES,
    Strategy,
    get_strategy,
)

__all__ = [
    "BYTES_PER_NODE",
    "DEFAULT_STRATEGY",
    "STRATEGIES",
    "Budget",
    "ChoiceStats",
    "Deadline",
    "GrowReport",
    "GrowStop",
    "InterruptingPlanner",
    "MotionPlanner",
    "Planner",
    "PlannerConfig",
    "SelectStatus",
    "Selection",
    "Strategy",
    "TestBudget",
    "TimedPlanner",
    "TreeCopy",
    "TreeSnapshot",
    "get_strategy",
]
