"""The interactive program's state around the frame loop, without any drawing (no Panda3D here).

The frame loop itself is ``motiontree.control.FrameDriver``; a ``Session`` adds what only the
interactive program has: live keys and stick, pause and single steps, the hand-picked camera,
switching strategies and controllers, the HUD's messages and numbered recording files.

Glossary:
- Camera space: ``x`` right on the screen, ``y`` up the screen; the keys are the arrow keys and
  WASD (``motiontree.control.input``). World vectors are ``(x, z)`` metres, +Y up.
- Frame interval: ``1 / min_fps`` seconds (``min_fps`` at least 15). The planner's budget each
  frame is the interval minus the frame's other work (drawing, input, this bookkeeping),
  measured by the caller with ``time.perf_counter`` and passed to ``tick``; or, for
  reproducible offscreen runs, a fixed number of feasibility tests (``tests_per_frame``).
- Driver: the player's keys (or a stick), or the autopilot until the player presses a
  direction key (then the player has the controls).
- Manual camera: ``C`` walks through the scene's cameras one after the other and then back to
  automatic switching; while a camera is chosen by hand, commands are read in its frame.
- Controller (``CONTROLLERS``): ``fmt``, the feasible motion tree with the session's strategy;
  ``mm``, motion matching with its obstacle rule; ``mm-blind``, motion matching without it
  (it walks through walls; for comparison only). Switching hands control over at the clip
  playing, without a jump (``Controller.set_planner``); the strategy is kept for the tree.
- Crowd (``avatars`` above 1): the player's avatar is avatar 0 of a ``crowd.Crowd`` whose
  command source is the keys (``PlayerCommands``) or an autopilot; the others are steered by
  autopilots to random reachable goals. Every frame steps the whole crowd at the fixed
  interval; its time is the frame's spare time, at least its own steps plus
  ``crowd_min_growth_s`` a tree (``tests_per_frame`` is per avatar).
- Recording: commands go to a new numbered JSON-lines file (never an existing one), with
  frames and times counted from the moment recording started.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.control import (
    AUTOPILOT_DEFAULTS,
    CONTROL_DEFAULTS,
    Autopilot,
    AutopilotCommands,
    BudgetSpec,
    Command,
    ControlConfig,
    Controller,
    FrameDriver,
    FrameState,
    frame_budget,
    keys_to_command,
    run_headless,
    stick_to_command,
)
from motiontree.control.autopilot import plan_route, shared_grid
from motiontree.control.config import AutopilotConfig
from motiontree.control.recording import CommandRecord, save_commands
from motiontree.crowd import CROWD_DEFAULTS, Crowd, CrowdConfig, FrameShares
from motiontree.errors import InputError
from motiontree.graph import MotionGraph, load_graph
from motiontree.graph.segments import with_decision_points
from motiontree.matching import MATCHING_DEFAULTS, MatchingDatabase, MatchingPlanner
from motiontree.planner import (
    DEFAULT_STRATEGY,
    Budget,
    ChoiceStats,
    MotionPlanner,
    Planner,
    PlannerConfig,
    Strategy,
    get_strategy,
)
from motiontree.scene import Scene, load_scene
from motiontree.scene.collision import CollisionWorld
from motiontree.viewer.config import VIEWER_DEFAULTS, ViewerConfig

DIRECTION_KEY_NAMES: tuple[str, ...] = ("up", "down", "left", "right", "w", "a", "s", "d")
CONTROLLERS: tuple[str, ...] = ("fmt", "mm", "mm-blind")
CONTROLLER_TITLES: dict[str, str] = {"fmt": "motion tree", "mm": "motion matching",
                                     "mm-blind": "motion matching, blind to obstacles"}


def check_controller(name: str) -> str:
    """``name`` if it is one of ``CONTROLLERS``; ``InputError`` naming them otherwise."""
    if name not in CONTROLLERS:
        raise InputError(f"unknown controller {name!r} (choose from {', '.join(CONTROLLERS)})")
    return name


def next_free_path(folder: str | Path, pattern: str) -> Path:
    """The first ``folder / pattern.format(n)`` (n = 1, 2, ...) that does not exist yet,
    created empty so no one else takes it."""
    d = Path(folder)
    for n in range(1, 100_000):
        p = d / pattern.format(n)
        try:
            with open(p, "x", encoding="utf-8"):
                return p
        except FileExistsError:
            continue
    raise InputError(f"no free file name of the form {pattern!r} left", str(d))


class PlayerCommands:
    """The command source of the player's avatar in a crowd: the session's keys or stick."""

    def __init__(self, session: Session) -> None:
        self.session = session

    def command(self, t_s: float, controller: Controller) -> Command:
        return self.session.command()


def crowd_places(scene: Scene, n: int, rng: np.random.Generator,
                 config: CrowdConfig = CROWD_DEFAULTS,
                 autopilot_config: AutopilotConfig = AUTOPILOT_DEFAULTS,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Starts ``(n, 3)`` (x, z, heading) and first goals ``(n, 2)`` of a crowd around the
    player: avatar 0 at the scene's start and goal, the others on random free cells of the
    autopilot's grid at least ``start_separation_m`` from every start, each with a goal at
    least ``goal_min_distance_m`` away that its route reaches. ``InputError`` when the scene
    has no room for that many."""
    grid = shared_grid(scene, autopilot_config)
    cells = np.argwhere(grid.free(autopilot_config.inflate_m))
    if len(cells) == 0:
        raise InputError("the scene has no free floor for a crowd", scene.source or None)
    starts = [np.asarray(scene.start, dtype=np.float64)]
    goals = [np.asarray(scene.goal[:2], dtype=np.float64)]

    def draw() -> np.ndarray:
        i, j = cells[int(rng.integers(len(cells)))]
        return np.array(grid.centre(int(i), int(j)))

    for a in range(1, n):
        for _ in range(config.draw_attempts):
            p = draw()
            if min(math.hypot(*(p - s[:2])) for s in starts) >= config.start_separation_m:
                break
        else:
            raise InputError(f"no room for {n} avatars {config.start_separation_m:g} m apart",
                             scene.source or None)
        for _ in range(config.draw_attempts):
            g = draw()
            if math.hypot(*(g - p)) >= config.goal_min_distance_m and len(plan_route(
                    grid, (float(p[0]), float(p[1])), (float(g[0]), float(g[1])),
                    autopilot_config)):
                break
        else:
            raise InputError(f"found no reachable goal for avatar {a}", scene.source or None)
        starts.append(np.array([p[0], p[1], rng.uniform(-math.pi, math.pi)]))
        goals.append(g)
    return np.array(starts), np.array(goals)


