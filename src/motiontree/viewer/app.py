"""The Panda3D program: window (or offscreen buffer), keys, drawing and the frame loop.

Glossary:
- ``ViewerApp`` is a ``ShowBase`` that never relies on Panda3D's injected builtins: it uses
  ``self.render``, ``self.taskMgr``, ``self.messenger`` and so on.
- Axes: the core is +Y up, Panda3D +Z up; every core point is converted by
  ``coords.to_panda`` (a rotation, so left stays left).
- The view is always from a designer camera of the scene: the one the camera rig has active
  (it switches as the avatar walks from region to region), or the one picked by hand with C.
  Each camera's vertical field of view is the scene's; the horizontal one follows the window.
- Frame loop (on screen): each frame, the planner is given the frame interval at the minimal
  frame rate minus the frame's other work, which is measured with ``time.perf_counter`` from
  the end of the previous frame's tree growth to the start of this one (drawing updates,
  rendering, input, bookkeeping). When the tree has nothing left to grow the loop sleeps off
  the rest of the frame, and that sleep is not counted as work.
- A crowd (``Session(avatars=N)``): the player's avatar is drawn as alone; the others are
  one ``Figures`` mesh, posed only when ``in_sight``, and their trees (key O) one overlay.
  On screen the crowd's step runs on a second thread while Panda3D renders the frame before
  it (``ViewerConfig.crowd_step_beside_render``, ``StepBesideRender``): started after the
  frame's input, drawing and other tasks, joined after rendering, so that nothing else
  touches the session while it runs; the frame that follows draws what it computed.
- Offscreen: the caller advances frames itself (``advance``), renders (``render_frame``) and
  reads pixels (``capture``), see ``offscreen``.
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from direct.showbase.ShowBase import ShowBase
from panda3d.core import (
    AntialiasAttrib,
    CullBinManager,
    GraphicsOutput,
    GraphicsPipeSelection,
    LVecBase4f,
    ModifierButtons,
    PerspectiveLens,
    Point2,
    Point3,
    Texture,
    loadPrcFileData,
)

from motiontree.control import FrameState
from motiontree.control.heap import HeapSettler
from motiontree.control.usage import ThreadUsage
from motiontree.errors import InputError
from motiontree.planner import GrowStop
from motiontree.viewer.avatar import Avatar, Figures
from motiontree.viewer.config import VIEWER_DEFAULTS, ViewerConfig
from motiontree.viewer.coords import to_panda
from motiontree.viewer.gamepad import Gamepad
from motiontree.viewer.hud import Hud
from motiontree.viewer.offscreen import write_png
from motiontree.viewer.overlay import TreeOverlay
from motiontree.viewer.scene_nodes import SceneNodes, add_lights
from motiontree.viewer.session import Session

# Pipe type to ask each display module for when rendering offscreen.
_OFFSCREEN_PIPES = {
    "p3tinydisplay": "TinyOffscreenGraphicsPipe",
    "p3headlessgl": "eglGraphicsPipe",
}
# Renderers that multiply a lit colour in twice get its square root (``scene_nodes.lit``).
_LIT_GAMMA = {"p3tinydisplay": 0.5}
# What each display module needs on a Debian system.
DISPLAY_PACKAGES = {
    "pandagl": "libgl1 libgl1-mesa-dri libx11-6",
    "p3tinydisplay": "libx11-6",
    "p3headlessgl": "libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri",
}


class StepBesideRender:
    """One function at a time run on a second thread, while the main thread renders.

    ``start(fn)`` runs ``fn()`` there; ``join()`` waits for it and returns what it returned
    and the seconds it ran (re-raising what it raised), or None when nothing was started.
    Between a ``join`` and the next ``start`` the thread runs nothing, so the main thread's
    key handlers and drawing never meet the function."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="motiontree-step")
        self._future: Future[tuple[Any, float]] | None = None

    @property
    def pending(self) -> bool:
        """Whether a function was started and not joined yet."""
        return self._future is not None

    def start(self, fn: Callable[[], Any]) -> None:
        if self._future is not None:
            raise RuntimeError("a step is still running beside the render")

        def timed() -> tuple[Any, float]:
            t0 = time.perf_counter()
            out = fn()
            return out, time.perf_counter() - t0

        self._future = self._pool.submit(timed)

    def join(self) -> tuple[Any, float] | None:
        future, self._future = self._future, None
        return None if future is None else future.result()

    def close(self) -> None:
        """Wait for a started function (its result and errors are dropped) and end the
        thread."""
        future, self._future = self._future, None
        if future is not None:
            future.exception()
        self._pool.shutdown(wait=True)


