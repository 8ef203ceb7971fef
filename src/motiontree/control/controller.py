"""The frame loop as one step function an engine calls once per frame.

Glossary:
- Axes: +Y up, ground y = 0, metres, radians; heading 0 faces +Z, positive turns toward +X.
- Command: ``(2,)`` camera space (``x`` right, ``y`` up the screen), zero = come to rest.
- Frame ``k`` shows simulation time ``t_k``; ``step`` for frame ``k`` first moves the clock on by
  ``dt`` (not on the very first frame, which shows ``t = 0``), then:
  1. turns the command into a world direction in the frame of the camera the player was looking
     through (the active camera of the previous frame, with the held-key rule) and hands it to
     the planner;
  2. when the root clip has played out, asks the planner for the next clip and starts it where
     the old one ended (time past the old clip's end carries into the new one);
  3. lets the camera rig follow the avatar;
  4. grows the tree within the frame's budget (the frame's spare time, or a test count); a
     ``Deadline`` counts from the start of the step, so the work of steps 1-3 (choosing a
     clip and re-rooting the tree can take a frame's worth) comes out of it;
  5. reports the pose to draw.
- Forced stop: the planner had no feasible child and put a stop/idle clip on (``FALLBACK``).
  Hold: nothing at all was feasible, the avatar holds its last frame and the planner is asked
  again on the next frame.
- Planner clock: a ``TimedPlanner`` (one testing against moving boxes or other avatars) is told
  the simulation time each clip started at (time carried past the old clip's end counted), and
  while the avatar holds its pose, that the root clip ends now.
- Avatar box: the collision box ``[minx, miny, minz, maxx, maxy, maxz]`` (metres, world) of the
  clip frame being shown, exactly as the planner tested it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from motiontree.control.cameras import CameraRig
from motiontree.control.config import CONTROL_DEFAULTS, ControlConfig
from motiontree.control.playback import Playback
from motiontree.errors import InputError
from motiontree.planner import (
    Budget,
    Deadline,
    GrowReport,
    InterruptingPlanner,
    Selection,
    SelectStatus,
    TimedPlanner,
)
from motiontree.scene.collision import frame_aabbs_world

if TYPE_CHECKING:
    from motiontree.graph import MotionGraph
    from motiontree.planner import MotionPlanner
    from motiontree.scene import Scene


@dataclass(frozen=True, eq=False)
class FrameState:
    """What one frame shows and did (see the module glossary)."""

    frame: int
    t: float  # seconds of simulation time shown
    clip: int
    clip_name: str
    clip_frame: int  # shown frame of the clip
    clip_time: float  # clip time tau in clip frames
    root: np.ndarray  # (4,) float64 (x, y, z, heading): root position (metres) and heading (rad)
    joints: np.ndarray | None  # (J, 3) float64 world positions, metres (None when not drawn)
    aabb: np.ndarray  # (6,) float64 the avatar's box this frame, metres, world
    tree_size: int
    camera: str  # active camera after this frame's rig update
    camera_index: int
    command_cam: np.ndarray  # (2,) the command as given
    command_world: np.ndarray  # (2,) (x, z) the direction handed to the planner
    command_camera: str  # the camera whose frame the command was taken in
    report: GrowReport
    selection: Selection | None = None  # set on frames where a clip ended
    clip_changed: bool = False
    forced_stop: bool = False
    hold: bool = False
    camera_switched: bool = False
    select_tests: int = 0
    started: tuple[int, ...] = ()  # clips started this frame, in order
    events: tuple[str, ...] = field(default=())


class Controller:
    """Drives playback, the planner and the camera rig one frame at a time.

    ``graph`` is a ``MotionGraph``, ``scene`` a ``Scene`` (start pose, cameras), ``planner`` a
    ``MotionPlanner`` (e.g. ``motiontree.planner.Planner``) over the same graph and the scene's
    collision world.
    ``start_clip`` (index) overrides the start clip (default: the first feasible clip tagged
    with one of ``config.start_tags``, else the first feasible clip). ``clip_path`` replays a
    recorded choice of clips: at each clip end the next index of it is forced (path replay);
    after it runs out, the planner chooses again.

    Raises ``InputError`` when no clip can start at the scene's start pose.
    """

    def __init__(
        self,
        graph: MotionGraph,
        scene: Scene,
        planner: MotionPlanner,
        config: ControlConfig = CONTROL_DEFAULTS,
        start_clip: int | None = None,
        clip_path: Iterable[int] | None = None,
    ) -> None:
        self.graph = graph
        self.clipset = graph.clipset
        self.scene = scene
        self.planner = planner
        # Protocol checks are slow (a crowd steps hundreds of controllers a frame): once each.
        self._timed_planner = isinstance(planner, TimedPlanner)
        self._interrupting = isinstance(planner, InterruptingPlanner)
        self.config = config
        self.rig = CameraRig.from_cameras(
            scene.cameras, config.camera_hysteresis_m, config.held_key_tolerance_rad
        )
        self.playback = Playback(self.clipset, config.blend_frames, config.draw_joints)
        self.clip_path: deque[int] = deque(int(c) for c in (clip_path or ()))
        pose = np.asarray(scene.start, dtype=np.float64).reshape(3)
        clip = self._start(start_clip, pose)
        self.playback.start(clip, pose, 0.0, blend=False)
        self._boxes = frame_aabbs_world(self.clipset, clip, pose)
        self.rig.reset(float(pose[0]), float(pose[1]))
        self.frame = 0
        self.t = 0.0
        self.forced_stops = 0
        # Seconds of the last step before its growth (set under a Deadline only).
        self.last_pre_grow_s = 0.0
        self.hold_frames = 0
        self.last: FrameState | None = None

    def _start(self, start_clip: int | None, pose: np.ndarray) -> int:
        names = self.clipset.names
        if start_clip is not None:
            candidates = [int(start_clip)]
        else:
            tagged = [
                i for i, c in enumerate(self.clipset.clips)
                if any(t in c.tags for t in self.config.start_tags)
            ]
            candidates = tagged + [i for i in range(len(names)) if i not in tagged]
        for c in candidates:
            try:
                self.planner.reset(c, pose)
            except ValueError:
                continue
            return c
        where = getattr(self.scene, "source", "") or None
        raise InputError(
            f"no clip can start at the start pose ({pose[0]:.2f}, {pose[1]:.2f}) without a "
            f"collision (tried {', '.join(names[c] for c in candidates[:4])})",
            where,
        )

    @property
    def ground_pose(self) -> np.ndarray:
        """World ground pose ``(3,)`` of the root as last shown."""
        return self.playback.sample().ground if self.last is None else self.last.root[[0, 2, 3]]

    def set_planner(self, planner: MotionPlanner) -> None:
        """Hand control to another planner (e.g. another strategy) without a jump: its tree
        starts from the clip now playing, where it started. ``ValueError`` from the planner if
        that clip collides in its world."""
        planner.reset(self.playback.clip, self.playback.pose)
        self.planner = planner
        self._timed_planner = isinstance(planner, TimedPlanner)
        self._interrupting = isinstance(planner, InterruptingPlanner)
        self._tell_root_time(self.t - (self.playback.tau - self.playback.start_frame)
                             / self.clipset.fps)

    def _tell_root_time(self, t_start_s: float) -> None:
        """Tell a ``TimedPlanner`` when its root clip started (simulation seconds)."""
        if self._timed_planner:
            self.planner.set_root_time(t_start_s)  # type: ignore[attr-defined]

    def _edge_blend(self, old: int, new: int) -> float:
        """Blend length in clip frames for the transition ``old -> new`` (0 for an edge of a
        graph whose clips hold their blends: what the collision test saw is what is shown)."""
        bf = getattr(self.graph, "blend_frames", None)
        baked = getattr(self.graph, "baked", False)
        if bf is None and not baked:
            return self.config.blend_frames
        succ = self.graph.successors(old)
        k = np.flatnonzero(succ == new)
        if len(k) == 0:
            return self.config.blend_frames
        if baked or bf is None:
            return 0.0
        edge = int(self.graph.succ_offset[old] + k[0])
        return float(max(int(bf[edge]), self.config.blend_frames))

    @property
    def interrupting(self) -> bool:
        """Whether the planner may leave the clip playing early (an ``InterruptingPlanner``,
        asked every frame)."""
        return self._interrupting

    def step(self, command_cam: np.ndarray, budget: Budget, dt_s: float) -> FrameState:
        """Run one frame (see the module glossary) and return what it shows.

        ``command_cam (2,)`` camera space; ``budget`` a ``TestBudget`` or ``Deadline`` for this
        frame's growth; ``dt_s`` seconds since the previous frame (ignored on the first).

        An ``InterruptingPlanner`` is asked ``interrupt(clip, tau, ground pose)`` on every frame
        but the first while the clip still plays (before the clip-end check); a ``Selection``
        it returns starts its clip at ``Selection.frame`` now, inertialized over
        ``config.blend_frames``. Every selection's clip starts at its ``frame``, and the
        avatar box is always the shown frame's.
        """
        step_start = budget.clock() if isinstance(budget, Deadline) else 0.0
        cmd = np.asarray(command_cam, dtype=np.float64).reshape(2)
        pb = self.playback
        first = self.last is None
        if not first:
            if not dt_s >= 0.0:
                raise ValueError(f"dt must be >= 0 seconds, got {dt_s}")
            self.t += dt_s
        command_camera = self.rig.active_name
        u_world = self.rig.command_to_world(cmd)
        self.planner.set_command(u_world)

        selection: Selection | None = None
        changed = forced = False
        select_tests = 0
        events: list[str] = []
        started: list[int] = []
        over = -1.0 if first else pb.advance(dt_s * self.clipset.fps)
        if pb.held:
            over = 0.0  # ask again every frame while holding
            self._tell_root_time(self.t - pb.n_frames / self.clipset.fps)
        if over < 0.0 and not first and self._interrupting:
            # A planner that may leave the clip early is asked once per frame while it plays.
            sel = self.planner.interrupt(  # type: ignore[attr-defined]
                pb.clip, pb.tau, pb.sample().ground)
            if sel is not None:
                select_tests += sel.tests
                selection = sel
                if sel.status is SelectStatus.FALLBACK:
                    forced = True
                    self.forced_stops += 1
                    events.append("forced_stop")
                pb.start(sel.clip, sel.pose, 0.0, blend_frames=self.config.blend_frames,
                         start_frame=sel.frame, leave_at=pb.tau)
                self._tell_root_time(self.t - (pb.tau - sel.frame) / self.clipset.fps)
                self._boxes = frame_aabbs_world(self.clipset, sel.clip, pb.pose)
                changed = True
                started.append(sel.clip)
                events.append("clip_changed")
                over = pb.tau - pb.n_frames
        while over >= 0.0:
            old = pb.clip
            force = self.clip_path.popleft() if self.clip_path else None
            sel = self.planner.select_next(force_clip=force)
            select_tests += sel.tests
            selection = sel
            if sel.status is SelectStatus.HOLD:
                if not pb.held:
                    events.append("hold")
                pb.hold()
                self.hold_frames += 1
                if force is not None:
                    self.clip_path.appendleft(force)
                break
            if sel.status is SelectStatus.FALLBACK:
                forced = True
                self.forced_stops += 1
                events.append("forced_stop")
            carry = 0.0 if pb.held else over
            pb.start(sel.clip, sel.pose, carry, blend_frames=self._edge_blend(old, sel.clip),
                     start_frame=sel.frame)
            self._tell_root_time(self.t - (pb.tau - sel.frame) / self.clipset.fps)
            self._boxes = frame_aabbs_world(self.clipset, sel.clip, pb.pose)
            changed = True
            started.append(sel.clip)
            events.append("clip_changed")
            over = pb.tau - pb.n_frames

        sample = pb.sample()
        switched = self.rig.update(float(sample.ground[0]), float(sample.ground[1]))
        if switched:
            events.append("camera_switched")
        if isinstance(budget, Deadline):
            # The deadline is the step's: what it spent choosing and re-rooting is not the
            # growth's to spend again (else a frame that changes clip runs over by that much).
            self.last_pre_grow_s = budget.clock() - step_start
            budget = Deadline(max(0.0, budget.seconds - self.last_pre_grow_s),
                              clock=budget.clock)
        report = self.planner.grow(budget)

        state = FrameState(
            frame=self.frame,
            t=self.t,
            clip=pb.clip,
            clip_name=self.clipset.names[pb.clip],
            clip_frame=sample.frame,
            clip_time=pb.tau,
            root=np.array([sample.ground[0], sample.root_y, sample.ground[1], sample.ground[2]]),
            joints=sample.joints,
            aabb=self._boxes[sample.frame].copy(),
            tree_size=int(self.planner.size),
            camera=self.rig.active_name,
            camera_index=self.rig.active,
            command_cam=cmd,
            command_world=u_world,
            command_camera=command_camera,
            report=report,
            selection=selection,
            clip_changed=changed,
            forced_stop=forced,
            hold=pb.held,
            camera_switched=switched,
            select_tests=select_tests,
            started=tuple(started),
            events=tuple(events),
        )
        self.last = state
        self.frame += 1
        return state
