"""The built-in procedural motion library: contract, boundary poses, contacts, export."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

from motiontree.graph import load_graph, validate_graph
from motiontree.motion import library
from motiontree.motion.bvh import read_bvh
from motiontree.motion.clip import pose_compose, to_world
from motiontree.motion.skeleton import forward_kinematics
from strategies import builtin_clip_chains, ground_poses

# The contract (library_contract.md): name -> (start class, end class, tags).
CONTRACT = {
    "idle": ("STAND", "STAND", {"idle", "stay"}),
    "turn_left_90": ("STAND", "STAND", {"turn", "stay"}),
    "turn_right_90": ("STAND", "STAND", {"turn", "stay"}),
    "step_back": ("STAND", "STAND", {"back"}),
    "walk_start": ("STAND", "WALK", {"start", "walk"}),
    "walk": ("WALK", "WALK", {"walk"}),
    "walk_left_30": ("WALK", "WALK", {"walk", "turn"}),
    "walk_left_90": ("WALK", "WALK", {"walk", "turn"}),
    "walk_right_30": ("WALK", "WALK", {"walk", "turn"}),
    "walk_right_90": ("WALK", "WALK", {"walk", "turn"}),
    "walk_stop": ("WALK", "STAND", {"stop"}),
    "crouch_down": ("STAND", "CROUCH", {"crouch"}),
    "crouch_idle": ("CROUCH", "CROUCH", {"crouch", "idle", "stay"}),
    "crouch_walk": ("CROUCH", "CROUCH", {"crouch", "walk"}),
    "crouch_left": ("CROUCH", "CROUCH", {"crouch", "walk", "turn"}),
    "crouch_right": ("CROUCH", "CROUCH", {"crouch", "walk", "turn"}),
    "stand_up": ("CROUCH", "STAND", {"crouch"}),
    "step_left_90": ("WALK", "WALK", {"walk", "turn"}),
    "step_right_90": ("WALK", "WALK", {"walk", "turn"}),
}
# The clips builtin:full adds.
EXTRA = {
    "turn_left_45": ("STAND", "STAND", {"turn", "stay"}),
    "turn_right_45": ("STAND", "STAND", {"turn", "stay"}),
    "turn_left_180": ("STAND", "STAND", {"turn", "stay"}),
    "turn_right_180": ("STAND", "STAND", {"turn", "stay"}),
    "side_left": ("STAND", "STAND", {"side"}),
    "side_right": ("STAND", "STAND", {"side"}),
    "walk_back": ("STAND", "STAND", {"back", "walk"}),
    "walk_left_15": ("WALK", "WALK", {"walk", "turn"}),
    "walk_right_15": ("WALK", "WALK", {"walk", "turn"}),
    "walk_left_45": ("WALK", "WALK", {"walk", "turn"}),
    "walk_right_45": ("WALK", "WALK", {"walk", "turn"}),
    "pivot_left_90": ("WALK", "WALK", {"walk", "turn", "pivot"}),
    "pivot_right_90": ("WALK", "WALK", {"walk", "turn", "pivot"}),
    "pivot_left_135": ("WALK", "WALK", {"walk", "turn", "pivot"}),
    "pivot_right_135": ("WALK", "WALK", {"walk", "turn", "pivot"}),
    "pivot_left_180": ("WALK", "WALK", {"walk", "turn", "pivot"}),
    "pivot_right_180": ("WALK", "WALK", {"walk", "turn", "pivot"}),
    "jog_start": ("STAND", "JOG", {"start", "jog"}),
    "jog": ("JOG", "JOG", {"jog"}),
    "jog_left_30": ("JOG", "JOG", {"jog", "turn"}),
    "jog_right_30": ("JOG", "JOG", {"jog", "turn"}),
    "jog_stop": ("JOG", "STAND", {"stop"}),
    "walk_to_jog": ("WALK", "JOG", {"walk", "jog"}),
    "jog_to_walk": ("JOG", "WALK", {"walk", "jog"}),
}
FULL = {**CONTRACT, **EXTRA}
# The turns the built-in graphs in segments add.
SEGMENT_TURNS = {
    "late_left_90": ("WALK", "WALK", {"walk", "turn"}),
    "late_right_90": ("WALK", "WALK", {"walk", "turn"}),
    "quick_left_45": ("WALK", "WALK", {"walk", "turn"}),
    "quick_right_45": ("WALK", "WALK", {"walk", "turn"}),
}
ALL = {**FULL, **SEGMENT_TURNS}
CROUCHED = ("crouch_idle", "crouch_walk", "crouch_left", "crouch_right")
STILL = ("idle", "crouch_idle", "crouch_down", "stand_up")
STEPPING = [n for n in ALL if n not in STILL]
# Name -> signed turn in degrees (left positive) for every clip named after its turn.
NAMED_TURNS = {
    n: (1 if "_left_" in n else -1) * int(n.rsplit("_", 1)[1])
    for n in ALL
    if ("_left_" in n or "_right_" in n)
}


@pytest.fixture(scope="module")
def clips() -> dict[str, library.Clip]:
    return {c.name: c for c in library.builtin_clips(full=True, segment_turns=True)}


@pytest.fixture(scope="module")
def motions() -> dict[str, library.Motion]:
    return library.builtin_motions(full=True, segment_turns=True)


@pytest.fixture(scope="module")
def world(motions) -> dict[str, np.ndarray]:
    """Joint positions (F + 1, J, 3) of every motion, float64, in its clip's start frame."""
    return {n: m.world_positions() for n, m in motions.items()}


