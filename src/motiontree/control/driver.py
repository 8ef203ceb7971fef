"""The one frame loop: a command source, the budget policy, the controller and the bookkeeping.

Glossary:
- Axes: +Y up, ground y = 0, metres, radians; commands are ``(2,)`` camera space (``x`` right,
  ``y`` up the screen), world directions ``(x, z)``.
- Frame clock ``t``: the time a frame's command is read at. With a fixed step (headless runs,
  replays, the viewer under a test budget) frame ``k`` reads at ``k * step_s``; with a variable
  step (the viewer in real time) at the controller's clock plus the frame's ``dt``.
- Command source: where a frame's command comes from when the caller gives none: the autopilot
  (``AutopilotCommands``) or a command log replayed by time (``LogCommands``). Live keys are
  given to ``tick`` by the caller.
- Budget policy: ``other_work_s -> Budget``, e.g. ``BudgetSpec.budget``; the other work is
  what the caller reports plus the time this frame spent before growth (reading the command),
  measured on ``clock`` (no clock: the caller's figure alone).
- Recording: one ``CommandRecord`` per frame while recording, frames and times counted from
  the frame recording started at.
- Trajectory rows: one per frame, ``TRAJECTORY_COLUMNS``, world space (the glossary of
  ``motiontree.control.runner`` says what they hold).
- Goal: the first frame whose root is inside the scene's goal circle; its clock time is
  ``reached_t``.

``FrameDriver`` is the only place that steps a ``Controller``: ``run_headless``, the viewer's
``Session`` and the experiments' replays all drive one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

from motiontree.control.input import keys_to_command
from motiontree.control.recording import CommandLog, CommandRecord

if TYPE_CHECKING:
    from motiontree.control.autopilot import Autopilot
    from motiontree.control.controller import Controller, FrameState
    from motiontree.planner import Budget

TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "frame", "t", "clip",
    "root_x", "root_y", "root_z", "heading",
    "aabb_min_x", "aabb_min_y", "aabb_min_z", "aabb_max_x", "aabb_max_y", "aabb_max_z",
    "tree_size", "camera",
    "command_x", "command_z", "tests", "forced_stop", "hold",
)
INT_COLUMNS: tuple[str, ...] = ("frame", "tree_size", "tests", "forced_stop", "hold")
STR_COLUMNS: tuple[str, ...] = ("clip", "camera")

BudgetPolicy = Callable[[float], "Budget"]


class Command(NamedTuple):
    """One frame's command: ``vector (2,)`` float64 camera space and the keys that make it."""

    vector: np.ndarray
    keys: tuple[str, ...]


class CommandSource(Protocol):
    """Gives the command of the frame read at clock time ``t_s``."""

    def command(self, t_s: float, controller: Controller) -> Command:
        ...


class AutopilotCommands:
    """The simulated player: the keys ``autopilot`` holds at ``t_s`` for where the avatar is."""

    def __init__(self, autopilot: Autopilot) -> None:
        self.autopilot = autopilot

    def command(self, t_s: float, controller: Controller) -> Command:
        keys = self.autopilot.decide(
            t_s, controller.ground_pose[:2], controller.rig.active_yaw
        ).keys
        return Command(keys_to_command(keys), tuple(keys))


class LogCommands:
    """A recorded command log replayed by time (the record in force at ``t_s``)."""

    def __init__(self, log: CommandLog) -> None:
        self.log = log

    def command(self, t_s: float, controller: Controller) -> Command:
        rec = self.log.at(t_s)
        return Command(np.array(rec.command, dtype=np.float64), tuple(rec.keys))


def columns_to_arrays(cols: dict[str, list[Any]]) -> dict[str, np.ndarray]:
    """Trajectory columns as arrays: object for names, int64 for counts, float64 otherwise."""
    out: dict[str, np.ndarray] = {}
    for c, vals in cols.items():
        if c in STR_COLUMNS:
            out[c] = np.array(vals, dtype=object)
        elif c in INT_COLUMNS:
            out[c] = np.array(vals, dtype=np.int64)
        else:
            out[c] = np.array(vals, dtype=np.float64)
    return out