class RendererError(InputError):
    """The renderer cannot start (no display module works here); the message says why."""


def display_available() -> bool:
    """True when a window system seems reachable (an X display is named)."""
    return bool(os.environ.get("DISPLAY"))


def _prc(offscreen: bool, size: tuple[int, int], title: str, multisamples: int = 0) -> str:
    quiet = "fatal" if offscreen else "error"
    lines = [
        f"window-type {'offscreen' if offscreen else 'onscreen'}",
        f"win-size {size[0]} {size[1]}",
        f"window-title {title}",
        "audio-library-name null",
        "sync-video #f",
        "show-frame-rate-meter #f",
        "want-pstats #f",
        "model-cache-dir",
        "print-pipe-types #f",
        "notify-level warning",
        "default-directnotify-level warning",
        # Input devices: a missing /dev/input is normal on servers and says nothing useful.
        "notify-level-device fatal",
        f"notify-level-x11display {quiet}",
        f"notify-level-egldisplay {quiet}",
        f"notify-level-display {quiet}",
    ]
    if not offscreen and multisamples > 0:
        lines += ["framebuffer-multisample #t", f"multisamples {int(multisamples)}"]
    else:
        lines += ["framebuffer-multisample #f", "multisamples 0"]
    return "\n".join(lines) + "\n"


def _pick_pipe(offscreen: bool, displays: tuple[str, ...]) -> tuple[str, Any]:
    """The first display module (and its pipe) that works here; ``RendererError`` if none."""
    sel = GraphicsPipeSelection.getGlobalPtr()
    tried = []
    for name in displays:
        try:
            if offscreen and name in _OFFSCREEN_PIPES:
                pipe = sel.makePipe(_OFFSCREEN_PIPES[name], name)
            else:
                pipe = sel.makeModulePipe(name)
        except Exception:  # noqa: BLE001  (a module that fails to load is just unavailable)
            pipe = None
        if pipe is not None and pipe.isValid():
            return name, pipe
        tried.append(name)
    needs = "; ".join(f"{n} needs {DISPLAY_PACKAGES.get(n, '?')}" for n in tried)
    where = "offscreen" if offscreen else "in a window"
    raise RendererError(f"cannot render {where}: no display module works here "
                        f"(tried {', '.join(tried)}; {needs})")


class FrameCost(NamedTuple):
    """Where one on-screen frame went, start to start: what it cost the main thread
    (``motiontree.control.usage``: CPU seconds, involuntary context switches) and the wall
    seconds of the frame task's parts: redrawing the tree, the session's tick (the planner's
    growth inside it), drawing the pose, and the whole task (a wait for the interval
    included). The rest of the frame is Panda3D's: rendering, swapping, its other tasks."""

    cpu_s: float
    switches: int
    overlay_s: float
    tick_s: float
    draw_s: float
    task_s: float


