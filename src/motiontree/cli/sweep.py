"""``motiontree sweep``: many maps x cell sizes x budgets x planners into one results table.

Dask (the cluster extra) is imported when the sweep runs on it, not at start.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from motiontree.cli._app import app
from motiontree.cli.evaluate import (
    CONNECT_HELP,
    GRAPH_HELP,
    SCHEDULER_HELP,
    TLS_CA_HELP,
    TLS_CERT_HELP,
    TLS_KEY_HELP,
    _num,
    check_budget,
    cluster_options,
    evaluate_config,
    progress_bar,
)
from motiontree.control.config import CONTROL_DEFAULTS
from motiontree.errors import InputError


def _summary_table(summary: list[dict[str, Any]], title: str) -> Table:
    t = Table(title=title, box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
    for col in ("budget", "planner"):
        t.add_column(col, no_wrap=True)
    for col in ("runs", "goal", "t/opt", "stops\n/min", "coll", "oob", "errors", "crashes",
                "hangs"):
        t.add_column(col, justify="right", no_wrap=True)
    for s in summary:
        t.add_row(s["budget"], s["planner"], str(s["problems"]), f"{s['reached']}",
                  _num(s["median_time_ratio"], ".2f"), _num(s["stops_per_min"], ".2f"),
                  str(s["collision_frames"]), str(s["out_of_bounds_frames"]),
                  str(s["errors"]), str(s["crashes"]), str(s["hangs"]))
    return t


@app.command("sweep")
def sweep_cmd(
    maps: list[str] = typer.Option(..., "--maps", help="Moving AI maps: a folder (every .map "
                                   "in it), a glob in quotes or a .map file; repeat for more. "
                                   "Each map's scenario is NAME.map.scen or the one "
                                   "STEM*.scen beside it."),
    planners: str | None = typer.Option(None, "--planners", help="Comma-separated, from "
                                        "canned, greedy, fmt0 ... fmt5, mm, mm-blind "
                                        "(default all)."),
    budgets: str = typer.Option(str(CONTROL_DEFAULTS.tests_per_frame), "--budgets",
                                help="Comma-separated planner budgets per frame: feasibility "
                                "tests (200; runs repeat exactly) or milliseconds (2ms)."),
    cells: str = typer.Option("2.5", "--cells", help="Comma-separated metres per map cell."),
    problems: int | None = typer.Option(None, "--problems", help="Problems per map and cell "
                                        "size, spread over the buckets (default 20)."),
    interval_ms: float | None = typer.Option(None, "--interval-ms", help="Frame interval "
                                             f"(default {CONTROL_DEFAULTS.interval_s * 1e3:.1f}"
                                             " ms)."),
    time_limit: float | None = typer.Option(None, "--time-limit", help="Simulated seconds per "
                                            "run (default 90)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the problem choice and the autopilot."),
    graph: str | None = typer.Option(None, "--graph", help=GRAPH_HELP),
    workers: int = typer.Option(1, "--workers", help="Local worker processes (a Dask "
                                "LocalCluster on 127.0.0.1 when above 1)."),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    tls_ca_file: Path | None = typer.Option(None, "--tls-ca-file", help=TLS_CA_HELP),
    tls_cert: Path | None = typer.Option(None, "--tls-cert", help=TLS_CERT_HELP),
    tls_key: Path | None = typer.Option(None, "--tls-key", help=TLS_KEY_HELP),
    connect_timeout: float | None = typer.Option(None, "--connect-timeout", help=CONNECT_HELP),
    max_runs: int | None = typer.Option(None, "--max-runs", help="Stop after this many new "
                                        "rows (a later sweep resumes)."),
    out: Path = typer.Option(..., "--out", help="Folder of the results table (results.csv, "
                             "appended as runs finish), summary.csv and sweep.json."),
    force: bool = typer.Option(False, "--force", help="Remove this folder's earlier sweep "
                               "outputs and start over (rows present are kept otherwise)."),
) -> None:
    """Run many maps, cell sizes, budgets and planners into one results table; an interrupted
    sweep resumes where it stopped."""
    from motiontree.experiments.evaluate import open_executor
    from motiontree.experiments.sweep import (
        SweepConfig,
        check_sweep_dir,
        open_table,
        parse_budgets,
        parse_cells,
        plan_sweep,
        run_sweep,
        write_summary,
    )

    base = evaluate_config(cell=None, problems=problems, planners=planners,
                           interval_ms=interval_ms, time_limit=time_limit, workers=workers,
                           seed=seed, graph=graph)
    swept_budgets = parse_budgets(budgets)
    for b in swept_budgets:
        check_budget(b.tests, b.ms, base.interval_ms)
    if max_runs is not None and max_runs < 1:
        raise InputError(f"--max-runs must be at least 1, got {max_runs}")
    cluster = cluster_options("sweep", scheduler, workers, tls_ca_file, tls_cert, tls_key,
                              connect_timeout)
    check_sweep_dir(out)
    plan = plan_sweep(maps, SweepConfig(evaluate=base, cells=parse_cells(cells),
                                        budgets=swept_budgets))
    console = Console(stderr=True)
    with open_executor(cluster) as executor:
        table = open_table(out, force)
        bar, progress = progress_bar(console, "sweeping")
        with bar:
            outcome = run_sweep(plan, table, executor, max_runs=max_runs, progress=progress)
    where = {"scheduler": scheduler, "workers": workers}
    paths = write_summary(outcome, plan, out, where)
    Console().print(_summary_table(
        outcome.summary, f"sweep: {len(plan.maps)} maps, {len(plan.groups)} groups, "
        f"{len(outcome.rows)} rows"))
    console.print(f"ran {outcome.ran} runs, kept {outcome.kept} rows from before; "
                  f"{outcome.missing} rows still to run")
    console.print("coll / oob: collision / out-of-bounds frames; errors include crashes "
                  "(a run that raised) and hangs (a run stopped at its wall-clock limit: the "
                  f"time limit plus {plan.config.evaluate.timeout_margin_s:g} s)")
    console.print(f"written: results.csv, {', '.join(p.name for p in paths)} in {out}")
