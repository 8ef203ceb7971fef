"""``motiontree play`` (the interactive program) and ``motiontree demo`` (play or a video)."""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from motiontree.cli._app import app
from motiontree.cli.options import float_option
from motiontree.control import trajectory_collisions
from motiontree.errors import InputError
from motiontree.io import LIMITS, check_target, replacing
from motiontree.planner import DEFAULT_STRATEGY, ChoiceStats
from motiontree.viewer.config import VIEWER_DEFAULTS as CFG
from motiontree.viewer.session import CONTROLLERS, Session, check_controller

# More avatars than this in a window is a typing error, not a crowd a window can show.
MAX_AVATARS = 200


def check_record_dir(folder: Path) -> None:
    """``InputError`` when ``folder`` (for recorded command logs) is not a folder and cannot be
    one: a file, or below a file."""
    if folder.exists() and not folder.is_dir():
        raise InputError("--record-dir is not a folder", str(folder))
    above = next((p for p in folder.absolute().parents if p.exists()), None)
    if not folder.exists() and above is not None and not above.is_dir():
        raise InputError(f"--record-dir cannot be created: {above} is a file", str(folder))


def _strategy(text: str) -> int | str:
    return int(text) if text.strip().isdigit() else text


def _summary_table(title: str, s: dict[str, Any], extra: list[tuple[str, str]]) -> Table:
    t = Table(title=title, show_header=False)
    t.add_column("what", style="bold")
    t.add_column("value")
    goal = f"yes, after {s['time_to_goal_s']:.1f} s" if s["reached_goal"] else "no"
    rows = [
        ("scene", str(s["scene"])),
        ("controller", s["controller"] if s["controller"] != "fmt" else
         f"fmt, strategy {s['strategy']} ({s['strategy_name']})"),
        ("planner budget", str(s["budget"])),
        ("reached goal", goal),
        ("time", f"{s['sim_seconds']:.1f} s ({s['frames']} frames)"),
        ("forced stops", str(s["forced_stops"])),
        ("mean tree size", f"{s['mean_tree_size']:.0f} nodes"),
        *extra,
    ]
    for k, v in rows:
        t.add_row(k, v)
    return t


FRAME_LOG_COLUMNS = ("frame", "wall_s", "frame_ms", "t", "root_x", "root_z", "collision",
                     "out_of_bounds", "forced_stop", "cpu_ms", "switches", "overlay_ms",
                     "tick_ms", "draw_ms", "task_ms")


class _FrameLog:
    """One CSV row per frame shown (``FRAME_LOG_COLUMNS``): the frame's wall-clock length as
    the player saw it (milliseconds, start to start), where it went (``FrameCost``: the main
    thread's CPU time and involuntary context switches over the same span, and the frame
    task's parts in milliseconds), and whether the avatar's box overlaps a
    scene box or leaves the floor, by the independent checker of headless runs. Written as
    frames go to the open file ``f``; totals are kept for the summary."""

    def __init__(self, f: TextIO, session: Session) -> None:
        self.writer = csv.writer(f)
        self.writer.writerow(FRAME_LOG_COLUMNS)
        self.session = session
        self.boxes = np.asarray(session.scene.boxes, dtype=np.float64).reshape(-1, 6)
        self.bounds = np.asarray(session.scene.bounds, dtype=np.float64)
        self.t0 = time.perf_counter()
        self.rows = 0
        self.collisions = 0
        self.out_of_bounds = 0
        self._seen = -1

    def task(self, viewer: Any, task: Any) -> Any:
        state = self.session.last
        if state is None or state.frame == self._seen or not viewer.frame_s:
            return task.cont
        self._seen = state.frame
        b = state.aabb
        cols = {f"aabb_{m}_{a}": np.array([b[i + 3 * (m == "max")]]) for m in ("min", "max")
                for i, a in enumerate("xyz")}
        hit, out = trajectory_collisions(cols, self.boxes, self.bounds)
        self.collisions += int(hit[0])
        self.out_of_bounds += int(out[0])
        r = state.root
        self.writer.writerow((state.frame, repr(time.perf_counter() - self.t0),
                              repr(1e3 * float(viewer.frame_s[-1])), repr(float(state.t)),
                              repr(float(r[0])), repr(float(r[2])), int(hit[0]), int(out[0]),
                              int(state.forced_stop), *_cost_row(viewer.frame_costs[-1])))
        self.rows += 1
        return task.cont


def _cost_row(c: Any) -> tuple[str | int, ...]:
    """A ``FrameCost`` as frame log fields (milliseconds)."""
    return (repr(1e3 * c.cpu_s), int(c.switches), repr(1e3 * c.overlay_s),
            repr(1e3 * c.tick_s), repr(1e3 * c.draw_s), repr(1e3 * c.task_s))