@dataclass(frozen=True)
class FrameStats:
    """The planner's share of one frame, for the HUD."""

    deterministic: bool
    budget_s: float  # the time granted (0 for a test budget)
    budget_tests: int  # the tests granted (0 for a time budget)
    used_s: float
    used_tests: int


class Session:
    """The avatar, its planner and controller, the driver, the camera choice and recording.

    ``scene``/``graph``: objects or specs (``builtin:obstacles``, a file). ``strategy`` 0-5 or a
    name. ``min_fps`` (>= 15) sets the frame interval. ``tests_per_frame``: a fixed test budget
    (reproducible) instead of the spare time. ``autopilot``: start with the simulated player
    steering. ``stats``: a ``ChoiceStats`` for strategies 3 and 4 (learnt from an autopilot run
    when needed and not given). ``record_dir``: where command logs go. ``intro``: a line
    the HUD shows for the first seconds. ``keep_trajectory``: keep the trajectory rows
    (``driver.trajectory()``), as a headless run does. ``controller``: which of
    ``CONTROLLERS`` steers first (see the glossary). ``avatars``: above 1, the player among
    that many minus one autopilot avatars of a crowd (see the glossary; ``fmt`` only).
    """

    def __init__(
        self,
        scene: Scene | str,
        graph: MotionGraph | str = "builtin:default",
        strategy: int | str = DEFAULT_STRATEGY,
        *,
        min_fps: float = VIEWER_DEFAULTS.min_fps,
        tests_per_frame: int | None = None,
        autopilot: bool = False,
        seed: int = VIEWER_DEFAULTS.seed,
        stats: ChoiceStats | None = None,
        record_dir: str | Path = ".",
        intro: str = "",
        planner_config: PlannerConfig | None = None,
        control_config: ControlConfig = CONTROL_DEFAULTS,
        config: ViewerConfig = VIEWER_DEFAULTS,
        keep_trajectory: bool = False,
        controller: str = "fmt",
        avatars: int = 1,
    ) -> None:
        if not (math.isfinite(min_fps) and min_fps >= control_config.min_fps):
            raise InputError(f"the frame rate must be at least {control_config.min_fps:g} fps, "
                             f"got {min_fps:g}")
        self.scene = load_scene(scene) if isinstance(scene, str) else scene
        self.graph = load_graph(graph) if isinstance(graph, str) else graph
        self.config = config
        self.control_config = control_config
        self.planner_config = planner_config
        self.min_fps = float(min_fps)
        self.interval_s = 1.0 / self.min_fps
        self.tests_per_frame = tests_per_frame
        self.seed = seed
        self.stats = stats
        self.record_dir = Path(record_dir)
        self.world = CollisionWorld(self.scene.boxes, self.scene.bounds)
        check_controller(controller)
        self.controller_name = controller
        self._strategy = get_strategy(strategy)
        if controller == "fmt" and self._strategy.timed:
            # Trajectory matching decides at the graph's decision points; every controller of
            # the session then plays that graph.
            self.graph = with_decision_points(self.graph)
        self._database: MatchingDatabase | None = None
        self._player = PlayerCommands(self)
        self.crowd: Crowd | None = None
        self._crowd_overhead_s = 0.0
        self._crowd_stats: FrameStats | None = None
        if avatars < 1:
            raise InputError(f"--avatars must be at least 1, got {avatars}")
        if avatars > 1:
            if controller != "fmt":
                raise InputError("a crowd is steered by motion trees: --avatars above 1 "
                                 "needs --controller fmt")
            self.crowd = self._make_crowd(avatars)
            self.driver = self.crowd.avatars[0].driver
            if not autopilot:
                self.driver.source = self._player
        else:
            planner: MotionPlanner
            if controller == "fmt":
                if self._strategy.needs_stats and self.stats is None:
                    self.stats = self.learn_stats()
                planner = Planner(self.graph, self.world, planner_config,
                                  strategy=self._strategy, stats=self.stats)
            else:
                planner = self._matching(controller)
            ctrl = Controller(self.graph, self.scene, planner, control_config)
            # The caller measures the frame's other work (drawing, input) and passes it to
            # tick.
            self.driver = FrameDriver(
                ctrl, self._budget, step_s=self.interval_s if self.deterministic else None,
                max_dt_s=config.max_dt_s, keep_rows=keep_trajectory, clock=None,
            )
            if autopilot:
                self.autopilot = Autopilot(self.scene, AUTOPILOT_DEFAULTS,
                                           np.random.default_rng(seed))
        self.keep_trajectory = keep_trajectory
        # Command records handed over by the driver's periodic drain while recording.
        self._drained_records: list[CommandRecord] = []
        self.keys: set[str] = set()
        self.stick = np.zeros(2, dtype=np.float64)
        self.paused = False
        self._pending_steps = 0
        self.manual_camera: int | None = None
        self._manual_visited = 0
        self.recording_path: Path | None = None
        self.last_stats: FrameStats | None = None
        self.message = ""
        self._message_until = -1.0
        if intro:
            self.say(intro, config.intro_s)

    # -- state ---------------------------------------------------------------------------

    def _budget(self, other_work_s: float) -> Budget:
        return frame_budget(self.interval_s, other_work_s, tests=self.tests_per_frame,
                            min_fps=self.control_config.min_fps)

    @property
    def controller(self) -> Controller:
        return self.driver.controller

    @property
    def planner(self) -> MotionPlanner:
        """The planner steering now (a ``Planner`` while the controller is ``fmt``)."""
        return self.controller.planner

    @property
    def tree(self) -> Planner | None:
        """The feasible motion tree while it steers, else None."""
        planner = self.controller.planner
        return planner if isinstance(planner, Planner) else None

    @property
    def strategy(self) -> Strategy:
        """The tree's strategy (kept while motion matching steers)."""
        return self._strategy

    @property
    def autopilot(self) -> Autopilot | None:
        """The simulated player while it steers, else None (the player has the controls)."""
        src = self.driver.source
        return src.autopilot if isinstance(src, AutopilotCommands) else None

    @autopilot.setter
    def autopilot(self, pilot: Autopilot | None) -> None:
        if pilot is not None:
            self.driver.source = AutopilotCommands(pilot)
        else:
            # A crowd steps every avatar from its command source; the player's is the keys.
            self.driver.source = self._player if self.crowd is not None else None

    @property
    def autopilot_keys(self) -> tuple[str, ...]:
        """The keys the autopilot held last frame (none when the player steered it)."""
        cmd = self.driver.last_command
        return cmd.keys if cmd is not None and self.autopilot is not None else ()

    @property
    def last(self) -> FrameState | None:
        return self.driver.last

    @property
    def frames(self) -> int:
        return self.driver.frames

    @property
    def reached_t(self) -> float | None:
        return self.driver.reached_t

    @property
    def deterministic(self) -> bool:
        return self.tests_per_frame is not None

    @property
    def t(self) -> float:
        return self.controller.t

    @property
    def view_camera(self) -> int:
        """Index of the camera the picture is taken from (the hand-picked one, if any)."""
        if self.manual_camera is not None:
            return self.manual_camera
        return self.controller.rig.active

    @property
    def mean_tree_size(self) -> float:
        return self.driver.mean_tree_size

    def say(self, text: str, seconds: float = 2.5) -> None:
        """Show ``text`` on the HUD for ``seconds`` of simulation time."""
        self.message = text
        self._message_until = self.t + seconds

    def current_message(self) -> str:
        return self.message if self.t <= self._message_until else ""

    # -- input ---------------------------------------------------------------------------

    def press(self, key: str) -> None:
        """A direction key went down (names as in ``DIRECTION_KEY_NAMES``)."""
        k = key.lower()
        if k not in DIRECTION_KEY_NAMES:
            return
        self.keys.add(k)
        if self.autopilot is not None:
            self.autopilot = None
            self.say("you have the controls")

    def release(self, key: str) -> None:
        self.keys.discard(key.lower())

    def set_stick(self, x: float, y: float) -> None:
        """Left stick deflection (``x`` right, ``y`` up, each in [-1, 1]); a real deflection
        takes the controls from the autopilot like a key does."""
        cmd = stick_to_command(x, y, self.control_config.stick_deadzone)
        self.stick = cmd
        if self.autopilot is not None and np.any(cmd != 0.0):
            self.autopilot = None
            self.say("you have the controls")

    def command(self) -> Command:
        """The player's camera-space command ``(2,)`` and the keys that make it."""
        if self.keys:
            keys = tuple(sorted(self.keys))
            return Command(keys_to_command(keys), keys)
        return Command(self.stick.copy(), ())

    def toggle_autopilot(self) -> None:
        if self.autopilot is None:
            self.autopilot = Autopilot(self.controller.scene, AUTOPILOT_DEFAULTS,
                                       np.random.default_rng(self.seed + self.frames))
            self.keys.clear()
            self.say("autopilot steering; any arrow key takes over")
        else:
            self.autopilot = None
            self.say("you have the controls")

    def toggle_pause(self) -> None:
        self.paused = not self.paused
        self._pending_steps = 0

    def step_once(self) -> None:
        """While paused, let exactly one more frame run."""
        if self.paused:
            self._pending_steps += 1

    def cycle_camera(self) -> None:
        """Next camera by hand; after the last one, back to automatic switching."""
        rig = self.controller.rig
        n = rig.n_cameras
        if n <= 1:
            self.say("this scene has one camera")
            return
        if self.manual_camera is None:
            self.manual_camera = (rig.active + 1) % n
            self._manual_visited = 1
        elif self._manual_visited >= n - 1:
            self.manual_camera = None
            self.say("cameras: automatic")
            return
        else:
            self.manual_camera = (self.manual_camera + 1) % n
            self._manual_visited += 1
        self.say(f"camera {rig.names[self.manual_camera]} (by hand; C again to go on)")

    # -- strategies ----------------------------------------------------------------------

    def learn_stats(self) -> ChoiceStats:
        """Choice statistics from one autopilot run through this scene (strategies 3, 4)."""
        res = run_headless(
            self.scene, self.graph, 1, BudgetSpec(interval_s=CONTROL_DEFAULTS.interval_s,
                                                  tests=CONTROL_DEFAULTS.tests_per_frame),
            autopilot=True, seconds=self.config.demo_seconds, seed=self.seed,
            planner_config=self.planner_config, control_config=self.control_config,
        )
        return ChoiceStats.from_choices(res.choices, self.graph.clipset.names, self.scene.bounds)

    def set_strategy(self, key: int | str) -> None:
        """Grow the tree with another strategy from now on (the tree starts over at the clip
        playing now); while motion matching steers, the tree takes over with it."""
        strat = get_strategy(key)
        if strat.number == self.strategy.number and self.controller_name == "fmt":
            return
        if self.crowd is not None:
            self.say("a crowd keeps the strategy it started with")
            return
        if strat.needs_stats and self.stats is None:
            self.stats = self.learn_stats()
        new = Planner(self.graph, self.world, self.planner_config, strategy=strat,
                      stats=self.stats)
        old = self.tree
        try:
            if old is not None:
                new.reset(old.root_clip, old.root_pose)
                self.controller.planner = new
            else:
                self.controller.set_planner(new)
        except ValueError:
            self.say(f"cannot switch to strategy {strat.number} here")
            return
        self._strategy = strat
        self.controller_name = "fmt"
        self.say(f"strategy {strat.number}: {strat.name}")

    def _matching(self, name: str) -> MatchingPlanner:
        """A motion matching planner (``mm`` or ``mm-blind``) over this session's graph; the
        database is built once per session."""
        from dataclasses import replace

        cfg = replace(MATCHING_DEFAULTS, blind=(name == "mm-blind"))
        planner = MatchingPlanner(self.graph, self.world, cfg, self._database)
        self._database = planner.db
        return planner

    def set_controller(self, name: str) -> None:
        """Hand control to another of ``CONTROLLERS`` at the clip playing (see the glossary)."""
        check_controller(name)
        if name == self.controller_name:
            return
        if self.crowd is not None:
            self.say("a crowd is steered by motion trees")
            return
        if name == "fmt":
            self.set_strategy(self.strategy.number)
            return
        try:
            self.controller.set_planner(self._matching(name))
        except ValueError:
            self.say(f"cannot switch to {name} here")
            return
        self.controller_name = name
        self.say(f"controller {name}: {CONTROLLER_TITLES[name]}")

    def cycle_controller(self) -> None:
        """The next of ``CONTROLLERS`` (fmt, mm, mm-blind, fmt, ...)."""
        k = CONTROLLERS.index(self.controller_name)
        self.set_controller(CONTROLLERS[(k + 1) % len(CONTROLLERS)])

    # -- recording -----------------------------------------------------------------------

    def toggle_recording(self) -> Path | None:
        """Start recording (returns the new file's path) or stop and write it (returns it)."""
        if self.recording_path is None:
            self.record_dir.mkdir(parents=True, exist_ok=True)
            self.recording_path = next_free_path(self.record_dir, self.config.record_pattern)
            self.driver.start_recording()
            self.say(f"recording commands to {self.recording_path.name}")
            return self.recording_path
        return self.stop_recording()

    def stop_recording(self) -> Path | None:
        """Write the records so far (if recording) and stop; returns the file written."""
        path = self.recording_path
        if path is None:
            return None
        records = self._drained_records + self.driver.stop_recording()
        self._drained_records = []
        # Written beside the file reserved when recording started, renamed over it when done.
        save_commands(path, records, force=True)
        self.recording_path = None
        self.say(f"wrote {len(records)} frames of commands to {path.name}")
        return path

    # -- the frame -----------------------------------------------------------------------

    def tick(self, dt_s: float, other_work_s: float = 0.0) -> FrameState | None:
        """Run one frame ``dt_s`` seconds after the last (fixed frames use the interval), with
        ``other_work_s`` seconds of the frame already spent elsewhere. Returns what to draw,
        or None while paused."""
        if self.paused:
            if self._pending_steps <= 0:
                return None
            self._pending_steps -= 1
            dt_s = self.interval_s
        if self.manual_camera is not None:
            self.controller.rig.select(self.manual_camera)
        reached_before = self.reached_t is not None
        if self.crowd is not None:
            state = self._crowd_step(other_work_s)
            reached_before = True
        else:
            state = self.driver.tick(dt_s, None if self.autopilot is not None
                                     else self.command(), other_work_s)
        if not self.keep_trajectory and self.frames % max(1, self.config.history_drain_frames) \
                == 0:
            self._drain()
        rep = state.report
        budget = self.driver.last_budget
        self.last_stats = FrameStats(
            self.deterministic,
            0.0 if self.deterministic else float(getattr(budget, "seconds", 0.0)),
            int(self.tests_per_frame or 0),
            rep.time_s,
            rep.tests,
        ) if self._crowd_stats is None else self._crowd_stats
        if not reached_before and self.reached_t is not None:
            self.say(f"goal reached after {state.t:.1f} s", 4.0)
        return state

    def _crowd_step(self, other_work_s: float) -> FrameState:
        """One crowd frame: every avatar steps at the fixed interval, the frame's spare time
        (or ``tests_per_frame`` tests per avatar) shared by the crowd's scheduler."""
        crowd = self.crowd
        assert crowd is not None
        n = len(crowd.avatars)
        crowd_s = 0.0
        if self.deterministic:
            shares = FrameShares(n, tests=int(self.tests_per_frame or 0) * n)
        else:
            # The crowd's share of the frame is what its other work leaves, and it covers
            # every avatar's step besides growth too (the scheduler counts the time from the
            # frame's start); at least that step, as the last frame took, plus
            # ``crowd_min_growth_s`` of growth for each avatar, or the avatars that step last
            # would never grow a tree.
            spare = float(getattr(self._budget(other_work_s), "seconds", 0.0))
            floor = self._crowd_overhead_s + n * self.config.crowd_min_growth_s
            crowd_s = max(spare, floor)
            shares = FrameShares(n, seconds=crowd_s)
        me = crowd.avatars[0]
        player_steers = self.autopilot is None
        before = me.goals_reached
        t0 = time.perf_counter()
        crowd.step(shares)
        reports = [av.driver.last.report for av in crowd.avatars if av.driver.last is not None]
        grown = sum(r.time_s for r in reports)
        self._crowd_overhead_s = max(0.0, time.perf_counter() - t0 - grown)
        # The HUD shows the whole crowd's planner budget and use.
        self._crowd_stats = FrameStats(
            self.deterministic, crowd_s,
            int(self.tests_per_frame or 0) * n, grown, sum(r.tests for r in reports))
        if player_steers and self.autopilot is not None:
            # On arrival the crowd hands every avatar a new goal and an autopilot for it; the
            # player keeps the keys.
            self.driver.source = self._player
        if me.goals_reached > before:
            self.say(f"goal {me.goals_reached} reached; a new goal is lit", 4.0)
        state = self.driver.last
        assert state is not None
        return state

    def _drain(self) -> None:
        """Drop what the drivers kept of past frames (clips played, choices, rows), so a long
        session holds no more than a short one; commands being recorded are kept."""
        drivers = [av.driver for av in self.crowd.avatars] if self.crowd is not None else \
            [self.driver]
        for d in drivers:
            out = d.drain()
            if d is self.driver and d.recording:
                self._drained_records.extend(out.records)
        if self.crowd is not None:
            self.crowd.frame_s.clear()

    @property
    def goal(self) -> np.ndarray:
        """The player's goal now ``(3,)``: x, z, radius (metres); in a crowd a new one is
        drawn at each arrival."""
        return np.asarray(self.controller.scene.goal, dtype=np.float64)

    @property
    def others(self) -> list[FrameState]:
        """What the other avatars of a crowd showed last frame (empty without a crowd)."""
        if self.crowd is None:
            return []
        return [av.driver.last for av in self.crowd.avatars[1:] if av.driver.last is not None]

    def draw_others(self, shown: np.ndarray) -> None:
        """Compute joint positions from the next frame on only for the other avatars marked
        in ``shown (N - 1,)`` bool (those in sight): posing a skeleton costs, and an avatar
        out of the picture needs only its root and box."""
        if self.crowd is None:
            return
        for av, on in zip(self.crowd.avatars[1:], shown, strict=True):
            av.controller.playback.draw_joints = bool(on)

    @property
    def other_trees(self) -> list[Planner]:
        """The trees of the other avatars of a crowd (empty without a crowd)."""
        return [] if self.crowd is None else [av.planner for av in self.crowd.avatars[1:]]

    def _make_crowd(self, n: int) -> Crowd:
        """The player (avatar 0, at the scene's start, steering to its goal) and ``n - 1``
        autopilot avatars at random free starts with random reachable goals. When no such
        placement works (a start the moving boxes cross, a first clip another's blocks), the
        crowd places every avatar itself, the player included, at random."""
        rng = np.random.default_rng(self.seed)
        kw: dict[str, Any] = {"interval_s": self.interval_s, "strategy": self._strategy.number,
                              "planner_config": self.planner_config,
                              "control_config": self.control_config}
        for _ in range(self.config.crowd_place_attempts):
            try:
                starts, goals = crowd_places(self.scene, n, rng)
                return Crowd(self.scene, self.graph, n, rng, starts=starts, goals=goals, **kw)
            except InputError:
                continue
        return Crowd(self.scene, self.graph, n, rng, **kw)

    def summary(self) -> dict[str, Any]:
        """What the run did: goal, time, forced stops, mean tree size, frames."""
        return {
            "scene": getattr(self.scene, "source", "") or getattr(self.scene, "name", ""),
            "controller": self.controller_name,
            "strategy": self.strategy.number,
            "strategy_name": self.strategy.name,
            "frames": self.frames,
            "avatars": 1 if self.crowd is None else len(self.crowd.avatars),
            "sim_seconds": self.t,
            "reached_goal": self.reached_t is not None,
            "time_to_goal_s": self.reached_t,
            "forced_stops": int(self.controller.forced_stops),
            "mean_tree_size": self.mean_tree_size,
            "budget": (f"{self.tests_per_frame} tests per frame" if self.deterministic
                       else f"spare time of a {self.interval_s * 1e3:.1f} ms frame"),
        }
