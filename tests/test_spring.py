"""The critically damped springs and the desired trajectory (motiontree.motion.spring)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from motiontree.motion.spring import (
    desired_trajectory,
    halflife_to_damping,
    spring_damper_exact,
    velocity_spring_exact,
)

halflives = st.floats(0.02, 2.0)
steps = st.floats(1e-3, 0.2)
values = st.floats(-10.0, 10.0)


@given(values, values, values, halflives, steps, st.integers(1, 40))
def test_n_steps_of_dt_equal_one_step_of_n_dt(x, v, g, hl, dt, n):
    """The exact solution composes: stepping n times by dt lands where one n*dt step does."""
    xa, va = x, v
    for _ in range(n):
        xa, va = spring_damper_exact(xa, va, g, hl, dt)
    xb, vb = spring_damper_exact(x, v, g, hl, n * dt)
    scale = 1.0 + abs(x) + abs(v) + abs(g)
    assert math.isclose(float(xa), float(xb), abs_tol=1e-9 * scale)
    assert math.isclose(float(va), float(vb), abs_tol=1e-8 * scale)


@given(values, values, values, values, halflives, steps, st.integers(1, 40))
def test_velocity_spring_composes_too(x, v, a, vg, hl, dt, n):
    """The velocity spring with its integrated position composes over steps as well."""
    s = (x, v, a)
    for _ in range(n):
        s = velocity_spring_exact(*s, vg, hl, dt)
    one = velocity_spring_exact(x, v, a, vg, hl, n * dt)
    scale = 1.0 + abs(x) + abs(v) + abs(a) + abs(vg)
    for got, want in zip(s, one, strict=True):
        assert math.isclose(float(got), float(want), abs_tol=1e-7 * scale)


@given(values, values, halflives)
def test_a_spring_started_at_rest_never_overshoots(x, g, hl):
    """From rest the distance to the goal shrinks monotonically and keeps its sign."""
    t = np.linspace(0.0, 10.0 * hl, 200)
    xs = np.array([float(spring_damper_exact(x, 0.0, g, hl, float(ti))[0]) for ti in t])
    off = xs - g
    assert np.all(off * (x - g) >= -1e-12)
    assert np.all(np.diff(np.abs(off)) <= 1e-12)


@given(values, values, values, halflives, st.floats(0.0, 3.0))
def test_spring_follows_the_critically_damped_closed_form(x, v, g, hl, t):
    """x(t) = g + e^(-yt)(j0 + j1 t) with y = 2 ln 2 / halflife, and its derivative."""
    y = halflife_to_damping(hl) / 2.0
    j0, j1 = x - g, v + (x - g) * y
    xt, vt = spring_damper_exact(x, v, g, hl, t)
    assert math.isclose(float(xt), g + math.exp(-y * t) * (j0 + j1 * t), abs_tol=1e-9)
    assert math.isclose(float(vt), math.exp(-y * t) * (v - j1 * y * t), abs_tol=1e-9)


def test_spring_solves_its_differential_equation():
    """Small explicit steps of x'' = -2y x' - y^2 (x - g) track the closed form."""
    hl, g, x, v = 0.3, 1.0, -2.0, 3.0
    y = halflife_to_damping(hl) / 2.0
    dt = 1e-5
    for _ in range(int(0.5 / dt)):
        acc = -2.0 * y * v - y * y * (x - g)
        v += acc * dt
        x += v * dt
    want, _ = spring_damper_exact(-2.0, 3.0, g, hl, 0.5)
    assert abs(x - float(want)) < 1e-3


def test_half_life_closes_about_half_the_gap():
    """After one half-life from rest about half the distance is left: y t = 2 ln 2, so the
    closed form leaves e^(-2 ln 2)(1 + 2 ln 2) = 0.597 of it (the half-life is exact for the
    first-order factor e^(-y t) squared, approximate with the critically damped start)."""
    x, _ = spring_damper_exact(1.0, 0.0, 0.0, 0.5, 0.5)
    assert math.isclose(float(x), 0.25 * (1.0 + 2.0 * math.log(2.0)), rel_tol=1e-4)


def test_desired_trajectory_heads_along_the_command_at_the_goal_speed():
    """From rest, facing +Z, a command toward +X: the path bends toward +X, the facing turns to
    +pi/2 (heading toward +X), and far ahead the avatar moves at the goal speed."""
    pos, fac = desired_trajectory(np.zeros(2), np.zeros(2), 0.0, np.array([1.0, 0.0]), 1.2,
                                  times=(0.5, 1.0, 5.0, 6.0))
    assert np.all(np.diff(pos[:, 0]) > 0) and np.allclose(pos[:, 1], 0.0)
    assert np.all(np.diff(fac) > 0) and math.isclose(fac[-1], math.pi / 2, abs_tol=1e-3)
    assert math.isclose(pos[3, 0] - pos[2, 0], 1.2, rel_tol=1e-3)


def test_desired_trajectory_turns_the_short_way_and_rests_on_zero_command():
    """Facing just left of -Z, a command toward -Z turns by a few degrees, not a full circle;
    a zero command brings the avatar to rest without turning."""
    h = math.pi - 0.1
    _, fac = desired_trajectory(np.zeros(2), np.zeros(2), h, np.array([0.0, -1.0]), 1.0)
    assert np.all(np.abs(fac - h) < 0.11)
    pos, fac = desired_trajectory(np.array([1.0, 2.0]), np.array([0.0, 1.0]), 0.4,
                                  np.zeros(2), 1.0, times=(1.0, 5.0, 9.0))
    assert np.allclose(fac, 0.4)
    assert np.allclose(pos[1], pos[2], atol=1e-3) and pos[2, 1] > 2.0
