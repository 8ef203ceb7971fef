"""Sharing one frame's spare time among a crowd's trees.

Glossary:
- Urgency of an avatar: ``(seconds until its root clip ends, tree size, index)``, smallest
  first. An avatar whose clip ends soonest must choose soonest, and a thin tree has the least
  to choose from; the index makes the order total (ties go to the lower index).
- Order: the avatars step in urgency order every frame. It is also the yielding order: an
  avatar that steps earlier commits first, and later ones must respect its commitment.
- Test budget ``B`` per frame (deterministic): every avatar gets ``B // N`` tests, and the
  ``B % N`` most urgent one more.
- Time budget ``S`` seconds per frame: each avatar in turn gets an equal share of what is left,
  ``(S - time used so far) / avatars still to step``; time one avatar leaves unused (an empty
  tree, a full one) goes to the avatars after it.
- Out of time: under a time budget, once the frame's time is used up, the avatars still to
  step get no growth; those that need not choose a clip this frame also put off bringing
  their trees up to date with their neighbours' new commitments (``Crowd.step``) to a frame
  with time for it. A test budget never runs out this way.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from motiontree.planner import Budget, Deadline, TestBudget


def urgency_order(time_left_s: Sequence[float] | np.ndarray,
                  tree_size: Sequence[int] | np.ndarray) -> list[int]:
    """Avatar indices, most urgent first (see the module glossary); ``time_left_s (N,)``
    seconds and ``tree_size (N,)`` nodes."""
    left = np.asarray(time_left_s, dtype=np.float64).reshape(-1)
    size = np.asarray(tree_size, dtype=np.int64).reshape(-1)
    return np.lexsort((np.arange(len(left)), size, left)).tolist()


def split_tests(total_tests: int, n_avatars: int) -> np.ndarray:
    """Tests ``(N,)`` int64 for the avatars in urgency order: ``total // N`` each, one more for
    the first ``total % N``."""
    if total_tests < 0:
        raise ValueError(f"a test budget cannot be negative, got {total_tests}")
    base, extra = divmod(int(total_tests), max(1, n_avatars))
    out = np.full(n_avatars, base, dtype=np.int64)
    out[:extra] += 1
    return out


class FrameShares:
    """The budgets of one frame, handed out in urgency order: ``next_budget()`` for each avatar
    as it steps. ``tests``: a test budget for the whole frame; else ``seconds`` of wall clock
    measured on ``clock``."""

    def __init__(self, n_avatars: int, *, tests: int | None = None, seconds: float | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        if (tests is None) == (seconds is None):
            raise ValueError("give a test budget or a time budget for the frame (exactly one)")
        self.n = n_avatars
        self.clock = clock
        self._tests = split_tests(tests, n_avatars) if tests is not None else None
        self._seconds = seconds
        self._start = clock()
        self._given = 0

    @property
    def out_of_time(self) -> bool:
        """True once a time budget's frame is used up (never for a test budget)."""
        return self._seconds is not None and self.clock() - self._start >= self._seconds

    def next_budget(self) -> Budget:
        """The budget of the next avatar in the order."""
        i = self._given
        if i >= self.n:
            raise IndexError("every avatar of the frame has had its budget")
        self._given += 1
        if self._tests is not None:
            return TestBudget(int(self._tests[i]))
        assert self._seconds is not None
        left = self._seconds - (self.clock() - self._start)
        return Deadline(max(0.0, left / (self.n - i)), clock=self.clock)
