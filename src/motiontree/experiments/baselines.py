"""Baseline planners the feasible motion tree is compared with: ``canned`` and ``greedy``.

Glossary:
- Axes: +Y up, ground y = 0, metres, radians; heading 0 faces +Z, positive heading turns
  toward +X, which is a turn to the avatar's left. A ground pose is ``(x, z, heading)``.
- Boundary: the moment the root clip ends. The avatar's boundary class is read from the
  successors the graph allows there: ``crouched`` when every successor is tagged ``crouch``,
  ``standing`` when some successor stays put (tagged ``idle`` or ``stay`` and slower than
  ``BaselineConfig.moving_mps``), else ``walking``.
- Relative command angle ``a``: the world command's heading minus the heading the root clip
  ends with, wrapped to ``(-pi, pi]``; positive is to the avatar's left. It falls in one of
  four classes (``BaselineConfig``): ``ahead``, ``slight``, ``turn``, ``behind``; a zero
  command is ``rest``.
- Canned table (the usual game approach): each (boundary class, command class) asks for one
  kind of clip and a target turn angle, e.g. walking + slight left asks for a moving clip
  turning about +30 degrees. Among the root clip's successors of that kind the one whose turn
  angle is closest to the target is played: chosen by tags and turn angles, so it works for any
  graph whose clips carry the tags (``idle``/``stay``, ``turn``, ``stop``, ``crouch``, ``back``).
  No look-ahead: when the chosen clip would collide it is not played and the avatar stops (an
  idle clip, counted as a forced stop), exactly as the planner's fallback does.
- Greedy: the feasible successor with the best command-matching priority of its own (the
  planner's first level). It is the ``Planner`` with its look-ahead cut to one clip
  (``max_depth = 1``), so scoring and fallback are the tree's own and the only difference is
  how far ahead it looks.

``CannedPlanner`` exposes what ``Controller`` calls on a planner (``reset``, ``set_command``,
``select_next``, ``grow``, ``size``), so the same frame loop, autopilot, playback and metrics
drive every planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from motiontree.graph import MotionGraph
from motiontree.motion.clip import pose_compose
from motiontree.planner import (
    Budget,
    GrowReport,
    GrowStop,
    Planner,
    PlannerConfig,
    Selection,
    SelectStatus,
    TreeSnapshot,
)
from motiontree.scene.collision import CollisionWorld, clip_is_free, clipset_kernel_args

#: Kinds of clip the canned table asks for.
KIND_STAY = "stay"  # stays put, no turn: idle
KIND_START = "start"  # from rest, moves forward
KIND_TURN_IN_PLACE = "turn_in_place"  # stays put and turns
KIND_MOVE = "move"  # keeps moving (walks on, turning by the target)
KIND_STOP = "stop"  # comes to rest
KIND_STAND_UP = "stand_up"  # leaves the crouch

BOUNDARY_CLASSES = ("standing", "walking", "crouched")
COMMAND_CLASSES = ("rest", "ahead", "slight", "turn", "behind")


@dataclass(frozen=True)
class BaselineConfig:
    """Every default of the baseline planners."""

    # A clip slower than this (ground speed over its duration) stays put.
    moving_mps: float = 0.2
    # Upper ends of the command classes by |relative angle|: ahead, slight, turn; beyond the
    # last is behind.
    ahead_rad: float = math.radians(20.0)
    slight_rad: float = math.radians(60.0)
    turn_rad: float = math.radians(135.0)
    # Target turn angles (left positive; the table mirrors them for the right).
    slight_target_rad: float = math.radians(30.0)
    turn_target_rad: float = math.radians(90.0)
    behind_target_rad: float = math.radians(180.0)
    # A command shorter than this is no command (as PlannerConfig.min_command).
    min_command: float = 1e-6


BASELINE_DEFAULTS = BaselineConfig()

#: The canned table: (boundary class, command class) -> (kind of clip, target turn magnitude
#: name). The sign of the target follows the command's side.
CANNED_TABLE: dict[tuple[str, str], tuple[str, str]] = {
    ("standing", "rest"): (KIND_STAY, "zero"),
    ("standing", "ahead"): (KIND_START, "zero"),
    ("standing", "slight"): (KIND_START, "zero"),
    ("standing", "turn"): (KIND_TURN_IN_PLACE, "turn"),
    ("standing", "behind"): (KIND_TURN_IN_PLACE, "behind"),
    ("walking", "rest"): (KIND_STOP, "zero"),
    ("walking", "ahead"): (KIND_MOVE, "zero"),
    ("walking", "slight"): (KIND_MOVE, "slight"),
    ("walking", "turn"): (KIND_MOVE, "turn"),
    ("walking", "behind"): (KIND_MOVE, "turn"),
    ("crouched", "rest"): (KIND_STAY, "zero"),
    ("crouched", "ahead"): (KIND_STAND_UP, "zero"),
    ("crouched", "slight"): (KIND_STAND_UP, "zero"),
    ("crouched", "turn"): (KIND_STAND_UP, "zero"),
    ("crouched", "behind"): (KIND_STAND_UP, "zero"),
}


def wrap_angle(a: float) -> float:
    """``a`` (radians) wrapped to ``(-pi, pi]``."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


