"""The Panda3D viewer, rendered offscreen: axes, the avatar on screen, camera-relative keys,
the tree overlay, the HUD, the frame budget, recording and the demo video."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

from motiontree.control import (
    TRAJECTORY_COLUMNS,
    BudgetSpec,
    camera_to_world,
    read_commands,
    run_headless,
)
from motiontree.control.config import CONTROL_DEFAULTS
from motiontree.errors import InputError
from motiontree.viewer.app import RendererError, ViewerApp, _pick_pipe
from motiontree.viewer.avatar import body_part, bone_segments
from motiontree.viewer.config import VIEWER_DEFAULTS
from motiontree.viewer.coords import from_panda, to_panda
from motiontree.viewer.geometry import box_arrays
from motiontree.viewer.hud import status_lines
from motiontree.viewer.offscreen import downsample, render_run
from motiontree.viewer.scene_nodes import occluders
from motiontree.viewer.session import Session
from strategies import boxes_and_segments, core_points
from viewer_support import advance, offscreen_app

SIZE = (320, 240)
TESTS = 100  # feasibility tests per frame: deterministic and quick
DT = 1.0 / 30.0


def _session(scene: str = "builtin:obstacles", **kw) -> Session:
    kw.setdefault("tests_per_frame", TESTS)
    return Session(scene, "builtin:default", 1, **kw)


@pytest.fixture(scope="module")
def viewer():
    """One offscreen app for the module."""
    yield from offscreen_app(_session(), SIZE)


def _run(app: ViewerApp, frames: int):
    return advance(app, frames, DT)


def _is_shirt(px: np.ndarray) -> np.ndarray:
    """Pixels of the avatar's red shirt (lit or in shade): red well above green and blue."""
    p = px.astype(np.int32)
    return (p[..., 0] > 110) & (p[..., 0] > 2 * p[..., 1] + 20) & (p[..., 0] > 2 * p[..., 2] + 20)


# -- axes ------------------------------------------------------------------------------


@given(core_points(), core_points())
@settings(max_examples=60)
def test_axis_conversion_is_a_rotation(a, b):
    """Core -> Panda keeps lengths and cross products (no mirror: left stays left) and
    ``from_panda`` undoes it."""
    pa, pb = to_panda(a), to_panda(b)
    assert np.allclose(np.linalg.norm(pa), np.linalg.norm(a))
    assert np.allclose(np.cross(pa, pb), to_panda(np.cross(a, b)), atol=1e-6)
    assert np.allclose(from_panda(pa), a)


def test_axis_conversion_puts_core_up_on_panda_up():
    """Core +Y (up) is Panda +Z; core +Z (heading 0) is Panda -Y; +X stays."""
    assert np.allclose(to_panda(np.array([0.0, 1.0, 0.0])), [0.0, 0.0, 1.0])
    assert np.allclose(to_panda(np.array([0.0, 0.0, 1.0])), [0.0, -1.0, 0.0])
    assert np.allclose(to_panda(np.array([1.0, 0.0, 0.0])), [1.0, 0.0, 0.0])


def test_box_faces_point_outward_and_wind_counter_clockwise():
    """Every box triangle's winding normal agrees with its stored outward normal."""
    lo = np.array([[0.0, 0.0, 0.0], [2.0, -1.0, 0.5]])
    hi = np.array([[1.0, 2.0, 3.0], [2.5, 1.0, 1.0]])
    v, n, t = box_arrays(lo, hi)
    wind = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    assert np.all(np.einsum("ij,ij->i", wind, n[t[:, 0]]) > 0)
    centre = np.repeat((lo + hi) / 2, 24, axis=0)
    assert np.all(np.einsum("ij,ij->i", v - centre, n) > 0)


