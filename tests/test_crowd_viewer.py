"""The viewer with a crowd (``play --avatars N``) and its bounded records, offscreen: the
figures mesh, the player among autopilot avatars, the others' trees, the demo's crowd scene."""

from __future__ import annotations

import numpy as np
import pytest

from motiontree.errors import InputError
from motiontree.viewer.app import ViewerApp
from motiontree.viewer.config import ViewerConfig
from motiontree.viewer.coords import to_panda
from motiontree.viewer.offscreen import render_run
from motiontree.viewer.session import Session, crowd_places
from viewer_support import advance, offscreen_app

SIZE = (320, 240)
TESTS = 60  # feasibility tests per avatar and frame: deterministic and quick
DT = 1.0 / 30.0


def _session(avatars: int = 1, scene: str = "builtin:open", **kw) -> Session:
    kw.setdefault("tests_per_frame", TESTS)
    return Session(scene, "builtin:default", 1, avatars=avatars, **kw)


@pytest.fixture(scope="module")
def viewer():
    """One offscreen app for the module."""
    yield from offscreen_app(_session(), SIZE)


def _run(app: ViewerApp, frames: int):
    return advance(app, frames, DT)


def _vertices(node) -> np.ndarray:
    """The vertex positions ``(V, 3)`` (Panda axes) of the one mesh under ``node``."""
    vdata = node.node().getGeom(0).getVertexData()
    stride = vdata.getArray(0).getArrayFormat().getStride() // 4
    rows = np.frombuffer(memoryview(vdata.getArray(0)).tobytes(), dtype=np.float32)
    return rows.reshape(-1, stride)[:, :3]


def _normals(node) -> np.ndarray:
    vdata = node.node().getGeom(0).getVertexData()
    stride = vdata.getArray(0).getArrayFormat().getStride() // 4
    rows = np.frombuffer(memoryview(vdata.getArray(0)).tobytes(), dtype=np.float32)
    return rows.reshape(-1, stride)[:, 3:6]


def test_figures_are_posed_where_their_joints_are(viewer):
    """Two figures in one mesh: the second, given the first's joints moved 3 m along x, has
    the first's vertices moved 3 m; every normal is a unit vector; the shadows follow."""
    from motiontree.viewer.avatar import Figures

    viewer.set_session(_session())
    state = _run(viewer, 3)
    clip = viewer.session.graph.clipset.clips[0]
    figs = Figures(viewer.world, clip.parents, clip.joint_names, 2)
    try:
        joints = np.stack((state.joints, state.joints + (3.0, 0.0, 0.0)))
        figs.update(joints)
        v = _vertices(figs.root).reshape(2, -1, 3)
        assert np.allclose(v[1] - v[0], to_panda(np.array([3.0, 0.0, 0.0])), atol=1e-4)
        lo, hi = v[0].min(axis=0), v[0].max(axis=0)
        root = to_panda(state.joints[0])
        assert np.all(lo[:2] < root[:2]) and np.all(root[:2] < hi[:2])
        assert lo[2] < 0.1 and hi[2] > 1.4  # from the feet to above the head
        n = _normals(figs.root)
        assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-3)
        sh = _vertices(figs.shadow).reshape(2, -1, 3)
        assert np.allclose(sh[1, 0, :2] - sh[0, 0, :2], to_panda(np.array([3.0, 0, 0]))[:2],
                           atol=1e-4)
    finally:
        figs.root.removeNode()
        figs.shadow.removeNode()


def test_crowd_places_the_player_at_the_start_and_the_others_apart():
    """The player starts at the scene's start with its goal; the others start at least the
    separation apart, each with a goal at least the minimum distance away."""
    from motiontree.crowd import CROWD_DEFAULTS
    from motiontree.scene import load_scene

    scene = load_scene("builtin:open")
    starts, goals = crowd_places(scene, 6, np.random.default_rng(3))
    assert starts.shape == (6, 3) and goals.shape == (6, 2)
    assert np.allclose(starts[0], scene.start) and np.allclose(goals[0], scene.goal[:2])
    d = np.hypot(*(starts[:, None, :2] - starts[None, :, :2]).transpose(2, 0, 1))
    assert np.all(d[~np.eye(6, dtype=bool)] >= CROWD_DEFAULTS.start_separation_m - 1e-9)
    far = np.hypot(*(goals[1:] - starts[1:, :2]).T)
    assert np.all(far >= CROWD_DEFAULTS.goal_min_distance_m)


