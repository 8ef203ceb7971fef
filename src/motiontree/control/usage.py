"""What a frame cost the thread that ran it, to tell a slow frame from a preempted one.

A frame can be late on the wall clock for two reasons: its own work took too long, or the
operating system gave the core to something else while it ran (another process, a
renderer's threads). The thread's CPU time over the frame measures the first; the count of
involuntary context switches (the scheduler took the core away) shows the second. Both are
read from the kernel (``CLOCK_THREAD_CPUTIME_ID`` and ``getrusage(RUSAGE_THREAD)``); where
``RUSAGE_THREAD`` does not exist (not Linux) the switch count reads as 0.
"""

from __future__ import annotations

import time

try:  # resource is POSIX only, RUSAGE_THREAD Linux only.
    import resource

    _WHO: int | None = getattr(resource, "RUSAGE_THREAD", None)
except ImportError:  # pragma: no cover - not on the machines the tests run on
    _WHO = None

__all__ = ["ThreadUsage", "thread_usage"]


def thread_usage() -> tuple[float, int]:
    """(CPU seconds the calling thread has used, involuntary context switches it has had)."""
    cpu = time.thread_time()
    if _WHO is None:  # pragma: no cover
        return cpu, 0
    return cpu, int(resource.getrusage(_WHO).ru_nivcsw)


class ThreadUsage:
    """Differences of :func:`thread_usage` between successive calls of :meth:`lap`."""

    def __init__(self) -> None:
        self._cpu, self._switches = thread_usage()

    def lap(self) -> tuple[float, int]:
        """(CPU seconds, involuntary switches) since the last lap (or since made)."""
        cpu, sw = thread_usage()
        out = (cpu - self._cpu, sw - self._switches)
        self._cpu, self._switches = cpu, sw
        return out
