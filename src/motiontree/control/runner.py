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
- Streamed run (``run_to_files``, what ``motiontree run`` does): the rows and command records
  go to temporary files beside the outputs every second of frames and are renamed into place
  at the end; per-frame times live in arrays sized once. Memory does not grow with the run.
- Frame time (streamed runs): the wall-clock time from one frame's start to the next's, in
  seconds (milliseconds in files); with real-time pacing a frame starts one interval after
  the one before, unless it is late. A frame's work is the part spent stepping the
  controller; the command source's own share (the simulated player's route planning, which a
  person at the keys would not cost) is logged beside it.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections import Counter
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from motiontree.control.autopilot import Autopilot
from motiontree.control.budget import BudgetSpec
from motiontree.control.config import (
    AUTOPILOT_DEFAULTS,
    CONTROL_DEFAULTS,
    AutopilotConfig,
    ControlConfig,
)
from motiontree.control.controller import Controller, FrameState
from motiontree.control.driver import (
    INT_COLUMNS,
    STR_COLUMNS,
    TRAJECTORY_COLUMNS,
    AutopilotCommands,
    Command,
    FrameDriver,
    LogCommands,
    columns_to_arrays,
)
from motiontree.control.heap import HeapSettler
from motiontree.control.recording import CommandLog, CommandRecord, write_commands
from motiontree.control.roam import Roamer
from motiontree.control.usage import ThreadUsage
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
    needs positive volume (strict inequalities), as in the collision query. The check is
    independent of the planner's: every row against every box, no grid, no broad phase.
    """
    lo = np.stack([trajectory[f"aabb_min_{a}"] for a in "xyz"], axis=1).astype(np.float64)
    hi = np.stack([trajectory[f"aabb_max_{a}"] for a in "xyz"], axis=1).astype(np.float64)
    boxes = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6)
    hit = _rows_hit(np.ascontiguousarray(lo), np.ascontiguousarray(hi), boxes)
    bd = np.asarray(bounds, dtype=np.float64)
    out = (lo[:, 0] < bd[0]) | (lo[:, 2] < bd[1]) | (hi[:, 0] > bd[2]) | (hi[:, 2] > bd[3])
    return hit, out


@njit(cache=True, nogil=True)
def _rows_hit(lo: np.ndarray, hi: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: row ``r``'s box ``lo[r]..hi[r]`` overlaps one of ``boxes`` with positive
    volume. Every row against every box until the first overlap (a map's few thousand boxes
    against a run's few thousand rows take milliseconds)."""
    n = lo.shape[0]
    hit = np.zeros(n, dtype=np.bool_)
    for r in range(n):
        ax0, ay0, az0 = lo[r, 0], lo[r, 1], lo[r, 2]
        ax1, ay1, az1 = hi[r, 0], hi[r, 1], hi[r, 2]
        for b in range(boxes.shape[0]):
            if (ax0 < boxes[b, 3] and boxes[b, 0] < ax1 and ay0 < boxes[b, 4]
                    and boxes[b, 1] < ay1 and az0 < boxes[b, 5] and boxes[b, 2] < az1):
                hit[r] = True
                break
    return hit


def _load(scene: Scene | str, graph: MotionGraph | str) -> tuple[Scene, MotionGraph]:
    return (load_scene(scene) if isinstance(scene, str) else scene,
            load_graph(graph) if isinstance(graph, str) else graph)


