"""Every experiment of ``docs/EXPERIMENTS.md`` in one go, and the figures redrawn from CSVs.

Glossary:
- One navigation (an autopilot run through ``builtin:maze``), one statistics file (autopilot
  runs with other seeds) and one calibration (tests per ms on this machine) serve every run.
- Regimes of the tree-size runs (``REGIMES``): the planner's defaults under both budgets and
  both replay modes; no depth cut-off at the calibrated rate (the node capacity is the limit);
  and no cut-off on a machine ``slow_factor`` times slower (tests per ms divided by it), where
  neither limit is reached, with real and with frame-locked timing; and the last two again with
  statistics counted from the evaluated run itself (``choice_stats_self.json``).
- Figures for the report: ``tree_size_default.png``, ``tree_size_unsaturated.png``,
  ``positions.png`` (slow machine, no cut-off), ``positions_default.png``, ``versatile.png``
  and, when the viewer could render offscreen, ``versatile_render_<obstacle>.png``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from motiontree.errors import InputError
from motiontree.experiments.common import (
    check_outputs,
    resolve_navigation,
    resolve_rate,
    resolve_stats,
    write_config,
)
from motiontree.experiments.config import (
    NAVIGATION_DEFAULTS,
    POSITIONS_DEFAULTS,
    TREE_SIZE_DEFAULTS,
    VERSATILE_DEFAULTS,
)
from motiontree.experiments.positions import positions_experiment
from motiontree.experiments.record_stats import build_stats
from motiontree.experiments.tree_size import tree_size_experiment
from motiontree.experiments.versatile import versatile_experiment
from motiontree.graph import load_graph
from motiontree.io import copy_atomic
from motiontree.scene import Scene, load_scene

# A depth cut-off no tree of these runs reaches: growth is limited by budget or capacity only.
NO_CUTOFF_DEPTH = 64


@dataclass(frozen=True)
class Regime:
    """One tree-size run of the suite."""

    folder: str
    title: str
    mode: str = "path"
    budget: str = "tests"
    timing: str = "real"
    max_depth: int = TREE_SIZE_DEFAULTS.max_depth
    slow: bool = False  # tests per ms divided by the slow factor
    # "other": statistics of autopilot runs with other seeds; "self": of the evaluated run
    # itself (what a statistics strategy learnt from the one recorded navigation sees).
    stats: str = "other"


REGIMES: tuple[Regime, ...] = (
    Regime("path_tests", "path replay, tests budget (defaults)"),
    Regime("closed_tests", "closed replay, tests budget (defaults)", mode="closed"),
    Regime("path_wall", "path replay, wall-clock budget (defaults)", budget="wall"),
    Regime("closed_wall", "closed replay, wall-clock budget (defaults)", mode="closed",
           budget="wall"),
    Regime("path_tests_nocut", "path, tests, no depth cut-off", max_depth=NO_CUTOFF_DEPTH),
    Regime("path_tests_slow", "path, tests, no cut-off, slow machine", max_depth=NO_CUTOFF_DEPTH,
           slow=True),
    Regime("closed_tests_slow", "closed, tests, no cut-off, slow machine", mode="closed",
           max_depth=NO_CUTOFF_DEPTH, slow=True),
    Regime("path_tests_slow_locked", "path, slow machine, frame-locked timing",
           max_depth=NO_CUTOFF_DEPTH, slow=True, timing="frame-locked"),
    Regime("path_tests_slow_selfstats", "path, slow machine, statistics of this very run",
           max_depth=NO_CUTOFF_DEPTH, slow=True, stats="self"),
    Regime("path_tests_slow_locked_selfstats", "path, slow, frame-locked, statistics of this run",
           max_depth=NO_CUTOFF_DEPTH, slow=True, timing="frame-locked", stats="self"),
)
DEFAULT_PANELS = ("path_tests", "closed_tests", "path_wall", "closed_wall")
UNSATURATED_PANELS = ("path_tests_nocut", "path_tests_slow", "closed_tests_slow",
                      "path_tests_slow_locked", "path_tests_slow_selfstats",
                      "path_tests_slow_locked_selfstats")


def run_suite(
    out_dir: str | Path, figures_dir: str | Path | None = None, *, seed: int = 0,
    tests_per_ms: float | None = None, slow_factor: float = 100.0, force: bool = False,
    on_run: Callable[[int, int, str], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run every experiment into ``out_dir`` (one sub-folder each), write ``suite.json`` and the
    report's figures (also copied into ``figures_dir`` when given)."""
    if not slow_factor >= 1:
        raise InputError(f"--slow-factor must be at least 1, got {slow_factor}")
    out = check_outputs(out_dir, ("suite.json",), force)
    if figures_dir is not None:
        check_outputs(figures_dir, REPORT_FIGURES, force, create=False)
    scene_spec, graph_spec = NAVIGATION_DEFAULTS.scene, NAVIGATION_DEFAULTS.graph
    scene, graph = load_scene(scene_spec), load_graph(graph_spec)
    total = len(REGIMES) + 3 + 3
    step = 0

    def tick(label: str) -> None:
        nonlocal step
        if on_run is not None:
            on_run(step, total, label)
        step += 1

    tick("recording the navigation")
    nav, nav_info = resolve_navigation(scene, graph, out, commands=None, trajectory=None,
                                       need_path=True, seed=seed, progress=progress)
    tick("recording runs for the statistics")
    _, stats_info = resolve_stats(scene, graph, out, (3,), stats_path=None, seed=seed,
                                  progress=progress)
    stats_self = out / "choice_stats_self.json"
    self_stats, _ = build_stats(scene, graph, [out / "navigation" / "trajectory.csv"])
    self_stats.save(stats_self)
    tick("calibrating")
    rate, rate_info = resolve_rate(scene, graph, nav, "tests", tests_per_ms)
    assert rate is not None
    commands = out / "navigation" / "commands.jsonl"
    stats_path = out / "choice_stats.json"
    outputs: dict[str, str] = {}
    for reg in REGIMES:
        tick(f"tree size: {reg.folder}")
        cfg = replace(TREE_SIZE_DEFAULTS, mode=reg.mode, budget=reg.budget, timing=reg.timing,
                      max_depth=reg.max_depth, seed=seed,
                      tests_per_ms=rate / slow_factor if reg.slow else rate)
        tree_size_experiment(scene_spec, graph_spec, cfg, out / "tree_size" / reg.folder,
                             commands=commands,
                             stats_path=stats_self if reg.stats == "self" else stats_path,
                             force=force, progress=progress)
        outputs[f"tree_size/{reg.folder}"] = str(out / "tree_size" / reg.folder)
    tick("positions (slow machine, no cut-off)")
    pcfg = replace(POSITIONS_DEFAULTS, tests_per_ms=rate / slow_factor,
                   max_depth=NO_CUTOFF_DEPTH, seed=seed)
    positions_experiment(scene_spec, graph_spec, pcfg, out / "positions", commands=commands,
                         stats_path=stats_path, force=force)
    outputs["positions"] = str(out / "positions")
    tick("positions (defaults)")
    positions_experiment(scene_spec, graph_spec, replace(pcfg, tests_per_ms=rate,
                                                         max_depth=POSITIONS_DEFAULTS.max_depth),
                         out / "positions_default", commands=commands, stats_path=stats_path,
                         force=force)
    outputs["positions_default"] = str(out / "positions_default")
    tick("versatile")
    versatile_experiment(replace(VERSATILE_DEFAULTS, seed=seed), out / "versatile", force=force,
                         progress=progress)
    outputs["versatile"] = str(out / "versatile")
    doc = {"experiment": "suite", "seed": seed, "tests_per_ms": rate, "slow_factor": slow_factor,
           "calibration": rate_info, "navigation": nav_info, "statistics": stats_info,
           "regimes": list(REGIMES), "outputs": outputs}
    write_config(out / "suite.json", doc)
    tick("figures")
    figs = report_figures(out, figures_dir)
    if on_run is not None:
        on_run(total, total, "done")
    return {"tests_per_ms": rate, "outputs": {**outputs, "figures": [str(f) for f in figs]}}