@dataclass(frozen=True)
class ClipFacts:
    """What the canned table reads of each clip: ``(C,)`` arrays and tag sets."""

    turn: np.ndarray  # (C,) float64 heading change, radians, wrapped
    forward: np.ndarray  # (C,) float64 displacement along the start heading, metres
    speed: np.ndarray  # (C,) float64 ground speed over the clip, m/s
    moving: np.ndarray  # (C,) bool
    tags: tuple[frozenset[str], ...]
    # (C,) float64 seconds until the heading has made half the clip's turn (0 for no turn)
    half_turn_s: np.ndarray | None = None

    @staticmethod
    def of(clipset: Any, config: BaselineConfig = BASELINE_DEFAULTS) -> ClipFacts:
        ep = np.asarray(clipset.end_pose, dtype=np.float64)
        dur = np.asarray(clipset.n_frames, dtype=np.float64) / float(clipset.fps)
        speed = np.hypot(ep[:, 0], ep[:, 1]) / dur
        turn = np.array([wrap_angle(float(h)) for h in ep[:, 2]])
        tags = tuple(frozenset(c.tags) for c in clipset.clips)
        half = np.zeros(len(turn))
        for i, clip in enumerate(clipset.clips):
            h = np.abs(np.asarray(clip.root_track, dtype=np.float64)[:, 2])
            if abs(turn[i]) > 1e-6 and h.max() >= 0.5 * abs(turn[i]):
                half[i] = float(np.argmax(h >= 0.5 * abs(turn[i]))) / float(clipset.fps)
        return ClipFacts(turn, ep[:, 1].copy(), speed, speed >= config.moving_mps, tags, half)

    def stays(self, c: int) -> bool:
        return (not self.moving[c]) and bool(self.tags[c] & {"idle", "stay"})


def boundary_class(facts: ClipFacts, successors: np.ndarray) -> str:
    """``standing``, ``walking`` or ``crouched`` for a boundary with these successor clips."""
    succ = [int(s) for s in successors]
    if succ and all("crouch" in facts.tags[s] for s in succ):
        return "crouched"
    if any(facts.stays(s) for s in succ):
        return "standing"
    return "walking"


def command_class(rel_rad: float | None, config: BaselineConfig = BASELINE_DEFAULTS) -> str:
    """The command class of a relative angle (``None``: no command)."""
    if rel_rad is None:
        return "rest"
    a = abs(rel_rad)
    if a <= config.ahead_rad:
        return "ahead"
    if a <= config.slight_rad:
        return "slight"
    if a <= config.turn_rad:
        return "turn"
    return "behind"


def _of_kind(facts: ClipFacts, c: int, kind: str, side: float, crouched: bool,
             leaves_crouch: bool) -> bool:
    tags = facts.tags[c]
    if kind == KIND_STAND_UP:
        return leaves_crouch
    # Direction keys alone never crouch or step back in the canned scheme.
    if ("crouch" in tags and not crouched) or "back" in tags:
        return False
    if kind == KIND_STAY:
        return facts.stays(c) and "turn" not in tags
    if kind == KIND_TURN_IN_PLACE:
        return (not facts.moving[c]) and abs(facts.turn[c]) > 1e-6 and (
            facts.turn[c] * side > 0.0)
    if kind == KIND_START:
        return bool(facts.moving[c]) and facts.forward[c] > 0.0
    if kind == KIND_STOP:
        return "stop" in tags
    if kind == KIND_MOVE:
        return bool(facts.moving[c]) and facts.forward[c] > 0.0 and "stop" not in tags
    raise ValueError(f"unknown clip kind {kind!r}")