class ViewerApp(ShowBase):
    """The viewer for one ``Session`` (see the module glossary).

    ``offscreen``: render into a buffer of ``size`` pixels instead of a window. ``size``
    defaults to the config's window size.
    """

    def __init__(
        self,
        session: Session,
        offscreen: bool = False,
        size: tuple[int, int] | None = None,
        config: ViewerConfig = VIEWER_DEFAULTS,
    ) -> None:
        self.viewer_config = config
        self.offscreen = offscreen
        self.size = size or config.window_size
        title = f"motiontree - {getattr(session.scene, 'source', '') or session.scene.name}"
        loadPrcFileData("motiontree-viewer", _prc(offscreen, self.size, title,
                                                      config.multisamples))
        displays = config.offscreen_displays if offscreen else config.onscreen_displays
        self.display_name, self._chosen_pipe = _pick_pipe(offscreen, displays)
        try:
            ShowBase.__init__(self, fStartDirect=False,
                              windowType="offscreen" if offscreen else "onscreen")
        except Exception as exc:  # noqa: BLE001  (Panda3D raises bare Exceptions here)
            raise RendererError(f"cannot open the {'offscreen buffer' if offscreen else 'window'}"
                                f" with {self.display_name} ({exc})") from None
        if self.win is None:
            raise RendererError(f"cannot open a window with {self.display_name}")
        self._grab: Texture | None = None
        if offscreen:
            # Every rendered frame is copied to RAM as part of rendering; reading it is a view.
            self._grab = Texture("frame")
            self.win.addRenderTexture(self._grab, GraphicsOutput.RTMCopyRam)
        self.disableMouse()
        # Opaque geometry in scene-graph order, not sorted by render state: state order
        # follows object addresses, and where two capsule caps meet at a joint it would
        # decide the depth ties differently from run to run (the video must repeat exactly).
        bins = CullBinManager.getGlobalPtr()
        bins.setBinType(bins.findBin("opaque"), CullBinManager.BT_unsorted)
        self.setBackgroundColor(*config.background)
        if not offscreen and config.multisamples > 0:
            self.render.setAntialias(AntialiasAttrib.MMultisample)
        if not offscreen:
            if self.buttonThrowers:
                # Shift or control held must not turn "w" into "shift-w".
                self.buttonThrowers[0].node().setModifierButtons(ModifierButtons())
        self.lens = PerspectiveLens()
        self.lens.setNearFar(0.2, 400.0)
        self.cam.node().setLens(self.lens)
        self.lights = add_lights(self.render, config)
        self.world = self.render.attachNewNode("world")
        self.fps = 0.0
        self.render_ms: deque[float] = deque(maxlen=max(1, config.frame_history))
        # On screen: wall-clock time of each recent frame (the last ``frame_history``), and
        # the count and sum over all frames for the mean frame rate.
        self.frame_s: deque[float] = deque(maxlen=max(1, config.frame_history))
        # ...and where each went (``FrameCost``, over the same start-to-start spans).
        self.frame_costs: deque[FrameCost] = deque(maxlen=max(1, config.frame_history))
        self._usage = ThreadUsage()
        self._phases = (0.0, 0.0, 0.0, 0.0)  # this frame's overlay, tick, draw, task (s)
        self.frames_shown = 0
        self.frame_total_s = 0.0
        self.quit_requested = False
        # On screen: quit by itself after this much simulation time (None: run until quit).
        self.stop_after_s: float | None = None
        self._view_index = -1
        self._focus: np.ndarray | None = None
        self._eye = np.zeros(3)
        self._last_t: float | None = None
        self._gamepad: Gamepad | None = None
        self._bind_keys()
        self.session: Session = session
        # On screen, garbage is collected once start-up is over and the survivors frozen
        # (``motiontree.control.heap``), so no full collection lands in a frame later.
        self._heap = HeapSettler(None if offscreen else session.control_config.settle_heap_s)
        self._built_at = time.perf_counter()
        self._build(session)
        self._last_start: float | None = None
        self._last_plan_end: float | None = None
        self._overlay_pending = False  # the on-screen loop redraws the tree next frame
        self._overlay_snap: Any = False  # ...and draws this copy the frame after (False: none)
        self._overlay_put_off = 0  # frames the copy waited for a frame that chooses no clip
        self._tick_extra_s = 0.0  # smoothed: a tick's time beyond its growth
        self._frame_dt = 0.0  # this frame's length as the frame task measured it (s)
        # On screen, a crowd's step beside the render (see the module glossary).
        self._beside: StepBesideRender | None = None
        # On screen, the thread that reads the tree's copies for its drawing.
        self._walker: ThreadPoolExecutor | None = None
        self._beside_share_s = 0.0  # the share of the frame the step beside was started with
        self._beside_over_s = 0.0  # smoothed: how far such steps ran past their share
        if not offscreen:
            self._gamepad = Gamepad(self)
            self._walker = ThreadPoolExecutor(max_workers=1,
                                              thread_name_prefix="motiontree-overlay")
            self.taskMgr.add(self._frame_task, "motiontree-frame")
            if config.crowd_step_beside_render:
                self._beside = StepBesideRender()
                # Panda3D renders in its task "igLoop" at sort 50.
                self.taskMgr.add(self._start_step_task, "motiontree-step-start", sort=45)
                self.taskMgr.add(self._join_step_task, "motiontree-step-join", sort=55)

    # -- set-up --------------------------------------------------------------------------

    def makeDefaultPipe(self, printPipeTypes: Any = None) -> None:  # noqa: N802  (ShowBase API)
        """Use the display module chosen at start (ShowBase calls this to get a pipe)."""
        self.pipe = self._chosen_pipe
        self.pipeList.append(self.pipe)

    def _build(self, session: Session) -> None:
        if hasattr(self, "_heap"):
            self._heap.reset()
            self._built_at = time.perf_counter()
        self.world.getChildren().detach()
        cfg = self.viewer_config
        gamma = _LIT_GAMMA.get(self.display_name, 1.0)
        self.level = SceneNodes(session.scene, self.world, cfg, gamma)
        clips = session.graph.clipset.clips
        self.avatar = Avatar(self.world, clips[0].parents, clips[0].joint_names, cfg, gamma,
                             rest=np.asarray(clips[0].positions[0], dtype=np.float64))
        self.overlay = TreeOverlay(self.world, session.graph.clipset, self.viewer_config)
        self._overlay_key: Any = None
        self._overlay_frame = -1
        self._overlay_snap = False  # the old session's copy is not drawn in the new one
        self._overlay_job: Future[Any] | None = None  # ...nor what the walker reads of it
        # What a step beside the last render computed and the seconds it ran (None: none).
        self._ticked: tuple[FrameState | None, float] | None = None
        self.crowd_figures: Figures | None = None
        self.others_overlay: TreeOverlay | None = None
        n_others = len(session.other_trees)
        if n_others:
            clothes = [cfg.crowd_clothes[k % len(cfg.crowd_clothes)] for k in range(n_others)]
            self.crowd_figures = Figures(
                self.world, clips[0].parents, clips[0].joint_names, n_others, cfg, gamma,
                rest=np.asarray(clips[0].positions[0], dtype=np.float64), clothes=clothes,
                segments=cfg.crowd_capsule_segments, name="crowd")
            self.others_overlay = TreeOverlay(self.world, session.graph.clipset, cfg)
            self.others_overlay.set_visible(False)
        if not hasattr(self, "hud"):
            self.hud = Hud(self, self.viewer_config)
        self._view_index = -1
        self._focus = None
        self._last_t = None

    def set_session(self, session: Session) -> None:
        """Show another session (a new level, avatar and tree) in the same window."""
        self.session = session
        self._build(session)

    def _bind_keys(self) -> None:
        arrows = {"arrow_up": "up", "arrow_down": "down", "arrow_left": "left",
                  "arrow_right": "right", "w": "w", "a": "a", "s": "s", "d": "d"}
        for event, key in arrows.items():
            self.accept(event, self._press, [key])
            self.accept(f"{event}-up", self._release, [key])
        for n in range(6):
            self.accept(str(n), self._strategy, [n])
        self.accept("t", self._toggle_overlay)
        self.accept("o", self._toggle_others_overlay)
        self.accept("p", lambda: self.session.toggle_pause())
        self.accept("n", lambda: self.session.step_once())
        self.accept("c", self._cycle_camera)
        self.accept("g", lambda: self.session.toggle_autopilot())
        self.accept("m", self._cycle_controller)
        self.accept("r", self._toggle_recording)
        self.accept("escape", self.request_quit)
        self.accept("q", self.request_quit)

    def _press(self, key: str) -> None:
        self.session.press(key)

    def _release(self, key: str) -> None:
        self.session.release(key)

    def _strategy(self, n: int) -> None:
        self.session.set_strategy(n)

    def _cycle_controller(self) -> None:
        self.session.cycle_controller()
        self._update_overlay()

    def _update_overlay(self, force: bool = True) -> None:
        """Draw the tree of the planner steering now; motion matching keeps none.

        Unless ``force``, the drawing is kept while the tree's size, root and the command
        are what they were when it was drawn, for up to ``overlay_max_age_frames`` frames
        (a tree that stopped growing under a held key looks the same frame after frame)."""
        self._overlay_snap = False  # a copy waiting to be drawn is older than this one
        self._overlay_job = None
        snap = self._overlay_snapshot(force)
        if snap is not False:
            self.overlay.update(snap)

    def _overlay_snapshot(self, force: bool) -> Any:
        """The tree to draw now (a ``TreeSnapshot``, or None for no tree), or False when the
        drawing may stay as it is (see ``_update_overlay``)."""
        src = self._overlay_source(force)
        return src.snapshot() if src is not None and src is not False else src

    def _overlay_source(self, force: bool) -> Any:
        """A copy of the tree to draw (a ``TreeCopy``, whose ``snapshot()`` may be taken on
        another thread), None for no tree, or False as ``_overlay_snapshot``."""
        tree = self.session.tree
        key = None
        if tree is not None:
            cmd = self.session.driver.last_command
            key = (tree.size, int(tree.root_clip), np.asarray(tree.root_pose).tobytes(),
                   None if cmd is None else np.asarray(cmd.vector).tobytes())
        frame = self.session.frames
        if (not force and key is not None and key == self._overlay_key
                and frame - self._overlay_frame < self.viewer_config.overlay_max_age_frames):
            return False
        self._overlay_key = key
        self._overlay_frame = frame
        return tree.tree_copy() if tree is not None else None

    def _chooses_this_frame(self) -> bool:
        """Whether the player's tree will choose a clip in the coming frame: its root clip
        ends within one frame interval (a planner without a tree never does)."""
        tree = self.session.tree
        if tree is None or self.session.crowd is not None:
            return False
        return float(tree.root_end_s) <= self.session.controller.t + self.session.interval_s

    def _overlay_due(self, frame: int) -> bool:
        """Whether the tree's drawing is rebuilt after frame ``frame``: every frame offscreen,
        every ``overlay_every_frames`` frames on screen, never while it is hidden."""
        every = self.viewer_config.overlay_every_frames if not self.offscreen else 1
        return self.overlay.visible and frame % max(1, every) == 0

    def _toggle_overlay(self) -> None:
        self.overlay.set_visible(not self.overlay.visible)
        if self.overlay.visible:
            self._update_overlay()

    def _draw_others(self) -> None:
        """Pose the other avatars of a crowd that were posed this frame, and ask for the
        joints next frame only of those near the picture (``in_sight``)."""
        figs = self.crowd_figures
        assert figs is not None
        others = self.session.others
        if len(others) != figs.n:
            return
        joints = np.zeros((figs.n, len(self.session.graph.clipset.clips[0].parents), 3))
        shown = np.zeros(figs.n, dtype=bool)
        for k, o in enumerate(others):
            if o.joints is not None:
                joints[k] = o.joints
                shown[k] = True
        figs.update(joints, shown)
        roots = np.array([o.root[:3] for o in others])
        self.session.draw_others(self.in_sight(roots))

    def in_sight(self, points_core: np.ndarray) -> np.ndarray:
        """``(P,)`` bool: which core points ``(P, 3)`` (metres) are in the picture or near it
        (``sight_margin`` of the picture's half size beyond its edges), in front of the
        camera."""
        proj = self.lens.getProjectionMat()
        view = self.render.getMat(self.cam)  # render's points into the camera's space
        out = np.zeros(len(points_core), dtype=bool)
        m = 1.0 + self.viewer_config.sight_margin
        for k, p in enumerate(points_core):
            rel = view.xformPoint(Point3(*to_panda(np.asarray(p, dtype=np.float64))))
            if rel.y <= 0.0:
                continue
            h = proj.xform(LVecBase4f(rel.x, rel.y, rel.z, 1.0))
            if h[3] > 0.0 and abs(h[0] / h[3]) <= m and abs(h[1] / h[3]) <= m:
                out[k] = True
        return out

    def _update_others_overlay(self) -> None:
        """Draw the points and best branches of the other avatars' trees (no ghosts)."""
        if self.others_overlay is not None:
            self.others_overlay.update_many([t.snapshot() for t in self.session.other_trees],
                                            self.viewer_config.other_tree_points)

    def _toggle_others_overlay(self) -> None:
        if self.others_overlay is None:
            self.session.say("no other avatars here (play --avatars N)")
            return
        self.others_overlay.set_visible(not self.others_overlay.visible)
        if self.others_overlay.visible:
            self._update_others_overlay()

    def _cycle_camera(self) -> None:
        self.session.cycle_camera()
        self._place_camera()

    def _toggle_recording(self) -> None:
        path = self.session.toggle_recording()
        if path is not None and self.session.recording_path is None:
            print(f"wrote {path}")

    def windowEvent(self, win: Any) -> None:  # noqa: N802  (ShowBase API)
        """A resized window gets its field of view recomputed on the next frame."""
        ShowBase.windowEvent(self, win)
        self._view_index = -1

    def userExit(self) -> None:  # noqa: N802  (ShowBase API)
        """Closing the window ends the loop like Q does (ShowBase would exit the process)."""
        self.request_quit()

    def request_quit(self) -> None:
        """Stop the frame loop (writes a recording in progress first)."""
        path = self.session.stop_recording()
        if path is not None:
            print(f"wrote {path}")
        self.quit_requested = True
        self.taskMgr.stop()

    # -- drawing -------------------------------------------------------------------------

    def _place_camera(self, dt_s: float = 0.0) -> None:
        """Look through the session's view camera (see the module glossary).

        The camera keeps the designer's direction and field of view (times the zoom) and
        follows the avatar by moving, not turning; a change of camera is a cut.
        """
        cfg = self.viewer_config
        s = self.session
        idx = s.view_camera
        cams = s.scene.cameras
        if cams:
            cam = cams[idx]
            pos, target, vfov = cam.position, cam.target, cam.fov_deg
        else:
            pos, target, vfov = self._default_view()
        pos = np.asarray(pos, dtype=np.float64)
        target = np.asarray(target, dtype=np.float64)
        g = s.controller.ground_pose
        focus = np.array([g[0], cfg.camera_focus_height_m, g[1]])
        want = target + cfg.camera_follow * (focus - target)
        cut = idx != self._view_index or self._focus is None
        if cut:
            self._focus = want
        elif dt_s > 0.0:
            a = 1.0 - math.exp(-dt_s / max(cfg.camera_smooth_s, 1e-6))
            self._focus = self._focus + a * (want - self._focus)
        self._view_index = idx
        look = self._focus
        assert look is not None  # set on the cut above
        eye = look + (pos - target)
        self._eye = eye
        self.camera.setPos(Point3(*to_panda(eye)))
        self.camera.lookAt(Point3(*to_panda(look)), (0.0, 0.0, 1.0))
        if cut:
            w, h = self.win.getXSize(), self.win.getYSize()
            aspect = w / max(1, h)
            v = vfov * cfg.camera_zoom
            hfov = math.degrees(2.0 * math.atan(math.tan(math.radians(v) / 2.0) * aspect))
            self.lens.setFov(hfov, v)

    @staticmethod
    def _sight_points(joints: np.ndarray) -> np.ndarray:
        """Points of the avatar that should stay in sight: head, root, feet (core, metres)."""
        j = np.asarray(joints, dtype=np.float64)
        top = j[int(np.argmax(j[:, 1]))]
        low = j[int(np.argmin(j[:, 1]))]
        return np.stack((top, j[0], low, 0.5 * (top + j[0])))

    def _default_view(self) -> tuple[np.ndarray, np.ndarray, float]:
        """A view over the whole floor for scenes without cameras (the rig's +Z default)."""
        b = self.session.scene.bounds
        cx, cz = 0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])
        depth = float(b[3] - b[1])
        return np.array([cx, 0.8 * depth + 3.0, b[1] - 0.6 * depth]), np.array([cx, 0.0, cz]), 50.0

    def draw(self, state: FrameState | None, overlay: bool = True) -> None:
        """Update the picture for frame ``state`` (a ``FrameState``; None: nothing new).
        ``overlay=False`` leaves the tree's drawing alone (the on-screen loop redraws it at
        the start of the next frame, before the planner's budget is measured)."""
        s = self.session
        dt = 0.0
        if state is not None and self._last_t is not None:
            dt = max(0.0, state.t - self._last_t)
        if state is not None:
            self._last_t = state.t
        self._place_camera(dt)
        if state is not None:
            if state.joints is not None:
                self.avatar.update(state.joints)
                self.level.fade_occluders(self._eye, self._sight_points(state.joints))
            self.level.update(state.t)
            self.level.place_goal(s.goal)
            if overlay and self._overlay_due(state.frame):
                self._update_overlay(force=self.offscreen)
            if self.crowd_figures is not None:
                self._draw_others()
                assert self.others_overlay is not None
                every = self.viewer_config.overlay_every_frames if not self.offscreen else 1
                if self.others_overlay.visible and state.frame % max(1, every) == 0:
                    self._update_others_overlay()
        names = s.controller.rig.names
        self.hud.update(s, self.fps, names[s.view_camera] if names else "default")

    def advance(self, dt_s: float, other_work_s: float = 0.0) -> FrameState | None:
        """Run one session frame and update the picture (no rendering); returns the state."""
        state = self.session.tick(dt_s, other_work_s)
        self.draw(state)
        return state

    def render_frame(self) -> float:
        """Render once; returns the time it took in milliseconds (also kept in ``render_ms``)."""
        t0 = time.perf_counter()
        self.graphicsEngine.renderFrame()
        ms = (time.perf_counter() - t0) * 1e3
        self.render_ms.append(ms)
        return ms

    def raw_frame(self) -> tuple[memoryview, int, int, str]:
        """The last rendered picture as Panda keeps it: bytes (rows bottom first), width,
        height and ffmpeg's name for the pixel layout (``bgra`` or ``bgr24``). No copy."""
        tex = self._grab
        if tex is None or not tex.hasRamImage():
            tex = self.win.getScreenshot()
            if tex is None:
                raise RendererError("the renderer returned no picture")
        comp = tex.getNumComponents()
        fmt = {4: "bgra", 3: "bgr24"}.get(comp)
        if fmt is None:
            raise RendererError(f"the renderer gave {comp} colour channels, not 3 or 4")
        return memoryview(tex.getRamImage()), tex.getXSize(), tex.getYSize(), fmt

    def capture(self) -> np.ndarray:
        """The last rendered picture as ``(H, W, 3)`` uint8 RGB, top row first."""
        tex = self._grab
        if tex is None or not tex.hasRamImage():
            tex = self.win.getScreenshot()
            if tex is None:
                raise RendererError("the renderer returned no picture")
        w, h, comp = tex.getXSize(), tex.getYSize(), tex.getNumComponents()
        data = np.frombuffer(tex.getRamImage(), dtype=np.uint8)
        # Panda keeps rows bottom first and channels as BGR(A).
        return np.ascontiguousarray(data.reshape(h, w, comp)[::-1, :, 2::-1])

    def project(self, point_core: np.ndarray) -> tuple[float, float] | None:
        """Pixel ``(column, row)`` (row 0 at the top) where core point ``(3,)`` appears, or
        None when it is outside the view."""
        p = Point3(*to_panda(np.asarray(point_core, dtype=np.float64)))
        rel = self.cam.getRelativePoint(self.render, p)
        out = Point2()
        if not self.lens.project(rel, out):
            return None
        w, h = self.win.getXSize(), self.win.getYSize()
        return (out.x + 1.0) * 0.5 * w, (1.0 - out.y) * 0.5 * h

    def screenshot_png(self, path: str | Path) -> Path:
        """Write the last rendered picture to a PNG file."""
        return write_png(path, self.capture())

    # -- the on-screen frame loop --------------------------------------------------------

    def _frame_task(self, task: Any) -> Any:
        now = time.perf_counter()
        dt = 0.0 if self._last_start is None else now - self._last_start
        self._last_start = now
        cpu_s, switches = self._usage.lap()
        if dt > 0:
            self.frame_s.append(dt)
            self.frame_costs.append(FrameCost(cpu_s, switches, *self._phases))
            self.frames_shown += 1
            self.frame_total_s += dt
            inst = 1.0 / dt
            self.fps = inst if self.fps == 0.0 else 0.9 * self.fps + 0.1 * inst
        if self._gamepad is not None:
            self._gamepad.poll(self.session)
        # The tree grown last frame is drawn now, before this frame's budget is measured, so
        # the planner's spare time leaves room for it (drawn after the growth, a frame that
        # redraws the tree would run over by the drawing's cost, and the next one short).
        # Copying a tree of 60,000 nodes and drawing it take 10-15 and 3-5 ms on a quiet
        # machine: one frame takes the copy, the next draws it, so neither frame has both.
        # Nor is the copy taken in a frame that will choose the next clip (choosing and
        # re-rooting a tree that size is another 15-20 ms), for up to a few frames.
        # With a second thread (on screen) the frame only copies the tree's arrays (about
        # 1 ms); reading them in pre-order, the priorities and the best branch (the 10-15 ms
        # of a snapshot, up to 66 ms on a busy machine) run there, and the first frame task
        # that finds them done draws them.
        job = self._overlay_job
        if self._overlay_snap is not False:
            self.overlay.update(self._overlay_snap)
            self._overlay_snap = False
        elif job is not None and job.done():
            self._overlay_job = None
            self.overlay.update(job.result())
        elif job is None and self._overlay_pending and (
                not self._chooses_this_frame()
                or self._overlay_put_off >= self.viewer_config.overlay_max_put_off_frames):
            self._overlay_pending = False
            self._overlay_put_off = 0
            if self._walker is None:
                self._overlay_snap = self._overlay_snapshot(force=False)
            else:
                src = self._overlay_source(force=False)
                if src is None:
                    self._overlay_snap = None  # no tree: drawn empty next frame
                elif src is not False:
                    self._overlay_job = self._walker.submit(src.snapshot)
        elif self._overlay_pending:
            self._overlay_put_off += 1
        overlay_s = time.perf_counter() - now
        # Other work: everything since last frame's growth ended, plus this frame's input and
        # the tree's drawing.
        other = 0.0 if self._last_plan_end is None else now - self._last_plan_end
        other += time.perf_counter() - now
        # The frame's own work around the growth (the motion's step before it, choosing and
        # posing after it) is counted too, as it ran in recent frames.
        t_tick = time.perf_counter()
        beside = self._steps_beside()
        self._frame_dt = dt
        tick_s = 0.0
        if beside:
            # The crowd stepped while the last frame rendered (``_start_step_task``).
            state, tick_s = self._ticked if self._ticked is not None else (None, 0.0)
            self._ticked = None
        else:
            state = self.session.tick(dt, other + self._tick_extra_s)
        self._last_plan_end = time.perf_counter()
        stats = self.session.last_stats
        if not beside and state is not None and stats is not None and not stats.deterministic:
            # The tick's time less the growth it did (the whole crowd's, in a crowd) and, for
            # one avatar, less the step's work before its growth, which the controller already
            # takes out of the growth's deadline.
            pre = 0.0 if self.session.crowd is not None else \
                self.session.controller.last_pre_grow_s
            extra = max(0.0, self._last_plan_end - t_tick - float(stats.used_s) - pre)
            self._tick_extra_s += 0.2 * (min(extra, self.session.interval_s) - self._tick_extra_s)
        drawn = time.perf_counter()
        self.draw(state, overlay=False)
        if not beside:
            tick_s = drawn - t_tick
        draw_s = time.perf_counter() - drawn
        if state is not None and self._overlay_due(state.frame):
            self._overlay_pending = True
        if self.stop_after_s is not None and self.session.t >= self.stop_after_s:
            self.request_quit()
        self._heap.update(time.perf_counter() - self._built_at)
        finished_early = state is None or state.report.reason is not GrowStop.BUDGET
        if finished_early and not beside:
            rest = self.session.interval_s - (time.perf_counter() - now)
            if rest > 0:
                time.sleep(rest)
                self._last_plan_end += rest
        self._phases = (overlay_s, tick_s, draw_s, time.perf_counter() - now)
        return task.cont

    def _steps_beside(self) -> bool:
        """Whether this frame's session steps beside the render (on screen, a crowd)."""
        return self._beside is not None and self.session.crowd is not None

    def _start_step_task(self, task: Any) -> Any:
        """Start the crowd's next step on the second thread, just before Panda3D renders.
        Its share of the frame is what the frame has left; the render runs beside it."""
        assert self._beside is not None
        if self._steps_beside() and not self.quit_requested and not self._beside.pending:
            start = self._last_start if self._last_start is not None else time.perf_counter()
            # What the frame used so far, and what recent steps ran past their share (the
            # last avatar's step is not cut short by the deadline).
            other = time.perf_counter() - start + self._beside_over_s
            self._beside_share_s = max(0.0, self.session.interval_s - other)
            dt, session = self._frame_dt, self.session
            self._beside.start(lambda: session.tick(dt, other))
        return task.cont

    def _join_step_task(self, task: Any) -> Any:
        """Wait for the step started before rendering; then, as the crowd's clock advances
        by the interval each frame, wait out the rest of the interval."""
        assert self._beside is not None
        if self._beside.pending:
            self._ticked = self._beside.join()
            if self._ticked is not None:
                over = min(max(0.0, self._ticked[1] - self._beside_share_s),
                           self.session.interval_s)
                self._beside_over_s += 0.2 * (over - self._beside_over_s)
            if self._last_start is not None:
                rest = self.session.interval_s - (time.perf_counter() - self._last_start)
                if rest > 0:
                    time.sleep(rest)
        return task.cont

    @property
    def mean_fps(self) -> float:
        """Frames per second on screen so far (0 before the second frame)."""
        return self.frames_shown / self.frame_total_s if self.frame_total_s > 0.0 else 0.0

    def run_window(self) -> None:
        """Run the on-screen loop until the player quits."""
        self.taskMgr.run()

    def close(self) -> None:
        """Release the window and Panda3D's global state (another app may open after)."""
        if self._beside is not None:
            self._beside.close()
            self._beside = None
        if self._walker is not None:
            self._walker.shutdown(wait=True)
            self._walker = None
        try:
            self.destroy()
        except Exception:  # noqa: BLE001  (tearing down a half-open window must not mask errors)
            pass