# The report's figures, in the suite's figures/ and copied into --figures.
REPORT_FIGURES = ("tree_size_default.png", "tree_size_unsaturated.png", "positions.png",
                  "positions_default.png", "versatile.png")


def report_figures(suite_dir: str | Path, figures_dir: str | Path | None = None) -> list[Path]:
    """The report's figures from a suite folder's CSVs, into ``suite_dir/figures`` (and copied
    into ``figures_dir``)."""
    # matplotlib (through figures) loads only when a figure is drawn
    from motiontree.experiments.figures import plot_tree_size_panels, shrink_png

    root = Path(suite_dir)
    titles = {r.folder: r.title for r in REGIMES}
    fig_dir = root / "figures"
    written = []
    for name, panels in (("tree_size_default.png", DEFAULT_PANELS),
                         ("tree_size_unsaturated.png", UNSATURATED_PANELS)):
        have = [(root / "tree_size" / p / "tree_size.csv", titles[p]) for p in panels
                if (root / "tree_size" / p / "tree_size.csv").is_file()]
        if have:
            written.append(plot_tree_size_panels(have, fig_dir / name))
    for sub, src_name, target_name in (
        ("positions", "positions.png", "positions.png"),
        ("positions_default", "positions.png", "positions_default.png"),
        ("versatile", "versatile.png", "versatile.png"),
    ):
        if not (root / sub).is_dir():
            continue
        replot(root / sub)
        target = fig_dir / target_name
        target.parent.mkdir(parents=True, exist_ok=True)
        written.append(copy_atomic(root / sub / src_name, target, force=True))
    # The viewer's rendered stills of the passes, when it could render here.
    for src in sorted((root / "versatile").glob("render_*.png")):
        written.append(shrink_png(src, fig_dir / f"versatile_{src.name}"))
    if figures_dir is not None:
        dest = Path(figures_dir)
        dest.mkdir(parents=True, exist_ok=True)
        for f in written:
            copy_atomic(f, dest / f.name, force=True)
    return written


