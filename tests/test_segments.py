"""Segments: clips cut at decision points, exits between clips, transitions baked in."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from motiontree.graph.builtin import segment_source
from motiontree.graph.model import to_local
from motiontree.graph.segments import (
    SegmentConfig,
    cut_points,
    segment_graph,
    shared_cuts,
    shared_prefixes,
)
from motiontree.motion.clip import pose_compose
from motiontree.motion.footlock import FOOTLOCK_DEFAULTS
from motiontree.motion.segment import (
    baked_transition,
    pose_inverse,
    relative_pose,
    root_relative,
    segment_clip,
)


@pytest.fixture(scope="module")
def graph():
    """The clip graph ``builtin:default-segments`` cuts (the default one and the late turns)."""
    return segment_source()


@pytest.fixture(scope="module")
def segmented(graph):
    return segment_graph(graph)


@given(st.integers(1, 400), st.integers(1, 40))
def test_cut_points_cover_the_clip_in_short_segments(n_frames, max_frames):
    """Cuts run from 0 to the clip's length, rise strictly and never exceed the maximum."""
    cuts = cut_points(n_frames, max_frames)
    assert cuts[0] == 0 and cuts[-1] == n_frames
    gaps = np.diff(cuts)
    assert np.all(gaps >= 1) and np.all(gaps <= max_frames)
    assert len(gaps) == math.ceil(n_frames / max_frames)


@given(st.lists(st.integers(2, 200), min_size=1, max_size=6), st.integers(1, 12),
       st.data())
def test_shared_cuts_follow_the_shorter_clip_over_a_shared_start(lengths, max_frames, data):
    """Whatever starts clips share, each clip's cuts run from 0 to its length in segments of
    at most ``max_frames``, rising strictly; over the frames a clip shares with a shorter one
    (the one sharing most), it is cut wherever that one is."""
    n = np.array(lengths, dtype=np.int64)
    pre = np.zeros((len(n), len(n)), dtype=np.int64)
    for a in range(len(n)):
        for b in range(a + 1, len(n)):
            pre[a, b] = pre[b, a] = data.draw(st.integers(0, int(min(n[a], n[b]))))
    cuts = shared_cuts(n, pre, max_frames)
    for c, cut in enumerate(cuts):
        assert cut[0] == 0 and cut[-1] == n[c]
        gaps = np.diff(cut)
        assert np.all(gaps >= 1) and np.all(gaps <= max_frames)
        shorter = [p for p in range(len(n)) if n[p] < n[c] or (n[p] == n[c] and p < c)]
        if not shorter:
            assert np.array_equal(cut, cut_points(int(n[c]), max_frames))
            continue
        p = max(shorter, key=lambda q: (pre[c, q], -q))
        d = min(int(pre[c, p]), int(n[c]) - 1)
        theirs = cut_points(int(n[p]), max_frames)
        assert np.isin(theirs[(theirs > 0) & (theirs <= d)], cut).all()


def test_turns_that_walk_first_are_cut_where_the_walk_is(graph, segmented):
    """The built-in turns walk as the walk does until they turn; each is cut at the walk's
    cuts up to its start, so a walk may leave for it at every decision point before then:
    the two-cycle ``late_*_90`` is entered from the walk as late as frame 22."""
    cs = graph.clipset
    names = list(cs.names)
    pre = shared_prefixes(list(cs.clips))
    walk = names.index("walk")
    walk_cuts = cut_points(int(cs.n_frames[walk]), 6)
    for side in ("left", "right"):
        for kind, frames in (("step", 10), ("late", 24)):
            c = names.index(f"{kind}_{side}_90")
            assert pre[c, walk] >= frames, (kind, int(pre[c, walk]))
            np.testing.assert_array_equal(
                segmented.first_frame[segmented.source_clip == c][:4], walk_cuts[:4])
    seg_names = list(segmented.graph.clipset.names)
    walk16 = seg_names.index("walk@16")
    succ = {seg_names[j] for j in segmented.graph.successors(walk16)}
    assert {"late_left_90@22<walk@22", "late_right_90@22<walk@22"} <= succ


