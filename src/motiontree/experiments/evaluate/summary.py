"""The summary of an evaluation: one row per planner from the rows of ``results.csv``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


def _f(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _b(v: Any) -> bool:
    return v is True or str(v).strip().lower() in ("true", "1", "yes")


def _finite(rows: Sequence[dict[str, Any]], col: str) -> list[float]:
    """The finite values of column ``col``."""
    return [v for v in (_f(r[col]) for r in rows) if math.isfinite(v)]


def _finite_get(rows: Sequence[dict[str, Any]], col: str) -> list[float]:
    """The finite values of column ``col``, rows without it skipped (results written before
    the column existed)."""
    return [v for v in (_f(r.get(col)) for r in rows) if math.isfinite(v)]


def _median(v: Sequence[float]) -> float:
    return float(np.median(v)) if len(v) else math.nan


def summarise(rows: Sequence[dict[str, Any]],
              planners: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """One summary row per planner (``SUMMARY_COLUMNS``) from results rows (as written or as
    read back from ``results.csv``).

    Success rate: reached / problems. Median time ratio over the reached problems, and over the
    problems every planner reached (``_common``). Stops per minute: all forced stops over all
    simulated minutes. Adherence: mean over all counted frames. Latency (turn and decision)
    and overshoot: medians of the per-problem medians. Foot slide: mean over every measured
    transition (the per-problem means weighted by their counts), and the largest. Crouch use:
    weighted by simulated time.
    """
    names = list(planners) if planners else list(dict.fromkeys(r["planner"] for r in rows))
    reached_by: dict[str, set[Any]] = {n: set() for n in names}
    for r in rows:
        if r["planner"] in reached_by and _b(r["reached"]):
            reached_by[r["planner"]].add(r["problem"])
    common = set.intersection(*reached_by.values()) if reached_by else set()
    out = []
    for n in names:
        mine = [r for r in rows if r["planner"] == n]
        if not mine:
            continue
        reached = [r for r in mine if _b(r["reached"])]
        sim_s = sum(_finite(mine, "sim_s"))
        stops = int(sum(_finite(mine, "forced_stops")))
        adh = [(_f(r["adherence_deg"]), _f(r["adherence_frames"])) for r in mine]
        adh = [(a, k) for a, k in adh if math.isfinite(a) and k > 0]
        changes = sum(_finite(mine, "command_changes"))
        answered = sum(_finite(mine, "changes_answered"))
        crouch = [(_f(r["crouch_frac"]), _f(r["sim_s"])) for r in mine]
        crouch = [(c, t) for c, t in crouch if math.isfinite(c) and math.isfinite(t)]
        crouch_t = sum(t for _, t in crouch)
        tree = _finite(mine, "mean_tree_size")
        slid = [(_f(r.get("slide_cm")), _f(r.get("slide_transitions"))) for r in mine]
        slid = [(v, k) for v, k in slid if math.isfinite(v) and math.isfinite(k) and k > 0]
        slide_n = sum(k for _, k in slid)
        slide_max = [v for v in (_f(r.get("slide_max_cm")) for r in mine) if math.isfinite(v)]
        out.append({
            "planner": n,
            "problems": len(mine),
            "reached": len(reached),
            "success_rate": len(reached) / len(mine),
            "median_time_ratio": _median(_finite(reached, "time_ratio")),
            "median_time_ratio_common": _median(
                _finite([r for r in reached if r["problem"] in common], "time_ratio")),
            "common_problems": len(common),
            "stops_per_min": stops / (sim_s / 60.0) if sim_s > 0 else 0.0,
            "forced_stops": stops,
            "hold_frames": int(sum(_finite(mine, "hold_frames"))),
            "collision_frames": int(sum(_finite(mine, "collision_frames"))),
            "out_of_bounds_frames": int(sum(_finite(mine, "out_of_bounds_frames"))),
            "adherence_deg": (sum(a * k for a, k in adh) / sum(k for _, k in adh)
                              if adh else math.nan),
            "latency_median_s": _median(_finite(mine, "latency_median_s")),
            "changes_answered_frac": answered / changes if changes else math.nan,
            "crouch_frac": sum(c * t for c, t in crouch) / crouch_t if crouch_t > 0 else 0.0,
            "stalled_s": sum(_finite(mine, "stalled_s")),
            "decision_median_s": _median(_finite_get(mine, "decision_median_s")),
            "overshoot_median_m": _median(_finite_get(mine, "overshoot_median_m")),
            "slide_cm": sum(v * k for v, k in slid) / slide_n if slide_n else math.nan,
            "slide_max_cm": max(slide_max) if slide_max else math.nan,
            "slide_transitions": int(slide_n),
            "mean_tree_size": float(np.mean(tree)) if tree else math.nan,
            "wall_s": sum(_finite(mine, "wall_s")),
        })
    return out
