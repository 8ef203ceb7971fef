"""Foot locking: two-bone IK, contact detection and locked transitions (motion.footlock)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motiontree.motion import library
from motiontree.motion.footlock import (
    FOOTLOCK_DEFAULTS,
    foot_contacts,
    leg_chains,
    lock_feet,
    planted_travel,
    two_bone_ik,
)
from motiontree.motion.segment import baked_transition, baked_transition_frames
from motiontree.motion.skeleton import forward_kinematics

coord = st.floats(-1.0, 1.0, allow_nan=False)
vec = st.tuples(coord, coord, coord).map(np.array)


@st.composite
def chains(draw):
    """A hip, a bent knee and an ankle (bones 0.1-0.6 m), and a target point."""
    hip = draw(vec)
    l1 = draw(st.floats(0.1, 0.6))
    l2 = draw(st.floats(0.1, 0.6))
    d1 = draw(vec)
    d2 = draw(vec)
    if np.linalg.norm(d1) < 0.1 or np.linalg.norm(d2) < 0.1:
        d1, d2 = np.array([0.0, -1.0, 0.2]), np.array([0.1, -1.0, -0.3])
    knee = hip + l1 * d1 / np.linalg.norm(d1)
    ankle = knee + l2 * d2 / np.linalg.norm(d2)
    target = hip + draw(vec) * 1.2
    return hip, knee, ankle, target


def _bend_side(hip, knee, target):
    u = (target - hip) / np.linalg.norm(target - hip)
    b = knee - hip
    return b - np.dot(b, u) * u


@settings(max_examples=300, deadline=None)
@given(chains())
def test_two_bone_ik_keeps_bones_hits_reachable_targets_and_keeps_the_knee_side(chain):
    """Bone lengths are kept exactly, a reachable target is hit to 1e-6 m, one out of reach
    gives a straight leg pointing at it, and the knee stays on its side of the hip-target line,
    in the plane through hip, target and the old knee."""
    hip, knee, ankle, target = chain
    l1, l2 = np.linalg.norm(knee - hip), np.linalg.norm(ankle - knee)
    d = np.linalg.norm(target - hip)
    new_knee, new_ankle, thigh_turn, shin_turn = two_bone_ik(hip, knee, ankle, target)
    assert abs(np.linalg.norm(new_knee - hip) - l1) < 1e-9
    assert abs(np.linalg.norm(new_ankle - new_knee) - l2) < 1e-9
    if d < 1e-3:
        return
    u = (target - hip) / d
    if abs(l1 - l2) + 1e-6 < d < l1 + l2 - 1e-6:
        assert np.linalg.norm(new_ankle - target) < 1e-6
    elif d >= l1 + l2:
        assert np.allclose((new_knee - hip) / l1, u, atol=1e-6)
        assert np.allclose((new_ankle - hip) / (l1 + l2), u, atol=1e-6)
    old_side = _bend_side(hip, knee, target)
    if np.linalg.norm(old_side) > 1e-3:
        new_side = _bend_side(hip, new_knee, target)
        if np.linalg.norm(new_side) > 1e-6:
            cos = np.dot(old_side, new_side) / np.linalg.norm(old_side) / np.linalg.norm(new_side)
            assert cos > 1.0 - 1e-6  # same side and same plane: no flip
    # The rotations move the old bones onto the new ones.
    from motiontree.motion.quat import quat_rotate

    thigh = quat_rotate(thigh_turn, knee - hip)
    assert np.allclose(thigh, new_knee - hip, atol=1e-6)
    shin = quat_rotate(shin_turn, quat_rotate(thigh_turn, ankle - knee))
    assert np.allclose(shin, new_ankle - new_knee, atol=1e-6)


def test_two_bone_ik_bends_a_straight_leg_toward_the_pole():
    """A leg straight along the hip-target line bends toward the pole point."""
    hip = np.array([0.0, 1.0, 0.0])
    knee = np.array([0.0, 0.5, 0.0])
    ankle = np.array([0.0, 0.0, 0.0])
    target = np.array([0.0, 0.2, 0.0])
    new_knee, new_ankle, _, _ = two_bone_ik(hip, knee, ankle, target, pole=np.array([0, 0.5, 1.0]))
    assert new_knee[2] > 0.1
    assert np.linalg.norm(new_ankle - target) < 1e-9


@pytest.fixture(scope="module")
def walk():
    clips = {c.name: c for c in library.builtin_clips()}
    return clips


def test_legs_of_the_builtin_skeleton_are_hip_knee_ankle(walk):
    c = walk["walk"]
    legs = leg_chains(c.parents, c.positions)
    names = [[c.joint_names[j] for j in ch] for ch in legs.chains]
    assert names == [["LeftUpLeg", "LeftLeg", "LeftFoot"], ["RightUpLeg", "RightLeg", "RightFoot"]]
    assert [c.joint_names[j] for j in legs.feet[0]] == [
        "LeftFoot", "LeftToeBase", "LeftToeBase_End"
    ]


def test_contacts_of_a_walk_alternate_and_idle_stands_on_both_feet(walk):
    """Walking plants each foot part of the time, and at times only one; standing still
    plants both all the time."""
    c = walk["walk"]
    legs = leg_chains(c.parents, c.positions)
    con = foot_contacts(c.positions, legs, c.fps)
    assert 0.2 < con[:, 0].mean() < 0.9 and 0.2 < con[:, 1].mean() < 0.9
    assert np.any(con.sum(axis=1) == 1)
    idle = walk["idle"]
    assert foot_contacts(idle.positions, legs, idle.fps).all()


def test_hysteresis_keeps_a_contact_through_a_small_rise():
    """A foot that rises between the two height thresholds stays planted; one that starts
    there does not plant."""
    from motiontree.motion.footlock import Legs

    legs = Legs(np.array([[1, 2, 3]]), ((3,),))
    y = np.array([0.0, 0.0, 0.03, 0.03, 0.06, 0.03])
    pos = np.zeros((6, 4, 3))
    pos[:, 3, 1] = y
    con = foot_contacts(pos, legs, 30.0)[:, 0]
    assert con.tolist() == [True, True, True, True, False, False]


def _lock_case(walk, sf, tgt_name, f0, f1):
    a, b = walk["walk"], walk[tgt_name]
    return a, b, baked_transition_frames(a, sf, b, f0, f1, None)


@pytest.mark.parametrize("sf,target,f0,f1", [(12, "walk_left_30", 10, 18), (5, "walk", 2, 9)])
def test_locked_feet_do_not_move_and_bones_keep_their_lengths(walk, sf, target, f0, f1):
    """While a foot is locked its lowest joint keeps its ground position; every bone keeps
    its length; frame 0 (the pose left) and the frame after are not changed."""
    a, b, (rot, trans) = _lock_case(walk, sf, target, f0, f1)
    legs = leg_chains(b.parents, b.positions)
    n = rot.shape[0] - 1
    contact = np.zeros((n + 1, legs.n_legs), dtype=bool)
    contact[: n - 3, 0] = True  # the left foot planted for the first frames
    cfg = FOOTLOCK_DEFAULTS
    new_rot, new_trans, shift = lock_feet(b.parents, rot, trans, legs, contact, b.fps, cfg)
    before, _ = forward_kinematics(b.parents, rot, trans)
    after, _ = forward_kinematics(b.parents, new_rot, new_trans)
    np.testing.assert_allclose(after[0], before[0], atol=1e-9)
    np.testing.assert_allclose(after[n], before[n] + [shift[n, 0], 0, shift[n, 1]], atol=1e-9)
    assert np.all(shift[-1] == 0.0)  # the lock ends before the window: no root shift
    foot = list(legs.feet[0])
    for k in range(1, n - 3):
        low = foot[int(np.argmin(after[k, foot, 1]))]
        low_prev = foot[int(np.argmin(after[k - 1, foot, 1]))]
        if low == low_prev:
            assert np.linalg.norm(after[k, low, [0, 2]] - after[k - 1, low, [0, 2]]) < 1e-6
    for j, p in enumerate(b.parents):
        if p >= 0:
            lb = np.linalg.norm(before[:, j] - before[:, p], axis=-1)
            la = np.linalg.norm(after[:, j] - after[:, p], axis=-1)
            np.testing.assert_allclose(la, lb, atol=1e-9)
    # Knees bend forward as before (no flip): the knee stays in front of the hip-ankle line.
    h, kn, an = legs.chains[0]
    for pos in (before, after):
        fwd = np.cross(pos[:, an] - pos[:, h], [1.0, 0.0, 0.0])
        assert np.all(np.sum((pos[:, kn] - pos[:, h]) * fwd, axis=-1) * np.sign(
            np.sum((before[:, kn] - before[:, h]) * fwd, axis=-1)) >= -1e-9)


def test_a_foot_planted_past_the_window_moves_the_root_instead(walk):
    """A foot planted through the window's end is met by a root shift, so it does not slide
    at the end of the transition; the shift is zero at frame 0 and bounded."""
    a, b = walk["walk"], walk["walk_left_30"]
    legs = leg_chains(b.parents, b.positions)
    con = foot_contacts(b.positions, legs, b.fps)
    n = 6
    f0, leg = next(
        (f, g) for f in range(b.n_frames - n) for g in range(2) if con[f : f + n + 1, g].all()
    )
    rot, trans = baked_transition_frames(a, f0 + 3, b, f0, f0 + n, None)
    contact = np.zeros((n + 1, legs.n_legs), dtype=bool)
    contact[:, leg] = True
    new_rot, new_trans, shift = lock_feet(b.parents, rot, trans, legs, contact, b.fps)
    assert np.all(shift[0] == 0.0)
    assert 0.0 < np.hypot(*shift[n]) <= FOOTLOCK_DEFAULTS.max_root_shift_m + 1e-12
    after, _ = forward_kinematics(b.parents, new_rot, new_trans)
    plain, _ = forward_kinematics(b.parents, rot, trans)
    foot = np.array(legs.feet[leg])
    high = np.full(len(foot), 1.0)
    assert planted_travel(after, foot, high) < 0.5 * planted_travel(plain, foot, high)


def test_baked_transitions_slide_less_with_foot_locking(walk):
    """Over exits of the built-in walks, foot locking lowers the planted feet's travel."""
    a = walk["walk"]
    feet = np.array([a.joint_names.index(n) for n in ("LeftToeBase", "RightToeBase")])
    h = np.full(2, 0.035)
    plain, locked = [], []
    for tgt in ("walk_left_30", "walk_right_30", "walk_left_90"):
        b = walk[tgt]
        for sf, f0 in ((6, 6), (12, 10), (20, 18)):
            for fl, out in ((None, plain), (FOOTLOCK_DEFAULTS, locked)):
                t = baked_transition(a, sf, b, f0, f0 + 6, "t", footlock=fl)
                out.append(planted_travel(t.positions.astype(np.float64), feet, h))
    assert np.sum(locked) < 0.7 * np.sum(plain)
