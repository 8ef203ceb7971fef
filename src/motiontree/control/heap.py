"""Keep Python's cycle collector out of paced frames.

A full collection walks every object the interpreter tracks: after start-up (the kernels
compiled, the graph, scene and tree built) that is some 140,000 objects and about 0.1 s, three
frames at 30 fps, and it comes when the allocation counts say so, in whichever frame that is.
A paced loop (``run --realtime``, the window) therefore collects once at the end of start-up
and moves every survivor into the permanent generation (``gc.freeze``); later collections
walk only what was made after it, which on a loop whose memory is flat is little.
"""

from __future__ import annotations

import gc

__all__ = ["HeapSettler", "settle_heap"]


def settle_heap() -> int:
    """Collect all garbage now, then freeze the survivors; return how many are frozen."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


class HeapSettler:
    """Calls :func:`settle_heap` once, the first time :meth:`update` sees ``t >= after_s``.

    ``after_s`` is a time on the loop's own clock (simulated or wall seconds); ``None`` never
    settles (an embedding program that manages the collector itself).
    """

    def __init__(self, after_s: float | None) -> None:
        self.after_s = after_s
        self.frozen: int | None = None

    @property
    def done(self) -> bool:
        return self.frozen is not None

    def update(self, t: float) -> bool:
        """Settle if it is time and has not been done; True on the call that settled."""
        if self.frozen is not None or self.after_s is None or t < self.after_s:
            return False
        self.frozen = settle_heap()
        return True

    def reset(self) -> None:
        """Start over (a new scene was loaded): unfreeze, so that what the old one left in
        reference cycles can be collected, and settle again at ``after_s`` on the new clock."""
        if self.frozen is not None:
            gc.unfreeze()
        self.frozen = None
