"""The default tree in the frame loop under wall-clock budgets: does growth use its budget, and
how big does the tree get?

The paper's trees (strategies 0-4 over whole clips, cut off a few clips deep) stop growing at
their depth cut-off within a few frames, whatever the budget: the spare time goes unused. The
default tree (strategy 5 on decision points, a horizon in seconds) is meant to be bound by its
budget instead. This section runs it as a game would, with the autopilot steering on a scene,
under each of a few wall-clock budgets per frame, and counts why each frame's growth stopped.

Figures per budget (one run of ``seconds`` of simulation, the same scene and seed):
- ``budget_frac``, ``cutoff_frac``, ``full_frac``: the fractions of frames whose growth stopped
  because the budget ran out, because nothing was left to expand within the horizon, or because
  the node capacity was reached (``planner.fmt.GrowStop``);
- ``tree_nodes_median`` / ``_p90`` / ``_max``: the tree's size after growth, nodes;
- ``tests_per_frame_median`` and ``tests_per_s`` (tests over the time growth took);
- ``overrun_p99_ms``: how far growth overshot its deadline.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motiontree.planner.fmt import GrowStop


def tree_budget_section(graph: Any, scene_spec: str, budgets_ms: tuple[float, ...],
                        seconds: float, seed: int) -> dict[str, Any]:
    """The figures above for ``graph`` (a ``MotionGraph``) on ``scene_spec`` under each budget of
    ``budgets_ms`` (milliseconds per frame), ``seconds`` of simulation each."""
    from motiontree.planner.strategies import DEFAULT_STRATEGY

    rows = [_one_budget(graph, scene_spec, ms, seconds, seed) for ms in budgets_ms]
    return {"scene": scene_spec, "strategy": DEFAULT_STRATEGY, "seconds": seconds,
            "budgets": rows}


def _one_budget(graph: Any, scene_spec: str, ms: float, seconds: float,
                seed: int) -> dict[str, Any]:
    from motiontree.control import BudgetSpec, run_headless
    from motiontree.control.controller import FrameState
    from motiontree.planner.strategies import DEFAULT_STRATEGY

    reasons: list[str] = []
    sizes: list[int] = []
    tests: list[int] = []
    grow_s: list[float] = []
    overruns: list[float] = []

    def keep(_k: int, st: FrameState) -> None:
        r = st.report
        reasons.append(str(r.reason))
        sizes.append(st.tree_size)
        tests.append(r.tests)
        grow_s.append(r.time_s)
        overruns.append(r.overrun_s)

    result = run_headless(
        scene_spec, graph, DEFAULT_STRATEGY,
        BudgetSpec(interval_s=1.0 / 30.0, tests=None, budget_s=ms / 1e3),
        autopilot=True, seconds=seconds, seed=seed, stop_at_goal=False, on_frame=keep,
    )
    n = len(reasons)
    size = np.asarray(sizes)
    return {
        "budget_ms": ms,
        "frames": n,
        "budget_frac": reasons.count(GrowStop.BUDGET) / n,
        "cutoff_frac": reasons.count(GrowStop.EMPTY) / n,
        "full_frac": reasons.count(GrowStop.FULL) / n,
        "tree_nodes_median": float(np.median(size)),
        "tree_nodes_p90": float(np.percentile(size, 90)),
        "tree_nodes_max": int(size.max()),
        "tests_per_frame_median": float(np.median(tests)),
        "tests_per_s": float(sum(tests) / sum(grow_s)) if sum(grow_s) > 0 else 0.0,
        "overrun_p99_ms": float(np.percentile(overruns, 99) * 1e3),
        "collisions": int(result.summary["collisions"]),
    }
