"""Budgets: how much growth one frame may do, passed in by the caller (never a global).

Two kinds, both immutable values:
- ``TestBudget(n)``: at most ``n`` feasibility tests (one test = one clip at one pose). The
  tree then depends on nothing but its inputs, so runs replay bit for bit.
- ``Deadline(seconds, clock)``: wall-clock time from the moment growth starts (the frame
  loop, ``Controller.step``, hands growth what is left of the frame's deadline). ``clock`` is
  any function returning seconds (``time.perf_counter`` by default) so tests can inject a
  fake one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass(frozen=True)
class TestBudget:
    """At most ``tests`` feasibility tests; an expansion is never split, so the last one may
    pass the count by less than one batch (the successors of one node)."""

    __test__ = False  # not a pytest test class despite the name

    tests: int

    def __post_init__(self) -> None:
        if self.tests < 0:
            raise ValueError(f"a test budget cannot be negative: {self.tests}")


@dataclass(frozen=True)
class Deadline:
    """Grow for at most ``seconds`` of ``clock`` time from the start of ``grow``."""

    seconds: float
    clock: Callable[[], float] = field(default=time.perf_counter, compare=False)


Budget = TestBudget | Deadline
