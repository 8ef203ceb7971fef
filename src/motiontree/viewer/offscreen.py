"""Offscreen rendering: PNG stills and MP4 video of a run, without a display.

Glossary:
- Pictures are ``(H, W, 3)`` uint8 RGB arrays, top row first.
- Supersampling: the buffer is ``k`` times the video size on each side and every ``k x k``
  block of pixels is averaged into one (anti-aliasing for software renderers).
- A headless demo is the autopilot run on the demo scene with a fixed test budget per frame,
  so the same command renders the same video on the same machine.
- Display modules: ``p3tinydisplay`` (software; needs the Debian package ``libx11-6``) is
  tried first, then ``p3headlessgl`` (EGL with Mesa; ``libegl1 libegl-mesa0 libgl1
  libgl1-mesa-dri``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.errors import InputError
from motiontree.planner import DEFAULT_STRATEGY
from motiontree.viewer.config import VIEWER_DEFAULTS, ViewerConfig
from motiontree.viewer.session import Session


def downsample(img: np.ndarray, k: int) -> np.ndarray:
    """Average ``k x k`` pixel blocks of ``img (H k, W k, C)`` uint8 into ``(H, W, C)`` uint8
    (rounded)."""
    if k <= 1:
        return img
    c = img.shape[2]
    h, w = img.shape[0] // k, img.shape[1] // k
    rows = img[: h * k, : w * k].reshape(h * k, w * k * c)
    # Sum whole rows first (contiguous, fast), then neighbouring pixels within each row.
    total = rows[0::k].astype(np.uint16)
    for i in range(1, k):
        total += rows[i::k]
    cols = total.reshape(h, w, k, c)
    out = cols[:, :, 0].copy()
    for j in range(1, k):
        out += cols[:, :, j]
    out += (k * k) // 2
    out //= k * k
    return out.astype(np.uint8)


def write_png(path: str | Path, img: np.ndarray) -> Path:
    """Write ``img (H, W, 3)`` uint8 RGB as a PNG file; returns the path."""
    # Panda3D loads only when a picture is written (downsample and the rest work without it).
    from panda3d.core import Filename, Texture

    p = Path(path)
    h, w = img.shape[:2]
    tex = Texture("still")
    tex.setup2dTexture(w, h, Texture.T_unsigned_byte, Texture.F_rgb)
    tex.setRamImageAs(np.ascontiguousarray(img[::-1]).tobytes(), "RGB")
    if not tex.write(Filename.fromOsSpecific(str(p))):
        raise InputError("cannot write the picture", str(p))
    return p


@dataclass
class RenderReport:
    """What an offscreen render wrote and how long its parts took."""

    path: Path
    frames: int
    summary: dict[str, Any]
    display: str
    size: tuple[int, int]
    render_ms: list[float] = field(default_factory=list)
    logic_ms: list[float] = field(default_factory=list)
    capture_ms: list[float] = field(default_factory=list)

    @staticmethod
    def _mean(v: list[float]) -> float:
        return float(np.mean(v)) if v else 0.0

    @property
    def mean_render_ms(self) -> float:
        return self._mean(self.render_ms)

    @property
    def mean_logic_ms(self) -> float:
        return self._mean(self.logic_ms)

    @property
    def mean_capture_ms(self) -> float:
        return self._mean(self.capture_ms)


def open_offscreen(session: Session, size: tuple[int, int],
                   config: ViewerConfig = VIEWER_DEFAULTS) -> Any:
    """A ``ViewerApp`` rendering ``session`` into an offscreen buffer of ``size`` pixels."""
    # app imports this module, and Panda3D with it.
    from motiontree.viewer.app import ViewerApp

    return ViewerApp(session, offscreen=True, size=size, config=config)


def demo_session(
    scene: Any = None,
    graph: Any = "builtin:default",
    strategy: int | str = DEFAULT_STRATEGY,
    config: ViewerConfig = VIEWER_DEFAULTS,
    tests_per_frame: int | None = None,
    controller: str = "fmt",
) -> Session:
    """The demo's run: the autopilot on the demo scene, a fixed test budget per frame;
    ``controller`` as ``Session``'s."""
    return Session(
        scene if scene is not None else config.demo_scene, graph, strategy,
        min_fps=float(config.video_fps),
        tests_per_frame=tests_per_frame if tests_per_frame is not None else config.headless_tests,
        autopilot=True, seed=config.seed, config=config, intro=config.demo_intro,
        controller=controller,
    )


def demo_crowd_session(config: ViewerConfig = VIEWER_DEFAULTS,
                       tests_per_frame: int | None = None) -> Session:
    """The demo's crowd scene: ``demo_crowd_avatars`` avatars on ``demo_crowd_scene``, the
    one the camera follows steered by the autopilot too; a fixed test budget per avatar."""
    return Session(
        config.demo_crowd_scene, "builtin:default", DEFAULT_STRATEGY,
        min_fps=float(config.video_fps),
        tests_per_frame=tests_per_frame if tests_per_frame is not None else config.headless_tests,
        autopilot=True, seed=config.seed, config=config, intro=config.demo_crowd_intro,
        avatars=config.demo_crowd_avatars,
    )


