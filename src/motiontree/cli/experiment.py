"""``motiontree experiment ...``: the paper's evaluation, headless, CSV first, plots from CSV.

Each command imports its experiment when it runs, so matplotlib (through the figures) and
the viewer load only for the commands that draw or render.
"""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from motiontree.cli._app import app
from motiontree.cli.extras import require_extra
from motiontree.errors import InputError
from motiontree.experiments.config import (
    NAVIGATION_DEFAULTS,
    POSITIONS_DEFAULTS,
    RESPONSIVENESS_DEFAULTS,
    TREE_SIZE_DEFAULTS,
    VERSATILE_DEFAULTS,
)
from motiontree.planner.config import PlannerConfig

experiment_app = typer.Typer(
    help="Reproduce the paper's evaluation: tree size, visited positions, versatile motions.",
    no_args_is_help=True,
)
app.add_typer(experiment_app, name="experiment")

_console = Console(stderr=True)


def _strategies(text: str) -> tuple[int, ...]:
    from motiontree.planner import get_strategy

    out = []
    for tok in (t.strip() for t in text.split(",")):
        if not tok:
            continue
        out.append(get_strategy(int(tok) if tok.isdigit() else tok).number)
    if not out:
        raise InputError("give at least one strategy (e.g. --strategies 0,1,2,3,4)")
    return tuple(dict.fromkeys(out))


def _joined(values: tuple[float, ...]) -> str:
    """A default tuple as the comma-separated text its option takes: ``0,1,2`` or ``10,20``."""
    return ",".join(f"{v:g}" for v in values)


