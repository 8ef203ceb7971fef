"""Control layer: input mapping, budgets, command logs, playback and the frame step."""

from __future__ import annotations

import ast
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motiontree.control import (
    DIRECTION_KEYS,
    BudgetSpec,
    Command,
    CommandLog,
    CommandRecord,
    ControlConfig,
    Controller,
    FrameDriver,
    Playback,
    best_direction,
    direction_vector,
    frame_budget,
    keys_to_command,
    read_commands,
    stick_to_command,
    write_commands,
)
from motiontree.control.config import CONTROL_DEFAULTS
from motiontree.control.playback import pose_positions
from motiontree.errors import InputError
from motiontree.motion.clip import ClipSet, clip_from_motion, pose_compose
from motiontree.motion.quat import quat_about_axis, quat_identity
from motiontree.motion.skeleton import Motion, forward_kinematics
from motiontree.planner import Deadline, GrowReport, GrowStop, Selection, SelectStatus, TestBudget

# -- hand-made clips -----------------------------------------------------------------------

# root, spine, head, left arm, left hand, right arm, right hand, left leg, right leg
_PARENTS = np.array([-1, 0, 1, 1, 3, 1, 5, 0, 0])
_OFFSETS = np.array(
    [
        [0, 0, 0], [0, 0.3, 0], [0, 0.5, 0], [0.2, 0.4, 0], [0.6, 0, 0],
        [-0.2, 0.4, 0], [-0.6, 0, 0], [0.1, -0.9, 0], [-0.1, -0.9, 0],
    ],
    dtype=np.float64,
)


def make_clip(name: str, frames: int = 20, speed: float = 1.2, turn: float = 0.0,
              arm: float = 0.0, sway: float = 0.1, tags: tuple[str, ...] = ()):
    """A stick figure walking ``speed`` m/s, turning ``turn`` rad over the clip, its left arm
    raised by ``arm`` rad about +Z and swinging by ``sway`` rad over the clip."""
    n = frames + 1
    fps = 30.0
    s = np.arange(n) / frames
    heading = turn * s
    step = speed / fps
    x = np.concatenate(([0.0], np.cumsum(step * np.sin(heading[:-1]))))
    z = np.concatenate(([0.0], np.cumsum(step * np.cos(heading[:-1]))))
    rot = quat_identity((n, len(_PARENTS)))
    rot[:, 0] = quat_about_axis("Y", heading)
    rot[:, 3] = quat_about_axis("Z", arm + sway * np.sin(2 * np.pi * s))
    trans = np.repeat(_OFFSETS[None], n, axis=0)
    trans[:, 0] = np.stack((x, np.full(n, 1.0), z), axis=1)
    motion = Motion(
        joint_names=[f"j{i}" for i in range(len(_PARENTS))],
        parents=_PARENTS,
        offsets=_OFFSETS,
        channels=[()] * len(_PARENTS),
        fps=fps,
        rotations=rot,
        translations=trans,
    )
    return clip_from_motion(motion, 0, frames, name, tags)


def toy_clipset() -> ClipSet:
    return ClipSet.from_clips(
        [
            make_clip("idle", 24, speed=0.0, tags=("idle", "stay")),
            make_clip("walk", 20),
            make_clip("left", 22, turn=0.6),
            make_clip("wave", 16, arm=0.35),
        ]
    )


class ScriptedPlanner:
    """A planner stand-in that plays a fixed cycle of clips, each where the last one ends."""

    def __init__(self, clipset: ClipSet, script: list[int]) -> None:
        self.clipset = clipset
        self.script = script
        self.k = 0
        self.commands: list[np.ndarray] = []
        self.budgets: list[object] = []
        self.size = 1
        self.root_clip = 0
        self.root_pose = np.zeros(3)

    def reset(self, clip: int, pose: np.ndarray) -> None:
        self.root_clip, self.root_pose = clip, np.asarray(pose, dtype=np.float64)

    def set_command(self, u: np.ndarray) -> None:
        self.commands.append(np.array(u))

    def grow(self, budget: object) -> GrowReport:
        self.budgets.append(budget)
        return GrowReport(0, 0, 0.0, 0.0, GrowStop.BUDGET)

    def select_next(self, force_clip: int | None = None) -> Selection:
        clip = self.script[self.k % len(self.script)] if force_clip is None else force_clip
        self.k += 1
        pose = pose_compose(self.root_pose, self.clipset.end_pose[self.root_clip])
        self.reset(clip, pose)
        return Selection(clip, pose, SelectStatus.OK, 0)