@given(boxes_and_segments())
@settings(max_examples=80)
def test_occluders_find_every_box_a_sight_line_passes_through(case):
    """A box holding any point strictly inside the segment is reported as an occluder; a box
    reported has the point halfway through its stretch of the segment inside (or touching)."""
    box, eye, point = case
    t = np.linspace(0.0, 1.0, 401)[1:-1, None]  # strictly inside: the ends are not
    samples = eye + t * (point - eye)
    inside = np.all((samples > box[:3]) & (samples < box[3:]), axis=1)
    hit = bool(occluders(box[None], eye, point[None])[0])
    if inside.any():
        assert hit
    if hit:
        d = point - eye
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t0, t1 = (box[:3] - eye) / d, (box[3:] - eye) / d
        lo = np.where(d == 0, -np.inf, np.minimum(t0, t1)).max()
        hi = np.where(d == 0, np.inf, np.maximum(t0, t1)).min()
        mid = eye + np.clip(0.5 * (max(lo, 0.0) + min(hi, 1.0)), 0, 1) * d
        assert np.all(mid >= box[:3] - 1e-6) and np.all(mid <= box[3:] + 1e-6)


def test_body_parts_from_common_joint_names():
    """The usual BVH joint names map to the right body parts."""
    cases = {
        "LeftUpLeg": "hip", "LHipJoint": "hip", "RightLeg": "thigh", "LeftFoot": "shin",
        "RightToeBase": "foot", "Spine1": "torso", "Neck": "torso", "Head": "neck",
        "Head_End": "head", "LeftShoulder": "collar", "LeftArm": "shoulder",
        "RightForeArm": "upper_arm", "LeftHand": "forearm", "RightHand_End": "hand",
    }
    for name, part in cases.items():
        assert body_part(name) == part, name


def test_long_neck_is_drawn_mostly_as_chest():
    """A skeleton whose chest joint links straight to the head gets an upper-chest piece and
    a short neck; a real neck joint keeps one neck piece."""
    names = ["Hips", "Spine", "Head", "Head_End"]
    parents = np.array([-1, 0, 1, 2])
    long = np.array([[0, 1.0, 0], [0, 1.2, 0], [0, 1.55, 0], [0, 1.7, 0]])
    short = long.copy()
    short[1, 1] = 1.45
    parts = [(j, t0, t1, p.part) for j, t0, t1, p in bone_segments(parents, names, long)]
    assert (2, 0.0, 0.65, "torso") in parts and (2, 0.55, 1.0, "neck") in parts
    parts = [(j, p.part) for j, _, _, p in bone_segments(parents, names, short)]
    assert parts == [(1, "torso"), (2, "neck"), (3, "head")]


def test_downsample_averages_blocks():
    """Each output pixel is the rounded mean of its k x k block."""
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (8, 12, 3), dtype=np.uint8)
    out = downsample(img, 2)
    ref = img.reshape(4, 2, 6, 2, 3).astype(np.float64).mean(axis=(1, 3))
    assert out.shape == (4, 6, 3)
    assert np.max(np.abs(out - ref)) <= 0.5


# -- the picture -----------------------------------------------------------------------


def test_rendered_frame_shows_the_avatar_where_its_root_projects(viewer):
    """Pixels of the avatar's shirt surround the projected root (just above it, the lower
    back); with the avatar hidden they are gone."""
    viewer.set_session(_session())
    state = _run(viewer, 20)
    viewer.render_frame()
    img = viewer.capture()
    assert img.shape == (SIZE[1], SIZE[0], 3)
    spine = state.joints[11] if len(state.joints) > 11 else state.joints[0]
    px = viewer.project(0.5 * (state.joints[0] + spine))
    assert px is not None
    c, r = int(round(px[0])), int(round(px[1]))
    win = img[max(0, r - 4) : r + 5, max(0, c - 4) : c + 5]
    assert _is_shirt(win).sum() >= 10
    viewer.avatar.root.hide()
    viewer.render_frame()
    hidden = viewer.capture()[max(0, r - 4) : r + 5, max(0, c - 4) : c + 5]
    viewer.avatar.root.show()
    assert _is_shirt(hidden).sum() == 0


