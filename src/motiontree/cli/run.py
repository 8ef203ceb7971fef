"""``motiontree run``: a headless run driven by the autopilot or a recorded command log."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from motiontree.cli._app import app
from motiontree.cli.options import float_option, run_length_option, seed_option
from motiontree.control import BudgetSpec, check_output_dir, read_commands, run_headless, write_run
from motiontree.errors import InputError
from motiontree.graph import load_graph
from motiontree.planner import DEFAULT_STRATEGY, ChoiceStats
from motiontree.scene import load_scene

# Runs shorter than this (wall clock) finish before a progress bar would be worth drawing.
_PROGRESS_AFTER_S = 2.0


class _LazyProgress:
    """A rich progress bar that only appears once the run has taken a few seconds."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.t0 = time.perf_counter()
        self.bar: Progress | None = None
        self.task: Any = None

    def __call__(self, frame: int, total: int) -> None:
        if self.bar is None:
            if time.perf_counter() - self.t0 < _PROGRESS_AFTER_S or frame >= total:
                return
            self.bar = Progress(
                TextColumn("running"),
                BarColumn(),
                TextColumn("{task.completed}/{task.total} frames"),
                TimeRemainingColumn(),
                console=self.console,
                transient=True,
            )
            self.bar.start()
            self.task = self.bar.add_task("run", total=total)
        self.bar.update(self.task, completed=frame)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _summary_table(s: dict[str, Any], out: Path) -> Table:
    t = Table(title=f"run: {s['scene']}", show_header=False)
    t.add_column("what", style="bold")
    t.add_column("value")
    b = s["budget"]
    if b["kind"] == "tests":
        budget = f"{b['tests']} tests per frame"
    elif b["kind"] == "fixed_time":
        budget = f"{b['budget_ms']:.2f} ms per frame"
    else:
        budget = f"spare time ({b['interval_ms']:.1f} ms frame - {b['render_ms']:.1f} ms render)"
    goal = f"yes, after {s['time_to_goal_s']:.2f} s" if s["reached_goal"] else "no"
    rows = [
        ("planner", s["planner"]),
        ("budget", budget),
        ("driver", s["mode"]),
        ("reached goal", goal),
        ("frames", f"{s['frames']} ({s['sim_seconds']:.2f} s simulated)"),
        ("mean tree size", f"{s['mean_tree_size']:.1f} nodes (max {s['max_tree_size']})"),
        ("forced stops", str(s["forced_stops"])),
        ("collisions", str(s["collisions"])),
        ("clip changes", str(s["clip_changes"])),
        ("run speed", f"{s['sim_fps']:.0f} frames/s" if s["sim_fps"] else "-"),
        ("written to", str(out)),
    ]
    for k, v in rows:
        t.add_row(k, v)
    return t


def _planner_kwargs(planner: str | None, strategy: str | None,
                    stats: ChoiceStats | None) -> dict[str, Any]:
    """``run_headless``'s keyword arguments for ``--planner`` or ``--strategy`` (one of them)."""
    if planner is not None and strategy is not None:
        raise InputError("choose one: --planner NAME or --strategy N (fmtN is strategy N)")
    if planner is None:
        text = strategy if strategy is not None else str(DEFAULT_STRATEGY)
        return {"strategy": int(text) if text.strip().isdigit() else text, "stats": stats}
    from motiontree.experiments.evaluate.planners import planner_run_kwargs

    try:
        return planner_run_kwargs(planner, stats)
    except ValueError as exc:
        raise InputError(f"--planner: {exc}") from None


