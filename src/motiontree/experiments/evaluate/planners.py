"""The planner registry: every controller ``run`` and ``evaluate`` can drive, by name.

Glossary:
- ``canned``: the fixed table from command to clip (``baselines.CannedPlanner``).
- ``greedy``: the tree's own scoring cut to one clip of look-ahead (``baselines.greedy_config``).
- ``fmt0`` ... ``fmt5``: the feasible motion tree with exploration strategy 0-5; strategy 5
  (trajectory matching) runs on the graph's decision points (``graph.with_decision_points``).
- ``mm``: motion matching with its obstacle rule; ``mm-blind``: without it
  (``motiontree.matching``).
Every one is driven by the same frame loop (``control.run_headless``); ``planner_run_kwargs``
gives the keyword arguments that select it there, ``planner_configs`` the full configuration
behind each name, so an evaluation's JSON hides nothing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, is_dataclass
from typing import Any

from motiontree.experiments.baselines import BASELINE_DEFAULTS, greedy_config, make_canned
from motiontree.matching import MATCHING_DEFAULTS, MatchingConfig, MatchingDatabase
from motiontree.planner import PlannerConfig

PLANNERS: tuple[str, ...] = ("canned", "greedy", "fmt0", "fmt1", "fmt2", "fmt3", "fmt4", "fmt5",
                             "mm", "mm-blind")
MATCHING_PLANNERS: tuple[str, ...] = ("mm", "mm-blind")


def check_planner(name: str) -> str:
    """``name`` stripped; ``ValueError`` naming the choices when it is no planner."""
    n = name.strip()
    if n not in PLANNERS:
        raise ValueError(f"unknown planner {n!r} (choose from {', '.join(PLANNERS)})")
    return n


def matching_config(name: str) -> MatchingConfig:
    """The ``MatchingConfig`` of ``mm`` or ``mm-blind`` (the defaults, blind for the latter)."""
    from dataclasses import replace

    return replace(MATCHING_DEFAULTS, blind=(name == "mm-blind"))


def matching_factory(
    name: str, database: MatchingDatabase | None = None,
) -> Callable[[Any, Any], Any]:
    """A ``planner_factory(graph, world)`` for ``mm`` or ``mm-blind``; ``database``: one built
    already for that graph (built per run otherwise; it depends on the graph alone)."""
    from motiontree.matching import MatchingPlanner

    cfg = matching_config(name)

    def factory(graph: Any, world: Any) -> Any:
        return MatchingPlanner(graph, world, cfg, database)

    return factory


def planner_run_kwargs(name: str, stats: Any = None,
                       database: MatchingDatabase | None = None) -> dict[str, Any]:
    """Keyword arguments of ``run_headless`` that select planner ``name``; ``stats``: the
    ``ChoiceStats`` of fmt3/fmt4, ``database``: see ``matching_factory``."""
    name = check_planner(name)
    if name == "canned":
        return {"planner_factory": make_canned}
    if name == "greedy":
        return {"strategy": 1, "planner_config": greedy_config(PlannerConfig())}
    if name in MATCHING_PLANNERS:
        return {"planner_factory": matching_factory(name, database)}
    return {"strategy": int(name.removeprefix("fmt")), "stats": stats}


def _as_dict(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        return {k: _as_dict(v) for k, v in asdict(value).items()}
    if isinstance(value, tuple | list):
        return [_as_dict(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None if value != value else repr(value)  # JSON has no NaN or infinity
    return value


def planner_configs(names: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Per planner in ``names``: the configuration classes behind it, as plain dicts
    (``{"PlannerConfig": {...}}``, ``{"BaselineConfig": {...}}``, ``{"MatchingConfig":
    {...}}``), so a result file says exactly what ran."""
    out: dict[str, dict[str, Any]] = {}
    for n in names:
        n = check_planner(n)
        if n == "canned":
            out[n] = {"BaselineConfig": _as_dict(BASELINE_DEFAULTS)}
        elif n == "greedy":
            out[n] = {"PlannerConfig": _as_dict(greedy_config(PlannerConfig())), "strategy": 1}
        elif n in MATCHING_PLANNERS:
            out[n] = {"MatchingConfig": _as_dict(matching_config(n))}
        else:
            out[n] = {"PlannerConfig": _as_dict(PlannerConfig()),
                      "strategy": int(n.removeprefix("fmt"))}
    return out


def shared_configs() -> dict[str, dict[str, Any]]:
    """The configuration every planner of an evaluation shares, as plain dicts: the frame
    loop's ``ControlConfig`` (as ``runs.run_job`` sets it) and the ``AutopilotConfig``."""
    from motiontree.control import AUTOPILOT_DEFAULTS, ControlConfig

    return {"ControlConfig": _as_dict(ControlConfig(draw_joints=False)),
            "AutopilotConfig": _as_dict(AUTOPILOT_DEFAULTS)}