def test_avatar_stands_on_the_floor_upright(viewer):
    """Feet at the floor, head above the hips, head higher on screen than the feet."""
    viewer.set_session(_session())
    state = _run(viewer, 5)
    j = state.joints
    assert -0.02 < j[:, 1].min() < 0.15
    assert j[:, 1].max() > j[0, 1] + 0.5
    head = viewer.project(j[int(np.argmax(j[:, 1]))])
    foot = viewer.project(j[int(np.argmin(j[:, 1]))])
    assert head is not None and foot is not None and head[1] < foot[1]


def test_left_of_the_avatar_is_left_on_screen(viewer):
    """At the start of builtin:obstacles the avatar faces +X and so does the camera; points
    on the avatar's left (its left hand, a point 1 m to its left) project left of centre."""
    viewer.set_session(_session())
    state = _run(viewer, 1)
    x, _, z, h = state.root
    left = np.array([x + math.cos(h), 1.0, z - math.sin(h)])  # heading h: left is (cos, -sin)
    right = np.array([x - math.cos(h), 1.0, z + math.sin(h)])
    pl, pr = viewer.project(left), viewer.project(right)
    assert pl is not None and pr is not None and pl[0] < pr[0]
    names = viewer.session.graph.clipset.clips[0].joint_names
    lh, rh = names.index("LeftHand"), names.index("RightHand")
    assert viewer.project(state.joints[lh])[0] < viewer.project(state.joints[rh])[0]


def test_view_direction_is_the_rig_yaw_for_every_camera(viewer):
    """Whichever camera shows (automatic, or each one picked with C), the picture looks along
    the yaw the camera rig reads commands in, so "up the screen" is what the rig thinks."""
    viewer.set_session(_session())
    _run(viewer, 2)
    rig = viewer.session.controller.rig
    seen = set()
    for _ in range(rig.n_cameras):
        idx = viewer.session.view_camera
        seen.add(idx)
        fwd = from_panda(np.array(viewer.camera.getQuat(viewer.render).getForward()))
        assert math.isclose(math.atan2(fwd[0], fwd[2]), rig.yaws[idx], abs_tol=1e-4)
        viewer.messenger.send("c")
        _run(viewer, 1)
    assert seen == set(range(rig.n_cameras))
    assert viewer.session.manual_camera is None  # back to automatic after the last one


# -- input -----------------------------------------------------------------------------


@pytest.mark.parametrize(("event", "command"), [
    ("arrow_up", (0.0, 1.0)), ("arrow_right", (1.0, 0.0)), ("a", (-1.0, 0.0)),
])
def test_keys_move_the_avatar_the_way_the_camera_shows(viewer, event, command):
    """A held key (sent as a Panda3D event) moves the avatar mostly that way in camera space,
    and on screen its root moves that way too."""
    viewer.set_session(_session("builtin:open"))
    start = _run(viewer, 2).root.copy()
    viewer.messenger.send(event)
    end = _run(viewer, 120).root
    viewer.messenger.send(f"{event}-up")
    assert not viewer.session.keys
    rig = viewer.session.controller.rig
    want = camera_to_world(np.array(command), rig.active_yaw)
    move = np.array([end[0] - start[0], end[2] - start[2]])
    assert float(move @ want) > 1.0  # metres along the wished direction
    assert float(move @ want) > 2.0 * abs(float(move @ np.array([-want[1], want[0]])))
    # Both ends seen through the camera as it is now (it moves along with the avatar).
    p0 = np.array(viewer.project(np.array([start[0], 0.0, start[2]])))
    p1 = np.array(viewer.project(np.array([end[0], 0.0, end[2]])))
    screen = (p1 - p0) * np.array([1.0, -1.0])  # rows grow downward
    assert float(screen @ np.array(command)) > 0.8 * np.linalg.norm(screen)