def test_clips_share_a_start_only_while_every_joint_agrees(graph):
    """``shared_prefixes`` is symmetric, 0 on the diagonal, and counts a clip against a copy
    of itself cut short as sharing exactly that copy's frames."""
    from dataclasses import replace

    cs = graph.clipset
    walk = cs.clips[list(cs.names).index("walk")]
    bent = walk.positions.copy()
    bent[20:, 0, 0] += 0.01
    other = replace(walk, name="bent", positions=bent)
    pre = shared_prefixes([walk, other, cs.clips[0]])
    assert np.array_equal(pre, pre.T) and np.all(np.diag(pre) == 0)
    assert pre[0, 1] == 20 and pre[0, 2] == 0


@given(st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-7, 7)))
def test_pose_inverse_undoes_a_pose(pose):
    """Composing a pose with its inverse lands on the origin facing +Z."""
    p = np.array(pose)
    np.testing.assert_allclose(pose_compose(p, pose_inverse(p)), 0.0, atol=1e-9)
    q = np.array([1.0, -2.0, 0.3])
    np.testing.assert_allclose(pose_compose(p, relative_pose(p, q)), q, atol=1e-9)


def test_segment_holds_the_clips_frames_in_its_own_start_frame(graph):
    """A segment's joints are the clip's frames seen from the segment's first root pose, and
    its end pose is where the clip's root is at the segment's stop frame."""
    clip = graph.clipset.clips[graph.names.index("walk_left_90")]
    f0, f1 = 12, 18
    seg = segment_clip(clip, f0, f1, "part")
    base = clip.root_track[f0]
    want = to_local(clip.positions[f0:f1].astype(np.float64), base)
    np.testing.assert_allclose(seg.positions, want, atol=2e-6)
    np.testing.assert_allclose(seg.root_track, relative_pose(base, clip.root_track[f0:f1]),
                               atol=1e-9)
    np.testing.assert_allclose(seg.end_pose, relative_pose(base, clip.root_track[f1]), atol=1e-9)
    tail = clip.n_frames - 6
    last = segment_clip(clip, tail, clip.n_frames, "tail")
    np.testing.assert_allclose(
        last.end_pose, relative_pose(clip.root_track[tail], clip.end_pose), atol=1e-9
    )


def test_segment_rejects_empty_and_outside_ranges(graph):
    clip = graph.clipset.clips[0]
    for f0, f1 in ((3, 3), (-1, 4), (0, clip.n_frames + 1)):
        with pytest.raises(ValueError, match="segment"):
            segment_clip(clip, f0, f1, "x")


def test_chained_segments_replay_the_clip(graph, segmented):
    """Playing one clip's regular segments one after another, each placed at the end pose of
    the one before, puts every joint where the whole clip has it."""
    cs = segmented.graph.clipset
    for name in ("walk_left_90", "crouch_walk", "turn_right_90"):
        c = graph.names.index(name)
        clip = graph.clipset.clips[c]
        segs = np.flatnonzero((segmented.source_clip == c) & ~segmented.transition)
        pose = np.zeros(3)
        for s in segs:
            seg = cs.clips[s]
            f0 = int(segmented.first_frame[s])
            world = to_local(seg.positions.astype(np.float64), pose_inverse(pose))
            np.testing.assert_allclose(world, clip.positions[f0 : f0 + seg.n_frames], atol=1e-5)
            pose = pose_compose(pose, seg.end_pose)
        np.testing.assert_allclose(pose, clip.end_pose, atol=1e-6)


def test_decision_points_lie_at_most_a_quarter_second_apart(segmented):
    """Every segment, transition segments included, lasts at most 0.25 s and at least 0.1 s
    unless its clip is shorter."""
    assert segmented.max_gap_s <= 0.25 + 1e-9
    n = segmented.graph.clipset.n_frames
    assert n.min() >= 3


