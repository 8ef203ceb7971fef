"""The planner's budget for one frame: the spare time of the frame, or a fixed test count.

Glossary:
- Frame interval: seconds between frames at the user's minimal frame rate (at least
  ``ControlConfig.min_fps``, 15 fps: the interval is at most 1/15 s = 66.7 ms).
- Other work: seconds the frame spent on everything but the planner (rendering, input,
  playback). The spare time is ``interval - other work``, never below zero.
- A ``TestBudget(n)`` grants ``n`` feasibility tests whatever the clock says: runs with it are
  deterministic and replay bit for bit. A ``Deadline(s)`` grants ``s`` seconds of wall clock:
  runs with it depend on the machine and its load.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from motiontree.control.config import CONTROL_DEFAULTS
from motiontree.planner import Budget, Deadline, TestBudget


def check_interval(interval_s: float, min_fps: float = CONTROL_DEFAULTS.min_fps) -> float:
    """``interval_s`` if it is a positive frame interval no longer than ``1 / min_fps``.

    Raises ``ValueError`` otherwise.
    """
    if not (math.isfinite(interval_s) and interval_s > 0.0):
        raise ValueError(f"the frame interval must be a positive time, got {interval_s} s")
    if interval_s > 1.0 / min_fps + 1e-12:
        raise ValueError(
            f"a frame interval of {interval_s * 1e3:.1f} ms is below {min_fps:g} fps; "
            f"the interval may be at most {1e3 / min_fps:.1f} ms"
        )
    return interval_s


def frame_budget(
    interval_s: float,
    other_work_s: float,
    *,
    tests: int | None = None,
    budget_s: float | None = None,
    min_fps: float = CONTROL_DEFAULTS.min_fps,
    min_spare_s: float = CONTROL_DEFAULTS.min_spare_s,
    clock: Callable[[], float] = time.perf_counter,
) -> Budget:
    """The planner's budget for one frame.

    ``tests``: a ``TestBudget`` of that many tests. Otherwise a ``Deadline`` of ``budget_s``
    seconds when given, else of the spare time ``interval_s - other_work_s``, at least
    ``min_spare_s`` (``ControlConfig``).
    ``clock`` is the deadline's clock. ``ValueError`` for an interval slower than ``min_fps``,
    or for both ``tests`` and ``budget_s``.
    """
    check_interval(interval_s, min_fps)
    if tests is not None and budget_s is not None:
        raise ValueError("give a test count or a time budget, not both")
    if tests is not None:
        return TestBudget(int(tests))
    if budget_s is not None:
        return Deadline(max(0.0, float(budget_s)), clock=clock)
    return Deadline(max(min_spare_s, float(interval_s - other_work_s)), clock=clock)


@dataclass(frozen=True)
class BudgetSpec:
    """How a headless run sizes each frame's budget.

    ``interval_s``: the frame interval (also the time step). ``render_s``: simulated render
    cost counted as the frame's other work. ``tests``: a fixed test count per frame.
    ``budget_s``: a fixed time budget per frame. With neither, each frame gets its spare time:
    ``interval - render - the measured time of the frame's other work``.
    """

    interval_s: float = CONTROL_DEFAULTS.interval_s
    render_s: float = 0.0
    tests: int | None = None
    budget_s: float | None = None

    def __post_init__(self) -> None:
        check_interval(self.interval_s)
        if not (math.isfinite(self.render_s) and self.render_s >= 0.0):
            raise ValueError(f"render cost must be >= 0 seconds, got {self.render_s}")
        if self.render_s >= self.interval_s:
            raise ValueError(
                f"a render cost of {self.render_s * 1e3:.1f} ms leaves no time in a "
                f"{self.interval_s * 1e3:.1f} ms frame"
            )
        if self.tests is not None and self.budget_s is not None:
            raise ValueError("give a test count or a time budget, not both")
        if self.tests is not None and self.tests < 0:
            raise ValueError(f"a test budget cannot be negative: {self.tests}")
        if self.budget_s is not None and not (math.isfinite(self.budget_s) and self.budget_s >= 0):
            raise ValueError(f"a time budget must be >= 0 seconds, got {self.budget_s}")

    @property
    def deterministic(self) -> bool:
        """True for a test-count budget: the run replays bit for bit."""
        return self.tests is not None

    @property
    def kind(self) -> str:
        if self.tests is not None:
            return "tests"
        return "fixed_time" if self.budget_s is not None else "spare_time"

    def budget(self, measured_other_s: float = 0.0,
               clock: Callable[[], float] = time.perf_counter) -> Budget:
        """This frame's budget, given the frame's measured other work (seconds)."""
        return frame_budget(
            self.interval_s,
            self.render_s + measured_other_s,
            tests=self.tests,
            budget_s=self.budget_s,
            clock=clock,
        )

    def describe(self) -> dict[str, Any]:
        """Plain data for summaries: kind, interval_ms, render_ms, tests, budget_ms."""
        return {
            "kind": self.kind,
            "interval_ms": self.interval_s * 1e3,
            "render_ms": self.render_s * 1e3,
            "tests": self.tests,
            "budget_ms": None if self.budget_s is None else self.budget_s * 1e3,
            "deterministic": self.deterministic,
        }