def test_the_player_steers_one_avatar_of_a_crowd(viewer):
    """With --avatars 4 the player's keys steer avatar 0 while three autopilots steer the
    others; every other avatar is drawn, the HUD counts them, O draws their trees, and the
    strategy and controller keys leave the crowd as it is."""
    viewer.set_session(_session(4))
    s = viewer.session
    assert s.crowd is not None and s.autopilot is None
    viewer.messenger.send("arrow_up")
    _run(viewer, 50)  # the idle clip at the start lasts a second
    assert s.driver.last_command.keys == ("up",)
    assert s.controller.ground_pose[1] > s.scene.start[1] + 0.05  # up the screen is +z here
    viewer.messenger.send("arrow_up-up")
    figs = viewer.crowd_figures
    assert figs is not None and figs.n == 3
    v = _vertices(figs.root).reshape(3, -1, 3)
    sight = viewer.in_sight(np.array([o.root[:3] for o in s.others]))
    for k, other in enumerate(s.others):
        if other.joints is None:  # out of sight last frame: not posed, not drawn
            assert np.ptp(v[k], axis=0).max() < 1e-6
            continue
        root = to_panda(other.joints[0])
        assert np.all(v[k].min(axis=0)[:2] < root[:2]) and np.all(root[:2] < v[k].max(
            axis=0)[:2])
    state = _run(viewer, 1)
    assert [o.joints is not None for o in s.others] == sight.tolist()
    assert viewer.in_sight(state.root[None, :3]).tolist() == [True]
    behind = 2.0 * viewer._eye - viewer._focus  # as far behind the camera as the focus is ahead
    assert viewer.in_sight(behind[None]).tolist() == [False]
    assert "avatars 4" in viewer.hud.text
    viewer.messenger.send("o")
    _run(viewer, 2)
    assert viewer.others_overlay.visible and viewer.others_overlay.n_points > 0
    viewer.messenger.send("o")
    assert not viewer.others_overlay.visible
    viewer.messenger.send("0")
    assert s.strategy.number == 1 and "crowd keeps the strategy" in s.current_message()
    viewer.messenger.send("m")
    assert s.controller_name == "fmt"
    viewer.messenger.send("g")
    assert s.autopilot is not None
    _run(viewer, 3)
    assert s.summary()["avatars"] == 4


def test_a_crowd_session_repeats_exactly_with_test_budgets():
    """Two crowd sessions with the same seed and test budget play the same clips at the same
    poses, frame for frame."""
    runs = []
    for _ in range(2):
        s = _session(3, autopilot=True)
        poses = []
        for _ in range(40):
            s.tick(DT)
            poses.append(np.concatenate([av.controller.ground_pose
                                         for av in s.crowd.avatars]))
        runs.append(np.array(poses))
    assert np.array_equal(runs[0], runs[1])


def test_a_crowd_needs_trees_and_at_least_one_avatar():
    """--avatars below 1, or a crowd under motion matching, is an input error."""
    with pytest.raises(InputError, match="at least 1"):
        _session(0)
    with pytest.raises(InputError, match="motion trees"):
        Session("builtin:open", avatars=3, controller="mm", tests_per_frame=TESTS)


def test_records_of_past_frames_stay_bounded_and_recording_survives_a_drain(tmp_path):
    """The driver's clips played are drained every ``history_drain_frames`` frames, and a
    recording across drains keeps every frame's command."""
    cfg = ViewerConfig(history_drain_frames=10)
    s = Session("builtin:open", "builtin:default", 1, tests_per_frame=TESTS, config=cfg,
                record_dir=tmp_path)
    s.toggle_recording()
    s.press("up")
    for _ in range(95):
        s.tick(DT)
        assert len(s.driver.clips_played) <= 11 and len(s.driver.choices) <= 10
    path = s.stop_recording()
    from motiontree.control import read_commands

    recs = read_commands(path)
    assert len(recs) == 95 and [r.frame for r in recs] == list(range(95))


def test_window_frame_times_are_a_bounded_record(viewer):
    """The frame times kept for the HUD are the last ``frame_history``; the mean frame rate
    counts every frame."""
    hist = viewer.viewer_config.frame_history
    viewer.frame_s.clear()
    viewer.frames_shown, viewer.frame_total_s = 0, 0.0
    for _ in range(hist + 50):
        viewer.frame_s.append(0.05)
        viewer.frames_shown += 1
        viewer.frame_total_s += 0.05
    assert len(viewer.frame_s) == hist
    assert viewer.mean_fps == pytest.approx(20.0)


def test_the_goal_marker_follows_the_players_goal(viewer):
    """Moving the goal (a crowd draws a new one at each arrival) moves its marker."""
    viewer.set_session(_session())
    viewer.level.place_goal(np.array([4.0, 7.0, 1.0]))
    assert np.allclose(np.array(viewer.level.goal.getPos()), to_panda(np.array([4.0, 0, 7.0])))


