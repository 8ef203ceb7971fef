"""Recorded navigation and its replay: the common ground of the tree-size and position experiments.

Glossary:
- Axes: +Y up, ground y = 0, metres, radians; ground points are ``(x, z)``.
- A navigation is a command log (camera-space commands by time, as ``motiontree run`` and the
  viewer's R key write it) plus the clip sequence chosen at successive clip ends (the path).
  The default one is an autopilot run through the scene under a test budget.
- Clip sequence from a trajectory: the trajectory's ``clip`` column at its changes. A clip
  chosen again right after itself (walk, walk) leaves no change in that column, so a run of
  equal names lasting ``n`` clip durations (hold frames not counted) stands for ``n`` plays.
- Replay: the frame loop at a given interval fed the log's commands by time; in ``path`` mode
  the recorded clip sequence is forced at clip ends (``Planner.select_next(force_clip=...)``)
  so every strategy travels the same path, in ``closed`` mode each strategy chooses.
- Frame budget: ``tests`` mode grants ``round(tests_per_ms * spare_ms)`` tests a frame,
  ``wall`` mode a deadline of the spare time minus the frame's measured other work;
  ``spare_ms = interval_ms - render_ms``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.control import (
    BudgetSpec,
    CommandLog,
    CommandRecord,
    ControlConfig,
    Controller,
    FrameDriver,
    FrameState,
    LogCommands,
    RunResult,
    read_commands,
    read_trajectory,
    run_headless,
)
from motiontree.errors import InputError
from motiontree.experiments.config import (
    BUDGET_MODES,
    CALIBRATION_DEFAULTS,
    NAVIGATION_DEFAULTS,
    REPLAY_MODES,
    TIMINGS,
    CalibrationConfig,
    NavigationConfig,
)
from motiontree.graph import MotionGraph
from motiontree.graph.segments import with_decision_points
from motiontree.motion.clip import ClipSet
from motiontree.planner import (
    ChoiceStats,
    Deadline,
    GrowStop,
    Planner,
    PlannerConfig,
    TestBudget,
    get_strategy,
)
from motiontree.scene import Scene
from motiontree.scene.collision import CollisionWorld

_REASON_CODES = {GrowStop.BUDGET: 0, GrowStop.EMPTY: 1, GrowStop.FULL: 2}
# Headless replays do not draw: skip forward kinematics.
_REPLAY_CONTROL = ControlConfig(draw_joints=False)


@dataclass(frozen=True, eq=False)
class Navigation:
    """A recorded navigation: the commands and the clip sequence chosen at clip ends."""

    commands: tuple[CommandRecord, ...]
    clip_path: tuple[str, ...] | None  # None when only the commands are known
    source: str  # where it came from, for the configuration file

    @property
    def seconds(self) -> float:
        return float(self.commands[-1].t)


@dataclass(frozen=True)
class FrameBudget:
    """How each replayed frame's planner budget is sized (see the module glossary)."""

    kind: str  # "tests" or "wall"
    interval_ms: float
    render_ms: float
    tests_per_ms: float | None = None  # needed for "tests"
    # The deadline's clock; calibration passes CPU time of this thread so that other
    # processes on the machine do not count as the planner's time.
    clock: Callable[[], float] = field(default=time.perf_counter, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in BUDGET_MODES:
            raise InputError(f"unknown budget mode {self.kind!r}; choose tests or wall")
        if not (math.isfinite(self.interval_ms) and self.interval_ms > 0):
            raise InputError(f"a frame interval must be positive, got {self.interval_ms} ms")
        if not (0 <= self.render_ms < self.interval_ms):
            raise InputError(f"a render cost of {self.render_ms} ms leaves no spare time in a "
                             f"{self.interval_ms} ms frame")
        if self.kind == "tests" and not (self.tests_per_ms is not None and self.tests_per_ms > 0):
            raise InputError("a test budget needs a positive number of tests per millisecond")

    @property
    def spare_ms(self) -> float:
        return self.interval_ms - self.render_ms

    @property
    def tests_per_frame(self) -> int | None:
        if self.kind != "tests":
            return None
        assert self.tests_per_ms is not None
        return int(round(self.tests_per_ms * self.spare_ms))

    def for_frame(self, other_s: float) -> TestBudget | Deadline:
        """The budget of one frame whose other work took ``other_s`` seconds."""
        n = self.tests_per_frame
        if n is not None:
            return TestBudget(n)
        return Deadline(max(0.0, self.spare_ms * 1e-3 - other_s), clock=self.clock)


@dataclass(frozen=True, eq=False)
class ReplayResult:
    """Per-frame numbers of one replay; arrays are ``(F,)`` over the frames run."""

    tree_size: np.ndarray  # int64 nodes after the frame's growth
    added: np.ndarray  # int64 nodes the frame's growth added
    changed: np.ndarray  # bool: a clip ended this frame (the tree was re-rooted or rebuilt)
    tests: np.ndarray  # int64 feasibility tests of the frame's growth
    grow_s: np.ndarray  # float64 seconds the growth took (0 under a test budget)
    reason: np.ndarray  # int8 why growth stopped: 0 budget, 1 empty (cut-off), 2 full
    t: np.ndarray  # float64 simulation time of the frame, seconds
    root: np.ndarray  # (F, 4) float64 (x, y, z, heading)
    clip: np.ndarray  # (F,) object clip name shown
    command_world: np.ndarray  # (F, 2) float64 world command direction
    reached_goal: bool
    forced_stops: int
    path_kept: bool  # every forced clip of the path could be played (path mode)
    controller: Controller  # as left after the last frame (its planner holds the tree)

    @property
    def frames(self) -> int:
        return int(self.tree_size.shape[0])

    def kept_at_reroot(self) -> float:
        """Mean share of the tree that survived the clip changes: nodes left after re-rooting
        over nodes the frame before (NaN without a clip change)."""
        k = np.flatnonzero(self.changed[1:]) + 1
        prev = self.tree_size[k - 1].astype(np.float64)
        ok = prev > 0
        if not ok.any():
            return float("nan")
        kept = (self.tree_size[k] - self.added[k]).astype(np.float64)
        return float(np.mean(kept[ok] / prev[ok]))


def record_navigation(
    scene: Scene,
    graph: MotionGraph,
    seed: int,
    config: NavigationConfig = NAVIGATION_DEFAULTS,
    progress: Callable[[int, int], None] | None = None,
) -> RunResult:
    """An autopilot run through ``scene`` under a test budget (deterministic for a seed)."""
    spec = BudgetSpec(interval_s=config.interval_ms / 1e3, tests=config.tests)
    return run_headless(
        scene, graph, config.strategy, spec, autopilot=True, seconds=config.seconds,
        seed=seed, progress=progress,
    )


def navigation_from_run(result: RunResult, source: str) -> Navigation:
    """The navigation a headless run recorded (its exact clip sequence)."""
    return Navigation(tuple(result.commands), tuple(result.clip_path), source)


def _clip_runs(traj: dict[str, np.ndarray], clipset: ClipSet) -> list[tuple[str, int, int]]:
    """``(clip name, first row, plays)`` for each run of equal names in the clip column."""
    clips = traj["clip"]
    n = len(clips)
    if n == 0:
        return []
    t = traj["t"]
    dt = float(np.median(np.diff(t))) if n > 1 else 0.0
    hold = traj["hold"] if "hold" in traj else np.zeros(n, dtype=np.int64)
    starts = [0, *(int(i) + 1 for i in np.flatnonzero(clips[1:] != clips[:-1]))]
    out = []
    for j, i0 in enumerate(starts):
        name = str(clips[i0])
        try:
            c = clipset.index(name)
        except KeyError:
            raise InputError(f"the trajectory plays clip {name!r}, which the graph does not "
                             "have") from None
        dur = float(clipset.n_frames[c]) / float(clipset.fps)
        last = j + 1 == len(starts)
        i1 = n if last else starts[j + 1]
        span = (float(t[i1 - 1]) + dt if last else float(t[i1])) - float(t[i0])
        span -= dt * float(np.sum(hold[i0:i1]))
        plays = span / dur
        # The last run may be cut off by the end of the recording: count whole plays started.
        k = int(math.floor(plays - 1e-6)) + 1 if last else int(round(plays))
        out.append((name, i0, max(1, k)))
    return out


def clip_path_from_trajectory(traj: dict[str, np.ndarray], clipset: ClipSet) -> list[str]:
    """The clips chosen at successive clip ends of a recorded trajectory (the start clip
    excluded), repeats restored from the runs' durations (see the module glossary)."""
    path: list[str] = []
    for j, (name, _, plays) in enumerate(_clip_runs(traj, clipset)):
        path.extend([name] * (plays - 1 if j == 0 else plays))
    return path


def choices_from_trajectory(
    traj: dict[str, np.ndarray], clipset: ClipSet
) -> list[tuple[float, float, str, str]]:
    """``(x, z, parent clip, chosen clip)`` at every clip end of a recorded trajectory, ``(x, z)``
    (metres) being the root where the chosen clip started (the nearest row in time)."""
    t = traj["t"]
    out: list[tuple[float, float, str, str]] = []
    prev: str | None = None
    for name, i0, plays in _clip_runs(traj, clipset):
        dur = float(clipset.n_frames[clipset.index(name)]) / float(clipset.fps)
        for k in range(plays):
            if prev is None:
                prev = name
                continue
            i = i0 if k == 0 else int(np.argmin(np.abs(t - (t[i0] + k * dur))))
            out.append((float(traj["root_x"][i]), float(traj["root_z"][i]), prev, name))
            prev = name
    return out


def load_navigation(
    commands_path: str | Path, trajectory_path: str | Path | None, clipset: ClipSet,
    need_path: bool,
) -> Navigation:
    """A user's recording: the command log, and the clip sequence from the trajectory CSV
    (``trajectory.csv`` beside the log when ``trajectory_path`` is None; a ``clip_path.txt``
    beside it, one clip name a line, is used first when present).

    ``need_path``: a missing trajectory is an ``InputError`` (path mode needs the sequence).
    """
    commands = read_commands(commands_path)
    tpath = Path(trajectory_path) if trajectory_path is not None else (
        Path(commands_path).parent / "trajectory.csv"
    )
    listed = Path(commands_path).parent / "clip_path.txt"
    clip_path: tuple[str, ...] | None = None
    if trajectory_path is None and listed.is_file():
        # Written beside the experiments' own recordings: the exact sequence, no inference.
        clip_path = tuple(ln.strip() for ln in listed.read_text(encoding="utf-8").splitlines()
                          if ln.strip())
        for name in clip_path:
            if name not in clipset.names:
                raise InputError(f"clip {name!r} is not in the graph", str(listed))
    elif tpath.is_file():
        clip_path = tuple(clip_path_from_trajectory(read_trajectory(tpath), clipset))
    elif trajectory_path is not None or need_path:
        raise InputError("path replay needs the recorded clip sequence: no trajectory CSV here "
                         "(give --trajectory, or use --mode closed)", str(tpath))
    return Navigation(tuple(commands), clip_path, str(commands_path))


def replay(
    scene: Scene,
    graph: MotionGraph,
    navigation: Navigation,
    *,
    strategy: int,
    budget: FrameBudget,
    mode: str = "path",
    timing: str = "real",
    planner_config: PlannerConfig | None = None,
    stats: ChoiceStats | None = None,
    stop_frame: int | None = None,
    stop_at_goal: bool = True,
    on_frame: Callable[[int, FrameState], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    control_config: ControlConfig = _REPLAY_CONTROL,
) -> ReplayResult:
    """Replay ``navigation`` in ``scene`` under one strategy and budget (see the glossary).

    Runs until the log ends (or ``stop_frame``, inclusive, or the goal). ``on_frame(k, state)``
    sees every ``FrameState``. Deterministic for a ``tests`` budget.
    """
    if mode not in REPLAY_MODES:
        raise InputError(f"unknown replay mode {mode!r}; choose path or closed")
    if timing not in TIMINGS:
        raise InputError(f"unknown timing {timing!r}; choose real or frame-locked")
    if mode == "path" and navigation.clip_path is None:
        raise InputError("path replay needs the recorded clip sequence", navigation.source)
    if get_strategy(strategy).timed:
        graph = with_decision_points(graph)  # as run_headless plays a timed strategy
    world = CollisionWorld(scene.boxes, scene.bounds)
    planner = Planner(graph, world, planner_config, strategy=strategy, stats=stats)
    cs = graph.clipset
    path = None
    if mode == "path":
        assert navigation.clip_path is not None
        path = [cs.index(n) for n in navigation.clip_path]
    ctrl = Controller(graph, scene, planner, control_config, clip_path=path)
    log = CommandLog(navigation.commands)
    interval_s = budget.interval_ms / 1e3
    # Frame-locked: one clip frame of animation per render frame, whatever the interval.
    step_s = interval_s if timing == "real" else 1.0 / float(cs.fps)
    n = int(math.floor(log.end_s / step_s + 1e-9)) + 1
    if stop_frame is not None:
        n = min(n, stop_frame + 1)
    size = np.zeros(n, dtype=np.int64)
    added = np.zeros(n, dtype=np.int64)
    changed = np.zeros(n, dtype=bool)
    tests = np.zeros(n, dtype=np.int64)
    grow_s = np.zeros(n, dtype=np.float64)
    reason = np.zeros(n, dtype=np.int8)
    ts = np.zeros(n, dtype=np.float64)
    root = np.zeros((n, 4), dtype=np.float64)
    clip = np.empty(n, dtype=object)
    cmd_w = np.zeros((n, 2), dtype=np.float64)

    def keep(k: int, st: FrameState) -> None:
        size[k] = st.tree_size
        added[k] = st.report.nodes_added
        changed[k] = st.clip_changed
        tests[k] = st.report.tests
        grow_s[k] = st.report.time_s
        reason[k] = _REASON_CODES[st.report.reason]
        ts[k] = st.t
        root[k] = st.root
        clip[k] = st.clip_name
        cmd_w[k] = st.command_world
        if on_frame is not None:
            on_frame(k, st)

    driver = FrameDriver(ctrl, budget.for_frame, LogCommands(log), step_s=step_s,
                         keep_rows=False)
    m = driver.run(n, stop_at_goal=stop_at_goal, on_frame=keep, progress=progress,
                   progress_steps=100)
    reached = driver.reached_t is not None
    return ReplayResult(
        size[:m], added[:m], changed[:m], tests[:m], grow_s[:m], reason[:m], ts[:m], root[:m],
        clip[:m], cmd_w[:m],
        reached, int(ctrl.forced_stops), path is None or ctrl.forced_stops == 0, ctrl,
    )


def calibrate_tests_per_ms(
    scene: Scene,
    graph: MotionGraph,
    navigation: Navigation,
    config: CalibrationConfig = CALIBRATION_DEFAULTS,
    base: PlannerConfig | None = None,
) -> dict[str, Any]:
    """Feasibility tests per millisecond of growth on this machine, end to end (priorities,
    heap, tests, node writes): the start of the navigation replayed under a deadline.

    Only frames whose growth ran out of time count (not those stopped by the capacity). The
    replay is repeated ``config.repeats`` times and the median rate is kept. Returns
    ``{"tests_per_ms", "repeats_tests_per_ms", "frames", "tests", "grow_ms", ...}`` for the
    configuration file.
    """
    pc = replace(base or PlannerConfig(), max_depth=config.max_depth)
    cmds = tuple(r for r in navigation.commands if r.t <= config.seconds) or navigation.commands[:1]
    nav = Navigation(cmds, navigation.clip_path, navigation.source)
    mode = "path" if nav.clip_path is not None else "closed"
    budget = FrameBudget("wall", config.budget_ms + 1.0, 1.0, clock=time.thread_time)
    # The first replay compiles and warms caches; only the second is measured.
    replay(scene, graph, Navigation(cmds[:30], nav.clip_path, nav.source),
           strategy=config.strategy, budget=budget, mode=mode, planner_config=pc)
    rates, frames, tests, grow_ms = [], 0, 0, 0.0
    for _ in range(max(1, config.repeats)):
        res = replay(scene, graph, nav, strategy=config.strategy, budget=budget, mode=mode,
                     planner_config=pc, stop_at_goal=False)
        ok = res.reason == _REASON_CODES[GrowStop.BUDGET]
        n = int(res.tests[ok].sum())
        ms = float(res.grow_s[ok].sum()) * 1e3
        if n == 0 or ms <= 0:
            raise InputError("calibration measured no growth; give --tests-per-ms")
        rates.append(n / ms)
        frames += int(ok.sum())
        tests += n
        grow_ms += ms
    return {
        "tests_per_ms": float(np.median(rates)),
        "repeats_tests_per_ms": rates,
        "frames": frames,
        "frames_total": res.frames,
        "tests": tests,
        "grow_ms": grow_ms,
        "deadline_ms": config.budget_ms,
        "strategy": config.strategy,
        "max_depth": config.max_depth,
        "seconds": config.seconds,
    }


def stats_from_runs(
    scene: Scene, graph: MotionGraph, seeds: Sequence[int],
    config: NavigationConfig = NAVIGATION_DEFAULTS,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[ChoiceStats, list[RunResult]]:
    """Choice statistics of autopilot runs with ``seeds`` in ``scene`` (their exact choices)."""
    records: list[tuple[float, float, str, str]] = []
    runs = []
    for s in seeds:
        r = record_navigation(scene, graph, s, config, progress)
        runs.append(r)
        records.extend(r.choices)
    stats = ChoiceStats.from_choices(records, graph.clipset.names, scene.bounds,
                                     cell_m=config.stats_cell_m)
    return stats, runs
