"""``motiontree evaluate``: every planner on Moving AI benchmark problems; ``evaluate-plots``.

The evaluation, its plots (matplotlib) and Dask (the cluster extra) are imported when a
command runs, not at start. ``cluster_options`` and ``evaluate_config`` are shared with
``motiontree sweep``.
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


SCHEDULER_HELP = ("A Dask scheduler's address (tcp://HOST:8786, tls://...) to run on; it runs "
                  "whatever its clients send, so use only one you trust. Default: a local "
                  "cluster of --workers processes on 127.0.0.1.")
GRAPH_HELP = "Motion graph: builtin:default or a graph spec TOML file (default builtin:default)."


def cluster_options(command: str, scheduler: str | None, workers: int, tls_ca_file: Path | None,
                    tls_cert: Path | None, tls_key: Path | None,
                    connect_timeout: float | None) -> Any:
    """The ``ClusterConfig`` of the options, checked; the cluster extra is required unless
    the runs stay in this process (one worker, no scheduler)."""
    from motiontree.experiments.evaluate import CLUSTER_DEFAULTS, ClusterConfig

    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if connect_timeout is not None:
        float_option(connect_timeout, "--connect-timeout", 0.0, 3600.0, lo_open=True, unit="s")
    if scheduler is not None or workers > 1:
        require_extra(command, "cluster")
    config = ClusterConfig(
        scheduler=scheduler, workers=workers,
        tls_ca_file=None if tls_ca_file is None else str(tls_ca_file),
        tls_cert=None if tls_cert is None else str(tls_cert),
        tls_key=None if tls_key is None else str(tls_key),
        connect_timeout_s=(connect_timeout if connect_timeout is not None
                           else CLUSTER_DEFAULTS.connect_timeout_s),
    )
    from motiontree.experiments.evaluate.executors import check_cluster_config

    check_cluster_config(config)
    return config


def check_budget(tests: int | None, budget_ms: float | None, interval_ms: float) -> None:
    """``InputError`` unless the budget and frame interval make a valid ``BudgetSpec``."""
    from motiontree.control import BudgetSpec

    try:
        BudgetSpec(interval_s=interval_ms / 1e3, tests=tests,
                   budget_s=None if budget_ms is None else budget_ms / 1e3)
    except ValueError as exc:
        raise InputError(str(exc)) from None


def evaluate_config(*, cell: float | None, problems: int | None, planners: str | None,
                    interval_ms: float | None, time_limit: float | None, workers: int,
                    seed: int, graph: str | None) -> Any:
    """The ``EvaluateConfig`` of the options both commands share, checked (budget aside)."""
    from motiontree.experiments.evaluate import EVALUATE_DEFAULTS, parse_planners

    if problems is not None and problems < 1:
        raise InputError(f"--problems must be at least 1, got {problems}")
    if cell is not None and not (math.isfinite(cell) and cell > 0):
        raise InputError(f"--cell must be a positive number of metres, got {cell}")
    seed_option(seed)
    if interval_ms is not None:
        float_option(interval_ms, "--interval-ms", LIMITS.min_interval_ms, 1e3, unit="ms")
    if time_limit is not None:
        float_option(time_limit, "--time-limit", 0.0, LIMITS.max_sim_s, lo_open=True, unit="s")
    if graph is not None and not graph.strip():
        raise InputError("--graph: empty graph spec")
    d = EVALUATE_DEFAULTS
    return replace(
        d,
        cell_m=cell if cell is not None else d.cell_m,
        problems=problems if problems is not None else d.problems,
        planners=parse_planners(planners) if planners is not None else d.planners,
        interval_ms=interval_ms if interval_ms is not None else d.interval_ms,
        time_limit_s=time_limit if time_limit is not None else d.time_limit_s,
        workers=workers, seed=seed, graph=graph if graph is not None else d.graph,
    )


def progress_bar(console: Console, label: str) -> tuple[Progress, Any]:
    """A transient progress bar of runs on ``console`` and its ``progress(done, total)``."""
    bar = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(),
                   TextColumn("runs"), TimeRemainingColumn(), console=console, transient=True)
    task = bar.add_task("runs", total=None)

    def progress(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)

    return bar, progress


TLS_CA_HELP = "CA certificate(s) (PEM) for a tls:// scheduler (Dask's Security tls_ca_file)."
TLS_CERT_HELP = "This client's certificate (PEM) for a tls:// scheduler."
TLS_KEY_HELP = "This client's private key (PEM), unless --tls-cert holds it."
CONNECT_HELP = "Seconds to wait for --scheduler before giving up (default 10)."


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
                                        "canned, greedy, fmt0 ... fmt5, mm, mm-blind "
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
    workers: int = typer.Option(1, "--workers", help="Local worker processes running "
                                "problems in parallel (a Dask LocalCluster on 127.0.0.1 when "
                                "above 1)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the problem choice and the autopilot."),
    graph: str | None = typer.Option(None, "--graph", help=GRAPH_HELP),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    tls_ca_file: Path | None = typer.Option(None, "--tls-ca-file", help=TLS_CA_HELP),
    tls_cert: Path | None = typer.Option(None, "--tls-cert", help=TLS_CERT_HELP),
    tls_key: Path | None = typer.Option(None, "--tls-key", help=TLS_KEY_HELP),
    connect_timeout: float | None = typer.Option(None, "--connect-timeout", help=CONNECT_HELP),
    out: Path = typer.Option(..., "--out", help="Folder for results.csv, summary.csv, "
                             "evaluation.json and the plots."),
    force: bool = typer.Option(False, "--force", help="Replace earlier results in --out."),
) -> None:
    """Compare the canned table, greedy choice, motion matching and the motion tree on
    benchmark maps."""
    from motiontree.experiments.evaluate import (
        EVALUATE_DEFAULTS,
        check_output_dir,
        open_executor,
        plan_evaluation,
        run_evaluation,
        write_evaluation,
    )

    if budget_tests is not None and budget_ms is not None:
        raise InputError("choose one budget: --budget-tests N or --budget-ms MS")
    base = evaluate_config(cell=cell, problems=problems, planners=planners,
                           interval_ms=interval_ms, time_limit=time_limit, workers=workers,
                           seed=seed, graph=graph)
    tests = budget_tests if budget_tests is not None else (
        None if budget_ms is not None else EVALUATE_DEFAULTS.budget_tests)
    check_budget(tests, budget_ms, base.interval_ms)
    config = replace(base, budget_tests=tests, budget_ms=budget_ms)
    cluster = cluster_options("evaluate", scheduler, workers, tls_ca_file, tls_cert, tls_key,
                              connect_timeout)
    check_output_dir(out, force)
    plan = plan_evaluation(str(map_path), str(scen_path), config, bucket=bucket, count=problems)
    console = Console(stderr=True)
    bar, progress = progress_bar(console, "evaluating")
    with open_executor(cluster) as executor, bar:
        result = run_evaluation(plan, progress, executor)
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
