"""Plots of ``motiontree evaluate`` results, made from the saved ``results.csv`` files only.

Glossary:
- Success: the fraction of a planner's problems whose goal was reached within the time limit.
- Time ratio: time to the goal over the optimal time (optimal length / walking speed); only
  reached problems have one. 1 is walking the optimal grid path at walking speed.
- Planners appear in the order of ``evaluate.PLANNERS``; evaluations (one per results file,
  labelled by the name of the folder holding it) in the order given.

Matplotlib runs on the Agg backend (no display).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib import ticker  # noqa: E402

from motiontree.experiments.evaluate import PLANNERS, read_results  # noqa: E402

_DPI = 100


def _planner_order(rows: Sequence[dict[str, str]]) -> list[str]:
    seen = list(dict.fromkeys(r["planner"] for r in rows))
    known = [p for p in PLANNERS if p in seen]
    return known + [p for p in seen if p not in known]


def _is_true(v: str) -> bool:
    return str(v).strip().lower() in ("true", "1")


def _ratio(v: str) -> float:
    try:
        return float(v)
    except ValueError:
        return math.nan


def _load(results: Sequence[str | Path]) -> list[tuple[str, list[dict[str, str]]]]:
    """Each results file's rows, labelled by its folder's name (one evaluation per folder)."""
    out = []
    for path in results:
        rows = read_results(path)
        label = Path(path).resolve().parent.name or (Path(rows[0]["map"]).stem if rows else "")
        out.append((label, rows))
    return out


def plot_success(results: Sequence[str | Path], path: str | Path) -> Path:
    """Bars of the success rate per planner, one group per ``results.csv`` (map)."""
    maps = _load(results)
    planners = _planner_order([r for _, rows in maps for r in rows])
    fig, ax = plt.subplots(figsize=(max(4.0, 1.1 * len(planners) + 1.5), 2.8), dpi=_DPI)
    width = 0.8 / max(1, len(maps))
    x = np.arange(len(planners))
    for k, (name, rows) in enumerate(maps):
        rates = []
        for p in planners:
            mine = [r for r in rows if r["planner"] == p]
            rates.append(sum(_is_true(r["reached"]) for r in mine) / len(mine) if mine else 0.0)
        n = len({r["problem"] for r in rows})
        ax.bar(x + (k - (len(maps) - 1) / 2) * width, rates, width,
               label=f"{name} ({n})")
    ax.set_xticks(x, planners)
    # Head room above the bars for the legend.
    ax.set_ylim(0, 1.3 if len(maps) > 1 else 1.05)
    ax.set_yticks([0.0, 0.25, 0.5, 0.75, 1.0])
    ax.set_ylabel("goal reached")
    ax.set_title("success rate per planner (problems per map in brackets)", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    if len(maps) > 1:
        ax.legend(fontsize=7, ncol=min(4, len(maps)), loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def plot_time_ratio(results: Sequence[str | Path], path: str | Path) -> Path:
    """Time ratios of the reached problems per planner (one dot per problem, median bar), one
    group per ``results.csv`` (map)."""
    maps = _load(results)
    planners = _planner_order([r for _, rows in maps for r in rows])
    fig, ax = plt.subplots(figsize=(max(4.0, 1.1 * len(planners) + 1.5), 2.8), dpi=_DPI)
    width = 0.8 / max(1, len(maps))
    rng = np.random.default_rng(0)  # jitter only, fixed so the figure is reproducible
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (name, rows) in enumerate(maps):
        colour = colours[k % len(colours)]
        labelled = False
        for i, p in enumerate(planners):
            v = [_ratio(r["time_ratio"]) for r in rows
                 if r["planner"] == p and _is_true(r["reached"])]
            v = [a for a in v if math.isfinite(a)]
            cx = i + (k - (len(maps) - 1) / 2) * width
            if v:
                jitter = rng.uniform(-0.3, 0.3, len(v)) * width
                ax.scatter(cx + jitter, v, s=6, color=colour, alpha=0.6,
                           label=None if labelled else name)
                labelled = True
                ax.hlines(np.median(v), cx - 0.45 * width, cx + 0.45 * width, color="black",
                          linewidth=1.5)
    ax.set_xticks(np.arange(len(planners)), planners)
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(ticker.LogLocator(base=10.0, subs=(1.0, 1.5, 2.0, 3.0, 5.0)))
    ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(ticker.NullFormatter())
    ax.set_ylabel("time / optimal time")
    ax.axhline(1.0, color="grey", linewidth=0.8, linestyle=":")
    ax.set_title("time ratio of reached problems (dots), median (bar)", fontsize=9)
    ax.grid(axis="y", alpha=0.3, which="both")
    if len(maps) > 1 and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=min(4, len(maps)), loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def plot_evaluation(results_csv: str | Path, out_dir: str | Path) -> list[Path]:
    """``success.png`` and ``time_ratio.png`` of one evaluation in ``out_dir``."""
    out = Path(out_dir)
    return [plot_success([results_csv], out / "success.png"),
            plot_time_ratio([results_csv], out / "time_ratio.png")]


def plot_report(results: Sequence[str | Path], prefix: str | Path) -> list[Path]:
    """The report's figures over several maps: ``PREFIX_success.png`` and
    ``PREFIX_time_ratio.png``, as 256-colour PNGs like every figure in the docs."""
    from motiontree.experiments.figures import shrink_png

    p = str(prefix)
    paths = [plot_success(results, p + "_success.png"),
             plot_time_ratio(results, p + "_time_ratio.png")]
    return [shrink_png(q, q) for q in paths]


PATH_COLORS = {"canned": "#7f7f7f", "greedy": "#2ca02c", "fmt0": "#8c564b", "fmt1": "#1f77b4",
               "fmt2": "#17becf", "mm": "#ff7f0e", "mm-blind": "#d62728"}


def plot_paths(paths: Any, out: str | Path, margin_m: float = 4.0) -> Path:
    """Top view of one problem's runs (a ``ProblemPaths``): the walls near the paths, each
    planner's root path (a dot every second), its collision frames (crosses) and forced stops
    (squares), the start (triangle) and the goal circle. A 256-colour PNG."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    from motiontree.control import trajectory_collisions
    from motiontree.experiments.figures import _save, _top_axes, draw_walls

    scene = paths.scene
    xs = np.concatenate([t["root_x"] for t in paths.trajectories.values()])
    zs = np.concatenate([t["root_z"] for t in paths.trajectories.values()])
    gx, gz, gr = (float(v) for v in scene.goal)
    lo_x, hi_x = min(xs.min(), gx) - margin_m, max(xs.max(), gx) + margin_m
    lo_z, hi_z = min(zs.min(), gz) - margin_m, max(zs.max(), gz) + margin_m
    window = (lo_x, lo_z, hi_x, hi_z)
    n = len(paths.trajectories)
    fig = Figure(figsize=(3.6 * n, 3.9), dpi=_DPI)
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, (name, t) in zip(axes, paths.trajectories.items(), strict=True):
        draw_walls(ax, scene, window)
        colour = PATH_COLORS.get(name, "#9467bd")
        ax.plot(t["root_x"], t["root_z"], color=colour, lw=1.2)
        dt = float(t["t"][1] - t["t"][0]) if len(t["t"]) > 1 else 1.0 / 30.0
        every = max(1, int(round(1.0 / dt)))
        ax.plot(t["root_x"][::every], t["root_z"][::every], "o", color=colour, ms=2.0)
        hit, out_of = trajectory_collisions(t, scene.boxes, scene.bounds)
        bad = hit | out_of
        ax.plot(t["root_x"][bad], t["root_z"][bad], "x", color="#d62728", ms=3.0, mew=0.8)
        stops = np.asarray(t["forced_stop"], dtype=bool)
        ax.plot(t["root_x"][stops], t["root_z"][stops], "s", color="black", ms=3.0)
        ax.add_patch(Circle((gx, gz), gr, fill=False, color="#2ca02c", lw=1.2))
        ax.plot([scene.start[0]], [scene.start[1]], "^", color="black", ms=5)
        s = paths.summaries[name]
        reached = (f"goal in {s['time_to_goal_s']:.1f} s" if s["reached_goal"]
                   else f"no goal in {s['sim_seconds']:.0f} s")
        ax.set_title(f"{name}: {reached}\n{int(bad.sum())} collision frames, "
                     f"{int(stops.sum())} forced stops, {s['clip_changes']} clip changes",
                     fontsize=8)
        _top_axes(ax, window)
    p = paths.problem
    fig.suptitle(f"problem {p.line} ({p.start_col},{p.start_row}) -> ({p.goal_col},"
                 f"{p.goal_row}), optimal {p.optimal_length:.1f} cells", fontsize=9)
    fig.tight_layout()
    return _save(fig, out)