@app.command("run")
def run(
    scene: str = typer.Option(..., "--scene", help="Scene: builtin:maze, builtin:obstacles, "
                              "a .toml, an ASCII maze or a Moving AI .map."),
    graph: str = typer.Option("builtin:default", "--graph", help="Motion graph spec."),
    planner: str | None = typer.Option(None, "--planner", help="Controller: mm, mm-blind, "
                                       "canned, greedy or fmt0 ... fmt4 (the tree with that "
                                       "strategy; default fmt5)."),
    strategy: str | None = typer.Option(None, "--strategy", help="The tree's exploration "
                                        "strategy 0-5 or its name (default 5, trajectory)."),
    interval_ms: float = typer.Option(1000.0 / 30.0, "--interval-ms",
                                      help="Frame interval at the minimal frame rate "
                                      "(at most 66.7 ms = 15 fps)."),
    render_ms: float = typer.Option(0.0, "--render-ms",
                                    help="Simulated render cost per frame, taken from the "
                                    "spare time."),
    budget_tests: int | None = typer.Option(None, "--budget-tests",
                                            help="Planner budget: this many feasibility tests "
                                            "per frame (deterministic, replays exactly)."),
    budget_ms: float | None = typer.Option(None, "--budget-ms",
                                           help="Planner budget: this many milliseconds per "
                                           "frame (default: the spare time of the frame)."),
    autopilot: bool = typer.Option(False, "--autopilot", help="Let the simulated user steer."),
    commands: Path | None = typer.Option(None, "--commands", help="Replay this command log."),
    seconds: float = typer.Option(60.0, "--seconds", help="Stop after this much simulated time."),
    seed: int = typer.Option(0, "--seed", help="Seed of the autopilot's reaction times."),
    stats: Path | None = typer.Option(None, "--stats",
                                      help="Choice statistics (JSON) for strategies 3 and 4."),
    out: Path = typer.Option(..., "--out", help="Folder for trajectory.csv, commands.jsonl "
                             "and summary.json."),
    force: bool = typer.Option(False, "--force", help="Replace earlier output files in --out."),
) -> None:
    """Run the avatar without a window and write its trajectory, commands and summary."""
    if autopilot == (commands is not None):
        raise InputError("choose exactly one driver: --autopilot or --commands LOG")
    if budget_tests is not None and budget_ms is not None:
        raise InputError("choose one budget: --budget-tests N or --budget-ms MS")
    run_length_option(seconds, interval_ms)
    seed_option(seed)
    float_option(render_ms, "--render-ms", 0.0, 1e3, unit="ms")
    if budget_ms is not None:
        float_option(budget_ms, "--budget-ms", 0.0, 1e3, unit="ms")
    try:
        spec = BudgetSpec(
            interval_s=interval_ms / 1e3,
            render_s=render_ms / 1e3,
            tests=budget_tests,
            budget_s=None if budget_ms is None else budget_ms / 1e3,
        )
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if not seconds > 0:
        raise InputError(f"--seconds must be positive, got {seconds}")
    protect = [commands] if commands is not None else []
    check_output_dir(out, force, protect)
    records = read_commands(commands) if commands is not None else None
    the_scene = load_scene(scene)
    the_graph = load_graph(graph)
    the_stats = ChoiceStats.load(stats) if stats is not None else None
    kwargs = _planner_kwargs(planner, strategy, the_stats)

    console = Console(stderr=True)
    progress = _LazyProgress(console)
    try:
        result = run_headless(
            the_scene, the_graph, budget=spec,
            commands=records, autopilot=autopilot, seconds=seconds, seed=seed,
            progress=progress, **kwargs,
        )
    finally:
        progress.close()
    result.summary["scene"] = scene
    result.summary["graph"] = graph
    result.summary["planner"] = planner if planner is not None else (
        f"strategy {result.summary['strategy']} ({result.summary['strategy_name']})")
    write_run(result, out, force=force, protect=protect)
    Console().print(_summary_table(result.summary, out))
    if result.summary.get("autopilot_goal_reachable") is False:
        console.print("note: the autopilot found no way to the goal (walled in?); it headed "
                      "straight for it until the time was up.")
    if not spec.deterministic:
        console.print("note: a time budget depends on this machine's speed; use --budget-tests "
                      "for runs that replay exactly.")