def _play_window(session: Session, title: str, seconds: float | None = None,
                 frame_log: TextIO | None = None, wall_seconds: float | None = None) -> None:
    """Open the window on ``session`` until it is closed, ``seconds`` of the session's clock
    have passed or ``wall_seconds`` of wall-clock time; ``frame_log``: see ``_FrameLog``."""
    # Panda3D loads only for the commands that open a window or render.
    from motiontree.viewer.app import ViewerApp

    viewer = ViewerApp(session)
    viewer.stop_after_s = seconds
    if wall_seconds is not None:
        end = time.perf_counter() + wall_seconds

        def stop_at_end(task: Any) -> Any:
            if time.perf_counter() >= end:
                viewer.request_quit()
            return task.cont

        viewer.taskMgr.add(stop_at_end, "motiontree-wall-clock", sort=2)
    log = _FrameLog(frame_log, session) if frame_log is not None else None
    if log is not None:
        # Sorted after the frame task, so it sees the frame just shown.
        viewer.taskMgr.add(lambda task: log.task(viewer, task), "motiontree-frame-log", sort=1)
    try:
        viewer.run_window()
    finally:
        viewer.close()
    extra = [("renderer", viewer.display_name), ("frame rate", f"{viewer.mean_fps:.1f} fps")]
    if log is not None:
        extra.append(("collisions", f"{log.collisions} frames ({log.out_of_bounds} off the "
                      f"floor) of {log.rows}"))
    Console().print(_summary_table(title, session.summary(), extra))


@app.command("play")
def play(
    scene: str = typer.Option("builtin:obstacles", "--scene",
                              help="Scene: builtin:maze, builtin:obstacles, builtin:open, a "
                              ".toml, an ASCII maze or a Moving AI .map."),
    graph: str = typer.Option("builtin:default", "--graph", help="Motion graph spec."),
    strategy: str = typer.Option(str(DEFAULT_STRATEGY), "--strategy",
                                 help="Exploration strategy 0-5 or its name (default 5, "
                                 "trajectory; keys 0-5 switch while playing)."),
    fps: float = typer.Option(30.0, "--fps", help="Minimal frame rate (at least 15): the "
                              "planner grows the tree in what is left of each frame."),
    stats: Path | None = typer.Option(None, "--stats", help="Choice statistics (JSON) for "
                                      "strategies 3 and 4 (otherwise learnt from an autopilot "
                                      "run when first needed)."),
    autopilot: bool = typer.Option(False, "--autopilot", help="Start with the simulated "
                                   "player steering (any arrow key takes over)."),
    record_dir: Path = typer.Option(Path("."), "--record-dir", help="Folder for command logs "
                                    "recorded with R."),
    controller: str = typer.Option("fmt", "--controller", help="Who steers first: "
                                   f"{', '.join(CONTROLLERS)} (the tree, motion matching, "
                                   "motion matching blind to obstacles; M switches while "
                                   "playing)."),
    seconds: float | None = typer.Option(None, "--seconds", help="Quit by itself after this "
                                         "many seconds of wall-clock time (default: when the "
                                         "window is closed)."),
    frame_log: Path | None = typer.Option(None, "--frame-log", help="Write a CSV with one row "
                                          "per frame: its wall-clock length (ms) and whether "
                                          "the avatar collided (a soak's record)."),
    force: bool = typer.Option(False, "--force", help="Replace an existing --frame-log file."),
    avatars: int = typer.Option(1, "--avatars", help="Avatars in the scene: yours and N-1 "
                                "others, each with its own tree, steered by autopilots to "
                                "random goals (O shows their trees)."),
) -> None:
    """Steer the avatar in a window: arrows/WASD relative to the camera, the tree drawn live."""
    # Panda3D loads only for the commands that open a window or render.
    from motiontree.viewer.app import display_available

    check_controller(controller)
    if not 1 <= avatars <= MAX_AVATARS:
        raise InputError(f"--avatars must be between 1 and {MAX_AVATARS}, got {avatars}")
    if avatars > 1 and controller != "fmt":
        raise InputError("a crowd is steered by motion trees: --avatars above 1 needs "
                         "--controller fmt")
    if seconds is not None:
        float_option(seconds, "--seconds", 0.0, LIMITS.max_sim_s, lo_open=True, unit="s")
    check_record_dir(record_dir)
    if frame_log is not None:
        check_target(frame_log, force)
    if not display_available():
        raise InputError("no display to open a window on (DISPLAY is not set); "
                         "'motiontree demo --headless' renders a video instead")
    the_stats = ChoiceStats.load(stats) if stats is not None else None
    session = Session(scene, graph, _strategy(strategy), min_fps=fps, stats=the_stats,
                      autopilot=autopilot, record_dir=record_dir, intro=CFG.play_intro,
                      controller=controller, avatars=avatars)
    if frame_log is None:
        _play_window(session, "motiontree play", wall_seconds=seconds)
        return
    with replacing([frame_log], force) as (tmp,), open(tmp, "w", newline="",
                                                      encoding="utf-8") as f:
        _play_window(session, "motiontree play", frame_log=f, wall_seconds=seconds)