def _config_scene(folder: Path, scene: str | None) -> Scene:
    if scene is not None:
        return load_scene(scene)
    for name in ("positions.json", "versatile.json"):
        p = folder / name
        if p.is_file():
            doc = json.loads(p.read_text(encoding="utf-8"))
            spec = doc.get("scene") or doc.get("config", {}).get("scene")
            if spec:
                return load_scene(spec)
    raise InputError("no scene in the configuration file; give --scene", str(folder))


def replot(folder: str | Path, scene: str | None = None,
           figures_dir: str | Path | None = None) -> list[Path]:
    """Redraw every figure an experiment left in ``folder`` from its CSVs (a suite folder:
    the report's figures too, also copied into ``figures_dir`` when given)."""
    # matplotlib (through figures) loads only when a figure is drawn
    from motiontree.experiments.figures import plot_positions, plot_tree_size, plot_versatile

    root = Path(folder)
    if not root.is_dir():
        raise InputError("is not a folder", str(root))
    written: list[Path] = []
    if (root / "suite.json").is_file():
        return report_figures(root, figures_dir)
    if (root / "tree_size.csv").is_file():
        written.append(plot_tree_size(root / "tree_size.csv", root / "tree_size.png"))
    if (root / "positions.csv").is_file():
        info = None
        if (root / "positions.json").is_file():
            info = json.loads((root / "positions.json").read_text(encoding="utf-8")).get("chosen")
        written.append(plot_positions(root / "positions.csv", _config_scene(root, scene),
                                      root / "positions.png", info))
    if (root / "versatile.csv").is_file():
        traj = root / "run" / "trajectory.csv"
        written.extend(plot_versatile(root / "versatile.csv", root / "versatile_poses.csv",
                                      _config_scene(root, scene), root,
                                      traj if traj.is_file() else None))
    if not written:
        raise InputError("holds no experiment CSV (tree_size.csv, positions.csv, "
                         "versatile.csv)", str(root))
    return written
