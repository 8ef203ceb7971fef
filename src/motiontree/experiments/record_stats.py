"""Choice statistics for the statistics and hybrid strategies (types 3 and 4) from recorded runs.

Glossary:
- A choice is ``(x, z, parent clip, chosen clip)``: at a clip end, the clip chosen next, the one
  before it and the ground point (metres) where the chosen clip started.
- Sources: trajectory CSVs (``trajectory.csv`` of ``motiontree run``, or a folder holding one);
  their choices are read back from the clip column (``navigation.choices_from_trajectory``).
  Autopilot runs made here give their exact choices.
- The statistics are counted on a grid of ``cell_m`` metre cells over the scene's floor, so they
  only mean something in the scene they were recorded in.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from motiontree.control import read_trajectory
from motiontree.errors import InputError
from motiontree.experiments.config import NAVIGATION_DEFAULTS, NavigationConfig
from motiontree.experiments.navigation import choices_from_trajectory, record_navigation
from motiontree.planner import ChoiceStats


def trajectory_file(path: str | Path) -> Path:
    """``path`` itself, or ``path/trajectory.csv`` for a run folder; ``InputError`` if absent."""
    p = Path(path)
    if p.is_dir():
        p = p / "trajectory.csv"
    if not p.is_file():
        raise InputError("no such trajectory file (give a trajectory.csv or a run folder)",
                         str(p))
    return p


def build_stats(
    scene: Any,
    graph: Any,
    trajectories: Sequence[str | Path] = (),
    autopilot_seeds: Sequence[int] = (),
    cell_m: float = NAVIGATION_DEFAULTS.stats_cell_m,
    nav_config: NavigationConfig = NAVIGATION_DEFAULTS,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[ChoiceStats, dict[str, Any]]:
    """Statistics of the choices in ``trajectories`` and in autopilot runs with
    ``autopilot_seeds``; also a description of the sources for the configuration file."""
    if not trajectories and not autopilot_seeds:
        raise InputError("give trajectory files or a number of autopilot runs")
    if not cell_m > 0:
        raise InputError(f"the cell size must be positive, got {cell_m}")
    records: list[tuple[float, float, str, str]] = []
    sources = []
    for t in trajectories:
        p = trajectory_file(t)
        got = choices_from_trajectory(read_trajectory(p), graph.clipset)
        records.extend(got)
        sources.append({"trajectory": str(p), "choices": len(got)})
    for s in autopilot_seeds:
        run = record_navigation(scene, graph, int(s), nav_config, progress)
        records.extend(run.choices)
        sources.append({"autopilot_seed": int(s), "choices": len(run.choices),
                        "reached_goal": bool(run.summary["reached_goal"])})
    if not records:
        raise InputError("the recorded runs hold no clip choices (no clip ever ended)")
    stats = ChoiceStats.from_choices(records, graph.clipset.names, scene.bounds, cell_m=cell_m)
    return stats, {"sources": sources, "choices": len(records), "cell_m": cell_m}