@app.command("demo")
def demo(
    headless: bool = typer.Option(False, "--headless", help="Render a video offscreen even "
                                  "when a display is there."),
    seconds: float | None = typer.Option(None, "--seconds", help="Length of the run in seconds "
                                         "(default: until shortly after the goal, at most 75)."),
    out: Path | None = typer.Option(None, "--out", help="Video to write (.mp4; default "
                                    "demo.mp4), or .png for one still of the last frame. "
                                    "Implies rendering offscreen."),
    strategy: str = typer.Option(str(DEFAULT_STRATEGY), "--strategy",
                                 help="Exploration strategy 0-5 (default 5, trajectory)."),
    controller: str = typer.Option("fmt", "--controller", help="Who steers: "
                                   f"{', '.join(CONTROLLERS)} (the HUD names it)."),
    force: bool = typer.Option(False, "--force", help="Replace an existing --out file."),
) -> None:
    """The autopilot through the obstacle course: in a window, or rendered to demo.mp4.

    An existing --out file is kept unless --force; without --out, an earlier demo.mp4 is kept
    and the video goes to the next free demo-N.mp4.
    """
    # Panda3D loads only for the commands that open a window or render.
    from motiontree.viewer.app import RendererError, display_available

    if seconds is not None and not seconds > 0:
        raise InputError(f"--seconds must be positive, got {seconds}")
    check_controller(controller)
    console = Console(stderr=True)
    if not headless and out is None and display_available():
        session = Session(CFG.demo_scene, "builtin:default", _strategy(strategy),
                          min_fps=CFG.min_fps, autopilot=True, seed=CFG.seed,
                          intro=CFG.demo_intro, controller=controller)
        try:
            _play_window(session, "motiontree demo", seconds)
            return
        except RendererError as exc:
            console.print(f"note: {exc}; rendering a video instead")
    if out is None:
        out = _free_name(Path("demo.mp4"))
    else:
        check_target(out, force)
    _render_demo(out, seconds, _strategy(strategy), controller, console)


def _free_name(path: Path) -> Path:
    """``path``, or ``stem-N.suffix`` with the smallest N that names no file yet."""
    n = 1
    candidate = path
    while candidate.exists():
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
        n += 1
    return candidate


def _render_demo(out: Path, seconds: float | None, strategy: int | str, controller: str,
                 console: Console) -> None:
    # The renderer (Panda3D, the video encoder) loads only when a video is made.
    from motiontree.viewer.offscreen import demo_crowd_session, demo_session, render_run

    session = demo_session(strategy=strategy, controller=controller)
    total_s = seconds if seconds is not None else CFG.demo_seconds
    # A video ends with the crowd scene (a still shows the single avatar's run).
    then = [] if out.suffix.lower() == ".png" else [(demo_crowd_session(),
                                                     CFG.demo_crowd_seconds)]
    with Progress(TextColumn("rendering"), BarColumn(),
                  TextColumn("{task.completed}/{task.total} frames"), TimeRemainingColumn(),
                  console=console, transient=True) as bar:
        crowd_frames = sum(int(round(s * CFG.video_fps)) for _, s in then)
        task = bar.add_task("render", total=int(round(total_s * CFG.video_fps)) + crowd_frames)

        def progress(done: int, n: int) -> None:
            bar.update(task, completed=done, total=n)

        # Rendered beside --out under a name with its suffix, renamed into place when done.
        with replacing([out], force=True, keep_suffix=True) as (tmp,):
            report = render_run(session, tmp, total_s, progress=progress, then=then)
    w, h = report.size
    what = "still" if out.suffix.lower() == ".png" else f"video, {report.frames} frames"
    extra = [
        ("renderer", f"{report.display}, {w} x {h}"),
        ("render time", f"{report.mean_render_ms:.1f} ms a frame"),
        ("written to", f"{out} ({what})"),
    ]
    Console().print(_summary_table("motiontree demo", report.summary, extra))
    print(f"wrote {out}")