def test_pause_step_and_strategy_keys(viewer):
    """P pauses (no frame runs), N runs one frame, P resumes; 0-4 switch the strategy, 3 and
    4 learning choice statistics from an autopilot run first."""
    viewer.set_session(_session())
    _run(viewer, 3)
    s = viewer.session
    viewer.messenger.send("p")
    f = s.controller.frame
    assert viewer.advance(DT) is None and s.controller.frame == f
    viewer.messenger.send("n")
    assert viewer.advance(DT) is not None and s.controller.frame == f + 1
    assert viewer.advance(DT) is None
    viewer.messenger.send("p")
    assert viewer.advance(DT) is not None
    viewer.messenger.send("0")
    assert s.strategy.number == 0
    _run(viewer, 2)
    assert "strategy 0 breadth-first" in viewer.hud.text
    viewer.messenger.send("3")
    assert s.strategy.number == 3 and s.stats is not None and s.stats.n_choices > 0
    assert _run(viewer, 3).tree_size > 1


def test_arrow_key_takes_over_from_the_autopilot(viewer):
    """With the autopilot steering, any direction key gives the player the controls."""
    viewer.set_session(_session(autopilot=True))
    _run(viewer, 3)
    assert viewer.session.autopilot is not None
    assert "AUTOPILOT" in viewer.hud.text
    viewer.messenger.send("arrow_left")
    assert viewer.session.autopilot is None
    viewer.messenger.send("arrow_left-up")


def test_recording_writes_new_numbered_logs_and_never_overwrites(viewer, tmp_path):
    """R starts and stops recording; each recording gets the next free numbered file, an
    existing file is never reused, and the log reads back with the frames recorded."""
    viewer.set_session(_session(record_dir=tmp_path))
    (tmp_path / "commands_002.jsonl").write_text("keep me\n")
    names = []
    for frames in (5, 7):
        viewer.messenger.send("r")
        viewer.messenger.send("arrow_up")
        _run(viewer, frames)
        viewer.messenger.send("arrow_up-up")
        viewer.messenger.send("r")
        names.append(sorted(p.name for p in tmp_path.iterdir()))
    assert names[0] == ["commands_001.jsonl", "commands_002.jsonl"]
    assert names[1] == ["commands_001.jsonl", "commands_002.jsonl", "commands_003.jsonl"]
    assert (tmp_path / "commands_002.jsonl").read_text() == "keep me\n"
    recs = read_commands(tmp_path / "commands_003.jsonl")
    assert len(recs) == 7 and recs[0].frame == 0 and recs[0].t == 0.0
    assert recs[-1].keys == ("up",) and recs[-1].command == (0.0, 1.0)


def test_closing_the_window_writes_the_recording_and_ends_the_loop(viewer, tmp_path):
    """Closing the window (ShowBase's user exit) stops the loop like Q, writing a recording
    in progress, instead of ending the process."""
    viewer.set_session(_session(record_dir=tmp_path))
    viewer.messenger.send("r")
    _run(viewer, 4)
    viewer.userExit()
    assert viewer.quit_requested
    assert len(read_commands(tmp_path / "commands_001.jsonl")) == 4
    viewer.quit_requested = False


# -- overlay and HUD -------------------------------------------------------------------


def test_overlay_draws_the_tree_and_the_hud_shows_its_size(viewer):
    """With a grown tree the overlay has a point per node (capped) and some ghost figures;
    T hides it; the HUD names the tree size, the strategy, the clip and the camera."""
    viewer.set_session(_session())
    state = _run(viewer, 10)
    ov = viewer.overlay
    cfg = viewer.viewer_config
    assert state.tree_size > 1
    assert ov.n_points == min(state.tree_size - 1, cfg.max_points)
    assert 0 < ov.n_ghosts <= cfg.max_ghosts
    assert ov.root.getNumChildren() > 0
    text = viewer.hud.text
    assert f"tree {state.tree_size} nodes" in text
    assert "strategy 1 command" in text and f"clip {state.clip_name}" in text
    assert f"camera {state.camera}" in text and "Q quit" in text
    viewer.messenger.send("t")
    assert not ov.visible
    viewer.messenger.send("t")
    assert ov.visible


def test_overlay_is_empty_for_a_tree_of_just_the_root(viewer):
    """A one-node tree draws no points and no ghosts."""
    viewer.set_session(_session(tests_per_frame=0))
    state = _run(viewer, 1)
    assert state.tree_size == 1
    assert viewer.overlay.n_points == 0 and viewer.overlay.n_ghosts == 0