def toy_scene(cameras=()) -> SimpleNamespace:
    return SimpleNamespace(start=np.array([1.0, 2.0, 0.3]), cameras=list(cameras),
                           boxes=np.zeros((0, 6)), bounds=np.array([-50, -50, 50, 50.0]),
                           source="toy")


def toy_controller(script: list[int], config: ControlConfig = ControlConfig()):
    cs = toy_clipset()
    graph = SimpleNamespace(clipset=cs, blend_frames=None)
    planner = ScriptedPlanner(cs, script)
    return Controller(graph, toy_scene(), planner, config), planner


# -- input -----------------------------------------------------------------------------------


def test_eight_key_directions_are_unit_vectors_45_degrees_apart():
    """Each of the eight key combinations gives a unit camera-space vector at k * 45 degrees."""
    for k, keys in enumerate(DIRECTION_KEYS):
        v = keys_to_command(keys)
        assert np.allclose(v, direction_vector(k))
        assert math.isclose(np.hypot(*v), 1.0)
        assert best_direction(v) == k
    assert np.allclose(keys_to_command(["up"]), [0, 1])
    assert np.allclose(keys_to_command(["right"]), [1, 0])


def test_wasd_equals_arrows_and_no_key_or_opposites_mean_rest():
    """WASD mirror the arrows; no key and opposite keys give the zero command."""
    assert np.allclose(keys_to_command(["w", "d"]), keys_to_command(["up", "right"]))
    assert np.allclose(keys_to_command(["w", "up"]), [0, 1])
    assert not keys_to_command([]).any()
    assert not keys_to_command(["left", "right"]).any()
    assert best_direction(keys_to_command([])) is None


def test_stick_dead_zone_and_direction():
    """Small deflections are ignored; larger ones keep their direction, length at most 1."""
    assert not stick_to_command(0.1, 0.1, 0.2).any()
    v = stick_to_command(0.0, 1.0, 0.2)
    assert np.allclose(v, [0, 1])
    v = stick_to_command(0.6, 0.0, 0.2)
    assert v[1] == 0 and 0 < v[0] < 1


# -- budgets ---------------------------------------------------------------------------------


def test_frame_budget_is_the_spare_time_or_a_test_count():
    """The budget is interval minus other work (never below the minimum spare time, so a frame
    that overran still looks ahead), or a fixed test count."""
    b = frame_budget(0.05, 0.02)
    assert isinstance(b, Deadline) and math.isclose(b.seconds, 0.03)
    assert frame_budget(0.05, 0.08).seconds == CONTROL_DEFAULTS.min_spare_s > 0.0
    assert frame_budget(0.05, 0.08, min_spare_s=0.0).seconds == 0.0
    assert frame_budget(0.05, 0.0, budget_s=0.004).seconds == 0.004
    assert frame_budget(0.05, 0.02, tests=123) == TestBudget(123)
    with pytest.raises(ValueError, match="15 fps"):
        frame_budget(0.07, 0.0)
    with pytest.raises(ValueError):
        frame_budget(0.05, 0.0, tests=3, budget_s=0.01)


def test_budget_spec_subtracts_render_and_measured_work():
    """A spec with a render cost hands the planner interval - render - measured other work."""
    spec = BudgetSpec(interval_s=0.04, render_s=0.01)
    assert math.isclose(spec.budget(0.005).seconds, 0.025)
    assert not spec.deterministic
    assert BudgetSpec(interval_s=0.04, tests=50).budget(0.5) == TestBudget(50)
    with pytest.raises(ValueError):
        BudgetSpec(interval_s=0.04, render_s=0.05)
    with pytest.raises(ValueError):
        BudgetSpec(interval_s=1 / 10)