class Drained(NamedTuple):
    """What ``FrameDriver.drain`` hands over: rows by column, command records, each frame's
    overrun (seconds), the clips started and the choices made since the last drain."""

    rows: dict[str, list[Any]]
    records: list[CommandRecord]
    overruns_s: list[float]
    clips_started: list[str]
    choices: list[tuple[float, float, str, str]]


class FrameDriver:
    """Steps ``controller`` once per ``tick`` and keeps what the frames did.

    ``budget``: the budget policy (see the glossary). ``source``: the command source used when
    ``tick`` is given no command (settable; None means the caller always gives one).
    ``step_s``: a fixed step (the frame clock is ``k * step_s`` and every frame advances by it,
    whatever ``dt_s`` says); None for a variable step: ``dt_s`` clamped to ``[0, max_dt_s]``.
    ``record``: record commands from the first frame. ``keep_rows``: keep the trajectory rows
    and each frame's overrun (a long interactive session may not want them).
    ``clock``: measures the frame's own work before growth (None: not measured).
    """

    def __init__(
        self,
        controller: Controller,
        budget: BudgetPolicy,
        source: CommandSource | None = None,
        *,
        step_s: float | None = None,
        max_dt_s: float = math.inf,
        record: bool = False,
        keep_rows: bool = True,
        clock: Callable[[], float] | None = time.perf_counter,
    ) -> None:
        if step_s is not None and not (math.isfinite(step_s) and step_s > 0.0):
            raise ValueError(f"the frame step must be a positive time, got {step_s} s")
        self.controller = controller
        self.budget_policy = budget
        self.source = source
        self.step_s = step_s
        self.max_dt_s = float(max_dt_s)
        self.clock = clock
        self.keep_rows = keep_rows
        self._rows: list[tuple[Any, ...]] = []  # one tuple per frame, TRAJECTORY_COLUMNS
        self.records: list[CommandRecord] | None = [] if record else None
        # (frame, t) recording started at; None until the first recorded frame.
        self._record_start: tuple[int, float] | None = None
        names = controller.clipset.names
        self.clips_played: list[str] = [names[controller.playback.clip]]
        # (x, z) where a chosen clip started, the clip before, the clip chosen; one per choice.
        self.choices: list[tuple[float, float, str, str]] = []
        self.frames = 0
        self.tree_size_sum = 0
        self.camera_switches = 0
        self.grow_s = 0.0
        self.overruns_s: list[float] = []
        self.reached_t: float | None = None
        self.goal_now = False  # the last frame's root was inside the goal circle
        self.last: FrameState | None = None
        self.last_budget: Budget | None = None
        self.last_command: Command | None = None

    # -- recording -----------------------------------------------------------------------

    @property
    def recording(self) -> bool:
        return self.records is not None

    def start_recording(self) -> None:
        """Record commands from the next frame on, counted from it."""
        self.records = []
        self._record_start = None

    def stop_recording(self) -> list[CommandRecord]:
        """The records since recording started (empty if it had not); recording stops."""
        out = self.records or []
        self.records = None
        return out

    # -- the frame -----------------------------------------------------------------------

    def next_time(self, dt_s: float) -> tuple[float, float]:
        """``(t, dt)`` of the next frame: its clock time and the step handed to the
        controller, for a frame ``dt_s`` seconds after the last."""
        ctrl = self.controller
        if self.step_s is not None:
            return ctrl.frame * self.step_s, self.step_s
        if ctrl.last is None:
            return 0.0, 0.0
        dt = min(max(float(dt_s), 0.0), self.max_dt_s)
        return ctrl.t + dt, dt

    def tick(self, dt_s: float, command: Command | None = None,
             other_work_s: float = 0.0) -> FrameState:
        """Run one frame ``dt_s`` seconds after the last, with ``command`` (or the source's),
        ``other_work_s`` seconds of the frame already spent elsewhere; returns what it shows."""
        t0 = self.clock() if self.clock is not None else 0.0
        ctrl = self.controller
        t, dt = self.next_time(dt_s)
        if command is None:
            if self.source is None:
                raise ValueError("no command given and no command source to ask")
            command = self.source.command(t, ctrl)
        cmd = command.vector
        camera_name = ctrl.rig.active_name
        own = self.clock() - t0 if self.clock is not None else 0.0
        budget = self.budget_policy(other_work_s + own)
        st = ctrl.step(cmd, budget, dt)
        self.last_budget = budget
        self.last_command = command
        if self.records is not None:
            if self._record_start is None:
                self._record_start = (st.frame, t)
            f0, r0 = self._record_start
            self.records.append(CommandRecord(
                st.frame - f0, t - r0, (float(cmd[0]), float(cmd[1])), command.keys,
                camera_name,
            ))
        self._account(st, t)
        self.last = st
        return st

    def _account(self, st: FrameState, t: float) -> None:
        names = self.controller.clipset.names
        if st.started:
            sel = st.selection
            assert sel is not None
            prev = self.clips_played[-1]
            for c in st.started:
                self.choices.append((float(sel.pose[0]), float(sel.pose[1]), prev, names[c]))
                prev = names[c]
            self.clips_played.extend(names[c] for c in st.started)
        self.frames += 1
        self.tree_size_sum += st.tree_size
        self.camera_switches += int(st.camera_switched)
        self.grow_s += st.report.time_s
        r = st.root.tolist()
        if self.keep_rows:
            self.overruns_s.append(st.report.overrun_s)
            u = st.command_world
            self._rows.append((
                st.frame, t, st.clip_name, *r, *st.aabb.tolist(), st.tree_size, st.camera,
                float(u[0]), float(u[1]), st.report.tests + st.select_tests,
                int(st.forced_stop), int(st.hold),
            ))
        self.goal_now = bool(self.controller.scene.goal_reached(r[0], r[2]))
        if self.goal_now and self.reached_t is None:
            self.reached_t = t

    def run(
        self,
        frames: int,
        *,
        stop_at_goal: bool = True,
        on_frame: Callable[[int, FrameState], None] | None = None,
        progress: Callable[[int, int], None] | None = None,
        progress_steps: int = 200,
    ) -> int:
        """Tick up to ``frames`` frames at the fixed step from the command source, stopping
        after the first frame at the goal when ``stop_at_goal``. ``on_frame(k, state)`` sees
        every frame; ``progress(k, frames)`` is called about ``progress_steps`` times and once
        at the end with ``(frames, frames)``. Returns the frames run."""
        if self.step_s is None:
            raise ValueError("run() needs a fixed step; tick a variable-step driver yourself")
        every = max(1, frames // progress_steps)
        done = 0
        for k in range(frames):
            st = self.tick(self.step_s)
            done = k + 1
            if on_frame is not None:
                on_frame(k, st)
            if progress is not None and k % every == 0:
                progress(k, frames)
            if stop_at_goal and self.goal_now:
                break
        if progress is not None:
            progress(frames, frames)
        return done

    # -- results -------------------------------------------------------------------------

    @property
    def rows(self) -> dict[str, list[Any]]:
        """The kept rows by column (``TRAJECTORY_COLUMNS``), since the last drain."""
        cols = zip(*self._rows, strict=True) if self._rows else ((),) * len(TRAJECTORY_COLUMNS)
        return {c: list(v) for c, v in zip(TRAJECTORY_COLUMNS, cols, strict=True)}

    @property
    def mean_tree_size(self) -> float:
        return self.tree_size_sum / self.frames if self.frames else 0.0

    def drain(self) -> Drained:
        """What the frames since the last drain kept, handed over and forgotten here, so a
        long run that streams it to files holds a bounded amount. Recording goes on, counted
        from where it started; the last clip played stays as the one the next choice follows."""
        out = Drained(self.rows, self.records or [], self.overruns_s, self.clips_played[1:],
                      self.choices)
        self._rows = []
        if self.records is not None:
            self.records = []
        self.overruns_s = []
        self.clips_played = self.clips_played[-1:]
        self.choices = []
        return out

    def trajectory(self) -> dict[str, np.ndarray]:
        """The kept rows as columns (``TRAJECTORY_COLUMNS``, ``(N,)`` arrays)."""
        return columns_to_arrays(self.rows)