def test_frame_task_gives_the_planner_the_spare_time(viewer, monkeypatch):
    """On screen, the planner's budget is the frame interval minus the time since the last
    frame's growth ended (drawing, rendering, input), measured on the clock, and never below
    the minimum spare time."""
    session = _session(tests_per_frame=None, min_fps=30.0)
    viewer.set_session(session)
    now = [100.0]

    class FakeTime:
        @staticmethod
        def perf_counter() -> float:
            return now[0]

        @staticmethod
        def sleep(s: float) -> None:
            now[0] += s

    import motiontree.viewer.app as app_module

    monkeypatch.setattr(app_module, "time", FakeTime)
    viewer._last_start = 100.0 - DT
    viewer._last_plan_end = 100.0 - 0.012  # 12 ms of other work since the last growth

    class Task:
        cont = 1

    viewer._frame_task(Task())
    stats = session.last_stats
    assert not stats.deterministic
    assert math.isclose(stats.budget_s, session.interval_s - 0.012, abs_tol=1e-9)
    viewer._last_plan_end = now[0] - 0.050  # a slow frame: only the minimum is left
    viewer._frame_task(Task())
    assert session.last_stats.budget_s == CONTROL_DEFAULTS.min_spare_s


def test_session_and_run_headless_drive_the_same_frame_loop(tmp_path):
    """Under a test budget, the viewer's session steered by the autopilot gives run_headless's
    trajectory and command log to the bit, and its recording replays to the same trajectory."""
    kw = {"seconds": 5.0, "stop_at_goal": False}
    ref = run_headless("builtin:obstacles", "builtin:default", 1,
                       BudgetSpec(interval_s=DT, tests=TESTS), autopilot=True, seed=5, **kw)
    s = _session(autopilot=True, seed=5, min_fps=1.0 / DT, keep_trajectory=True,
                 record_dir=tmp_path)
    log = s.toggle_recording()
    for _ in range(ref.frames):
        s.tick(DT)
    s.stop_recording()
    traj = s.driver.trajectory()
    for c in TRAJECTORY_COLUMNS:
        assert np.array_equal(traj[c], ref.trajectory[c]), c
    assert read_commands(log) == ref.commands
    again = run_headless("builtin:obstacles", "builtin:default", 1,
                         BudgetSpec(interval_s=DT, tests=TESTS), commands=read_commands(log),
                         **kw)
    for c in TRAJECTORY_COLUMNS:
        assert np.array_equal(again.trajectory[c], ref.trajectory[c]), c
    assert s.summary()["frames"] == ref.summary["frames"]
    assert s.mean_tree_size == ref.summary["mean_tree_size"]


def test_status_lines_use_tests_or_milliseconds():
    """A test budget is shown as tests, a time budget as milliseconds."""
    s = _session()
    s.tick(DT)
    assert "of 100 tests" in status_lines(s, 30.0, "hall")[0]
    s2 = _session(tests_per_frame=None)
    s2.tick(DT, 0.005)
    assert "of 28.3 ms" in status_lines(s2, 30.0, "hall")[0]


def test_frame_rate_below_15_is_refused():
    """--fps below the minimal frame rate is a user error."""
    from motiontree.errors import InputError

    with pytest.raises(InputError, match="at least 15"):
        Session("builtin:open", min_fps=10.0)


# -- offscreen output and the command line ---------------------------------------------


def test_still_of_a_run(viewer, tmp_path):
    """A .png output writes one picture of the run's last frame."""
    out = tmp_path / "still.png"
    report = render_run(_session(autopilot=True), out, 0.5, app=viewer)
    assert out.stat().st_size > 1000 and report.frames == 15
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_offscreen_runs_render_the_same_pictures(viewer, tmp_path):
    """With the test budget, the same run renders the same picture twice (the video is
    reproducible)."""
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    render_run(_session(autopilot=True), a, 1.0, app=viewer)
    render_run(_session(autopilot=True), b, 1.0, app=viewer)
    assert a.read_bytes() == b.read_bytes()