def _setup(
    scene: Scene | str,
    graph: MotionGraph | str,
    strategy: int | str,
    stats: ChoiceStats | str | Path | None,
    planner_config: PlannerConfig | None,
    planner_factory: Callable[[MotionGraph, CollisionWorld], MotionPlanner] | None,
) -> tuple[Scene, MotionGraph, MotionPlanner]:
    """The scene, the graph played and the planner of a run (see ``run_headless``)."""
    scene, graph = _load(scene, graph)
    if planner_factory is not None:
        return scene, graph, planner_factory(graph, CollisionWorld(scene.boxes, scene.bounds))
    if get_strategy(strategy).timed:
        # A strategy that decides every few tenths of a second needs the decision points.
        graph = with_decision_points(graph)
    if isinstance(stats, str | Path):
        stats = ChoiceStats.load(stats)
    world = CollisionWorld(scene.boxes, scene.bounds)
    return scene, graph, Planner(graph, world, planner_config, strategy=strategy, stats=stats)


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
    wall_limit_s: float | None = None,
    on_frame: Callable[[int, FrameState], None] | None = None,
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
    ``planner_config`` are then unused and the summary names the object's ``name``.
    ``wall_limit_s``: the run's wall-clock limit; ``RunTimedOut`` once it is passed (checked
    about 200 times per run, between frames). ``on_frame(k, state)`` sees every frame's
    ``FrameState`` (its growth report, tree size, clip). Nothing is printed or written.
    """
    if (commands is None) == (not autopilot):
        raise ValueError("drive the run with the autopilot or with commands (exactly one)")
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"seconds must be a positive number, got {seconds}")
    spec = budget if budget is not None else BudgetSpec(
        interval_s=control_config.interval_s, tests=control_config.tests_per_frame
    )
    scene, graph, planner = _setup(scene, graph, strategy, stats, planner_config, planner_factory)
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
    driver.run(max_frames, stop_at_goal=stop_at_goal, on_frame=on_frame,
               progress=_watched(progress, wall0, wall_limit_s))
    wall_s = time.perf_counter() - wall0

    traj = driver.trajectory()
    played = driver.clips_played
    tally = _Tally(scene.boxes, scene.bounds)
    tally.add(traj)
    times = _FrameTimes(0)
    times.overruns_s = np.asarray(driver.overruns_s, dtype=np.float64)
    summary = _summary(tally, times, driver, ctrl, spec, source, strategy, planner,
                       planner_factory is None, scene, graph, seed, seconds, played, wall_s)
    return RunResult(traj, driver.records or [], summary, played, driver.choices)


class RunTimedOut(RuntimeError):
    """A headless run passed its wall-clock limit (``run_headless(wall_limit_s=...)``)."""

    def __init__(self, limit_s: float, frame: int) -> None:
        super().__init__(f"the run passed its wall-clock limit of {limit_s:g} s at frame {frame}")
        self.limit_s = limit_s
        self.frame = frame


def _watched(progress: Callable[[int, int], None] | None, wall0: float,
             limit_s: float | None) -> Callable[[int, int], None] | None:
    """``progress`` that also raises ``RunTimedOut`` once ``limit_s`` seconds have passed
    since ``wall0`` (``progress`` itself when there is no limit)."""
    if limit_s is None:
        return progress
    if not (math.isfinite(limit_s) and limit_s > 0):
        raise ValueError(f"wall_limit_s must be a positive number, got {limit_s}")

    def check(k: int, n: int) -> None:
        if time.perf_counter() - wall0 > limit_s:
            raise RunTimedOut(limit_s, k)
        if progress is not None:
            progress(k, n)

    return check


class _Tally:
    """Running totals over trajectory rows, added chunk by chunk: the summary's figures,
    with the collisions counted by the independent checker (``trajectory_collisions``)."""

    def __init__(self, boxes: np.ndarray, bounds: np.ndarray) -> None:
        self.boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
        self.bounds = np.asarray(bounds, dtype=np.float64)
        self.frames = 0
        self.tree_sum = 0
        self.tree_max = 0
        self.tests = 0
        self.hold = 0
        self.collisions = 0
        self.out_of_bounds = 0
        self.path_m = 0.0
        self.last_t = 0.0
        self._last_xz: np.ndarray | None = None

    def add(self, traj: dict[str, np.ndarray]) -> None:
        """Count the rows of ``traj`` (columns of equal length, TRAJECTORY_COLUMNS)."""
        n = len(traj["frame"])
        if n == 0:
            return
        hit, out = trajectory_collisions(traj, self.boxes, self.bounds)
        self.collisions += int(hit.sum())
        self.out_of_bounds += int(out.sum())
        self.frames += n
        self.tree_sum += int(np.sum(traj["tree_size"]))
        self.tree_max = max(self.tree_max, int(np.max(traj["tree_size"])))
        self.tests += int(np.sum(traj["tests"]))
        self.hold += int(np.sum(traj["hold"]))
        xz = np.stack((traj["root_x"], traj["root_z"]), axis=1)
        if self._last_xz is not None:
            xz = np.vstack((self._last_xz[None, :], xz))
        if len(xz) > 1:
            self.path_m += float(np.hypot(*np.diff(xz, axis=0).T).sum())
        self._last_xz = xz[-1].copy()
        self.last_t = float(traj["t"][-1])


class _FrameTimes:
    """Each frame's overrun, and in a streamed run its wall-clock length and work, in arrays
    sized once for the whole run (seconds), so a long run does not grow while it goes."""

    def __init__(self, frames: int) -> None:
        # Filled now, so the pages are resident from the start rather than as frames go by.
        self.overruns_s = np.full(frames, np.nan)
        self.frame_s = np.full(frames, np.nan)
        self.work_s = np.full(frames, np.nan)
        self.n = 0

    def describe(self, interval_s: float, startup_s: float) -> dict[str, Any]:
        """Frame-time statistics in milliseconds: the wall-clock length of a frame (start to
        start, as a player sees it), its own work, and how many frames after the first
        ``startup_s`` seconds took more than twice the frame interval."""
        n = self.n
        if n == 0:
            return {"frames": 0}
        ft = self.frame_s[:n]
        work = self.work_s[:n]
        skip = min(n, int(math.ceil(startup_s / interval_s)))
        late = ft[skip:]
        return {
            "frames": n,
            "interval_ms": 1e3 * interval_s,
            "mean_ms": 1e3 * float(np.mean(ft)),
            "p50_ms": 1e3 * float(np.percentile(ft, 50)),
            "p99_ms": 1e3 * float(np.percentile(ft, 99)),
            "max_ms": 1e3 * float(np.max(ft)),
            "max_after_startup_ms": 1e3 * float(np.max(late)) if len(late) else 0.0,
            "startup_s": startup_s,
            "over_2x_after_startup": int(np.sum(late > 2.0 * interval_s)),
            "work_mean_ms": 1e3 * float(np.mean(work)),
            "work_p99_ms": 1e3 * float(np.percentile(work, 99)),
        }


def _summary(tally: _Tally, times: _FrameTimes, driver: FrameDriver, ctrl: Controller,
             spec: BudgetSpec, source: Any, strategy: int | str, planner: MotionPlanner,
             is_tree: bool, scene: Scene, graph: MotionGraph, seed: int, seconds: float,
             played: Sequence[str] | Counter[str], wall_s: float) -> dict[str, Any]:
    n = tally.frames
    overruns = times.overruns_s[np.isfinite(times.overruns_s)]
    strat = get_strategy(strategy) if is_tree else None
    pilot = source.autopilot if isinstance(source, AutopilotCommands) else None
    used = played if isinstance(played, Counter) else Counter(played)
    return {
        "scene": getattr(scene, "source", "") or getattr(scene, "name", ""),
        "graph": getattr(graph, "source", "") or getattr(graph, "name", ""),
        "mode": "autopilot" if pilot is not None else "replay",
        "strategy": strat.number if strat is not None else None,
        "strategy_name": strat.name if strat is not None else getattr(planner, "name", ""),
        "budget": spec.describe(),
        "seed": seed,
        "seconds_limit": seconds,
        "frames": n,
        "sim_seconds": tally.last_t if n else 0.0,
        "reached_goal": driver.reached_t is not None,
        "time_to_goal_s": driver.reached_t,
        "mean_tree_size": tally.tree_sum / n if n else 0.0,
        "max_tree_size": tally.tree_max,
        "forced_stops": int(ctrl.forced_stops),
        "hold_frames": tally.hold,
        "collisions": tally.collisions,
        "out_of_bounds": tally.out_of_bounds,
        "clips_used": dict(sorted(used.items())),
        "clip_changes": sum(used.values()) - 1,
        "tests_total": tally.tests,
        "mean_tests_per_frame": tally.tests / n if n else 0.0,
        "mean_grow_ms": 1e3 * driver.grow_s / max(1, n),
        "overrun_p99_ms": 1e3 * float(np.percentile(overruns, 99)) if len(overruns) else 0.0,
        "max_overrun_ms": 1e3 * float(np.max(overruns)) if len(overruns) else 0.0,
        "camera_switches": driver.camera_switches,
        "path_length_m": tally.path_m,
        "wall_s": wall_s,
        "sim_fps": n / wall_s if wall_s > 0 else None,
        "autopilot_replans": pilot.replans if pilot is not None else None,
        # False when the autopilot found no way to the goal (it is walled in).
        "autopilot_goal_reachable": pilot.reachable if pilot is not None else None,
        "clip_names": list(ctrl.clipset.names),
    }


FRAME_LOG = "frames.csv"
FRAME_LOG_COLUMNS = ("frame", "wall_s", "frame_ms", "work_ms", "overrun_ms", "source_ms",
                     "cpu_ms", "switches")


class _TimedSource:
    """A command source that times the one it wraps (the simulated player's own thinking,
    which a person at the keys would not cost the frame): ``last_s`` of the last frame."""

    def __init__(self, inner: AutopilotCommands | LogCommands) -> None:
        self.inner = inner
        self.last_s = 0.0

    def command(self, t_s: float, controller: Controller) -> Command:
        t0 = time.perf_counter()
        out = self.inner.command(t_s, controller)
        self.last_s = time.perf_counter() - t0
        return out


def run_to_files(
    scene: Scene | str,
    graph: MotionGraph | str,
    out_dir: str | Path,
    strategy: int | str = DEFAULT_STRATEGY,
    budget: BudgetSpec | None = None,
    *,
    force: bool = False,
    protect: Sequence[str | Path] = (),
    commands: Sequence[CommandRecord] | None = None,
    autopilot: bool = False,
    seconds: float = 60.0,
    seed: int = 0,
    stats: ChoiceStats | str | Path | None = None,
    planner_config: PlannerConfig | None = None,
    control_config: ControlConfig = CONTROL_DEFAULTS,
    autopilot_config: AutopilotConfig = AUTOPILOT_DEFAULTS,
    planner_factory: Callable[[MotionGraph, CollisionWorld], MotionPlanner] | None = None,
    roam: bool = False,
    realtime: bool = False,
    frame_log: bool = False,
    summary_extra: dict[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
    sleep: Callable[[float], None] = time.sleep,
) -> dict[str, Any]:
    """A run like ``run_headless`` whose rows go to the files in ``out_dir`` as they are made.

    Writes ``trajectory.csv``, ``commands.jsonl`` and ``summary.json`` (and ``frames.csv``
    with ``frame_log``: each frame's wall-clock length, work and overrun, milliseconds) to
    temporary files beside their targets, renamed into place when the run is over (an error
    or an interrupt leaves the folder as it was). What the run holds in memory does not
    grow with its length: rows are written every second of frames, and the per-frame times
    live in arrays sized once. ``roam`` (autopilot only): a new random reachable goal on every
    arrival, until ``seconds`` are up (``motiontree.control.roam``). ``realtime``: each frame
    starts one frame interval after the last (``sleep`` waits), so frame times are what a
    player would see. ``summary_extra`` is merged into the summary. Returns the summary.
    """
    if (commands is None) == (not autopilot):
        raise ValueError("drive the run with the autopilot or with commands (exactly one)")
    if roam and not autopilot:
        raise ValueError("roaming needs the autopilot")
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"seconds must be a positive number, got {seconds}")
    names = list(OUTPUT_FILES) + ([FRAME_LOG] if frame_log else [])
    targets = check_output_dir(out_dir, force, protect, names)
    spec = budget if budget is not None else BudgetSpec(
        interval_s=control_config.interval_s, tests=control_config.tests_per_frame
    )
    scene, graph, planner = _setup(scene, graph, strategy, stats, planner_config, planner_factory)
    ctrl = Controller(graph, scene, planner, control_config)
    dt = spec.interval_s
    max_frames = int(math.floor(seconds / dt + 1e-9)) + 1
    log = CommandLog(commands) if commands is not None else None
    if log is not None:
        max_frames = min(max_frames, int(math.floor(log.end_s / dt + 1e-9)) + 1)
    pilot = Autopilot(scene, autopilot_config, np.random.default_rng(seed)) if autopilot else None
    inner = AutopilotCommands(pilot) if pilot is not None else LogCommands(log) \
        if log is not None else None
    assert inner is not None
    source = _TimedSource(inner)
    roamer = None
    if roam and pilot is not None:
        roamer = Roamer(pilot, float(scene.goal[2]), np.random.default_rng([seed, 1]),
                        autopilot_config)
        roamer.new_goal(0.0, float(scene.start[0]), float(scene.start[1]))
    driver = FrameDriver(ctrl, spec.budget, source, step_s=dt, record=True)
    try:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror or exc}", str(out_dir)) from None
    tally = _Tally(scene.boxes, scene.bounds)
    times = _FrameTimes(max_frames)
    used: Counter[str] = Counter(driver.clips_played)
    chunk = max(1, int(round(1.0 / dt)))
    every = max(1, max_frames // 200)
    with replacing(targets, force) as temps, ExitStack() as files:
        traj_f = files.enter_context(open(temps[0], "w", newline="", encoding="utf-8"))
        cmd_f = files.enter_context(open(temps[1], "w", encoding="utf-8"))
        frame_f = (files.enter_context(open(temps[3], "w", newline="", encoding="utf-8"))
                   if frame_log else None)
        traj_w = csv.writer(traj_f)
        traj_w.writerow(TRAJECTORY_COLUMNS)
        frame_w = csv.writer(frame_f) if frame_f is not None else None
        if frame_w is not None:
            frame_w.writerow(FRAME_LOG_COLUMNS)

        def flush() -> None:
            got = driver.drain()
            rows = columns_to_arrays(got.rows)
            _write_rows(traj_w, rows)
            for r in got.records:
                cmd_f.write(r.to_json() + "\n")
            tally.add(rows)
            used.update(got.clips_started)

        wall0 = time.perf_counter()
        frame_start = wall0
        due = wall0
        other = 0.0
        settler = HeapSettler(control_config.settle_heap_s if realtime else None)
        usage = ThreadUsage()
        k = 0
        for k in range(max_frames):
            st = driver.tick(dt, other_work_s=other)
            work_end = time.perf_counter()
            times.overruns_s[k] = st.report.overrun_s
            if roamer is not None:
                roamer.update(float(ctrl.t), float(st.root[0]), float(st.root[2]))
            if (k + 1) % chunk == 0:
                flush()
            if progress is not None and k % every == 0:
                progress(k, max_frames)
            done_at_goal = roamer is None and driver.goal_now
            settler.update((k + 1) * dt)
            before_sleep = time.perf_counter()
            if realtime:
                # Frames start on a fixed schedule (one interval apart); a frame later than a
                # whole interval gives up the debt rather than rush the frames after it.
                due += dt
                if before_sleep > due + dt:
                    due = before_sleep
                if due > before_sleep:
                    sleep(due - before_sleep)
            now = time.perf_counter()
            times.frame_s[k] = now - frame_start
            times.work_s[k] = work_end - frame_start
            times.n = k + 1
            if frame_w is not None:
                cpu_s, switches = usage.lap()
                frame_w.writerow((k, repr(frame_start - wall0),
                                  repr(1e3 * float(times.frame_s[k])),
                                  repr(1e3 * float(times.work_s[k])),
                                  repr(1e3 * float(st.report.overrun_s)),
                                  repr(1e3 * source.last_s), repr(1e3 * cpu_s), switches))
            # The bookkeeping after the frame's growth is the next frame's other work.
            other = before_sleep - work_end
            frame_start = now
            if done_at_goal:
                break
        flush()
        wall_s = time.perf_counter() - wall0
        if progress is not None:
            progress(max_frames, max_frames)
        summary = _summary(tally, times, driver, ctrl, spec, inner, strategy, planner,
                           planner_factory is None, scene, graph, seed, seconds, used, wall_s)
        summary["realtime"] = realtime
        summary["frame_times"] = times.describe(dt, control_config.startup_s)
        if roamer is not None:
            summary["roam"] = roamer.describe()
        summary.update(summary_extra or {})
        temps[2].write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary


def _write_rows(writer: Any, rows: dict[str, np.ndarray]) -> None:
    cols = [rows[c] for c in TRAJECTORY_COLUMNS]
    for row in zip(*cols, strict=True):
        writer.writerow([repr(float(v)) if isinstance(v, float | np.floating) else v
                         for v in row])


def write_trajectory(path: str | Path, trajectory: dict[str, np.ndarray]) -> None:
    """Write the trajectory columns as CSV with round-trip float precision."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(TRAJECTORY_COLUMNS)
        _write_rows(w, trajectory)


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
                     protect: Sequence[str | Path] = (),
                     names: Sequence[str] = OUTPUT_FILES) -> list[Path]:
    """The output paths ``names`` (default: the three of a run) in ``out_dir`` if a run may
    write them, else ``InputError``.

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
    targets = [out / name for name in names]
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