def canned_choice(
    facts: ClipFacts,
    successors: np.ndarray,
    rel_rad: float | None,
    succ_of: Any = None,
    config: BaselineConfig = BASELINE_DEFAULTS,
) -> int:
    """The clip the canned table plays next (an index from ``successors``), ignoring obstacles.

    ``rel_rad``: the command angle relative to the heading at the boundary (``None``: no
    command). ``succ_of(c)`` gives clip ``c``'s successors (needed to recognise a clip that
    leaves the crouch). When no successor is of the wanted kind the closest by turn angle
    among all of them (moving ones first unless resting) is played.
    """
    succ = [int(s) for s in successors]
    if not succ:
        raise ValueError("the root clip has no successors")
    bclass = boundary_class(facts, successors)
    cclass = command_class(rel_rad, config)
    kind, target_name = CANNED_TABLE[(bclass, cclass)]
    side = 1.0 if (rel_rad or 0.0) >= 0.0 else -1.0
    target = side * {"zero": 0.0, "slight": config.slight_target_rad,
                     "turn": config.turn_target_rad,
                     "behind": config.behind_target_rad}[target_name]

    def leaves(c: int) -> bool:
        if succ_of is None or "crouch" not in facts.tags[c]:
            return False
        return any("crouch" not in facts.tags[int(n)] for n in succ_of(c))

    cands = [c for c in succ if _of_kind(facts, c, kind, side, bclass == "crouched", leaves(c))]
    if not cands:
        want_moving = cclass != "rest"
        cands = [c for c in succ if bool(facts.moving[c]) == want_moving] or succ
    # Closest turn to the target (within a degree counts as the same); then the clip that
    # turns soonest (a table maps a key to the turn that answers it first); then the faster
    # clip for moves, the slower for the rest.
    err = {c: abs(wrap_angle(facts.turn[c] - target)) for c in cands}
    best = min(err.values())
    cands = [c for c in cands if err[c] <= best + math.radians(1.0)]

    def key(c: int) -> tuple[float, float, int]:
        speed = -facts.speed[c] if kind in (KIND_MOVE, KIND_START) else facts.speed[c]
        soon = 0.0 if facts.half_turn_s is None else float(facts.half_turn_s[c])
        return (soon, float(speed), c)

    return min(cands, key=key)


