"""Headless runs: the frame loop (``FrameDriver``) without a window, driven by the autopilot or
a command log; trajectory files.

Glossary:
- Axes: +Y up, ground y = 0, metres, radians (degrees only in files meant for people: none
  here; headings in the trajectory are radians).
- A run steps the controller at a fixed frame interval ``dt`` (the budget spec's interval) for
  at most ``seconds`` of simulation time, stopping early when the root reaches the goal (with
  the autopilot; a replay stops at the goal or where its log ends).
- Trajectory: one row per frame (``TRAJECTORY_COLUMNS``), world space; the AABB is the
  avatar's collision box for the clip frame shown.
- Collisions are counted from the trajectory rows alone, against the scene's boxes and floor
  bounds (touching is free), independently of the planner's bookkeeping.
- A run with a test-count budget is deterministic: replaying its command log gives the same
  trajectory to the bit. With a time budget the tree, and so the clips, depend on the machine.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.control.autopilot import Autopilot
from motiontree.control.budget import BudgetSpec
from motiontree.control.config import (
    AUTOPILOT_DEFAULTS,
    CONTROL_DEFAULTS,
    AutopilotConfig,
    ControlConfig,
)
from motiontree.control.controller import Controller
from motiontree.control.driver import (
    INT_COLUMNS,
    STR_COLUMNS,
    TRAJECTORY_COLUMNS,
    AutopilotCommands,
    FrameDriver,
    LogCommands,
)
from motiontree.control.recording import CommandLog, CommandRecord, write_commands
from motiontree.errors import InputError
from motiontree.graph import MotionGraph, load_graph
from motiontree.graph.segments import with_decision_points
from motiontree.io import check_regular_file, check_target, replacing
from motiontree.planner import (
    DEFAULT_STRATEGY,
    ChoiceStats,
    MotionPlanner,
    Planner,
    PlannerConfig,
    get_strategy,
)
from motiontree.scene import Scene, load_scene
from motiontree.scene.collision import CollisionWorld

OUTPUT_FILES = ("trajectory.csv", "commands.jsonl", "summary.json")


@dataclass(frozen=True, eq=False)
class RunResult:
    """Everything a headless run produced (see the module glossary)."""

    trajectory: dict[str, np.ndarray]  # column name -> (N,) array, TRAJECTORY_COLUMNS order
    commands: list[CommandRecord]
    summary: dict[str, Any]
    clips_played: list[str]  # every clip started, in order, the start clip first
    # One per clip end with a new clip: (x, z) where it started, the clip before, the clip
    # chosen; what ``ChoiceStats.from_choices`` reads.
    choices: list[tuple[float, float, str, str]]

    @property
    def clip_path(self) -> list[str]:
        """The clips chosen at clip ends: pass as ``run_headless(clip_path=...)`` to replay
        the same path of clips."""
        return self.clips_played[1:]

    @property
    def frames(self) -> int:
        return int(len(self.trajectory["frame"]))


def trajectory_collisions(
    trajectory: dict[str, np.ndarray], boxes: np.ndarray, bounds: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rows whose avatar box overlaps an obstacle, and rows whose box leaves the floor.

    ``boxes (B, 6)`` and ``bounds (4,)`` in metres; returns two ``(N,)`` bool arrays. Overlap
    needs positive volume (strict inequalities), as in the collision query.
    """
    lo = np.stack([trajectory[f"aabb_min_{a}"] for a in "xyz"], axis=1).astype(np.float64)
    hi = np.stack([trajectory[f"aabb_max_{a}"] for a in "xyz"], axis=1).astype(np.float64)
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    hit = np.zeros(len(lo), dtype=bool)
    step = max(1, 2_000_000 // max(1, len(boxes)))
    for r in range(0, len(lo), step):
        a, b = lo[r : r + step, None, :], hi[r : r + step, None, :]
        overlap = np.all((a < boxes[None, :, 3:]) & (boxes[None, :, :3] < b), axis=2)
        hit[r : r + step] = overlap.any(axis=1)
    bd = np.asarray(bounds, dtype=np.float64)
    out = (lo[:, 0] < bd[0]) | (lo[:, 2] < bd[1]) | (hi[:, 0] > bd[2]) | (hi[:, 2] > bd[3])
    return hit, out


def _load(scene: Scene | str, graph: MotionGraph | str) -> tuple[Scene, MotionGraph]:
    return (load_scene(scene) if isinstance(scene, str) else scene,
            load_graph(graph) if isinstance(graph, str) else graph)


def _clip_indices(graph: MotionGraph, names: Sequence[str | int]) -> list[int]:
    out = []
    for n in names:
        if isinstance(n, int | np.integer):
            out.append(int(n))
            continue
        try:
            out.append(graph.clipset.index(str(n)))
        except KeyError:
            raise InputError(f"clip path names clip {n!r}, which the graph does not have") from None
    return out


def run_headless(
    scene: Scene | str,
    graph: MotionGraph | str = "builtin:default",
    strategy: int | str = DEFAULT_STRATEGY,
    budget: BudgetSpec | None = None,
    *,
    commands: Sequence[CommandRecord] | None = None,
    autopilot: bool = False,
    seconds: float = 60.0,
    seed: int = 0,
    stats: ChoiceStats | str | Path | None = None,
    planner_config: PlannerConfig | None = None,
    control_config: ControlConfig = CONTROL_DEFAULTS,
    autopilot_config: AutopilotConfig = AUTOPILOT_DEFAULTS,
    clip_path: Sequence[str | int] | None = None,
    stop_at_goal: bool = True,
    progress: Callable[[int, int], None] | None = None,
    planner_factory: Callable[[MotionGraph, CollisionWorld], MotionPlanner] | None = None,
) -> RunResult:
    """Run the frame loop without a window and return the trajectory, commands and summary.

    ``scene``: a ``Scene`` or a scene spec (``builtin:maze``, a file); ``graph``: a
    ``MotionGraph`` or a graph spec. ``strategy``: 0-4 or a name. ``budget``: how each frame's
    planner budget is sized (default: 200 tests per frame at 30 fps). Exactly one driver:
    ``autopilot=True`` or ``commands`` (records of a log, replayed by time). ``seconds``: the
    simulation time limit. ``seed`` seeds the autopilot's reaction times. ``stats``: a
    ``ChoiceStats`` (or its JSON path) for strategies 3 and 4. ``clip_path``: clip names (or
    indices) forced at successive clip ends (path replay). ``progress(frame, max_frames)`` is
    called now and then. ``planner_factory(graph, world)``, when given, makes the planner
    instead (any ``MotionPlanner``); ``strategy``, ``stats`` and
    ``planner_config`` are then unused and the summary names the object's ``name``. Nothing is
    printed or written.
    """
    if (commands is None) == (not autopilot):
        raise ValueError("drive the run with the autopilot or with commands (exactly one)")
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"seconds must be a positive number, got {seconds}")
    spec = budget if budget is not None else BudgetSpec(
        interval_s=control_config.interval_s, tests=control_config.tests_per_frame
    )
    scene, graph = _load(scene, graph)
    if planner_factory is None and get_strategy(strategy).timed:
        # A strategy that decides every few tenths of a second needs the decision points.
        graph = with_decision_points(graph)
    if isinstance(stats, str | Path):
        stats = ChoiceStats.load(stats)
    world = CollisionWorld(scene.boxes, scene.bounds)
    planner: MotionPlanner
    if planner_factory is not None:
        planner = planner_factory(graph, world)
    else:
        planner = Planner(graph, world, planner_config, strategy=strategy, stats=stats)
    path = _clip_indices(graph, clip_path) if clip_path is not None else None
    ctrl = Controller(graph, scene, planner, control_config, clip_path=path)
    dt = spec.interval_s
    max_frames = int(math.floor(seconds / dt + 1e-9)) + 1
    log = CommandLog(commands) if commands is not None else None
    if log is not None:
        max_frames = min(max_frames, int(math.floor(log.end_s / dt + 1e-9)) + 1)
    source = (
        AutopilotCommands(Autopilot(scene, autopilot_config, np.random.default_rng(seed)))
        if autopilot else LogCommands(log) if log is not None else None
    )
    driver = FrameDriver(ctrl, spec.budget, source, step_s=dt, record=True)
    wall0 = time.perf_counter()
    driver.run(max_frames, stop_at_goal=stop_at_goal, progress=progress)
    wall_s = time.perf_counter() - wall0

    traj = driver.trajectory()
    played = driver.clips_played
    overruns = driver.overruns_s
    reached_t = driver.reached_t
    names = ctrl.clipset.names
    hit, out = trajectory_collisions(traj, scene.boxes, scene.bounds)
    n = len(traj["frame"])
    xz = np.stack((traj["root_x"], traj["root_z"]), axis=1)
    strat = get_strategy(strategy) if planner_factory is None else None
    summary: dict[str, Any] = {
        "scene": getattr(scene, "source", "") or getattr(scene, "name", ""),
        "graph": getattr(graph, "source", "") or getattr(graph, "name", ""),
        "mode": "autopilot" if autopilot else "replay",
        "strategy": strat.number if strat is not None else None,
        "strategy_name": strat.name if strat is not None else getattr(planner, "name", ""),
        "budget": spec.describe(),
        "seed": seed,
        "seconds_limit": seconds,
        "frames": n,
        "sim_seconds": float(traj["t"][-1]) if n else 0.0,
        "reached_goal": reached_t is not None,
        "time_to_goal_s": reached_t,
        "mean_tree_size": float(np.mean(traj["tree_size"])) if n else 0.0,
        "max_tree_size": int(np.max(traj["tree_size"])) if n else 0,
        "forced_stops": int(ctrl.forced_stops),
        "hold_frames": int(np.sum(traj["hold"])),
        "collisions": int(hit.sum()),
        "out_of_bounds": int(out.sum()),
        "clips_used": dict(sorted(Counter(played).items())),
        "clip_changes": len(played) - 1,
        "tests_total": int(np.sum(traj["tests"])),
        "mean_tests_per_frame": float(np.mean(traj["tests"])) if n else 0.0,
        "mean_grow_ms": 1e3 * driver.grow_s / max(1, n),
        "overrun_p99_ms": 1e3 * float(np.percentile(overruns, 99)) if overruns else 0.0,
        "max_overrun_ms": 1e3 * max(overruns, default=0.0),
        "camera_switches": driver.camera_switches,
        "path_length_m": float(np.hypot(*np.diff(xz, axis=0).T).sum()) if n > 1 else 0.0,
        "wall_s": wall_s,
        "sim_fps": n / wall_s if wall_s > 0 else None,
        "autopilot_replans": (source.autopilot.replans if isinstance(source, AutopilotCommands)
                              else None),
        # False when the autopilot found no way to the goal (it is walled in).
        "autopilot_goal_reachable": (source.autopilot.reachable
                                     if isinstance(source, AutopilotCommands) else None),
        "clip_names": list(names),
    }
    return RunResult(traj, driver.records or [], summary, played, driver.choices)


