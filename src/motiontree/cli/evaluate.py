"""``motiontree evaluate``: every planner on Moving AI benchmark problems; ``evaluate-plots``.

The evaluation and its plots (matplotlib) are imported when a command runs, not at start.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import typer
from rich import box
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from motiontree.cli._app import app
from motiontree.cli.extras import has_extra, require_extra
from motiontree.cli.options import float_option, seed_option
from motiontree.control.config import CONTROL_DEFAULTS
from motiontree.errors import InputError
from motiontree.io import LIMITS


def _num(v: Any, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def _summary_table(summary: list[dict[str, Any]], info: dict[str, Any]) -> Table:
    t = Table(title=f"evaluate: {Path(info['map']).name}, {len(info['problems'])} problems, "
              f"{info['config']['cell_m']:g} m cells", box=box.SIMPLE_HEAD, pad_edge=False,
              collapse_padding=True)
    t.add_column("planner", no_wrap=True, min_width=7)
    for col in ("goal", "t/opt", "t/opt\ncommon", "stops\n/min", "adh\ndeg", "lat\ns",
                "dec\ns", "slide\ncm", "crouch", "coll", "tree"):
        t.add_column(col, justify="right", no_wrap=True)
    for s in summary:
        t.add_row(
            s["planner"],
            f"{s['reached']}/{s['problems']}",
            _num(s["median_time_ratio"], ".2f"),
            _num(s["median_time_ratio_common"], ".2f"),
            _num(s["stops_per_min"], ".2f"),
            _num(s["adherence_deg"], ".1f"),
            _num(s["latency_median_s"], ".2f"),
            _num(s["decision_median_s"], ".2f"),
            _num(s["slide_cm"], ".1f"),
            f"{100 * s['crouch_frac']:.0f}%",
            str(s["collision_frames"] + s["out_of_bounds_frames"]),
            _num(s["mean_tree_size"], ".0f"),
        )
    return t


@app.command("evaluate")
def evaluate_cmd(
    map_path: Path = typer.Option(..., "--map", help="Moving AI .map file."),
    scen_path: Path = typer.Option(..., "--scen", help="Its .scen scenario file."),
    cell: float | None = typer.Option(None, "--cell", help="Metres per map cell "
                                      "(default 2.5: a one-cell corridor fits a walking turn)."),
    problems: int | None = typer.Option(None, "--problems", help="How many problems, spread "
                                        "over the buckets (default 20)."),
    bucket: int | None = typer.Option(None, "--bucket", help="Only the problems of this bucket "
                                      "(all of them unless --problems)."),
    planners: str | None = typer.Option(None, "--planners", help="Comma-separated, from "
                                        "canned, greedy, fmt0 ... fmt4, mm, mm-blind "
                                        "(default all)."),
    budget_tests: int | None = typer.Option(None, "--budget-tests", help="Planner budget: "
                                            "feasibility tests per frame (default "
                                            f"{CONTROL_DEFAULTS.tests_per_frame}; "
                                            "deterministic)."),
    budget_ms: float | None = typer.Option(None, "--budget-ms", help="Planner budget: "
                                           "milliseconds per frame (depends on the machine)."),
    interval_ms: float | None = typer.Option(None, "--interval-ms", help="Frame interval "
                                             f"(default {CONTROL_DEFAULTS.interval_s * 1e3:.1f} "
                                             "ms, at most 66.7 ms)."),
    time_limit: float | None = typer.Option(None, "--time-limit", help="Simulated seconds per "
                                            "run (default 90); problems longer than a 2.5th "
                                            "of it at walking speed are skipped."),
    workers: int = typer.Option(1, "--workers", help="Processes running problems in parallel."),
    seed: int = typer.Option(0, "--seed", help="Seed of the problem choice and the autopilot."),
    out: Path = typer.Option(..., "--out", help="Folder for results.csv, summary.csv, "
                             "evaluation.json and the plots."),
    force: bool = typer.Option(False, "--force", help="Replace earlier results in --out."),
) -> None:
    """Compare the canned table, greedy choice, motion matching and the motion tree on
    benchmark maps."""
    from motiontree.control import BudgetSpec
    from motiontree.experiments.evaluate import (
        EVALUATE_DEFAULTS,
        check_output_dir,
        parse_planners,
        plan_evaluation,
        run_evaluation,
        write_evaluation,
    )

    if budget_tests is not None and budget_ms is not None:
        raise InputError("choose one budget: --budget-tests N or --budget-ms MS")
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if problems is not None and problems < 1:
        raise InputError(f"--problems must be at least 1, got {problems}")
    if cell is not None and not (math.isfinite(cell) and cell > 0):
        raise InputError(f"--cell must be a positive number of metres, got {cell}")
    seed_option(seed)
    if interval_ms is not None:
        float_option(interval_ms, "--interval-ms", LIMITS.min_interval_ms, 1e3, unit="ms")
    if time_limit is not None:
        float_option(time_limit, "--time-limit", 0.0, LIMITS.max_sim_s, lo_open=True, unit="s")
    d = EVALUATE_DEFAULTS
    tests = budget_tests if budget_tests is not None else (
        None if budget_ms is not None else d.budget_tests)
    interval = interval_ms if interval_ms is not None else d.interval_ms
    try:
        BudgetSpec(interval_s=interval / 1e3, tests=tests,
                   budget_s=None if budget_ms is None else budget_ms / 1e3)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    config = replace(
        d,
        cell_m=cell if cell is not None else d.cell_m,
        planners=parse_planners(planners) if planners is not None else d.planners,
        budget_tests=tests, budget_ms=budget_ms, interval_ms=interval,
        time_limit_s=time_limit if time_limit is not None else d.time_limit_s,
        workers=workers, seed=seed,
    )
    check_output_dir(out, force)
    plan = plan_evaluation(str(map_path), str(scen_path), config, bucket=bucket, count=problems)
    console = Console(stderr=True)
    bar = Progress(TextColumn("evaluating"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("runs"), TimeRemainingColumn(), console=console, transient=True)
    task = bar.add_task("runs", total=None)

    def progress(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)

    with bar:
        result = run_evaluation(plan, progress)
    plots = has_extra("plots")
    paths = write_evaluation(result, out, force=force, plots=plots)
    info = result.info
    Console().print(_summary_table(result.summary, info))
    console.print(f"walking speed {info['walk_speed_mps']:.2f} m/s (clip {info['walk_clip']}); "
                  f"skipped {info['skipped_too_long']} problems longer than "
                  f"{info['longest_optimal_time_s']:.0f} s at that speed")
    console.print("t/opt: median time over optimal time of the reached problems (common: of "
                  "the problems every planner reached); adh: command adherence; lat: response "
                  "(turn) latency; dec: decision latency; slide: foot slide per transition; "
                  "coll: collision frames")
    if not info["deterministic"]:
        console.print("note: a time budget depends on this machine's speed and load; use "
                      "--budget-tests for results that repeat exactly.")
    console.print(f"written: {', '.join(p.name for p in paths)} in {out}")
    if not plots:
        console.print("note: no plots without the plots extra: pip install 'motiontree[plots]'")


@app.command("evaluate-plots")
def evaluate_plots_cmd(
    results: list[Path] = typer.Argument(..., help="results.csv files (one per map)."),
    prefix: Path = typer.Option(..., "--prefix", help="Write PREFIX_success.png and "
                                "PREFIX_time_ratio.png."),
) -> None:
    """Plot several evaluations (maps) side by side from their results.csv files."""
    require_extra("evaluate-plots", "plots")
    from motiontree.experiments.evaluate_plots import plot_report

    for r in results:
        if not r.is_file():
            raise InputError("no such results file", str(r))
    if not prefix.parent.is_dir():
        raise InputError("the folder does not exist", str(prefix.parent))
    for p in plot_report([str(r) for r in results], prefix):
        Console(stderr=True).print(f"written: {p}")


@app.command("evaluate-paths")
def evaluate_paths_cmd(
    map_path: Path = typer.Option(..., "--map", help="Moving AI .map file."),
    scen_path: Path = typer.Option(..., "--scen", help="Its .scen scenario file."),
    problem: int = typer.Option(..., "--problem", help="The problem's .scen line (the "
                                "'problem' column of results.csv)."),
    planners: str = typer.Option("mm,fmt1", "--planners", help="Comma-separated planners "
                                 "(not fmt3/fmt4)."),
    cell: float | None = typer.Option(None, "--cell", help="Metres per map cell, as the "
                                      "evaluation used (default 2.5)."),
    problems: int | None = typer.Option(None, "--problems", help="As the evaluation's "
                                        "--problems (default 20)."),
    seed: int = typer.Option(0, "--seed", help="As the evaluation's --seed."),
    out: Path = typer.Option(..., "--out", help="The PNG to write."),
    force: bool = typer.Option(False, "--force", help="Replace an existing --out file."),
) -> None:
    """Run one problem of an evaluation again (same seed and heading) and draw each planner's
    path over the map."""
    require_extra("evaluate-paths", "plots")
    from motiontree.experiments.evaluate import EVALUATE_DEFAULTS, parse_planners
    from motiontree.experiments.evaluate.paths import problem_paths
    from motiontree.experiments.evaluate_plots import plot_paths

    if out.exists() and not force:
        raise InputError("exists; pass --force to replace it", str(out))
    if not out.parent.is_dir():
        raise InputError("the folder does not exist", str(out.parent))
    if cell is not None and not (math.isfinite(cell) and cell > 0):
        raise InputError(f"--cell must be a positive number of metres, got {cell}")
    d = EVALUATE_DEFAULTS
    config = replace(d, cell_m=cell if cell is not None else d.cell_m,
                     planners=parse_planners(planners), seed=seed,
                     problems=problems if problems is not None else d.problems)
    paths = problem_paths(map_path, scen_path, problem, config)
    plot_paths(paths, out)
    console = Console(stderr=True)
    for name, s in paths.summaries.items():
        goal = f"goal in {s['time_to_goal_s']:.1f} s" if s["reached_goal"] else "no goal"
        console.print(f"{name}: {goal}, {s['collisions']} collision frames, "
                      f"{s['forced_stops']} forced stops, {s['clip_changes']} clip changes, "
                      f"path {s['path_length_m']:.1f} m")
    console.print(f"written: {out}")