def test_unknown_display_module_is_a_one_line_error():
    """When no display module can start, the error names what was tried and what it needs."""
    with pytest.raises(RendererError) as err:
        _pick_pipe(True, ("p3nosuchdisplay",))
    msg = str(err.value)
    assert "\n" not in msg and "p3nosuchdisplay" in msg


def _cli(args: list[str], cwd: Path, env: dict[str, str] | None = None):
    return subprocess.run([sys.executable, "-m", "motiontree", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_play_without_a_display_says_so_in_one_line(tmp_path):
    """``motiontree play`` with no display exits 2 with one ``error:`` line."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = _cli(["play"], tmp_path, env)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "demo --headless" in lines[0]
    for bad in (["--avatars", "0"], ["--avatars", "3", "--controller", "mm"]):
        res = _cli(["play", *bad], tmp_path, env)
        assert res.returncode == 2 and res.stderr.startswith("error:"), res.stderr
        assert "--avatars" in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
    res = _cli(["play", "--controller", "mx"], tmp_path, env)
    assert res.returncode == 2 and res.stderr.startswith("error: unknown controller 'mx'")


def test_demo_headless_writes_a_video_that_changes(tmp_path):
    """``motiontree demo --headless --seconds 5 --out x.mp4`` writes 150 frames of 30 fps
    video that are not all alike, and prints where it wrote them and the run's summary."""
    import imageio_ffmpeg

    t0 = time.perf_counter()
    res = _cli(["demo", "--headless", "--seconds", "5", "--out", "x.mp4"], tmp_path)
    assert res.returncode == 0, res.stderr
    out = tmp_path / "x.mp4"
    assert out.is_file() and "wrote x.mp4" in res.stdout
    for word in ("reached goal", "forced stops", "mean tree size"):
        assert word in res.stdout
    frames = imageio_ffmpeg.read_frames(str(out))
    meta = next(frames)
    w, h = meta["size"]
    pics = [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in frames]
    crowd = round(VIEWER_DEFAULTS.demo_crowd_seconds * 30)  # the crowd scene at the end
    assert abs(len(pics) - 150 - crowd) <= 1 and meta["fps"] == 30
    first = pics[0].astype(np.int16)
    diffs = [float(np.mean(np.abs(p.astype(np.int16) - first))) for p in pics[:150:10]]
    assert max(diffs) > 2.0  # grey levels on average: the picture moves
    assert len({p.tobytes() for p in pics[:150:15]}) > 5
    assert len({p.tobytes() for p in pics[150::15]}) > 5, "the crowd scene moves too"
    print(f"demo 5 s took {time.perf_counter() - t0:.1f} s")
    again = _cli(["demo", "--headless", "--seconds", "1", "--out", "x.mp4"], tmp_path)
    assert again.returncode == 2 and "pass --force" in again.stderr, "the video is kept"


def test_demo_without_out_keeps_an_earlier_demo(tmp_path):
    """A second plain demo writes demo-1.mp4 next to the first one's demo.mp4."""
    from motiontree.cli.play import _free_name

    first = tmp_path / "demo.mp4"
    assert _free_name(first) == first
    first.write_bytes(b"earlier")
    assert _free_name(first) == tmp_path / "demo-1.mp4"
    (tmp_path / "demo-1.mp4").write_bytes(b"")
    assert _free_name(first) == tmp_path / "demo-2.mp4"


# -- controllers -----------------------------------------------------------------------


def test_play_with_motion_matching_and_the_controller_key(viewer):
    """A session started with controller mm plays under the offscreen viewer with the HUD
    naming it and no tree drawn; M cycles mm -> mm-blind -> fmt (the tree, with the strategy
    kept) without a jump, and a strategy key hands control back to the tree too."""
    viewer.set_session(_session(controller="mm", autopilot=True))
    s = viewer.session
    state = _run(viewer, 20)
    assert s.controller_name == "mm" and s.tree is None
    assert state.tree_size == 1 and viewer.overlay.n_points == 0
    assert "controller mm (motion matching)" in viewer.hud.text
    assert "M controller" in viewer.hud.text
    assert s.planner.searches > 0
    before = s.controller.ground_pose.copy()
    viewer.messenger.send("m")
    assert s.controller_name == "mm-blind" and s.planner.name == "mm-blind"
    viewer.messenger.send("m")
    assert s.controller_name == "fmt" and s.tree is not None
    assert np.allclose(s.controller.ground_pose, before)
    state = _run(viewer, 5)
    assert state.tree_size > 1 and "controller fmt" in viewer.hud.text
    assert "strategy 1 command" in viewer.hud.text
    viewer.messenger.send("m")
    assert s.controller_name == "mm"
    viewer.messenger.send("2")
    assert s.controller_name == "fmt" and s.strategy.number == 2
    assert s.summary()["controller"] == "fmt"


def test_unknown_controller_is_refused():
    """A controller outside fmt, mm, mm-blind is an input error naming the choices."""
    with pytest.raises(InputError, match="unknown controller 'mx'.*fmt, mm, mm-blind"):
        Session("builtin:open", controller="mx")


def test_window_loop_counts_the_trees_drawing_in_the_next_frames_other_work(viewer,
                                                                           monkeypatch):
    """On screen, the tree grown in a frame is copied at the start of the next and drawn at
    the start of the one after, each before that frame's other work is measured for the
    planner's budget: a slow copy or drawing shows up in the time the planner is told has
    gone, instead of making the frame run over, and no frame has both."""
    seen: list[float] = []
    real_tick = viewer.session.tick

    def tick(dt_s: float, other_work_s: float):
        seen.append(other_work_s)
        return real_tick(dt_s, other_work_s)

    done: list[tuple[str, int]] = []

    def slow_copy(force: bool):
        done.append(("copy", len(seen)))
        time.sleep(0.05)
        return "a copy"

    def slow_drawing(snap) -> None:
        assert snap == "a copy"
        done.append(("draw", len(seen)))
        time.sleep(0.05)

    monkeypatch.setattr(viewer.session, "tick", tick)
    monkeypatch.setattr(viewer, "_overlay_snapshot", slow_copy)
    monkeypatch.setattr(viewer.overlay, "update", slow_drawing)
    monkeypatch.setattr(viewer, "_overlay_pending", False)
    monkeypatch.setattr(viewer, "_overlay_snap", False)
    monkeypatch.setattr(viewer, "_last_plan_end", None)
    monkeypatch.setattr(viewer, "_last_start", None)
    task = type("Task", (), {"cont": 1})()
    for _ in range(5):
        assert viewer._frame_task(task) == 1
    # Offscreen the tree is due every frame: copied before the 2nd tick, drawn before the
    # 3rd, copied again before the 4th (due after the 3rd), drawn before the 5th.
    assert done == [("copy", 1), ("draw", 2), ("copy", 3), ("draw", 4)]
    assert all(seen[k] >= 0.05 for k in (1, 2, 3, 4))


def test_window_loop_puts_the_trees_copy_off_while_a_frame_will_choose_a_clip(viewer,
                                                                            monkeypatch):
    """The tree is not copied in a frame that will choose the next clip (both cost a tree's
    worth of work), but after ``overlay_max_put_off_frames`` such frames in a row it is; and
    the player's tree says it will choose when its root clip ends within the interval."""
    copies: list[int] = []
    frames = [0]
    choosing = [True]
    monkeypatch.setattr(viewer, "_overlay_snapshot",
                        lambda force: copies.append(frames[0]) or "a copy")
    monkeypatch.setattr(viewer.overlay, "update", lambda snap: None)
    monkeypatch.setattr(viewer, "_chooses_this_frame", lambda: choosing[0])
    monkeypatch.setattr(viewer, "_overlay_due", lambda frame: True)
    monkeypatch.setattr(viewer, "_overlay_pending", False)
    monkeypatch.setattr(viewer, "_overlay_snap", False)
    monkeypatch.setattr(viewer, "_overlay_put_off", 0)
    task = type("Task", (), {"cont": 1})()
    wait = viewer.viewer_config.overlay_max_put_off_frames
    for k in range(1, wait + 3):
        frames[0] = k
        viewer._frame_task(task)
    # Due after frame 1; put off in frames 2 .. wait + 1; copied in frame wait + 2.
    assert copies == [wait + 2]
    choosing[0] = False
    frames[0] = wait + 3
    viewer._frame_task(task)  # draws the copy
    frames[0] = wait + 4
    viewer._frame_task(task)  # due again, nothing chosen: copied at once
    assert copies == [wait + 2, wait + 4]
    monkeypatch.undo()
    tree = viewer.session.tree
    if tree is not None:
        ctrl = viewer.session.controller
        assert viewer._chooses_this_frame() == (
            tree.root_end_s <= ctrl.t + viewer.session.interval_s)


def test_window_loop_counts_a_ticks_own_work_not_its_growth(viewer, monkeypatch):
    """The time a tick spends besides growing (stepping, choosing, posing) is carried into
    the next frame's other work; the growth itself is not, whether one tree grew or a whole
    crowd's did (a crowd's growth is the sum of its trees')."""
    from motiontree.viewer.session import FrameStats

    real_tick = viewer.session.tick

    def tick(dt_s: float, other_work_s: float):
        t0 = time.perf_counter()
        state = real_tick(dt_s, other_work_s)
        time.sleep(max(0.0, 0.060 - (time.perf_counter() - t0)))
        # As if 50 ms of the 60 had been growth on the spare time, and 10 ms the tick's own.
        viewer.session.last_stats = FrameStats(False, 0.060, 0, 0.050, 1000)
        return state

    monkeypatch.setattr(viewer.session, "tick", tick)
    monkeypatch.setattr(viewer, "_tick_extra_s", 0.0)
    monkeypatch.setattr(viewer, "_last_plan_end", None)
    monkeypatch.setattr(viewer, "_last_start", None)
    task = type("Task", (), {"cont": 1})()
    for _ in range(25):
        viewer._frame_task(task)
    # About 10 ms; far below the 60 ms tick, of which the growth is not counted.
    assert 0.006 < viewer._tick_extra_s < 0.040


def test_window_loop_reads_the_trees_copy_on_another_thread(viewer, monkeypatch):
    """With the overlay's thread, a frame only copies the tree; reading the copy (slow here:
    60 ms) runs on that thread without counting in any frame's other work, and the first frame
    after it is done draws what it read, once."""
    from concurrent.futures import ThreadPoolExecutor

    seen: list[float] = []
    real_tick = viewer.session.tick

    def tick(dt_s: float, other_work_s: float):
        seen.append(other_work_s)
        return real_tick(dt_s, other_work_s)

    class SlowCopy:
        def snapshot(self):
            time.sleep(0.06)
            return "what the copy holds"

    drawn: list[tuple[object, int]] = []
    monkeypatch.setattr(viewer.session, "tick", tick)
    monkeypatch.setattr(viewer, "_overlay_source", lambda force: SlowCopy())
    monkeypatch.setattr(viewer.overlay, "update", lambda snap: drawn.append((snap, len(seen))))
    monkeypatch.setattr(viewer, "_overlay_due", lambda frame: len(seen) == 1)
    monkeypatch.setattr(viewer, "_overlay_pending", False)
    monkeypatch.setattr(viewer, "_overlay_snap", False)
    monkeypatch.setattr(viewer, "_overlay_job", None)
    monkeypatch.setattr(viewer, "_last_plan_end", None)
    monkeypatch.setattr(viewer, "_last_start", None)
    walker = ThreadPoolExecutor(max_workers=1)
    monkeypatch.setattr(viewer, "_walker", walker)
    task = type("Task", (), {"cont": 1})()
    try:
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 5.0 and not drawn:
            viewer._frame_task(task)
        viewer._frame_task(task)
    finally:
        walker.shutdown(wait=True)
    # Due after the first tick, copied before the second, drawn once when read.
    assert [d for d, _ in drawn] == ["what the copy holds"]
    assert drawn[0][1] >= 2
    assert max(seen[1:]) < 0.05, "the reading was counted as the frame's work"