def write_trajectory(path: str | Path, trajectory: dict[str, np.ndarray]) -> None:
    """Write the trajectory columns as CSV with round-trip float precision."""
    cols = [trajectory[c] for c in TRAJECTORY_COLUMNS]
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(TRAJECTORY_COLUMNS)
        for row in zip(*cols, strict=True):
            w.writerow([repr(float(v)) if isinstance(v, float | np.floating) else v for v in row])


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a trajectory CSV written by ``write_trajectory``; ``InputError`` if malformed."""
    p = str(path)
    check_regular_file(path, "trajectory")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise InputError(f"cannot read the trajectory ({exc})", p) from None
    if not rows:
        raise InputError("the trajectory is empty", p)
    header = rows[0]
    missing = [c for c in TRAJECTORY_COLUMNS[:15] if c not in header]
    if missing:
        raise InputError(f"missing columns: {', '.join(missing)}", p, 1)
    cols: dict[str, list[Any]] = {c: [] for c in header}
    for ln, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"expected {len(header)} fields, got {len(row)}", p, ln)
        for c, v in zip(header, row, strict=True):
            cols[c].append(v)
    out: dict[str, np.ndarray] = {}
    for c, vals in cols.items():
        try:
            if c in STR_COLUMNS:
                out[c] = np.array(vals, dtype=object)
            elif c in INT_COLUMNS:
                out[c] = np.array([int(v) for v in vals], dtype=np.int64)
            else:
                out[c] = np.array([float(v) for v in vals], dtype=np.float64)
        except ValueError:
            raise InputError(f"column {c!r} has a value that is not a number", p) from None
    return out


def check_output_dir(out_dir: str | Path, force: bool = False,
                     protect: Sequence[str | Path] = ()) -> list[Path]:
    """The three output paths in ``out_dir`` if a run may write them, else ``InputError``.

    Refuses a path that is not a folder, output files already there (unless ``force``), and
    any output that would overwrite one of ``protect`` (e.g. the log being replayed).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("is not a folder", str(out))
    # Found before the run, not after it: the folder must be creatable below a folder.
    above = next((p for p in out.absolute().parents if p.exists()), None)
    if not out.exists() and above is not None and not above.is_dir():
        raise InputError(f"cannot create the folder: {above} is a file", str(out))
    targets = [out / name for name in OUTPUT_FILES]
    guarded = {Path(p).resolve() for p in protect}
    for t in targets:
        if t.resolve() in guarded:
            raise InputError(f"writing the run here would overwrite {t.name}, which it reads; "
                             "choose another output folder", str(out))
    existing = [t.name for t in targets if t.exists() or t.is_symlink()]
    if existing and not force:
        raise InputError(f"already holds {', '.join(existing)}; use --force to replace them",
                         str(out))
    for t in targets:
        if t.exists() or t.is_symlink():
            check_target(t, force)  # only a regular file is ever replaced
    return targets


def write_run(result: RunResult, out_dir: str | Path, force: bool = False,
              protect: Sequence[str | Path] = ()) -> list[Path]:
    """Write ``trajectory.csv``, ``commands.jsonl`` and ``summary.json`` into ``out_dir``.

    Creates the folder if needed. Without ``force`` an existing output file is an
    ``InputError``; with it only these three files are replaced, nothing else in the folder
    is touched. ``protect``: see ``check_output_dir``. Returns the paths written.
    """
    targets = check_output_dir(out_dir, force, protect)
    try:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror or exc}", str(out_dir)) from None
    # All three are written completely before any replaces an earlier one (motiontree.io).
    with replacing(targets, force) as (traj, cmds, summary):
        write_trajectory(traj, result.trajectory)
        write_commands(cmds, result.commands)
        summary.write_text(json.dumps(result.summary, indent=2) + "\n", encoding="utf-8")
    return targets
