"""A crowd: many avatars, each with its own tree, controller and frame driver, in one scene.

Glossary (metres, seconds, radians; +Y up, heading 0 faces +Z):
- Avatar ``a``: a ``Planner`` over a ``TimedWorld`` (the scene's static and moving boxes, and
  the commitments of the avatars near it as timed boxes), a ``Controller``, a ``FrameDriver``
  and an ``Autopilot`` steering it to its own goal (random reachable goals, a new one each
  time it arrives, or the goals given).
- Frame ``k`` at ``t = k dt``: the avatars step in urgency order (``scheduler``); before it
  steps, an avatar's timed boxes are brought up to date with the commitments near its root
  and its tree repaired against the ones that are new; its clip choices pass the rule of
  ``commitments`` (its planner's ``commit_filter``); a clip it starts is published at once.
  Who is near whom is found for all avatars at once at the start of the frame (one table),
  and an avatar re-reads its neighbours' boxes only when its row of it or one of them changed.
- Trajectories are the drivers' rows (``TRAJECTORY_COLUMNS``), one per avatar and frame.
- Stalled: a row where the avatar is asked to move but its root is within ``stall_m`` of where
  it was ``stall_s`` before (``CrowdConfig``); a jam cell is a ``jam_cell_m`` square where
  stalled, held and forced-stop rows pile up.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from motiontree.control.autopilot import Autopilot, shared_grid
from motiontree.control.config import (
    AUTOPILOT_DEFAULTS,
    CONTROL_DEFAULTS,
    AutopilotConfig,
    ControlConfig,
)
from motiontree.control.controller import Controller
from motiontree.control.driver import AutopilotCommands, FrameDriver
from motiontree.control.runner import trajectory_collisions
from motiontree.crowd.commitments import Board
from motiontree.crowd.config import CROWD_DEFAULTS, CrowdConfig
from motiontree.crowd.goals import Reachability
from motiontree.crowd.scheduler import FrameShares, urgency_order
from motiontree.errors import InputError
from motiontree.graph import MotionGraph
from motiontree.graph.segments import with_decision_points
from motiontree.planner import Budget, Planner, PlannerConfig, TestBudget
from motiontree.planner.strategies import get_strategy
from motiontree.scene import Scene
from motiontree.scene.collision import CollisionWorld
from motiontree.scene.timed import TimedWorld, crowd_collisions

#: Headless crowds draw no skeletons: the frame loop's defaults without joint positions.
CROWD_CONTROL = replace(CONTROL_DEFAULTS, draw_joints=False)


@dataclass(eq=False)
class Avatar:
    """One member of the crowd (see the module glossary)."""

    index: int
    scene: Scene  # the crowd's scene with this avatar's start and current goal
    planner: Planner
    controller: Controller
    driver: FrameDriver
    autopilot: Autopilot
    budget: Budget = field(default_factory=lambda: TestBudget(0))
    goals_reached: int = 0
    # The commitments its timed boxes hold: other avatars (ascending) and their versions.
    synced_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    synced_versions: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    repairs: int = 0
    repair_s: float = 0.0
    rechecked: int = 0
    freed: int = 0


class Crowd:
    """``n_avatars`` avatars in ``scene`` over ``graph`` (see the module glossary).

    ``starts (N, 3)`` and ``goals (N, 2)`` (ground poses and points) may be given; otherwise
    they are drawn with ``rng`` on the autopilot's free floor, starts apart by
    ``config.start_separation_m``. ``problems``: starts ``(P, 3)`` and goals ``(P, 2)`` of a
    list of problems (a ``.scen`` file's, ``goals.problem_poses``) instead: each avatar takes
    the next problem whose start it may commit to among the others (``problems_skipped``
    counts the others), and each arrival the next problem's goal, round the list.
    ``InputError`` when the scene cannot hold that many.
    """

    def __init__(
        self,
        scene: Scene,
        graph: MotionGraph,
        n_avatars: int,
        rng: np.random.Generator,
        *,
        starts: np.ndarray | None = None,
        goals: np.ndarray | None = None,
        interval_s: float = CONTROL_DEFAULTS.interval_s,
        strategy: int | str = 1,
        config: CrowdConfig = CROWD_DEFAULTS,
        planner_config: PlannerConfig | None = None,
        control_config: ControlConfig = CROWD_CONTROL,
        autopilot_config: AutopilotConfig = AUTOPILOT_DEFAULTS,
        problems: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        if n_avatars < 1:
            raise InputError(f"a crowd needs at least one avatar, got {n_avatars}")
        if get_strategy(strategy).timed:
            # A strategy that decides every few tenths of a second needs the decision points.
            graph = with_decision_points(graph)
        self.scene = scene
        self.graph = graph
        self.config = config
        self.rng = rng
        self.dt = float(interval_s)
        self.strategy = strategy
        self.planner_config = planner_config or PlannerConfig(max_nodes=config.max_nodes)
        self.control_config = control_config
        self.autopilot_config = autopilot_config
        self.world = TimedWorld(CollisionWorld(scene.boxes, scene.bounds), scene.moving)
        self.board = Board(n_avatars, self.world, graph.clipset, config)
        self.grid = shared_grid(scene, autopilot_config)
        self.reach = Reachability(self.grid, autopilot_config)
        self._free = self.grid.free(autopilot_config.inflate_m)
        self._free_cells = np.argwhere(self._free)
        if len(self._free_cells) == 0:
            raise InputError("the scene has no free floor for an avatar", scene.source or None)
        self.avatars: list[Avatar] = []
        self._problems = problems
        self._next_problem = 0
        self.problems_skipped = 0
        for a in range(n_avatars):
            if problems is not None:
                self.avatars.append(self._place_problem(a))
                continue
            start = None if starts is None else np.asarray(starts[a], dtype=np.float64)
            goal = None if goals is None else np.asarray(goals[a], dtype=np.float64)
            self.avatars.append(self._place(a, start, goal))
        # Squares of reach_m round each avatar's root at the start of the frame: what its tree
        # is tested against (``_near_rows``).
        self._near = np.zeros((n_avatars, n_avatars), dtype=bool)
        self._squares = np.zeros((n_avatars, 4))
        # Avatars whose near row or a near commitment changed since their last ``_sync``.
        self._stale = np.ones(n_avatars, dtype=bool)
        self.frame = 0
        self.frame_s: list[float] = []

    # -- placing avatars -----------------------------------------------------------------

    def _draw_point(self) -> np.ndarray:
        i, j = self._free_cells[int(self.rng.integers(len(self._free_cells)))]
        x, z = self.grid.centre(int(i), int(j))
        return np.array([x, z])

    def _draw_goal(self, start: np.ndarray) -> np.ndarray:
        for _ in range(self.config.draw_attempts):
            g = self._draw_point()
            if math.hypot(*(g - start[:2])) < self.config.goal_min_distance_m:
                continue
            if self.reach.reachable(start, g):
                return g
        raise InputError("found no reachable goal for an avatar", self.scene.source or None)

    def _place(self, a: int, start: np.ndarray | None, goal: np.ndarray | None) -> Avatar:
        placed = np.array([av.controller.ground_pose[:2] for av in self.avatars]).reshape(-1, 2)
        attempts = 1 if start is not None else self.config.draw_attempts
        for _ in range(attempts):
            if start is None:
                p = self._draw_point()
                if len(placed) and np.min(np.hypot(*(placed - p).T)) < \
                        self.config.start_separation_m:
                    continue
                pose = np.array([p[0], p[1], self.rng.uniform(-math.pi, math.pi)])
            else:
                pose = start
            av = self._make(a, pose, goal)
            if av is not None:
                return av
        raise InputError(f"found no free start for avatar {a} among the others",
                         self.scene.source or None)

    def _place_problem(self, a: int) -> Avatar:
        """Avatar ``a`` at the next problem whose start it may take (see the class)."""
        assert self._problems is not None
        starts, goals = self._problems
        for _ in range(len(starts)):
            k = self._next_problem % len(starts)
            self._next_problem += 1
            av = self._make(a, np.asarray(starts[k], dtype=np.float64),
                            np.asarray(goals[k, :2], dtype=np.float64))
            if av is not None:
                return av
            self.problems_skipped += 1
        raise InputError(f"found no problem whose start avatar {a} may take among the others",
                         self.scene.source or None)

    def _make(self, a: int, pose: np.ndarray, goal: np.ndarray | None) -> Avatar | None:
        g = goal if goal is not None else self._draw_goal(pose)
        scene = self.scene.with_start_goal(tuple(pose), (g[0], g[1], self.scene.goal[2]))
        near = self.board.near(a, self._square(pose, 3.0 * self.config.reach_m))
        world = self.world.with_timed(self.board.others(near))
        planner = Planner(self.graph, world, self.planner_config, strategy=self.strategy)
        try:
            ctrl = Controller(self.graph, scene, planner, self.control_config)
        except InputError:
            return None
        clip, cpose = ctrl.playback.clip, ctrl.playback.pose
        if not self.board.may_commit(a, clip, cpose, 0.0):
            return None
        self.board.commit(a, clip, cpose, 0.0)
        planner.commit_filter = lambda c, p, t, a=a: self.board.may_commit(a, c, p, t)
        ap = Autopilot(scene, self.autopilot_config,
                       np.random.default_rng(self.rng.integers(2**63)))
        driver = FrameDriver(ctrl, self._budget_of(a), AutopilotCommands(ap), step_s=self.dt,
                             clock=None)
        return Avatar(a, scene, planner, ctrl, driver, ap, synced_ids=near.astype(np.int64),
                      synced_versions=self.board.version[near].copy())

    def _budget_of(self, a: int):  # noqa: ANN202
        return lambda other_work_s: self.avatars[a].budget

    def _square(self, pose: np.ndarray, half_m: float) -> np.ndarray:
        x, z = float(pose[0]), float(pose[1])
        return np.array([x - half_m, -np.inf, z - half_m, x + half_m, np.inf, z + half_m])

    # -- the frame -----------------------------------------------------------------------

    def _near_rows(self) -> None:
        """Who is near whom at the start of the frame: ``_near[a, o]`` when avatar ``o``'s
        commitment's bounding box meets the square of ``reach_m`` round ``a``'s root (as
        ``Board.near``, for every avatar at once). A root moves only when its own avatar
        steps, after its ``_sync``; a commitment made during the frame updates its column."""
        r = self.config.reach_m
        root = np.array([av.planner.root_pose[:2] for av in self.avatars]).reshape(-1, 2)
        sq = self._squares
        sq[:, 0], sq[:, 1] = root[:, 0] - r, root[:, 1] - r
        sq[:, 2], sq[:, 3] = root[:, 0] + r, root[:, 1] + r
        e = self.board.extent
        with np.errstate(invalid="ignore"):
            near = ((e[None, :, 0] < sq[:, None, 2]) & (sq[:, None, 0] < e[None, :, 3])
                    & (e[None, :, 2] < sq[:, None, 3]) & (sq[:, None, 1] < e[None, :, 5])
                    & (e[None, :, 1] < np.inf) & (-np.inf < e[None, :, 4]))
        np.fill_diagonal(near, False)
        self._stale |= np.any(near != self._near, axis=1)
        self._near = near

    def _near_column(self, o: int) -> None:
        """Update ``_near[:, o]`` after avatar ``o`` committed (see ``_near_rows``)."""
        e = self.board.extent[o]
        sq = self._squares
        col = ((e[0] < sq[:, 2]) & (sq[:, 0] < e[3]) & (e[2] < sq[:, 3]) & (sq[:, 1] < e[5])
               & (e[1] < np.inf) & (-np.inf < e[4]))
        col[o] = False
        # Whoever had it near, or has it near now, must look again.
        self._stale |= col | self._near[:, o]
        self._near[:, o] = col

    def _sync(self, av: Avatar) -> None:
        """Bring ``av``'s timed boxes up to date with the commitments near its root; repair
        its tree against the new ones."""
        if not self._stale[av.index]:
            return
        self._stale[av.index] = False
        board = self.board
        near = np.flatnonzero(self._near[av.index])
        versions = board.version[near]
        if np.array_equal(near, av.synced_ids) and np.array_equal(versions, av.synced_versions):
            return
        pos = np.searchsorted(av.synced_ids, near)
        pos = np.minimum(pos, max(0, len(av.synced_ids) - 1))
        same = ((av.synced_ids[pos] == near) & (av.synced_versions[pos] == versions)
                if len(av.synced_ids) else np.zeros(len(near), dtype=bool))
        new = near[~same]
        av.planner.set_timed(board.others(near))
        av.synced_ids, av.synced_versions = near, versions
        if len(new):
            change = board.others(new)
            t0 = time.perf_counter()
            rep = av.planner.repair(change.boxes, float(change.t_start.min()),
                                    float(change.t_end.max()))
            av.repair_s += time.perf_counter() - t0
            av.repairs += 1
            av.rechecked += rep.rechecked
            av.freed += rep.freed

    def _chooses(self, av: Avatar, t: float) -> bool:
        """Whether ``av`` may choose a clip in the frame at time ``t``: its root clip ends
        within the frame (or has ended: it holds), or its planner may leave a clip early."""
        return (av.planner.root_end_s <= t + self.dt + 1e-9
                or av.controller.interrupting)

    def step(self, shares: FrameShares) -> None:
        """Run one frame for every avatar, budgets from ``shares`` in urgency order."""
        t = self.frame * self.dt
        wall0 = time.perf_counter()
        avs = self.avatars
        order = urgency_order(np.array([av.planner.root_end_s for av in avs]) - t,
                              np.array([av.planner.size for av in avs]))
        self._near_rows()
        for a in order:
            av = avs[a]
            # Out of time, an avatar that will not choose this frame neither grows nor needs
            # its tree up to date; the commitment rule checks any clip it chooses anyway.
            if not shares.out_of_time or self._chooses(av, t):
                self._sync(av)
            av.budget = shares.next_budget()
            st = av.driver.tick(self.dt)
            if st.started:
                pb = av.controller.playback
                self.board.commit(a, pb.clip, pb.pose, av.planner.root_start_s)
                self._near_column(a)
            if av.driver.goal_now and st.root is not None:
                self._arrived(av, st.root[[0, 2, 3]])
        self.frame += 1
        self.frame_s.append(time.perf_counter() - wall0)

    def _arrived(self, av: Avatar, pose: np.ndarray) -> None:
        if not self.config.new_goals:
            # It stays at its goal, which counts once (not once for every frame there).
            av.goals_reached = 1
            return
        av.goals_reached += 1
        if self._problems is not None:
            goals = self._problems[1]
            g = np.asarray(goals[self._next_problem % len(goals), :2], dtype=np.float64)
            self._next_problem += 1
        else:
            g = self._draw_goal(pose)
        scene = self.scene.with_start_goal(tuple(pose), (g[0], g[1], self.scene.goal[2]))
        av.scene = scene
        av.controller.scene = scene
        av.autopilot = Autopilot(scene, self.autopilot_config,
                                 np.random.default_rng(self.rng.integers(2**63)))
        av.driver.source = AutopilotCommands(av.autopilot)
        av.driver.goal_now = False

    def run(self, seconds: float, *, tests: int | None = None,
            seconds_per_frame: float | None = None) -> None:
        """Run ``seconds`` of simulation with a frame budget of ``tests`` tests or
        ``seconds_per_frame`` of wall clock (shared by ``scheduler.FrameShares``)."""
        frames = int(math.floor(seconds / self.dt + 1e-9)) + 1
        for _ in range(frames):
            self.step(FrameShares(len(self.avatars), tests=tests, seconds=seconds_per_frame))

    # -- results -------------------------------------------------------------------------

    def trajectories(self) -> list[dict[str, np.ndarray]]:
        return [av.driver.trajectory() for av in self.avatars]

    def summary(self, trajectories: list[dict[str, np.ndarray]] | None = None) -> dict[str, Any]:
        """Counts of the run, collisions found from the trajectories alone."""
        trajs = trajectories if trajectories is not None else self.trajectories()
        walls = outside = 0
        for tr in trajs:
            hit, out = trajectory_collisions(tr, self.scene.boxes, self.scene.bounds)
            walls += int(hit.sum())
            outside += int(out.sum())
        cc = crowd_collisions(trajs, self.scene.moving)
        jam: Counter[tuple[float, float]] = Counter()
        cell = self.config.jam_cell_m
        lag = max(1, int(round(self.config.stall_s / self.dt)))
        stalled_frames = 0
        for tr in trajs:
            stuck = stalled(tr, lag, self.config.stall_m)
            stalled_frames += int(stuck.sum())
            stuck |= (tr["hold"] > 0) | (tr["forced_stop"] > 0)
            for x, z in zip(tr["root_x"][stuck], tr["root_z"][stuck], strict=True):
                jam[(cell * math.floor(x / cell), cell * math.floor(z / cell))] += 1
        ms = 1e3 * np.asarray(self.frame_s) if self.frame_s else np.zeros(1)
        avs = self.avatars
        repairs = sum(av.repairs for av in avs)
        return {
            "scene": self.scene.source or self.scene.name,
            "avatars": len(avs),
            "frames": self.frame,
            "sim_seconds": self.frame * self.dt,
            "collisions": {
                "walls": walls,
                "out_of_bounds": outside,
                "moving": cc.n_moving,
                "avatars": cc.n_avatars,
            },
            "collision_frames": walls + outside + cc.n_moving + cc.n_avatars,
            "goals_reached": int(sum(av.goals_reached for av in avs)),
            "goals_reached_per_avatar": [av.goals_reached for av in avs],
            "forced_stops": int(sum(av.controller.forced_stops for av in avs)),
            "hold_frames": int(sum(int(np.sum(tr["hold"])) for tr in trajs)),
            "stalled_frames": stalled_frames,
            "mean_tree_size": float(np.mean([np.mean(tr["tree_size"]) for tr in trajs])),
            "path_length_m": float(sum(
                np.hypot(np.diff(tr["root_x"]), np.diff(tr["root_z"])).sum() for tr in trajs)),
            "ms_per_frame": {
                "mean": float(ms.mean()),
                "p50": float(np.percentile(ms, 50)),
                "p99": float(np.percentile(ms, 99)),
                "max": float(ms.max()),
            },
            "repairs": repairs,
            "repair_us_mean": 1e6 * sum(av.repair_s for av in avs) / max(1, repairs),
            "rechecked_per_repair": sum(av.rechecked for av in avs) / max(1, repairs),
            "freed_per_repair": sum(av.freed for av in avs) / max(1, repairs),
            "commit_checks": self.board.checks,
            "jams": [{"x": x, "z": z, "cell_m": cell, "avatar_frames": n}
                     for (x, z), n in jam.most_common(5)],
        }


def stalled(trajectory: dict[str, np.ndarray], lag_frames: int, within_m: float) -> np.ndarray:
    """``(N,)`` bool: rows where the avatar is asked to move (a nonzero command) but its root
    is within ``within_m`` metres of where it was ``lag_frames`` rows before: held up."""
    x, z = trajectory["root_x"], trajectory["root_z"]
    out = np.zeros(len(x), dtype=bool)
    if len(x) > lag_frames:
        moved = np.hypot(x[lag_frames:] - x[:-lag_frames], z[lag_frames:] - z[:-lag_frames])
        asked = np.hypot(trajectory["command_x"], trajectory["command_z"])[lag_frames:] > 0.0
        out[lag_frames:] = asked & (moved < within_m)
    return out