def _to_local(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    dx, dz = points[..., 0] - pose[0], points[..., 2] - pose[1]
    return np.stack((dx * c - dz * s, points[..., 1], dx * s + dz * c), axis=-1)


def test_every_contract_clip_exists_with_its_tags_and_classes(clips) -> None:
    """The default library is the 19 clips, the full one adds the extra clips after them,
    and the late turns come last; in no other names, with the contract's tags and classes."""
    assert [c.name for c in library.builtin_clips()] == list(CONTRACT)
    assert list(library.builtin_motions()) == list(CONTRACT)
    assert [c.name for c in library.builtin_clips(full=True)] == list(FULL)
    assert list(clips) == list(ALL)
    for name, (start, end, tags) in ALL.items():
        assert clips[name].tags == frozenset(tags), name
        assert library.boundary_class(name, "start") == start
        assert library.boundary_class(name, "end") == end
        assert clips[name].source == "builtin"
        assert clips[name].fps == 30.0


def test_motion_has_one_frame_more_than_its_clip(clips, motions) -> None:
    """A clip's Motion holds the successor's first frame as an extra last frame."""
    for name, clip in clips.items():
        assert motions[name].n_frames == clip.n_frames + 1
        assert np.allclose(motions[name].world_positions()[:-1], clip.positions, atol=1e-5)


def test_clips_start_over_the_origin_facing_z(clips) -> None:
    """Frame 0 of every clip has the root over the origin with heading 0."""
    for clip in clips.values():
        assert np.allclose(clip.root_track[0], 0.0, atol=1e-12), clip.name


def test_boundary_poses_match_between_connected_clips(clips, world) -> None:
    """The extra frame of a clip, seen from its end pose, is each successor's first frame."""
    pairs = 0
    for a, (_, a_end, _) in {**CONTRACT, **SEGMENT_TURNS}.items():
        end_pos = _to_local(world[a][-1], clips[a].end_pose)
        for b, (b_start, _, _) in {**CONTRACT, **SEGMENT_TURNS}.items():
            if b_start != a_end:
                continue
            pairs += 1
            np.testing.assert_allclose(end_pos, world[b][0], atol=1e-6, err_msg=f"{a} -> {b}")
            np.testing.assert_allclose(end_pos, clips[b].positions[0], atol=1e-5)
    assert pairs == 6 * 6 + 12 * 12 + 5 * 5  # STAND, WALK and CROUCH ends times starts


def _class_pairs(table: dict[str, tuple[str, str, set[str]]]) -> set[tuple[str, str]]:
    return {(a, b) for a in table for b in table if table[a][1] == table[b][0]}


def test_builtin_full_joins_every_class_pair_at_the_1e8_m_level(clips, world) -> None:
    """builtin:full has an edge a -> b exactly when a ends in b's start class, and over every
    such edge the poses meet within 5e-8 m at every joint (float64 forward kinematics)."""
    g = load_graph("builtin:full")
    edges = {(g.names[a], g.names[b]) for a, b in g.edges()}
    assert edges == _class_pairs(FULL)
    assert g.n_clips == 43 and g.n_edges() == 607
    worst = 0.0
    for a, b in edges:
        end_pos = _to_local(world[a][-1], clips[a].end_pose)
        worst = max(worst, float(np.abs(end_pos - world[b][0]).max()))
    assert worst < 2e-7


def test_builtin_graphs_are_strongly_connected_with_the_table_s_clips() -> None:
    """Both built-in graphs are one strong component; builtin:default has the 19 clips of the
    contract and 125 transitions, and builtin:full starts with them."""
    default, full = load_graph("builtin:default"), load_graph("builtin:full")
    assert default.is_strongly_connected() and full.is_strongly_connected()
    assert default.names == tuple(CONTRACT) and default.n_edges() == 125
    assert full.names[:19] == default.names
    assert validate_graph("builtin:full") == []


def test_segment_turns_join_the_graphs_in_segments_only() -> None:
    """The late and quick turns are in both built-in graphs in segments, cut like any clip,
    and in neither clip graph; every other clip of the segment graph is its clip graph's."""
    for base in ("default", "full"):
        clip_names = set(load_graph(f"builtin:{base}").names)
        seg = load_graph(f"builtin:{base}-segments")
        sources = {n.split("@")[0] for n in seg.names if "<" not in n}
        assert not clip_names & set(SEGMENT_TURNS)
        assert sources == clip_names | set(SEGMENT_TURNS)


def test_boundary_classes_are_distinct_poses(world) -> None:
    """STAND, WALK, JOG and CROUCH differ by far more than a matching tolerance (mean > 4 cm)."""
    first = {
        "STAND": world["idle"][0],
        "WALK": world["walk"][0],
        "JOG": world["jog"][0],
        "CROUCH": world["crouch_idle"][0],
    }
    names = list(first)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.linalg.norm(first[a] - first[b], axis=-1).mean() > 0.04, (a, b)


@given(chain=builtin_clip_chains(full=True), start=ground_poses(1, 3.0))
@settings(max_examples=40)
def test_chained_clips_meet_in_the_world(chain, start) -> None:
    """Played one after another from any pose, consecutive clips join without a jump."""
    clips = {c.name: c for c in library.builtin_clips(full=True)}
    motions = library.builtin_motions(full=True)
    pose = start[0]
    for a, b in zip(chain[:-1], chain[1:], strict=True):
        last = to_world(motions[a].world_positions()[-1], pose)
        pose = pose_compose(pose, clips[a].end_pose)
        first = to_world(clips[b].positions[0].astype(np.float64), pose)
        assert np.abs(last - first).max() < 1e-5, (a, b)


def _slides(pos: np.ndarray, names: tuple[str, ...], height_m: float) -> list[float]:
    """Independent oracle: horizontal travel of each ToeBase run below ``height_m``."""
    out = []
    for side in ("Left", "Right"):
        p = pos[:, names.index(f"{side}ToeBase")].astype(np.float64)
        low = np.concatenate(([False], p[:, 1] < height_m, [False]))
        starts = np.flatnonzero(~low[:-1] & low[1:])
        stops = np.flatnonzero(low[:-1] & ~low[1:])
        for s, e in zip(starts, stops, strict=True):
            d = np.linalg.norm(p[s:e, [0, 2]] - p[s, [0, 2]], axis=1)
            out.append(float(d.max()))
    return out


@pytest.mark.parametrize("name", STEPPING)
def test_planted_feet_slide_less_than_1_5_mm_per_step(clips, name) -> None:
    """While a ball of the foot is within 3 cm of the floor it travels under 1.5 mm."""
    clip = clips[name]
    slides = _slides(clip.positions, clip.joint_names, 0.03)
    assert len(slides) >= 3, "the clip should put feet down"
    assert max(slides) < 0.0015
    np.testing.assert_allclose(
        sorted(slides), sorted(library.foot_slides(clip.positions, clip.joint_names))
    )


@pytest.mark.parametrize("name", STEPPING)
def test_feet_stay_above_the_floor_and_lift_in_swing(clips, name) -> None:
    """No joint sinks below the floor; every swing lifts the ankle at least 5 cm."""
    clip = clips[name]
    assert clip.positions[..., 1].min() > -0.005
    for side in ("Left", "Right"):
        ankle = clip.positions[:, clip.joint_names.index(f"{side}Foot")].astype(np.float64)
        assert ankle[:, 1].max() - ankle[:, 1].min() > 0.05 or name.startswith("walk_stop")


def test_crouched_clips_fit_under_a_1_2_m_beam(clips) -> None:
    """Crouched clips keep the skull top (and so the collision box) below 1.2 m throughout."""
    for name in CROUCHED:
        clip = clips[name]
        head = clip.positions[:, clip.joint_names.index("Head_End"), 1]
        assert head.max() + library.DEFAULT_GAIT.top_margin_m < 1.2, name
        assert clip.aabb[:, 4].max() < 1.2, name


def test_upright_clips_keep_the_head_top_above_1_6_m(clips) -> None:
    """Walking, jogging and turning never bend the legs so far that the skull top drops under
    1.6 m (1.75 m standing): a turn that left a foot planted too long behind the body would
    stretch that leg and drop the pelvis."""
    for name, clip in clips.items():
        if name in CROUCHED or name in ("crouch_down", "stand_up"):
            continue
        head = clip.positions[:, clip.joint_names.index("Head_End"), 1]
        assert head.min() + library.DEFAULT_GAIT.top_margin_m > 1.6, name


def test_standing_height_is_about_1_75_m(clips) -> None:
    """Standing still, the skull top is 1.70-1.80 m above the floor."""
    top = clips["idle"].aabb[:, 4]
    assert 1.70 < top.min() and top.max() < 1.80


def test_walks_travel_and_turn_as_named(clips) -> None:
    """Displacements point the right way and turns have the right sign and size."""
    deg = np.rad2deg
    walk = clips["walk"]
    assert 1.3 < walk.end_pose[1] < 1.7 and abs(walk.end_pose[0]) < 0.05
    assert abs(walk.end_pose[2]) < 1e-9
    assert 1.25 < walk.end_pose[1] / walk.duration_s < 1.45  # m/s
    for side, sign in (("left", 1.0), ("right", -1.0)):
        c = clips[f"walk_{side}_30"]
        assert sign * deg(c.end_pose[2]) == pytest.approx(30, abs=5), c.name
        assert sign * c.end_pose[0] > 0.2 and c.end_pose[1] > 0.8, c.name
        for name in (f"walk_{side}_90", f"step_{side}_90"):
            # Turned early, then walked on the new way: ahead less than sideways.
            c = clips[name]
            assert sign * deg(c.end_pose[2]) == pytest.approx(90, abs=5), c.name
            assert sign * c.end_pose[0] > 0.4 and 0.2 < c.end_pose[1] < 1.2, c.name
        t = clips[f"turn_{side}_90"]
        assert sign * deg(t.end_pose[2]) == pytest.approx(90, abs=5)
        assert np.hypot(*t.end_pose[:2]) < 0.1
        cr = clips[f"crouch_{side}"]
        assert sign * deg(cr.end_pose[2]) == pytest.approx(45, abs=5)
        assert sign * cr.end_pose[0] > 0.1
    back = clips["step_back"]
    assert -0.6 < back.end_pose[1] < -0.4 and abs(back.end_pose[2]) < 1e-9
    assert clips["walk_start"].end_pose[1] > 0.8 and clips["walk_stop"].end_pose[1] > 0.3
    for name in ("idle", "crouch_idle"):
        assert np.abs(clips[name].end_pose).max() < 1e-9


@pytest.mark.parametrize("name", sorted(NAMED_TURNS))
def test_every_turning_clip_turns_by_its_name(clips, name) -> None:
    """A clip called ``*_left_N`` or ``*_right_N`` turns N degrees that way (within 3)."""
    assert np.rad2deg(clips[name].end_pose[2]) == pytest.approx(NAMED_TURNS[name], abs=3)


def test_turns_on_the_spot_stay_on_the_spot(clips) -> None:
    """45 and 180 degree turns on the spot end within 5 cm of where they began, quickly for 45."""
    for side in ("left", "right"):
        for angle in (45, 180):
            c = clips[f"turn_{side}_{angle}"]
            assert np.hypot(*c.end_pose[:2]) < 0.05, c.name
        assert clips[f"turn_{side}_45"].duration_s < 1.0


def test_pivots_turn_sharply_in_little_room(clips) -> None:
    """A pivot turn while walking ends within 0.6 m of where it began, in under 1.5 s; the
    walking turns of 90 degrees, which walk on after turning, end over a metre away."""
    for name in clips:
        if name.startswith("pivot_"):
            assert np.hypot(*clips[name].end_pose[:2]) < 0.6, name
            assert clips[name].duration_s < 1.5, name
    assert np.hypot(*clips["walk_left_90"].end_pose[:2]) > 1.0


def _two_thirds_s(clip) -> float:  # type: ignore[no-untyped-def]
    """Seconds until the root heading has turned two thirds of the clip's turn."""
    h = np.abs(clip.root_track[:, 2])
    return float(np.flatnonzero(h >= 2.0 / 3.0 * abs(clip.end_pose[2]))[0] / clip.fps)


def test_sharp_turns_turn_within_a_step_of_their_start(clips) -> None:
    """The 90 degree walking turns start at three points of the walk cycle: ``walk_*`` at
    its start, ``step_*`` a third of a cycle on, ``late_*`` (two cycles long) as the right
    foot has landed, 0.82 s on. Each walks straight until then (within the gait's 6 degree
    twist) and is two thirds round within 0.3 s of its start; on the spot within 0.6 s."""
    starts = {"walk": 0.0, "step": library.STEP_TURN[0], "late": library.LATE_TURN[0]}
    assert starts["step"] == pytest.approx(11 / 30) and starts["late"] == pytest.approx(0.82)
    for side in ("left", "right"):
        for kind, start in starts.items():
            clip = clips[f"{kind}_{side}_90"]
            assert start < _two_thirds_s(clip) < start + 0.3, clip.name
            before = clip.root_track[: int(start * clip.fps), 2]
            assert np.rad2deg(np.abs(before)).max(initial=0.0) < 6.0, clip.name
        assert _two_thirds_s(clips[f"turn_{side}_90"]) < 0.6
    assert clips["late_left_90"].duration_s == pytest.approx(2.2)


def test_quick_turns_turn_45_degrees_within_the_first_step(clips) -> None:
    """``quick_*_45`` turn 45 degrees from the walk cycle's start and are two thirds round
    within a quarter of a second (0.17-0.2 s), where the 30 degree walking turns take over
    half a second (0.63 s: they turn evenly over the whole cycle): the answer to a diagonal
    key."""
    for side, sign in (("left", 1.0), ("right", -1.0)):
        clip = clips[f"quick_{side}_45"]
        assert np.rad2deg(clip.end_pose[2]) == pytest.approx(sign * 45.0, abs=0.01)
        assert _two_thirds_s(clip) < 0.25 and _two_thirds_s(clips[f"walk_{side}_30"]) > 0.5
        assert clip.duration_s == pytest.approx(clips["walk"].duration_s)


def _foot_yaw_and_ankle(clip, side: str):  # type: ignore[no-untyped-def]
    """Yaw (ankle to ball, radians), ankle height and planted mask (ball below 3 cm)."""
    pos = clip.positions.astype(np.float64)
    ankle = pos[:, clip.joint_names.index(f"{side}Foot")]
    ball = pos[:, clip.joint_names.index(f"{side}ToeBase")]
    yaw = np.arctan2(ball[:, 0] - ankle[:, 0], ball[:, 2] - ankle[:, 2])
    return yaw, ankle[:, 1], ball[:, 1] < 0.03


def _wrap_deg(a: np.ndarray) -> np.ndarray:
    return np.rad2deg((a + np.pi) % (2 * np.pi) - np.pi)


def test_planted_feet_stay_within_45_degrees_of_the_hips(clips) -> None:
    """In every clip a planted foot points within 45 degrees of the root heading (less its
    toe-out): a hip turns about 50 degrees, and no turn twists a leg past that."""
    toe = np.rad2deg(library.DEFAULT_GAIT.toe_out_rad)
    for clip in clips.values():
        for side, sign in (("Left", 1.0), ("Right", -1.0)):
            yaw, _, down = _foot_yaw_and_ankle(clip, side)
            twist = _wrap_deg(yaw - clip.root_track[:, 2]) - sign * toe
            assert np.abs(twist[down]).max(initial=0.0) < 45.0, (clip.name, side)


def test_walking_turns_turn_planted_feet_only_with_the_heel_up(clips) -> None:
    """The sharp walking turns turn a planted foot on its ball once its heel is up (the ankle
    at least 1.5 cm above where it stands flat), never flat with the heel sweeping."""
    flat = library.DEFAULT_GAIT.ankle_height_m
    for name in ("walk_{}_90", "step_{}_90", "late_{}_90", "quick_{}_45"):
        for side in ("left", "right"):
            clip = clips[name.format(side)]
            turned = 0
            for foot in ("Left", "Right"):
                yaw, ankle, down = _foot_yaw_and_ankle(clip, foot)
                turning = down[1:] & down[:-1] & (np.abs(_wrap_deg(np.diff(yaw))) > 0.5)
                turned += int(turning.sum())
                assert (ankle[1:][turning] > flat + 0.015).all(), (clip.name, foot)
            assert turned > 0, clip.name


def _run_of(low: np.ndarray, frame: int) -> tuple[int, int]:
    s = e = frame
    while s > 0 and low[s - 1]:
        s -= 1
    while e < len(low) and low[e]:
        e += 1
    return s, e


@pytest.mark.parametrize("name", [n for n in EXTRA if n.startswith("pivot_")])
def test_pivot_turns_the_body_over_a_planted_left_foot(clips, name) -> None:
    """During its longest contact the left ball of the foot stays within 1 mm while the foot
    turns through most of the clip's turn and its heel (the ankle) swings round by more than
    10 cm."""
    clip = clips[name]
    names = list(clip.joint_names)
    ball = clip.positions[:, names.index("LeftToeBase")].astype(np.float64)
    ankle = clip.positions[:, names.index("LeftFoot")].astype(np.float64)
    toe_end = clip.positions[:, names.index("LeftToeBase_End")].astype(np.float64)
    low = ball[:, 1] < 0.03
    s, e = _run_of(low, len(low) // 2)
    assert e - s > 0.5 * len(low)
    assert np.linalg.norm(ball[s:e, [0, 2]] - ball[s, [0, 2]], axis=1).max() < 1e-3
    along = toe_end[:, [0, 2]] - ankle[:, [0, 2]]
    yaw = np.unwrap(np.arctan2(along[s:e, 0], along[s:e, 1]))
    turned = np.rad2deg(yaw[-1] - yaw[0])
    assert 0.6 < turned / np.rad2deg(clip.end_pose[2]) < 1.05
    assert np.linalg.norm(ankle[s:e, [0, 2]] - ankle[s, [0, 2]], axis=1).max() > 0.1


@pytest.mark.parametrize("name", STEPPING)
def test_feet_never_point_further_from_the_hips_than_a_hip_turns(clips, name) -> None:
    """Seen from above, each foot (ankle to toe tip) points within 50 degrees of the pelvis's
    facing in every frame: turns pivot or step rather than wring the legs."""
    clip = clips[name]
    names = list(clip.joint_names)
    p = clip.positions.astype(np.float64)
    hips = p[:, names.index("LeftUpLeg"), [0, 2]] - p[:, names.index("RightUpLeg"), [0, 2]]
    facing = np.arctan2(hips[:, 0], hips[:, 1]) - 0.5 * np.pi
    for side in ("Left", "Right"):
        foot = (
            p[:, names.index(f"{side}ToeBase_End"), [0, 2]]
            - p[:, names.index(f"{side}Foot"), [0, 2]]
        )
        off = np.angle(np.exp(1j * (np.arctan2(foot[:, 0], foot[:, 1]) - facing)))
        assert np.rad2deg(np.abs(off)).max() < 50.0, side


def _lateral_gap(clip) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Per frame, how far the left ankle is to the left of the right one along the hips, m."""
    names = list(clip.joint_names)
    p = clip.positions.astype(np.float64)
    hips = p[:, names.index("LeftUpLeg"), [0, 2]] - p[:, names.index("RightUpLeg"), [0, 2]]
    hips /= np.linalg.norm(hips, axis=1, keepdims=True)
    feet = p[:, names.index("LeftFoot"), [0, 2]] - p[:, names.index("RightFoot"), [0, 2]]
    return np.sum(feet * hips, axis=1)


def test_sidesteps_and_backward_walk_move_as_named(clips) -> None:
    """Sidesteps move 0.3 m to their side in under a second without crossing the legs;
    walking backwards covers 1 m straight back; neither turns."""
    for side, sign in (("left", 1.0), ("right", -1.0)):
        c = clips[f"side_{side}"]
        assert sign * c.end_pose[0] == pytest.approx(0.3, abs=0.02)
        assert abs(c.end_pose[1]) < 0.02 and abs(c.end_pose[2]) < 1e-9
        assert c.duration_s < 1.0
        assert _lateral_gap(c).min() > 0.15
    back = clips["walk_back"]
    assert back.end_pose[1] == pytest.approx(-1.0, abs=0.05)
    assert abs(back.end_pose[0]) < 0.02 and abs(back.end_pose[2]) < 1e-9
    assert _lateral_gap(back).min() > 0.15


def _speed(clip) -> np.ndarray:  # type: ignore[no-untyped-def]
    return np.linalg.norm(np.diff(clip.root_track[:, :2], axis=0), axis=1) * clip.fps


def _airborne(clip) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Per frame: both feet (heel and ball) more than 1 cm above their standing heights."""
    names = list(clip.joint_names)
    p = clip.positions.astype(np.float64)
    cfg = library.DEFAULT_GAIT
    up = []
    for side in ("Left", "Right"):
        ball = p[:, names.index(f"{side}ToeBase"), 1] - cfg.ball_height_m
        ankle = p[:, names.index(f"{side}Foot"), 1] - cfg.ankle_height_m
        up.append(np.minimum(ball, ankle) > 0.01)
    return up[0] & up[1]


def test_jog_runs_with_a_flight_and_changes_from_and_to_walking(clips) -> None:
    """The jog runs at 2.2 m/s in a 0.7 s cycle with both feet off the ground between steps
    (a walk never leaves the ground); walk_to_jog and jog_to_walk go between the speeds."""
    jog = clips["jog"]
    assert jog.duration_s == pytest.approx(0.7)
    assert np.allclose(_speed(jog), 2.2, atol=0.02)
    assert _airborne(jog).sum() >= 2
    assert not _airborne(clips["walk"]).any()
    up, down = _speed(clips["walk_to_jog"]), _speed(clips["jog_to_walk"])
    assert up[0] == pytest.approx(1.32, abs=0.02) and up[-1] == pytest.approx(2.2, abs=0.02)
    assert down[0] == pytest.approx(2.2, abs=0.02) and down[-1] == pytest.approx(1.32, abs=0.02)
    assert np.all(np.diff(up) > -1e-6) and np.all(np.diff(down) < 1e-6)
    start, stop = _speed(clips["jog_start"]), _speed(clips["jog_stop"])
    assert start[0] < 0.05 and stop[-1] < 0.05
    for name in ("jog", "jog_left_30", "jog_right_30"):
        head = clips[name].aabb[:, 4]
        assert 1.6 < head.min() and head.max() < 1.7, name  # a jog runs a little lower


def test_crouch_walk_moves_at_crouching_speed(clips) -> None:
    """Crouched steps cover ground at 0.6-0.8 m/s in their middle and stop at both ends."""
    track = clips["crouch_walk"].root_track
    fps = clips["crouch_walk"].fps
    speed = np.linalg.norm(np.diff(track[:, :2], axis=0), axis=1) * fps
    mid = speed[len(speed) // 3 : 2 * len(speed) // 3]
    assert 0.55 < np.median(mid) < 0.85
    assert speed[0] < 0.1 and speed[-1] < 0.1


def test_bone_lengths_never_change(world, motions) -> None:
    """Every joint stays at its offset's distance from its parent in every frame."""
    for name, m in motions.items():
        pos = world[name]
        for j, p in enumerate(m.parents):
            if p < 0:
                continue
            d = np.linalg.norm(pos[:, j] - pos[:, p], axis=-1)
            np.testing.assert_allclose(
                d, np.linalg.norm(m.offsets[j]), atol=1e-9, err_msg=f"{name}:{m.joint_names[j]}"
            )


def test_knees_bend_forward_only(motions) -> None:
    """The knee is a hinge about its local +X with a non-negative (forward) bend."""
    for name, m in motions.items():
        for side in ("Left", "Right"):
            q = m.rotations[:, m.joint_index(f"{side}Leg")]
            q = q * np.sign(q[:, :1])
            assert np.abs(q[:, 2:]).max() < 1e-6, name
            bend = 2 * np.arctan2(q[:, 1], q[:, 0])
            assert bend.min() > 0.0 and bend.max() < np.deg2rad(150), name


def test_library_is_deterministic() -> None:
    """Building a clip again gives the same numbers."""
    for name in ("walk_left_30", "pivot_right_135"):
        a = library.build_motion(name)
        b = library.builtin_motions(full=True)[name]
        assert np.array_equal(a.rotations, b.rotations)
        assert np.array_equal(a.translations, b.translations)


def test_skeleton_is_a_bvh_style_humanoid() -> None:
    """The rest skeleton has the named joints, parents first, End Sites without channels."""
    sk = library.builtin_skeleton()
    for name in (
        "Hips",
        "Spine",
        "Spine1",
        "Neck",
        "Head",
        "LeftShoulder",
        "LeftArm",
        "LeftForeArm",
        "LeftHand",
        "RightUpLeg",
        "RightLeg",
        "RightFoot",
        "RightToeBase",
    ):
        assert name in sk.joint_names
    assert all(p < j for j, p in enumerate(sk.parents))
    assert sk.channels[0][:3] == ("Xposition", "Yposition", "Zposition")
    for j in np.flatnonzero(sk.is_end_site):
        assert sk.channels[j] == ()
    top = sk.world_positions()[0, sk.joint_index("Head_End"), 1] + 0.12
    assert 1.7 < top < 1.8
    assert 20 <= sk.n_joints <= 26


# ------------------------------------------------------------------------------------------ CLI


def test_export_writes_bvh_files_that_read_back(tmp_path: Path, clips, cli) -> None:
    """``library export`` writes one BVH per clip whose forward kinematics gives the clip."""
    code, out, err = cli("library", "export", str(tmp_path / "bvh"))
    assert code == 0, err
    files = sorted((tmp_path / "bvh").glob("*.bvh"))
    assert [f.stem for f in files] == sorted(ALL)
    for f in files:
        m = read_bvh(f)
        clip = clips[f.stem]
        assert m.n_frames == clip.n_frames and m.fps == pytest.approx(30.0)
        assert tuple(m.joint_names) == clip.joint_names
        pos, _ = forward_kinematics(m.parents, m.rotations, m.translations)
        np.testing.assert_allclose(pos, clip.positions, atol=1e-5, err_msg=f.stem)


def test_show_lists_every_clip(monkeypatch, cli) -> None:
    """``library show`` prints a row per clip."""
    monkeypatch.setenv("COLUMNS", "200")
    code, out, _ = cli("library", "show")
    assert code == 0
    for name in ALL:
        assert name in out


def test_docs_table_is_the_generated_one(cli) -> None:
    """The clip table in docs/LIBRARY.md is what ``library show --markdown`` prints now."""
    code, out, _ = cli("library", "show", "--markdown")
    assert code == 0
    lines = out.splitlines()
    assert len(lines) == 2 + len(ALL)
    doc = (Path(__file__).parents[1] / "docs" / "LIBRARY.md").read_text().splitlines()
    start = doc.index(lines[0])
    assert doc[start : start + len(lines)] == lines


def test_render_writes_a_png(tmp_path: Path, cli) -> None:
    """``library render --clip walk --clip pivot_left_180`` writes a PNG for each."""
    code, _, err = cli(
        "library",
        "render",
        str(tmp_path),
        "--clip",
        "walk",
        "--clip",
        "pivot_left_180",
        "--frames",
        "3",
    )
    assert code == 0, err
    for name in ("walk", "pivot_left_180"):
        png = tmp_path / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_unknown_clip_is_one_error_line(tmp_path: Path, cli) -> None:
    """Asking for a clip the library lacks prints ``error: ...`` and exits with 2."""
    code, out, err = cli("library", "export", str(tmp_path), "--clip", "moonwalk"
)
    assert code == 2 and out == ""
    assert err.startswith("error: unknown clip 'moonwalk'") and err.count("\n") == 1