# -- command logs ------------------------------------------------------------------------------

_records = st.lists(
    st.tuples(
        st.sampled_from([(), ("up",), ("down", "left"), ("w",)]),
        st.floats(-1, 1, allow_nan=False),
        st.floats(-1, 1, allow_nan=False),
        st.sampled_from(["cam0", "north", ""]),
    ),
    min_size=1,
    max_size=30,
)


@settings(max_examples=40)
@given(_records, st.floats(0.01, 0.0667))
def test_command_log_round_trips_bit_for_bit(tmp_path_factory, rows, dt):
    """Writing and reading a log gives back the same records, floats to the bit."""
    recs = []
    for k, (keys, x, y, cam) in enumerate(rows):
        n = math.hypot(x, y)
        cmd = (x / n, y / n) if n > 1 else (x, y)
        recs.append(CommandRecord(k, k * dt, cmd, keys, cam))
    path = tmp_path_factory.mktemp("log") / "c.jsonl"
    write_commands(path, recs)
    assert read_commands(path) == recs


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"frame": 0, "t": 0, "command": [0, 1]}\nnot json\n', "c.jsonl:2: not valid JSON"),
        ('[1, 2]\n', "c.jsonl:1: a command record must be a JSON object"),
        ('{"frame": 0, "command": [0, 1]}\n', "c.jsonl:1: missing field 't'"),
        ('{"frame": -1, "t": 0, "command": [0, 1]}\n', "c.jsonl:1: 'frame' must be"),
        ('{"frame": 0, "t": 0, "command": [0]}\n', "c.jsonl:1: 'command' must be two"),
        ('{"frame": 0, "t": 0, "command": [3, 0]}\n', "c.jsonl:1: 'command' [3, 0] is longer"),
        ('{"frame": 0, "t": 0, "command": [0, 1], "keys": "up"}\n', "c.jsonl:1: 'keys' must"),
        ('{"frame": 0, "t": 0, "command": [0, 1], "camera": 3}\n', "c.jsonl:1: 'camera' must"),
        ('{"frame": 1, "t": 0.1, "command": [0, 1]}\n{"frame": 1, "t": 0.2, "command": [0, 1]}\n',
         "c.jsonl:2: frame 1 does not follow frame 1"),
        ('{"frame": 0, "t": 0.1, "command": [0, 1]}\n{"frame": 1, "t": 0.1, "command": [0, 1]}\n',
         "c.jsonl:2: time 0.1 s does not follow"),
        ("\n\n", "c.jsonl: the command log has no records"),
    ],
)
def test_bad_command_logs_give_one_line_errors(tmp_path, text, message):
    """Each malformed log is an InputError of one line naming the file and line."""
    path = tmp_path / "c.jsonl"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        read_commands(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(str(path.parent)) and message in msg


def test_missing_command_log_is_an_input_error(tmp_path):
    """A log that does not exist is a one-line InputError, not a traceback."""
    with pytest.raises(InputError, match="no such command log"):
        read_commands(tmp_path / "nope.jsonl")


def test_command_log_lookup_holds_the_last_record_in_force():
    """Replay by time: the record at or before t holds until the next one."""
    recs = [CommandRecord(0, 0.0, (0, 1)), CommandRecord(1, 0.5, (1, 0)),
            CommandRecord(2, 1.0, (0, 0))]
    log = CommandLog(recs)
    assert log.at(0.0) is recs[0] and log.at(0.49) is recs[0]
    assert log.at(0.5) is recs[1] and log.at(0.99) is recs[1]
    assert log.at(7.0) is recs[2]
    json.loads(recs[1].to_json())


# -- playback --------------------------------------------------------------------------------


def _play(dt: float, seconds: float, script: list[int], blend: float = 6.0):
    ctrl, _ = toy_controller(script, ControlConfig(blend_frames=blend))
    out = []
    for _ in range(int(round(seconds / dt)) + 1):
        out.append(ctrl.step(np.zeros(2), TestBudget(0), dt))
    return out


def test_clip_timeline_does_not_depend_on_the_render_rate():
    """At 60 and 20 fps the same instants show the same clip, clip time, pose and joints."""
    script = [1, 2, 3, 1, 0, 2]
    fast = _play(1 / 60, 4.0, script)
    slow = _play(1 / 20, 4.0, script)
    assert len(fast) == 3 * (len(slow) - 1) + 1
    changes = 0
    for k, s in enumerate(slow):
        f = fast[3 * k]
        assert math.isclose(f.t, s.t, abs_tol=1e-9)
        assert (f.clip, f.clip_frame) == (s.clip, s.clip_frame)
        assert math.isclose(f.clip_time, s.clip_time, abs_tol=1e-9)
        assert np.allclose(f.root, s.root, atol=1e-9)
        assert np.allclose(f.joints, s.joints, atol=1e-9)
        assert np.array_equal(f.aabb, s.aabb)
        changes += s.clip_changed
    assert changes >= 5
    assert sum(f.clip_changed for f in fast) == changes


def test_clip_ends_on_the_clip_frame_clock():
    """A 20-frame clip at 30 fps hands over after 20/30 s; the overshoot carries into the next."""
    states = _play(1 / 30, 1.0, [1, 1, 1])
    clip_frames = [(s.clip, s.clip_frame) for s in states]
    assert clip_frames[0] == (0, 0)
    # idle has 24 frames: frame 24 at t = 0.8 s is the next clip's frame 0.
    assert clip_frames[23] == (0, 23) and clip_frames[24] == (1, 0)
    assert states[24].clip_changed and not states[23].clip_changed


def _max_step(states, rows) -> float:
    return max(float(np.max(np.linalg.norm(states[i].joints - states[i - 1].joints, axis=1)))
               for i in rows)


def test_blending_removes_joint_jumps_at_clip_changes():
    """With blending, joints at a clip change move little more than the motion itself does;
    without, the mismatched arm pose of the next clip shows as a jump."""
    script = [3, 1, 3, 1, 3]
    hard = _play(1 / 30, 4.0, script, blend=0.0)
    soft = _play(1 / 30, 4.0, script, blend=6.0)
    change = [i for i, s in enumerate(soft) if s.clip_changed and i > 0]
    assert len(change) >= 4
    steady = [i for i in range(1, len(soft)) if all(abs(i - c) > 8 for c in change)]
    natural = _max_step(soft, steady)
    # The arm (0.6 m) is off by 0.35 rad between clips: about 0.2 m.
    jump = _max_step(hard, change) - natural
    assert jump > 0.15
    around = [i + d for i in change for d in range(0, 8) if i + d < len(soft)]
    assert _max_step(soft, around) < natural + 0.35 * jump


def test_ground_pose_is_continuous_across_clip_changes():
    """The root's ground point moves by about one frame's travel at every clip change."""
    states = _play(1 / 30, 4.0, [1, 2, 1, 2])
    step = 1.2 / 30
    for a, b in zip(states, states[1:], strict=False):
        d = math.hypot(b.root[0] - a.root[0], b.root[2] - a.root[2])
        assert d <= step * 1.05 + 1e-9
        assert abs(b.root[3] - a.root[3]) < 0.05


@settings(max_examples=30)
@given(st.integers(0, 2**32 - 1))
def test_single_pose_kinematics_kernel_matches_the_numpy_oracle(seed):
    """The compiled one-pose FK gives the positions of ``forward_kinematics``."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 30))
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, n)], dtype=np.int64)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    t = rng.normal(size=(n, 3))
    want, _ = forward_kinematics(parents, q[None], t[None])
    assert np.allclose(pose_positions(parents, q, t), want[0], atol=1e-12)


def test_drawn_pose_interpolates_between_clip_frames():
    """At 60 fps, a half-frame instant shows the root halfway between two clip frames."""
    cs = toy_clipset()
    pb = Playback(cs)
    pb.start(1, np.zeros(3), 0.0, blend=False)
    pb.advance(2.0)
    a = pb.sample().ground.copy()
    pb.advance(1.0)
    b = pb.sample().ground.copy()
    pb.tau = 2.5
    mid = pb.sample()
    assert mid.frame == 2
    assert np.allclose(mid.ground, 0.5 * (a + b))


# -- the frame step ----------------------------------------------------------------------------


def test_step_hands_the_planner_the_world_command_and_budget():
    """Each frame's camera-space command reaches the planner as a world direction."""
    ctrl, planner = toy_controller([1])
    # The toy scene has no cameras: one default camera looking toward +Z, so "up" is +Z and
    # "right" is -X (right-handed, +Y up: facing +Z, +X is on the left).
    ctrl.step(np.array([0.0, 1.0]), TestBudget(7), 1 / 30)
    ctrl.step(np.array([1.0, 0.0]), TestBudget(8), 1 / 30)
    ctrl.step(np.zeros(2), TestBudget(9), 1 / 30)
    assert np.allclose(planner.commands[0], [0, 1])
    assert np.allclose(planner.commands[1], [-1, 0])
    assert not planner.commands[2].any()
    assert planner.budgets == [TestBudget(7), TestBudget(8), TestBudget(9)]


def test_first_frame_shows_the_start_pose():
    """Frame 0 is the start pose at t = 0 with the start (idle) clip on."""
    ctrl, _ = toy_controller([1])
    s = ctrl.step(np.zeros(2), TestBudget(0), 1 / 30)
    assert s.frame == 0 and s.t == 0.0 and s.clip_name == "idle"
    assert np.allclose(s.root[[0, 2, 3]], [1.0, 2.0, 0.3])
    assert s.aabb[0] < 1.0 < s.aabb[3] and s.aabb[2] < 2.0 < s.aabb[5]


class _HoldingPlanner(ScriptedPlanner):
    def __init__(self, clipset, holds: int) -> None:
        super().__init__(clipset, [1])
        self.holds = holds

    def select_next(self, force_clip=None):
        if self.holds > 0:
            self.holds -= 1
            return Selection(self.root_clip, self.root_pose, SelectStatus.HOLD, 0)
        sel = super().select_next(force_clip)
        return Selection(sel.clip, sel.pose, SelectStatus.FALLBACK, 0)


def test_hold_freezes_the_last_frame_and_asks_again_each_frame():
    """On HOLD the avatar stays on the last frame; the next answer starts a clip (a forced stop)."""
    cs = toy_clipset()
    planner = _HoldingPlanner(cs, holds=3)
    ctrl = Controller(SimpleNamespace(clipset=cs, blend_frames=None), toy_scene(), planner)
    states = [ctrl.step(np.zeros(2), TestBudget(0), 1 / 30) for _ in range(30)]
    held = [s for s in states if s.hold]
    assert len(held) == 3
    assert all(s.clip == 0 and s.clip_frame == 23 for s in held)
    assert all(np.array_equal(s.root, held[0].root) for s in held)
    after = states[states.index(held[-1]) + 1]
    assert after.clip_changed and after.forced_stop and not after.hold
    assert ctrl.forced_stops == 1 and ctrl.hold_frames == 3


def test_clip_path_forces_the_recorded_choices():
    """Path replay: the listed clips are forced at successive clip ends."""
    ctrl, planner = toy_controller([0])
    ctrl.clip_path.extend([2, 3])
    started = []
    for _ in range(100):
        started.extend(ctrl.step(np.zeros(2), TestBudget(0), 1 / 30).started)
    assert started[:3] == [2, 3, 0]


def test_switching_planners_keeps_the_clip_playing():
    """A new planner takes over from the clip now playing, at its start pose, with no jump."""
    ctrl, old = toy_controller([1])
    for _ in range(40):
        before = ctrl.step(np.zeros(2), TestBudget(0), 1 / 30)
    new = ScriptedPlanner(ctrl.clipset, [2])
    ctrl.set_planner(new)
    assert new.root_clip == ctrl.playback.clip and np.array_equal(new.root_pose, ctrl.playback.pose)
    after = ctrl.step(np.zeros(2), TestBudget(0), 1 / 30)
    assert np.linalg.norm(after.root[[0, 2]] - before.root[[0, 2]]) < 0.05
    started = []
    for _ in range(60):
        started.extend(ctrl.step(np.zeros(2), TestBudget(0), 1 / 30).started)
    assert started and started[0] == 2


def test_unplayable_start_is_an_input_error():
    """A start pose where no clip fits is a one-line InputError."""

    class Refusing(ScriptedPlanner):
        def reset(self, clip, pose):
            raise ValueError("collides")

    cs = toy_clipset()
    with pytest.raises(InputError, match="no clip can start"):
        Controller(SimpleNamespace(clipset=cs), toy_scene(), Refusing(cs, [0]))


class _ClockedSource:
    """A command source that notes when it is asked and costs ``cost_s`` on a fake clock."""

    def __init__(self, now: list[float], cost_s: float = 0.0) -> None:
        self.now, self.cost_s, self.asked = now, cost_s, []

    def command(self, t_s: float, controller: Controller) -> Command:
        self.asked.append(t_s)
        self.now[0] += self.cost_s
        return Command(np.array([0.0, 1.0]), ("up",))


def _goal_after(ctrl: Controller, calls: int) -> None:
    """Make the controller's scene report the goal from the ``calls``-th frame on."""
    seen = [0]

    def goal_reached(x: float, z: float) -> bool:
        seen[0] += 1
        return seen[0] >= calls

    ctrl.scene.goal_reached = goal_reached


def test_driver_fixed_step_reads_commands_at_k_steps_whatever_dt_says():
    """With a fixed step, frame k reads its command at k * step and the clock advances by the
    step, not by the dt the caller passes."""
    ctrl, _ = toy_controller([1])
    _goal_after(ctrl, 10**6)
    src = _ClockedSource([0.0])
    drv = FrameDriver(ctrl, lambda other: TestBudget(0), src, step_s=0.05)
    for dt in (0.3, 0.0, 0.01, 0.2):
        drv.tick(dt)
    assert src.asked == [0.0, 0.05, 0.1, 0.15000000000000002]
    assert ctrl.t == pytest.approx(0.15) and drv.frames == 4


def test_driver_variable_step_clamps_dt_and_starts_at_zero():
    """Without a fixed step the first frame shows t = 0, later frames advance by dt clamped
    to [0, max_dt_s], and the command is read at the new time."""
    ctrl, _ = toy_controller([1])
    _goal_after(ctrl, 10**6)
    src = _ClockedSource([0.0])
    drv = FrameDriver(ctrl, lambda other: TestBudget(0), src, max_dt_s=0.1)
    for dt in (0.5, 0.04, -1.0, 0.5):
        drv.tick(dt)
    assert src.asked == pytest.approx([0.0, 0.04, 0.04, 0.14])
    assert ctrl.t == pytest.approx(0.14)


def test_driver_budget_sees_the_callers_work_and_its_own():
    """The budget policy is handed the caller's other work plus the time the frame spent
    before growth (reading the command), measured on the driver's clock."""
    ctrl, planner = toy_controller([1])
    _goal_after(ctrl, 10**6)
    now = [10.0]
    seen: list[float] = []

    def policy(other_s: float) -> Deadline:
        seen.append(other_s)
        return Deadline(0.03 - other_s, clock=lambda: now[0])

    drv = FrameDriver(ctrl, policy, _ClockedSource(now, 0.004), step_s=1 / 30,
                      clock=lambda: now[0])
    drv.tick(1 / 30, other_work_s=0.01)
    assert seen == [pytest.approx(0.014)]
    assert planner.budgets[-1] == drv.last_budget
    drv_no_clock = FrameDriver(ctrl, policy, _ClockedSource(now, 0.004), step_s=1 / 30,
                               clock=None)
    drv_no_clock.tick(1 / 30, other_work_s=0.01)
    assert seen[-1] == 0.01


class _SlowChoicePlanner(ScriptedPlanner):
    """Choosing the next clip takes ``choose_s`` of the fake clock ``now``; ``chose[k]`` says
    whether the step of the ``k``-th growth chose one."""

    def __init__(self, clipset, now: list[float], choose_s: float) -> None:
        super().__init__(clipset, [1])
        self.now, self.choose_s = now, choose_s
        self.chose: list[bool] = []
        self._chose = False

    def select_next(self, force_clip=None):
        self.now[0] += self.choose_s
        self._chose = True
        return super().select_next(force_clip)

    def grow(self, budget):
        self.chose.append(self._chose)
        self._chose = False
        return super().grow(budget)


@pytest.mark.parametrize("choose_s, grown_s", [(0.012, 0.018), (0.05, 0.0)])
def test_a_deadline_counts_from_the_start_of_the_step(choose_s, grown_s):
    """The time a step spends choosing the next clip comes out of its deadline, so growth gets
    only what is left (none when the choice took longer than the whole deadline); a step that
    chooses nothing hands growth the deadline as it is."""
    cs = toy_clipset()
    now = [5.0]
    planner = _SlowChoicePlanner(cs, now, choose_s)
    ctrl = Controller(SimpleNamespace(clipset=cs, blend_frames=None), toy_scene(), planner)
    for _ in range(60):
        ctrl.step(np.zeros(2), Deadline(0.03, clock=lambda: now[0]), 1 / 30)
    given = [b.seconds for b in planner.budgets]
    changed = [g for g, c in zip(given, planner.chose, strict=True) if c]
    plain = [g for g, c in zip(given, planner.chose, strict=True) if not c]
    assert len(changed) >= 2 and plain
    assert changed == pytest.approx([grown_s] * len(changed))
    assert plain == pytest.approx([0.03] * len(plain))


def test_driver_records_from_where_recording_starts():
    """A recording counts frames and times from its first frame and keeps the keys and the
    camera the command was read in; stopping hands the records over and stops recording."""
    ctrl, _ = toy_controller([1])
    _goal_after(ctrl, 10**6)
    drv = FrameDriver(ctrl, lambda other: TestBudget(0), _ClockedSource([0.0]), step_s=0.1)
    for _ in range(3):
        drv.tick(0.1)
    assert not drv.recording
    drv.start_recording()
    drv.tick(0.1)
    drv.tick(0.1, Command(np.array([1.0, 0.0]), ("right",)))
    recs = drv.stop_recording()
    drv.tick(0.1)
    assert [(r.frame, r.keys, r.command) for r in recs] == [
        (0, ("up",), (0.0, 1.0)), (1, ("right",), (1.0, 0.0))]
    assert recs[0].t == 0.0 and recs[1].t == pytest.approx(0.1)
    assert not drv.recording and drv.stop_recording() == []


def test_driver_run_stops_after_the_first_frame_at_the_goal():
    """``run`` stops after the first frame at the goal (or runs on when told to), remembers
    when the goal was first reached and reports progress ending at (n, n)."""
    for stop, frames in ((True, 4), (False, 10)):
        ctrl, _ = toy_controller([1])
        _goal_after(ctrl, 4)
        calls: list[tuple[int, int]] = []
        drv = FrameDriver(ctrl, lambda other: TestBudget(0), _ClockedSource([0.0]),
                          step_s=0.1)
        ran = drv.run(10, stop_at_goal=stop, progress=lambda k, n, seen=calls: seen.append((k, n)))
        assert ran == frames
        assert drv.reached_t == pytest.approx(0.3) and drv.frames == frames
        assert calls[-1] == (10, 10) and len(drv.trajectory()["frame"]) == frames


def test_driver_without_a_command_or_source_refuses():
    """A frame with no command and no source to ask is a ValueError, as is run() without a
    fixed step."""
    ctrl, _ = toy_controller([1])
    drv = FrameDriver(ctrl, lambda other: TestBudget(0))
    with pytest.raises(ValueError, match="no command"):
        drv.tick(0.1)
    with pytest.raises(ValueError, match="fixed step"):
        drv.run(3)


# The core packages in ARCHITECTURE.md's order: each may import only those before it.
CORE_LAYERS = ("motion", "graph", "scene", "planner", "control")
NOT_IN_CORE = ("panda3d", "matplotlib", "motiontree.viewer", "motiontree.experiments",
               "motiontree.cli")


def _imported_modules(source: str, module: str) -> list[tuple[int, str]]:
    """``(line, absolute name)`` of every import statement in ``source``, the module named
    ``module`` (a package's ``__init__`` as ``pkg.__init__``; relative imports resolved;
    ``from m import n`` counts as ``m.n``), in line order."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            parts = module.split(".")
            base = ".".join(parts[: len(parts) - node.level]) if node.level else ""
            mod = ".".join(p for p in (base, node.module or "") if p)
            out.extend((node.lineno, f"{mod}.{a.name}") for a in node.names)
    return sorted(out)


def _layering_problems(source: str, module: str) -> list[str]:
    """What in ``source``, the core module named ``module``, breaks the layering rules."""
    layer = CORE_LAYERS.index(module.split(".")[1])
    above = [f"motiontree.{p}" for p in CORE_LAYERS[layer + 1 :]]
    bad = []
    for line, mod in _imported_modules(source, module):
        for banned in (*NOT_IN_CORE, *above):
            if mod == banned or mod.startswith(banned + "."):
                bad.append(f"line {line}: {mod}")
    return bad


def test_layering_checker_sees_upward_relative_and_display_imports():
    """The checker flags an upward import (absolute or relative), a display library and a
    lazy import inside a function, and accepts imports of lower layers."""
    src = ("import numpy as np\nfrom motiontree.motion import clip\nfrom .. import planner\n"
           "from motiontree.control.driver import FrameDriver\n"
           "def f():\n    import matplotlib.pyplot as plt\n")
    assert _layering_problems(src, "motiontree.scene.model") == [
        "line 3: motiontree.planner", "line 4: motiontree.control.driver.FrameDriver",
        "line 6: matplotlib.pyplot",
    ]


def test_core_packages_import_no_display_library_and_nothing_above_them():
    """motion, graph, scene, planner and control never import panda3d, matplotlib, the viewer,
    the experiments or the CLI, nor a core package above them (ARCHITECTURE.md's order); read
    from every module's import statements, lazy and TYPE_CHECKING ones included."""
    src = Path(__file__).resolve().parents[1] / "src" / "motiontree"
    problems, seen = [], 0
    for pkg in CORE_LAYERS:
        for f in sorted((src / pkg).rglob("*.py")):
            rel = f.relative_to(src.parent).with_suffix("")
            seen += 1
            problems += [f"{rel}: {p}" for p in _layering_problems(f.read_text(),
                                                                  ".".join(rel.parts))]
    assert seen > 30 and problems == []


def test_builtin_clip_changes_are_continuous_and_stay_in_the_checked_boxes():
    """Playing a tour of the built-in library at 30 fps: joints move no more per frame at clip
    changes than inside clips (plus 2 cm), and the drawn body stays inside the collision box
    of the clip frame shown (within 3 cm of its joint extent)."""
    from motiontree.graph import load_graph

    graph = load_graph("builtin:default")
    cs = graph.clipset
    tour = ["walk_start", "walk", "walk_left_30", "walk_right_90", "walk", "walk_stop",
            "crouch_down", "crouch_walk", "crouch_left", "crouch_idle", "stand_up",
            "turn_left_90", "step_back", "idle", "walk_start", "walk_stop"]
    planner = ScriptedPlanner(cs, [cs.index(n) for n in tour])
    ctrl = Controller(graph, toy_scene(), planner)
    frames = int(sum(cs.n_frames[cs.index(n)] for n in tour)) + 30
    states = [ctrl.step(np.zeros(2), TestBudget(0), 1 / 30) for _ in range(frames)]
    assert sum(s.clip_changed for s in states) == len(tour)
    joints = np.array([s.joints for s in states])
    step = np.linalg.norm(np.diff(joints, axis=0), axis=2).max(axis=1)
    at_change = np.array([states[i + 1].clip_changed for i in range(len(step))])
    assert step[at_change].max() <= step[~at_change].max() + 0.02
    m = cs.margin_xz
    worst = 0.0
    for s in states:
        lo, hi = s.aabb[[0, 2]] + m, s.aabb[[3, 5]] - m
        xz = s.joints[:, [0, 2]]
        worst = max(worst, float(np.max(np.maximum(lo - xz, xz - hi))))
    assert worst <= 0.03