class CannedPlanner:
    """The canned-table baseline: a ``MotionPlanner`` the ``Controller`` drives like the tree.

    ``graph``: a ``MotionGraph``; ``world``: the scene's ``CollisionWorld``. It keeps no tree:
    ``grow`` does nothing and ``size`` is 1 (the clip playing).
    """

    name = "canned"

    def __init__(self, graph: MotionGraph, world: CollisionWorld,
                 config: BaselineConfig = BASELINE_DEFAULTS) -> None:
        self.graph = graph
        self.clipset = graph.clipset
        self.world = world
        self.config = config
        self.facts = ClipFacts.of(self.clipset, config)
        self._clip_args = clipset_kernel_args(self.clipset)
        self._world_args = world.kernel_args()
        self._scratch = world.new_scratch()
        self._fallback = self._fallback_clips()
        self._clip = -1
        self._pose = np.zeros(3, dtype=np.float64)
        self._u = np.zeros(2, dtype=np.float64)

    # -- the Planner interface -------------------------------------------------------------

    @property
    def size(self) -> int:
        return 1 if self._clip >= 0 else 0

    @property
    def root_clip(self) -> int:
        return self._clip

    @property
    def root_pose(self) -> np.ndarray:
        return self._pose.copy()

    @property
    def root_end_pose(self) -> np.ndarray:
        """World pose ``(3,)`` where the playing clip ends."""
        return pose_compose(self._pose, np.asarray(self.clipset.end_pose[self._clip]))

    def reset(self, clip: int, pose: np.ndarray) -> None:
        """The clip playing is ``clip`` from world ``pose (3,)``; ``ValueError`` if it collides."""
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        if not self.is_free(clip, pose):
            raise ValueError(f"clip {self.clipset.names[clip]!r} collides from pose "
                             f"({pose[0]:.2f}, {pose[1]:.2f})")
        self._clip = int(clip)
        self._pose = pose.copy()

    def set_command(self, u_world: np.ndarray) -> None:
        """The player's wish as a world direction ``(2,)`` (x, z); zero means "stay"."""
        self._u = np.asarray(u_world, dtype=np.float64).reshape(2).copy()

    def grow(self, budget: Budget) -> GrowReport:  # noqa: ARG002  (no tree to grow)
        return GrowReport(0, 0, 0.0, 0.0, GrowStop.EMPTY)

    def select_next(self, force_clip: int | None = None) -> Selection:
        """The table's clip when it is free, else a forced stop (idle), else hold."""
        if self._clip < 0:
            raise RuntimeError("call CannedPlanner.reset(clip, pose) first")
        pose = self.root_end_pose
        clip = int(force_clip) if force_clip is not None else self.choose(pose)
        tests = 1
        if self.is_free(clip, pose):
            self._clip, self._pose = clip, pose
            return Selection(clip, pose, SelectStatus.OK, tests)
        for c in self._fallback:
            tests += 1
            if self.is_free(int(c), pose):
                self._clip, self._pose = int(c), pose
                return Selection(int(c), pose, SelectStatus.FALLBACK, tests)
        return Selection(self._clip, self._pose.copy(), SelectStatus.HOLD, tests)

    def snapshot(self) -> TreeSnapshot:
        """The one node there is: the clip playing."""
        end = self.root_end_pose[None, :2]
        one_i = np.zeros(1, dtype=np.int32)
        return TreeSnapshot(
            node=one_i, clip=np.array([self._clip], dtype=np.int32),
            pose=self._pose[None].copy(), end=end, depth=one_i.copy(),
            parent=np.array([-1], dtype=np.int32), priority=np.ones(1),
            growth_priority=np.ones(1), expanded=np.zeros(1, dtype=bool),
            on_best_branch=np.zeros(1, dtype=bool),
        )

    # -- the table -------------------------------------------------------------------------

    def relative_command(self, heading_rad: float) -> float | None:
        """The command angle relative to ``heading_rad`` (``None`` for no command)."""
        u = self._u
        if math.hypot(float(u[0]), float(u[1])) < self.config.min_command:
            return None
        return wrap_angle(math.atan2(float(u[0]), float(u[1])) - heading_rad)

    def choose(self, pose: np.ndarray) -> int:
        """The table's next clip at boundary pose ``pose (3,)``, obstacles ignored."""
        return canned_choice(self.facts, self.graph.successors(self._clip),
                             self.relative_command(float(pose[2])), self.graph.successors,
                             self.config)

    def is_free(self, clip: int, pose: np.ndarray) -> bool:
        """Whether ``clip`` played from world ``pose (3,)`` is collision-free."""
        return bool(clip_is_free(int(clip), float(pose[0]), float(pose[1]), float(pose[2]),
                                 self._clip_args, self._world_args, self._scratch))

    def _fallback_clips(self) -> np.ndarray:
        """Clips a forced stop puts on: idle ones first, then any that stay, then stops (the
        planner's order)."""
        order: list[int] = []
        for tag in ("idle", "stay", "stop"):
            for c in self.clipset.tagged(tag):
                if int(c) not in order:
                    order.append(int(c))
        return np.array(order, dtype=np.int64)


def greedy_config(config: PlannerConfig | None = None) -> PlannerConfig:
    """The planner configuration of the greedy baseline: look one clip ahead."""
    return replace(config or PlannerConfig(), max_depth=1)


def make_greedy(graph: MotionGraph, world: CollisionWorld,
                config: PlannerConfig | None = None) -> Planner:
    """The greedy baseline: the command-matching ``Planner`` cut to one clip of look-ahead."""
    return Planner(graph, world, greedy_config(config), strategy=1, name="greedy")


def make_canned(graph: MotionGraph, world: CollisionWorld,
                config: BaselineConfig = BASELINE_DEFAULTS) -> CannedPlanner:
    """The canned-table baseline for ``graph`` in ``world``."""
    return CannedPlanner(graph, world, config)