def test_a_video_can_end_with_a_crowd_scene(viewer, tmp_path):
    """``render_run(..., then=[(crowd, s)])`` renders the first run, then the crowd scene
    with the others' trees drawn: the frames of both."""
    first = _session(autopilot=True)
    crowd = _session(3, autopilot=True)
    rep = render_run(first, tmp_path / "v.mp4", 0.5, app=viewer, then=[(crowd, 0.5)])
    assert rep.frames == 30 and (tmp_path / "v.mp4").stat().st_size > 0
    assert viewer.session is crowd and viewer.others_overlay.visible
    assert crowd.frames == 15 and first.frames == 15


def test_the_overlay_is_redrawn_only_when_the_tree_or_the_command_changes(viewer,
                                                                          monkeypatch):
    """On screen the overlay keeps its drawing while the tree's size, root and the command
    are unchanged (up to ``overlay_max_age_frames``), and redraws when one changes."""
    viewer.set_session(_session())
    _run(viewer, 5)
    calls = []
    monkeypatch.setattr(viewer.overlay, "update", lambda snap: calls.append(snap.size))
    viewer._update_overlay()
    viewer._update_overlay(force=False)
    assert len(calls) == 1
    tree = viewer.session.tree
    size = tree.size
    viewer.session.driver.tick(DT, viewer.session.command())  # the tree grows: size changes
    assert tree.size != size
    viewer._update_overlay(force=False)
    assert len(calls) == 2
    for _ in range(viewer.viewer_config.overlay_max_age_frames):
        viewer.session.driver.frames += 1
    viewer._update_overlay(force=False)
    assert len(calls) == 3, "an old drawing is redrawn anyway"


def test_a_crowd_steps_on_a_second_thread_while_the_last_frame_renders(viewer, monkeypatch):
    """On screen a crowd's step starts after the frame's input and drawing (sort 45), runs on
    another thread while Panda3D renders (sort 50), is joined after it (sort 55), and the next
    frame draws what it computed. The step is told the time the frame had already used, a
    frame lasts at least the interval, and an error in the step comes out at the join."""
    import threading
    import time

    from motiontree.viewer.app import StepBesideRender

    viewer.set_session(_session(avatars=3))
    session = viewer.session
    real_tick = session.tick
    ticks: list[tuple[int, float, int]] = []  # (thread, other work, frame computed)

    def tick(dt_s: float, other_work_s: float):
        state = real_tick(dt_s, other_work_s)
        ticks.append((threading.get_ident(), other_work_s, state.frame))
        return state

    drawn: list[int | None] = []
    real_draw = viewer.draw

    def draw(state, overlay: bool = True) -> None:
        drawn.append(None if state is None else state.frame)
        real_draw(state, overlay)

    monkeypatch.setattr(session, "tick", tick)
    monkeypatch.setattr(viewer, "draw", draw)
    monkeypatch.setattr(viewer, "_last_start", None)
    beside = StepBesideRender()
    monkeypatch.setattr(viewer, "_beside", beside)
    task = type("Task", (), {"cont": 1})()
    lengths: list[float] = []
    try:
        for _ in range(4):
            assert viewer._frame_task(task) == 1
            assert viewer._start_step_task(task) == 1
            assert beside.pending
            viewer.render_frame()  # the main thread renders meanwhile
            assert viewer._join_step_task(task) == 1
            assert not beside.pending
            lengths.append(time.perf_counter() - viewer._last_start)
            assert lengths[-1] >= session.interval_s - 1e-4
        # Every step ran off the main thread, was told what the frame had used before it
        # started, and the frame after drew its state.
        assert all(t != threading.get_ident() for t, _, _ in ticks)
        assert all(0.0 < other < n for (_, other, _), n in zip(ticks, lengths, strict=True))
        frames = [f for _, _, f in ticks]
        assert frames == list(range(frames[0], frames[0] + 4))
        assert drawn == [None, *frames[:3]]
        # Nothing is started once the window is to close, and a failing step fails the join.
        viewer.quit_requested = True
        viewer._start_step_task(task)
        assert not beside.pending
        viewer.quit_requested = False

        def broken(dt_s: float, other_work_s: float):
            raise ValueError("a broken step")

        monkeypatch.setattr(session, "tick", broken)
        viewer._frame_task(task)
        viewer._start_step_task(task)
        with pytest.raises(ValueError, match="a broken step"):
            viewer._join_step_task(task)
        # One avatar alone steps in the frame task, as before.
        monkeypatch.setattr(session, "tick", real_tick)
        viewer.set_session(_session())
        viewer._frame_task(task)
        viewer._start_step_task(task)
        assert not beside.pending and viewer._ticked is None
    finally:
        beside.close()
        viewer.quit_requested = False