def _video_writer(out: Path, size: tuple[int, int], pix_fmt: str, config: ViewerConfig) -> Any:
    """An imageio-ffmpeg frame writer (primed) taking ``size`` frames of ``pix_fmt``, bottom
    row first, writing an H.264 MP4."""
    # The video encoder loads only when a video is written.
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(
        str(out), size, pix_fmt_in=pix_fmt, fps=config.video_fps,
        quality=config.video_quality, macro_block_size=2, ffmpeg_log_level="error",
        output_params=["-vf", "vflip", "-preset", config.video_preset],
    )
    writer.send(None)
    return writer


def render_run(
    session: Session,
    out: str | Path,
    seconds: float,
    config: ViewerConfig = VIEWER_DEFAULTS,
    *,
    size: tuple[int, int] | None = None,
    supersample: int | None = None,
    app: Any = None,
    progress: Callable[[int, int], None] | None = None,
    then: Sequence[tuple[Session, float]] = (),
) -> RenderReport:
    """Render ``session`` for up to ``seconds`` (stopping ``demo_linger_s`` after the goal) to
    ``out``: ``.png`` writes one still of the last frame, anything else an MP4 video at the
    config's frame rate.

    ``size``: picture size (default the config's video size), rendered ``supersample`` times
    larger. ``app``: an offscreen ``ViewerApp`` to reuse (its buffer size is the picture size,
    no supersampling); otherwise one is opened and closed here. ``progress(frame, total)``
    is called after every frame. ``then``: more scenes for a video, each a session rendered
    for its seconds after the first (a cut between them); the summary is the first's.
    """
    out = Path(out)
    if not (math.isfinite(seconds) and seconds > 0):
        raise InputError(f"the run must last a positive time, got {seconds} s")
    if not out.parent.is_dir():
        raise InputError("no such folder", str(out.parent))
    still = out.suffix.lower() == ".png"
    own = app is None
    if own:
        k = max(1, int(supersample if supersample is not None else config.video_supersample))
        w, h = size or config.video_size
        app = open_offscreen(session, (w * k, h * k), config)
    else:
        k = 1
        app.set_session(session)
        w, h = app.win.getXSize(), app.win.getYSize()
    app.fps = float(config.video_fps)
    report = RenderReport(out, 0, {}, app.display_name, (w, h))
    dt = 1.0 / config.video_fps
    n_frames = max(1, int(round(seconds * config.video_fps)))
    linger = int(round(config.demo_linger_s * config.video_fps))
    n_then = sum(max(1, int(round(t * config.video_fps))) for _, t in then) if not still else 0
    total = n_frames + n_then
    pipe: dict[str, Any] = {}

    def emit(last: bool) -> None:
        """Render the frame just advanced and hand it to the still or the video."""
        report.render_ms.append(app.render_frame())
        t1 = time.perf_counter()
        if still:
            if last:
                write_png(out, downsample(app.capture(), k))
        else:
            # Panda's bottom-up BGR(A) rows go to ffmpeg as they are (it flips them and
            # converts the colours in its own process), averaged down first so only the
            # video's own size goes through the pipe.
            buf, bw, bh, fmt = app.raw_frame()
            if k > 1:
                comps = 4 if fmt == "bgra" else 3
                raw = np.frombuffer(buf, dtype=np.uint8).reshape(bh, bw, comps)
                buf = downsample(raw, k).data
            if "writer" not in pipe:
                pipe["writer"] = _video_writer(out, (w, h), fmt, config)
            pipe["writer"].send(buf)
        report.capture_ms.append((time.perf_counter() - t1) * 1e3)

    try:
        after_goal = 0
        for i in range(n_frames):
            t0 = time.perf_counter()
            app.advance(dt)
            report.logic_ms.append((time.perf_counter() - t0) * 1e3)
            if session.reached_t is not None:
                after_goal += 1
            last = i == n_frames - 1 or after_goal > linger
            if not still or last:
                emit(last)
            report.frames += 1
            if last:
                total = i + 1 + n_then
            if progress is not None:
                progress(i + 1, total)
            if last:
                break
        report.summary = session.summary()
        for scene_session, scene_s in ([] if still else then):
            app.set_session(scene_session)
            app.fps = float(config.video_fps)
            if app.others_overlay is not None:
                app.others_overlay.set_visible(True)
            for _ in range(max(1, int(round(scene_s * config.video_fps)))):
                t0 = time.perf_counter()
                app.advance(dt)
                report.logic_ms.append((time.perf_counter() - t0) * 1e3)
                emit(False)
                report.frames += 1
                if progress is not None:
                    progress(report.frames, total)
    finally:
        writer = pipe.get("writer")
        if writer is not None:
            writer.close()
        if own:
            app.close()
    return report
