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
from motiontree.control import BudgetSpec, check_output_dir, read_commands
from motiontree.control.runner import FRAME_LOG, OUTPUT_FILES, run_to_files
from motiontree.errors import InputError
from motiontree.graph import load_graph
from motiontree.planner import DEFAULT_STRATEGY, ChoiceStats, get_strategy
from motiontree.scene import load_scene

# Runs shorter than this (wall clock) finish before a progress bar would be worth drawing.
_PROGRESS_AFTER_S = 2.0


class _LazyProgress:
    """A rich progress bar that only appears once the run has taken a few seconds, and only on
    a terminal."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.t0 = time.perf_counter()
        self.bar: Progress | None = None
        self.task: Any = None

    def __call__(self, frame: int, total: int) -> None:
        if self.bar is None:
            # Not into a pipe or a log: a bar there is noise, and its last line would break
            # the one-line error of a run that fails.
            if not self.console.is_terminal:
                return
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
        *_soak_rows(s),
        ("written to", str(out)),
    ]
    for k, v in rows:
        t.add_row(k, v)
    return t


def _soak_rows(s: dict[str, Any]) -> list[tuple[str, str]]:
    """Rows for a roaming or real-time run: goals, and frame times as a player sees them."""
    rows = []
    r = s.get("roam")
    if r:
        rows.append(("goals", f"{r['goals_reached']} reached, {r['goals_given_up']} given up"))
    f = s.get("frame_times") or {}
    if s.get("realtime") and f.get("frames"):
        rows.append(("frame time", f"mean {f['mean_ms']:.1f} ms, p99 {f['p99_ms']:.1f} ms, max "
                     f"{f['max_after_startup_ms']:.1f} ms after start-up; "
                     f"{f['over_2x_after_startup']} over 2x the interval"))
    return rows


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
                                       "canned, greedy or fmt0 ... fmt5 (the tree with that "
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
    roam: bool = typer.Option(False, "--roam", help="With --autopilot: a new random reachable "
                              "goal on every arrival, until --seconds are up (a soak)."),
    realtime: bool = typer.Option(False, "--realtime", help="Pace the frames in real time: "
                                  "each starts one frame interval after the last, so frame "
                                  "overruns show as a player would see them."),
    frame_log: bool = typer.Option(False, "--frame-log", help="Also write frames.csv: each "
                                   "frame's wall-clock length, work and overrun (ms)."),
) -> None:
    """Run the avatar without a window and write its trajectory, commands and summary.

    The rows go to the files as the run goes (a temporary file beside each, renamed into
    place at the end), so an hour's run holds no more in memory than a minute's."""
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
    if roam and not autopilot:
        raise InputError("--roam needs --autopilot (it gives the autopilot its goals)")
    protect = [commands] if commands is not None else []
    names = list(OUTPUT_FILES) + ([FRAME_LOG] if frame_log else [])
    check_output_dir(out, force, protect, names)
    records = read_commands(commands) if commands is not None else None
    the_scene = load_scene(scene)
    the_graph = load_graph(graph)
    the_stats = ChoiceStats.load(stats) if stats is not None else None
    kwargs = _planner_kwargs(planner, strategy, the_stats)

    if planner is not None:
        label = planner
    else:
        chosen = get_strategy(kwargs["strategy"])
        label = f"strategy {chosen.number} ({chosen.name})"
    console = Console(stderr=True)
    progress = _LazyProgress(console)
    try:
        summary = run_to_files(
            the_scene, the_graph, out, budget=spec, force=force, protect=protect,
            commands=records, autopilot=autopilot, seconds=seconds, seed=seed,
            roam=roam, realtime=realtime, frame_log=frame_log,
            summary_extra={"scene": scene, "graph": graph, "planner": label},
            progress=progress, **kwargs,
        )
    finally:
        progress.close()
    Console().print(_summary_table(summary, out))
    if summary.get("autopilot_goal_reachable") is False and not roam:
        console.print("note: the autopilot found no way to the goal (walled in?); it headed "
                      "straight for it until the time was up.")
    if not spec.deterministic:
        console.print("note: a time budget depends on this machine's speed; use --budget-tests "
                      "for runs that replay exactly.")