def _numbers(text: str, what: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise InputError(f"{what} must be numbers separated by commas, got {text!r}") from None
    if not vals:
        raise InputError(f"give at least one value for {what}")
    return vals


class _Bars:
    """Two rich bars: the runs of an experiment and the frames of the current run."""

    def __init__(self) -> None:
        self.bar = Progress(TextColumn("{task.description:<34}"), BarColumn(),
                            TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                            console=_console, transient=True)
        self.runs = self.bar.add_task("starting", total=1)
        self.frames = self.bar.add_task("frames", total=1)

        # Bars only on a terminal: piped output gets the results, not a trail of redraws.
        self.live = _console.is_terminal

    def __enter__(self) -> _Bars:
        if self.live:
            self.bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.live:
            self.bar.stop()

    def on_run(self, done: int, total: int, label: str) -> None:
        if self.live:
            self.bar.update(self.runs, completed=done, total=max(total, 1), description=label)

    def progress(self, frame: int, total: int) -> None:
        if self.live:
            self.bar.update(self.frames, completed=frame, total=max(total, 1))


def _tree_size_table(rows: list[dict[str, Any]]) -> Table:
    t = Table(title="mean tree size (nodes)")
    intervals = sorted({r["interval_ms"] for r in rows})
    t.add_column("strategy")
    for iv in intervals:
        t.add_column(f"{iv:g} ms", justify="right")
    for s in sorted({r["strategy"] for r in rows}):
        by = {r["interval_ms"]: r for r in rows if r["strategy"] == s}
        name = next(r["strategy_name"] for r in rows if r["strategy"] == s)
        t.add_row(f"{s} {name}", *(f"{by[iv]['mean_tree_size']:.0f}" if iv in by else "-"
                                   for iv in intervals))
    return t


_SCENE = typer.Option(NAVIGATION_DEFAULTS.scene, "--scene", help="Scene of the navigation.")
_GRAPH = typer.Option(NAVIGATION_DEFAULTS.graph, "--graph", help="Motion graph spec.")
_COMMANDS = typer.Option(None, "--commands", help="A recorded command log (commands.jsonl of "
                         "'motiontree run' or the viewer's R key); default: an autopilot run.")
_TRAJ = typer.Option(None, "--trajectory", help="Trajectory CSV of that recording, for its clip "
                     "sequence (default: trajectory.csv beside the log).")
_STATS = typer.Option(None, "--stats", help="Choice statistics for types 3 and 4 (default: made "
                      "from autopilot runs with other seeds).")
_RATE = typer.Option(None, "--tests-per-ms", help="Feasibility tests per ms of spare time for "
                     "the tests budget (default: calibrated on this machine).")
_RENDER = typer.Option(TREE_SIZE_DEFAULTS.render_ms, "--render-ms",
                       help="Simulated render cost per frame (ms).")
_MAX_DEPTH = typer.Option(PlannerConfig.max_depth, "--max-depth", help="Depth cut-off of the tree.")
_MAX_NODES = typer.Option(PlannerConfig.max_nodes, "--max-nodes", help="Node capacity of the tree.")
_SEED = typer.Option(0, "--seed", help="Seed of the autopilot recording.")
_FORCE = typer.Option(False, "--force", help="Replace earlier outputs in --out.")


@experiment_app.command("tree-size")
def tree_size(
    scene: str = _SCENE,
    graph: str = _GRAPH,
    commands: Path | None = _COMMANDS,
    trajectory: Path | None = _TRAJ,
    strategies: str = typer.Option(_joined(TREE_SIZE_DEFAULTS.strategies), "--strategies",
                                   help="Strategies to compare."),
    intervals: str = typer.Option(_joined(TREE_SIZE_DEFAULTS.intervals_ms), "--intervals",
                                  help="Frame intervals in ms."),
    mode: str = typer.Option(TREE_SIZE_DEFAULTS.mode, "--mode", help="path: force the recorded "
                             "clips; closed: replay the commands and let each strategy choose."),
    budget: str = typer.Option(TREE_SIZE_DEFAULTS.budget, "--budget", help="tests: calibrated "
                               "tests per ms (deterministic); wall: real time on this machine."),
    timing: str = typer.Option(TREE_SIZE_DEFAULTS.timing, "--timing", help="real: clips play at "
                               "their own rate; frame-locked: one clip frame per render frame."),
    render_ms: float = _RENDER,
    tests_per_ms: float | None = _RATE,
    max_depth: int = _MAX_DEPTH,
    max_nodes: int = _MAX_NODES,
    stats: Path | None = _STATS,
    seed: int = _SEED,
    out: Path = typer.Option(..., "--out", help="Folder for tree_size.csv/.json/.png."),
    force: bool = _FORCE,
) -> None:
    """Mean tree size per strategy and frame interval (the paper's Fig. 9)."""
    require_extra("experiment tree-size", "plots")
    from motiontree.experiments.tree_size import tree_size_experiment

    cfg = replace(TREE_SIZE_DEFAULTS, strategies=_strategies(strategies),
                  intervals_ms=_numbers(intervals, "--intervals"), mode=mode, budget=budget,
                  timing=timing, render_ms=render_ms, tests_per_ms=tests_per_ms,
                  max_depth=max_depth, max_nodes=max_nodes, seed=seed)
    with _Bars() as bars:
        res = tree_size_experiment(scene, graph, cfg, out, commands=commands,
                                   trajectory=trajectory, stats_path=stats, force=force,
                                   on_run=bars.on_run, progress=bars.progress)
    Console().print(_tree_size_table(res["rows"]))
    rate = res["config"]["tests_per_ms"]
    if rate is not None:
        Console().print(f"budget: {rate:.1f} tests per ms of spare time "
                        f"({render_ms:g} ms render per frame)")
    Console().print(f"written: {', '.join(str(p) for p in res['paths'])}")


@experiment_app.command("positions")
def positions(
    scene: str = _SCENE,
    graph: str = _GRAPH,
    commands: Path | None = _COMMANDS,
    trajectory: Path | None = _TRAJ,
    frame: int | None = typer.Option(None, "--frame", help="Frame of the navigation (default: "
                                     "one in a straight corridor)."),
    strategies: str = typer.Option(_joined(POSITIONS_DEFAULTS.strategies), "--strategies",
                                   help="One panel each."),
    interval_ms: float = typer.Option(POSITIONS_DEFAULTS.interval_ms, "--interval",
                                      help="Frame interval in ms."),
    budget: str = typer.Option(POSITIONS_DEFAULTS.budget, "--budget", help="tests or wall."),
    render_ms: float = _RENDER,
    tests_per_ms: float | None = _RATE,
    max_depth: int = _MAX_DEPTH,
    max_nodes: int = _MAX_NODES,
    stats: Path | None = _STATS,
    seed: int = _SEED,
    out: Path = typer.Option(..., "--out", help="Folder for positions.csv/.json/.png."),
    force: bool = _FORCE,
) -> None:
    """Future root positions held in the tree at one frame, per strategy (Fig. 10)."""
    require_extra("experiment positions", "plots")
    from motiontree.experiments.positions import positions_experiment

    cfg = replace(POSITIONS_DEFAULTS, strategies=_strategies(strategies), interval_ms=interval_ms,
                  budget=budget, render_ms=render_ms, tests_per_ms=tests_per_ms,
                  max_depth=max_depth, max_nodes=max_nodes, frame=frame, seed=seed)
    with _Bars() as bars:
        res = positions_experiment(scene, graph, cfg, out, commands=commands,
                                   trajectory=trajectory, stats_path=stats, force=force,
                                   on_run=bars.on_run, progress=bars.progress)
    info = res["info"]
    t = Table(title="tree size at the chosen frame")
    t.add_column("strategy")
    t.add_column("nodes", justify="right")
    for name, n in info["sizes"].items():
        t.add_row(name, str(n))
    Console().print(t)
    Console().print(f"frame {info['frame']} (t = {info['t']:.2f} s), playing {info['clip']}")
    Console().print(f"written: {', '.join(str(p) for p in res['paths'])}")


@experiment_app.command("versatile")
def versatile(
    scene: str = typer.Option(VERSATILE_DEFAULTS.scene, "--scene",
                              help="Scene with low obstacles."),
    graph: str = _GRAPH,
    strategy: str = typer.Option(str(VERSATILE_DEFAULTS.strategy), "--strategy",
                                 help="Strategy steering the run."),
    interval_ms: float = typer.Option(VERSATILE_DEFAULTS.interval_ms, "--interval",
                                      help="Frame interval in ms."),
    tests: int = typer.Option(VERSATILE_DEFAULTS.tests, "--budget-tests",
                              help="Feasibility tests per frame."),
    seconds: float = typer.Option(VERSATILE_DEFAULTS.seconds, "--seconds",
                                  help="Simulation time limit."),
    renderer: str = typer.Option("auto", "--renderer", help="auto, offscreen or matplotlib."),
    seed: int = _SEED,
    out: Path = typer.Option(..., "--out", help="Folder for versatile.csv, stills, config."),
    force: bool = _FORCE,
) -> None:
    """How the autopilot's avatar passes each low obstacle (Fig. 11), with stills."""
    require_extra("experiment versatile", "plots")
    from motiontree.experiments.versatile import versatile_experiment

    if tests < 0:
        raise InputError(f"--budget-tests must be >= 0, got {tests}")
    if not seconds > 0:
        raise InputError(f"--seconds must be positive, got {seconds}")
    cfg = replace(VERSATILE_DEFAULTS, scene=scene, graph=graph, strategy=_strategies(strategy)[0],
                  interval_ms=interval_ms, tests=tests, seconds=seconds, seed=seed)
    try:
        from motiontree.control import check_interval

        check_interval(interval_ms / 1e3)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    with _Bars() as bars:
        bars.on_run(0, 1, "autopilot run")
        res = versatile_experiment(cfg, out, renderer=renderer, force=force,
                                   progress=bars.progress)
    t = Table(title=f"obstacles passed ({scene})")
    for c in ("obstacle", "pass", "time", "clip", "head (m)", "clips during the pass"):
        t.add_column(c)
    for p in res["passes"]:
        t.add_row(p["obstacle"], p["pass"], f"{p['time']:.2f} s", p["clip"],
                  f"{p['head_height']:.2f}", p["clips_during"])
    Console().print(t)
    run = res["config"]["run"]
    Console().print(f"goal reached: {run['reached_goal']}, collisions: {run['collisions']}")
    Console().print(f"rendered stills: {res['config']['renderer']}")
    Console().print(f"written: {', '.join(str(p) for p in res['paths'])}, "
                    f"{len(res['stills']) + len(res['rendered'])} pictures")


@experiment_app.command("record-stats")
def record_stats(
    trajectories: list[Path] = typer.Argument(None, help="trajectory.csv files (or run folders) "
                                              "recorded in the scene."),
    scene: str = _SCENE,
    graph: str = _GRAPH,
    autopilot: int = typer.Option(0, "--autopilot", help="Also record this many autopilot runs "
                                  "(seeds --seed, --seed + 1, ...)."),
    seed: int = typer.Option(1, "--seed", help="First autopilot seed."),
    cell_m: float = typer.Option(NAVIGATION_DEFAULTS.stats_cell_m, "--cell-m",
                                 help="Grid cell of the statistics (m)."),
    out: Path = typer.Option(..., "--out", help="Statistics file to write (JSON)."),
    force: bool = _FORCE,
) -> None:
    """Choice statistics for strategies 3 and 4 from recorded runs in one scene."""
    from motiontree.experiments.common import check_outputs, write_config
    from motiontree.experiments.record_stats import build_stats
    from motiontree.graph import load_graph
    from motiontree.scene import load_scene

    if autopilot < 0:
        raise InputError(f"--autopilot must be >= 0, got {autopilot}")
    if out.is_dir():
        raise InputError("is a folder; give a file name for the statistics", str(out))
    cfg_path = out.with_name(out.stem + ".config.json")
    check_outputs(out.parent, [out.name, cfg_path.name], force, create=False)
    trajs = list(trajectories or [])
    the_scene = load_scene(scene)
    the_graph = load_graph(graph)
    with _Bars() as bars:
        bars.on_run(0, max(1, autopilot), "recording autopilot runs" if autopilot else "reading")
        stats, info = build_stats(the_scene, the_graph, trajs,
                                  [seed + i for i in range(autopilot)], cell_m,
                                  progress=bars.progress)
    out.parent.mkdir(parents=True, exist_ok=True)
    stats.save(out)
    write_config(cfg_path, {"experiment": "record-stats", "scene": scene, "graph": graph,
                            "output": str(out), **info})
    t = Table(title=f"choice statistics for {scene}")
    t.add_column("source")
    t.add_column("choices", justify="right")
    for s in info["sources"]:
        t.add_row(s.get("trajectory") or f"autopilot seed {s['autopilot_seed']}",
                  str(s["choices"]))
    Console().print(t)
    Console().print(f"written: {out} ({stats.n_choices} choices) and {cfg_path}")


@experiment_app.command("plot")
def plot(
    folder: Path = typer.Argument(..., help="A folder written by an experiment command."),
    scene: str | None = typer.Option(None, "--scene", help="Scene for positions and stills "
                                     "(default: the one in the configuration file)."),
    figures: Path | None = typer.Option(None, "--figures", help="For a folder of 'experiment "
                                        "all': also copy the report's figures here."),
) -> None:
    """Redraw the figures of an experiment folder from its saved CSVs."""
    require_extra("experiment plot", "plots")
    from motiontree.experiments.suite import replot

    written = replot(folder, scene, figures)
    Console().print(f"written: {', '.join(str(p) for p in written)}")


@experiment_app.command("all")
def run_all(
    out: Path = typer.Option(..., "--out", help="Folder for every experiment's outputs."),
    figures: Path | None = typer.Option(None, "--figures", help="Also copy the report's "
                                        "figures here (e.g. docs/figures)."),
    seed: int = _SEED,
    tests_per_ms: float | None = _RATE,
    slow_factor: float = typer.Option(100.0, "--slow-factor", help="The unsaturated runs "
                                      "replay as if on a machine this many times slower."),
    force: bool = _FORCE,
) -> None:
    """Every experiment of docs/EXPERIMENTS.md, then its figures (minutes, not seconds)."""
    require_extra("experiment all", "plots")
    from motiontree.experiments.suite import run_suite

    with _Bars() as bars:
        summary = run_suite(out, figures, seed=seed, tests_per_ms=tests_per_ms,
                            slow_factor=slow_factor, force=force, on_run=bars.on_run,
                            progress=bars.progress)
    Console().print(f"calibrated: {summary['tests_per_ms']:.1f} tests per ms")
    for name, path in summary["outputs"].items():
        Console().print(f"{name}: {path}")


@experiment_app.command("responsiveness")
def responsiveness(
    scenes: list[str] = typer.Option(list(RESPONSIVENESS_DEFAULTS.scenes), "--scene",
                                     help="Scene of the trials (repeat for several)."),
    trials: int = typer.Option(RESPONSIVENESS_DEFAULTS.trials, "--trials",
                               help="Trials per kind of change (walk90, walk180, stand90, "
                               "sweep)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the change moments and sides."),
    out: Path = typer.Option(..., "--out", help="Folder for responsiveness.csv, summary.csv, "
                             "paths.csv, config.json and a paths_SCENE.png per scene."),
    force: bool = _FORCE,
) -> None:
    """How fast each controller answers a key or a turning stick: decision and turn latency,
    overshoot, lateral overshoot, sweep error and lag, foot slide per transition."""
    require_extra("experiment responsiveness", "plots")
    from motiontree.experiments.common import check_outputs, write_config
    from motiontree.experiments.responsiveness import (
        CONTROLLERS,
        PATH_COLUMNS,
        SUMMARY_COLUMNS,
        plot_paths,
        run_responsiveness,
        summarise,
        write_rows,
    )
    from motiontree.scene import load_scene

    if trials < 1:
        raise InputError(f"--trials must be at least 1, got {trials}")
    if seed < 0:
        raise InputError(f"--seed must be >= 0, got {seed}")
    scenes = list(dict.fromkeys(scenes))
    if not scenes:
        raise InputError("give at least one --scene")
    for sc in scenes:
        load_scene(sc)  # a bad scene is an error before any trial runs
    names = ["responsiveness.csv", "summary.csv", "paths.csv", "config.json"]
    folder = check_outputs(out, names, force)
    cfg = replace(RESPONSIVENESS_DEFAULTS, scenes=tuple(scenes), trials=trials)
    with _Bars() as bars:
        bars.on_run(0, 1, "trials")
        rows, paths = run_responsiveness(cfg, CONTROLLERS, seed=seed, progress=bars.progress)
    write_rows(rows, folder / "responsiveness.csv")
    summary = summarise(rows)
    write_rows(summary, folder / "summary.csv", SUMMARY_COLUMNS)
    write_rows(paths, folder / "paths.csv", PATH_COLUMNS)
    write_config(folder / "config.json", {"experiment": "responsiveness", "seed": seed,
                                          "config": asdict(cfg),
                                          "controllers": [list(c) for c in CONTROLLERS]})
    figures = plot_paths(folder / "paths.csv", folder)
    cols = ("controller", "kind", "trials", "decision_s", "turn_s", "overshoot_m", "lateral_m",
            "sweep_mean_deg", "sweep_lag_s", "slide_cm", "unanswered", "collisions")
    for sc in scenes:
        t = Table(title=f"responsiveness on {sc}, {trials} trials per change (medians)")
        for i, c in enumerate(cols):
            t.add_column(c.replace("_", " "), justify="left" if i < 2 else "right")
        for r in summary:
            if r["scene"] != sc:
                continue
            t.add_row(*("-" if r[c] is None else (f"{r[c]:.2f}" if isinstance(r[c], float)
                                                  else str(r[c])) for c in cols))
        Console().print(t)
    Console().print(f"written: {', '.join(str(folder / n) for n in names)}, "
                    f"{', '.join(str(p) for p in figures)}")
