"""Inertialization (motiontree.motion.inertialize) and its use in playback."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from motiontree.motion.inertialize import (
    Inertializer,
    angular_velocity,
    quat_exp,
    quat_log,
    quintic_decay,
)
from motiontree.motion.quat import quat_mul, quat_normalize, quat_rotate

blend = st.floats(0.05, 1.0)
offsets = st.floats(-3.0, 3.0)
rates = st.floats(-30.0, 30.0)


@given(offsets, rates, blend)
def test_quintic_starts_at_the_offset_with_its_rate_when_the_rate_decays_it(x0, v0, t1):
    """At t = 0 the offset and (when it points toward zero) its rate are carried over; an
    offset rate pointing away from zero is held at zero (Bollo's rule)."""
    x, v = quintic_decay(x0, v0, t1, 0.0)
    assert math.isclose(float(x), x0, abs_tol=1e-12)
    if x0 * v0 <= 0.0 and abs(x0) > 1e-9:
        assert math.isclose(float(v), v0, abs_tol=1e-9)
    else:
        assert float(v) == 0.0 or math.isclose(float(v), 0.0, abs_tol=1e-9)


@given(offsets, rates, blend)
def test_quintic_decays_monotonically_to_zero_by_the_blend_time(x0, v0, t1):
    """|x(t)| never grows, never crosses zero, and is exactly zero from t1 on."""
    t = np.linspace(0.0, t1, 400)
    x = np.array([float(quintic_decay(x0, v0, t1, float(ti))[0]) for ti in t])
    assert np.all(x * x0 >= -1e-12)
    assert np.all(np.diff(np.abs(x)) <= 1e-9 * (1.0 + abs(x0)))
    assert float(quintic_decay(x0, v0, t1, t1)[0]) == 0.0
    assert float(quintic_decay(x0, v0, t1, 2.0 * t1)[0]) == 0.0


@given(offsets, rates, blend, st.floats(0.0, 1.0))
def test_quintic_rate_is_the_derivative_of_the_offset(x0, v0, t1, u):
    """The reported rate matches a central difference of the offset."""
    t = u * t1 * 0.98 + 1e-3
    h = 1e-6
    _, v = quintic_decay(x0, v0, t1, t)
    a, _ = quintic_decay(x0, v0, t1, t - h)
    b, _ = quintic_decay(x0, v0, t1, t + h)
    assert math.isclose(float(v), float(b - a) / (2 * h), abs_tol=1e-3 * (1 + abs(x0) + abs(v0)))


@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4))
def test_log_and_exp_are_inverse(q):
    """exp(log(q)) is q up to sign for unit quaternions."""
    qq = np.array(q)
    if np.linalg.norm(qq) < 1e-3:
        return
    qq = quat_normalize(qq)
    back = quat_exp(quat_log(qq))
    assert np.allclose(back, qq, atol=1e-9) or np.allclose(back, -qq, atol=1e-9)


def _random_rot(rng, n):
    return quat_normalize(rng.normal(size=(n, 4)))


@given(st.integers(0, 2**32 - 1), st.floats(0.1, 0.5), st.floats(0.0, 3.0))
def test_switch_is_continuous_in_pose_and_velocity(seed, blend_s, decay_rate):
    """Just after the switch, new motion + offset shows the old pose moved on by the old
    angular velocity (offsets whose rate points toward zero); the offsets reach zero by the
    blend time and their angles fall monotonically."""
    rng = np.random.default_rng(seed)
    n = 5
    dst = _random_rot(rng, n)
    x0 = rng.normal(size=(n, 3))
    x0 *= rng.uniform(0.0, 2.5, size=(n, 1)) / np.linalg.norm(x0, axis=1, keepdims=True)
    q_off = quat_exp(x0)
    src = quat_mul(q_off, dst)
    dst_w = rng.normal(scale=2.0, size=(n, 3))
    # the offset's own rate points straight back toward zero, so its axis stays put
    src_w = -decay_rate * x0 + quat_rotate(q_off, dst_w)
    ins = Inertializer.transition(src, src_w, dst, dst_w, 0.9, 0.2, 1.0, 0.1, blend_s)
    q0, y0 = ins.offset(0.0)
    assert np.allclose(np.abs(np.sum(quat_mul(q0, dst) * src, axis=1)), 1.0, atol=1e-9)
    assert math.isclose(y0 + 1.0, 0.9, abs_tol=1e-12)
    dt = 1e-7  # the quintic's a0 (up to 5e3 rad/s^2 here) adds a0 dt / 2 to the difference
    shown_next = quat_mul(ins.offset(dt)[0], quat_mul(quat_exp(dst_w * dt), dst))
    src_next = quat_mul(quat_exp(src_w * dt), src)
    assert np.allclose(angular_velocity(src, shown_next, dt),
                       angular_velocity(src, src_next, dt), atol=1e-3)
    q_end, y_end = ins.offset(blend_s)
    assert np.allclose(np.abs(q_end[:, 0]), 1.0) and y_end == 0.0
    angles = [np.linalg.norm(quat_log(ins.offset(t)[0]), axis=1)
              for t in np.linspace(0.0, blend_s, 50)]
    assert np.all(np.diff(np.array(angles), axis=0) <= 1e-9)


def test_height_offset_holds_rather_than_grows():
    """A height offset whose rate would first make it grow is held (Bollo's rule): the shown
    height moves at the new clip's rate; a decaying one carries the old rate."""
    one = quat_normalize(np.array([[1.0, 0.0, 0.0, 0.0]]))
    w = np.zeros((1, 3))
    dt = 1e-4
    grows = Inertializer.transition(one, w, one, w, 0.9, -0.2, 1.0, 0.1, 0.2)
    _, y1 = grows.offset(dt)
    assert abs((1.0 + 0.1 * dt + y1) - (0.9 + 0.1 * dt)) < 1e-6  # a0 dt^2 / 2 is 1e-7
    decays = Inertializer.transition(one, w, one, w, 0.9, 0.2, 1.0, 0.1, 0.2)
    _, y1 = decays.offset(dt)
    assert abs((1.0 + 0.1 * dt + y1) - (0.9 + 0.2 * dt)) < 1e-6