def test_segmented_graph_keeps_the_source_graph_and_adds_exits(graph, segmented):
    """Continuation edges join a clip's consecutive segments, every source edge survives as a
    clip-end edge, exits leave clips at inner decision points, and the graph stays strongly
    connected."""
    g = segmented.graph
    assert g.is_strongly_connected()
    counts = segmented.counts()
    assert counts["exit_edges"] > 0 and counts["transition_segments"] > 0
    src = segmented.source_clip
    pairs = set()
    for (a, b), kind in zip(g.edges(), segmented.kind, strict=True):
        if kind == "continue":
            assert src[a] == src[b] and segmented.stop_frame[a] == segmented.first_frame[b]
        elif kind == "clip_end":
            assert segmented.stop_frame[a] == graph.clipset.n_frames[src[a]]
            assert segmented.first_frame[b] == 0
            pairs.add((int(src[a]), int(src[b])))
        else:
            assert segmented.transition[b]
            assert 0 < segmented.stop_frame[a] < graph.clipset.n_frames[src[a]]
    assert pairs == {tuple(map(int, e)) for e in graph.edges()}


def test_exits_join_matching_poses(graph, segmented):
    """An exit's pose distance is within the threshold and the first shown frame of the
    transition is closer to the pose left than the unblended target frame is."""
    cfg = segmented.config
    exits = [i for i, k in enumerate(segmented.kind) if k == "exit"]
    assert np.all(segmented.cost[exits] <= cfg.exit_threshold_m)
    e = segmented.graph.edges()
    cs = segmented.graph.clipset
    worst = 0.0
    checked = 0
    for i in exits[:: max(1, len(exits) // 40)]:
        a, b = e[i]
        src_clip = graph.clipset.clips[segmented.source_clip[a]]
        left = src_clip.positions[segmented.stop_frame[a]].astype(np.float64)
        left = to_local(left, src_clip.root_track[segmented.stop_frame[a]])
        tgt_clip = graph.clipset.clips[segmented.source_clip[b]]
        g0 = int(segmented.first_frame[b])
        raw = to_local(tgt_clip.positions[g0].astype(np.float64), tgt_clip.root_track[g0])
        shown = cs.clips[b].positions[0].astype(np.float64)
        d_shown = np.linalg.norm(shown - left, axis=-1).mean()
        d_raw = np.linalg.norm(raw - left, axis=-1).mean()
        if d_raw > 1e-3:
            # The first frame keeps most of the offset (n >= 3 frames: at least 74 %).
            assert d_shown <= 0.6 * d_raw
            checked += 1
        worst = max(worst, d_shown)
    assert checked >= 10
    assert worst < cfg.exit_threshold_m


def test_baked_transition_fades_into_the_target_motion(graph):
    """A baked transition starts at the pose left and its offset falls frame by frame until,
    where the range ends, the avatar is on the target's own motion (the playback's
    inertialization, zero with zero rate at the blend's end)."""
    cs = graph.clipset
    a = cs.clips[graph.names.index("walk")]
    c = cs.clips[graph.names.index("walk_left_30")]
    t = baked_transition(a, 12, c, 10, 18, "t", footlock=None)
    plain = segment_clip(c, 10, 18, "p")
    np.testing.assert_allclose(t.end_pose, plain.end_pose, atol=1e-6)
    # Foot locking may move the root across the ground to meet a planted foot, never more
    # than its bound, and never turns it.
    locked = baked_transition(a, 12, c, 10, 18, "t")
    moved = np.hypot(*(locked.end_pose[:2] - plain.end_pose[:2]))
    assert moved <= FOOTLOCK_DEFAULTS.max_root_shift_m + 1e-9
    assert abs(locked.end_pose[2] - plain.end_pose[2]) < 1e-9
    gap = np.linalg.norm(t.positions - plain.positions, axis=-1).mean(axis=-1)  # (8,)
    assert gap[0] > 1e-3  # the two poses differ
    assert np.all(np.diff(gap) <= 1e-6)
    assert gap[-1] < 0.05 * gap[0]
    _, y_a = root_relative(a)
    _, y_t = root_relative(t)
    assert abs(y_t[0] - y_a[12]) < 1e-9  # frame 0 is the source's pose


def test_segment_config_that_cannot_cut_is_refused(graph):
    with pytest.raises(ValueError, match="cannot be cut"):
        segment_graph(graph, SegmentConfig(max_segment_s=0.01))
    with pytest.raises(ValueError, match="cannot be cut"):
        segment_graph(graph, SegmentConfig(max_segment_s=0.3, max_gap_s=0.2))


def test_a_graph_built_from_takes_segments_into_a_playable_graph(shared_data):
    """A graph built from CMU takes (every clip-end edge blended) cuts into segments whose
    decision points lie at most 0.25 s apart, with exits, strongly connected, and whose baked
    clip-end transitions end on the target's own frames."""
    from motiontree.graph.build import build_from_takes

    files = sorted((shared_data / "cmu_bvh").glob("16_*_snu30.bvh"))[:5]
    source = build_from_takes(files).graph
    seg = segment_graph(source)
    assert seg.graph.is_strongly_connected()
    assert seg.max_gap_s <= 0.25 + 1e-9
    counts = seg.counts()
    assert counts["exit_edges"] > 0 and counts["clip_end_edges"] > 0
    cs = seg.graph.clipset
    for i in np.flatnonzero(seg.transition)[:20]:
        target = source.clipset.clips[seg.source_clip[i]]
        f0, f1 = int(seg.first_frame[i]), int(seg.stop_frame[i])
        plain = segment_clip(target, f0, f1, "p", margins=None)
        # The offset is gone one frame after the range; in its last frame at most a few
        # millimetres are left, and the root may turn a hair off the target's. Foot locking
        # may have shifted the root across the ground: compare poses about the root.
        def about_root(clip):
            p = clip.positions[-1].astype(np.float64)
            return p - [clip.root_track[-1, 0], 0.0, clip.root_track[-1, 1]]

        gap = np.linalg.norm(about_root(cs.clips[i]) - about_root(plain), axis=-1).mean()
        assert gap < 5e-3


def test_the_avatar_shows_the_frames_the_collision_test_checks(segmented):
    """Driving the frame loop on a segmented graph, every drawn pose is a frame of the segment
    playing, placed where the planner placed it: no blend is added at run time, so the boxes
    the planner tested are the boxes of what is shown."""
    from motiontree.control import Controller
    from motiontree.motion.clip import to_world
    from motiontree.planner import Planner, TestBudget
    from motiontree.scene import load_scene
    from motiontree.scene.collision import CollisionWorld

    scene = load_scene("builtin:open")
    g = segmented.graph
    planner = Planner(g, CollisionWorld(scene.boxes, scene.bounds))
    ctrl = Controller(g, scene, planner)
    cs = g.clipset
    changes = 0
    for k in range(150):
        cmd = np.array([1.0, 0.0]) if k < 60 else np.array([0.0, 1.0])
        st = ctrl.step(cmd, TestBudget(200), 1.0 / 30.0)
        changes += int(st.clip_changed)
        pb = ctrl.playback
        want = to_world(cs.clips[st.clip].positions[st.clip_frame].astype(np.float64), pb.pose)
        np.testing.assert_allclose(st.joints, want, atol=1e-5)
    assert changes >= 20  # it went through many segments, exits and clip ends included


def test_segmented_built_in_graphs_load_by_name(segmented):
    """``builtin:default-segments`` is the default graph with the late turns in segments,
    under its own name."""
    from motiontree.graph import load_graph

    g = load_graph("builtin:default-segments")
    assert g.source == "builtin:default-segments" and g.baked
    assert g.names == segmented.graph.names
    np.testing.assert_array_equal(g.succ, segmented.graph.succ)


def test_no_exit_of_the_builtin_segments_slides_a_planted_foot_over_the_limit(graph, segmented):
    """Every exit's baked transition, with the frame after it, moves a planted foot joint at
    most ``max_slide_m`` (foot locking first, and exits that still slide are left out)."""
    from motiontree.graph.segments import planted_heights, transition_slide

    feet, contact_y = planted_heights(graph.clipset)
    cs = segmented.graph.clipset
    slides = [
        transition_slide(
            cs.clips[i], graph.clipset.clips[segmented.source_clip[i]],
            int(segmented.stop_frame[i]), feet, contact_y,
        )
        for i in np.flatnonzero(segmented.transition)
    ]
    assert len(slides) > 100
    assert max(slides) <= segmented.config.max_slide_m + 1e-12
