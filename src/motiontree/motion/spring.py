"""Critically damped springs and the desired trajectory a command asks for.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians. A ground vector is ``(x, z)``. Heading
  0 faces +Z, positive heading turns toward +X: the direction of heading ``h`` is
  ``(sin h, cos h)`` and the heading of a vector ``(x, z)`` is ``atan2(x, z)``.
- Half-life: the time, in seconds, in which the spring closes about half of the distance to
  its goal (Holden's parametrisation: damping ``d = 4 ln 2 / halflife``, ``y = d / 2``).
- Critically damped spring: ``x'' = -2 y x' - y^2 (x - g)``, with the exact solution for a
  constant goal ``g`` (D. Holden, "Spring-It-On: The Game Developer's Spring-Roll-Call", 2021,
  ``simple_spring_damper_exact``)::

      j0 = x0 - g,  j1 = v0 + j0 y
      x(t) = g + e^{-y t} (j0 + j1 t)
      v(t) = e^{-y t} (v0 - j1 y t)

  Started at rest (``v0 = 0``) the offset ``j0 e^{-y t} (1 + y t)`` keeps its sign: no
  overshoot.
- Velocity spring: the same spring on the velocity toward a goal velocity, with the position
  its exact integral (Holden's ``spring_character_update``, the trajectory prediction of his
  Motion-Matching demo)::

      j0 = v0 - vg,  j1 = a0 + j0 y
      x(t) = x0 + vg t + j0 / y + j1 / y^2 + e^{-y t} (-j1 / y^2 - (j0 + j1 t) / y)
      v(t) = vg + e^{-y t} (j0 + j1 t)
      a(t) = e^{-y t} (a0 - j1 y t)

- Desired trajectory: where the avatar would be, and which way it would face, at a few future
  times if it followed the command with these springs. Positions and facings are in the world
  frame (the caller moves them into whatever frame it compares in).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motiontree.motion.clip import ClipSet

_LN2 = math.log(2.0)
_EPS = 1e-5  # keeps the damping finite for a half-life of zero (an instant spring)


@dataclass(frozen=True)
class TrajectoryConfig:
    """Defaults of the desired trajectory."""

    # Half-life of the velocity spring (how fast the speed and direction follow a new command)
    # and of the facing spring, seconds (the values of Holden's demo).
    velocity_halflife_s: float = 0.27
    facing_halflife_s: float = 0.27
    # Sample times ahead of now, seconds: 10, 20 and 30 frames at 30 fps.
    times_s: tuple[float, ...] = (1.0 / 3.0, 2.0 / 3.0, 1.0)
    # A command shorter than this asks to come to rest (and keeps the facing).
    min_command: float = 1e-6


TRAJECTORY_DEFAULTS = TrajectoryConfig()


def halflife_to_damping(halflife_s: float) -> float:
    """Damping ``d = 4 ln 2 / halflife`` (1/s) of a critically damped spring."""
    return 4.0 * _LN2 / (halflife_s + _EPS)


def spring_damper_exact(
    x: np.ndarray | float,
    v: np.ndarray | float,
    goal: np.ndarray | float,
    halflife_s: float,
    dt_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity after ``dt_s`` seconds of the critically damped spring toward a
    constant ``goal`` (see the module glossary). Arrays broadcast; units are the caller's."""
    y = halflife_to_damping(halflife_s) / 2.0
    j0 = np.asarray(x, dtype=np.float64) - goal
    j1 = v + j0 * y
    e = math.exp(-y * dt_s)
    return e * (j0 + j1 * dt_s) + goal, e * (v - j1 * y * dt_s)


def velocity_spring_exact(
    x: np.ndarray | float,
    v: np.ndarray | float,
    a: np.ndarray | float,
    v_goal: np.ndarray | float,
    halflife_s: float,
    dt_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration after ``dt_s`` seconds when the velocity follows a
    critically damped spring toward a constant ``v_goal`` (see the module glossary)."""
    y = halflife_to_damping(halflife_s) / 2.0
    j0 = np.asarray(v, dtype=np.float64) - v_goal
    j1 = a + j0 * y
    e = math.exp(-y * dt_s)
    x1 = (
        e * (-j1 / (y * y) - (j0 + j1 * dt_s) / y)
        + j1 / (y * y) + j0 / y + v_goal * dt_s + x
    )
    return x1, e * (j0 + j1 * dt_s) + v_goal, e * (a - j1 * y * dt_s)


def full_speed(clipset: ClipSet) -> float:
    """The ground speed (m/s) of the fastest clip over its whole duration, 0.5 if nothing moves
    faster: the goal speed of a held key, as in a game (every controller asks for the same)."""
    metres = np.hypot(clipset.end_pose[:, 0], clipset.end_pose[:, 1])
    speed = metres * clipset.fps / clipset.n_frames
    top = float(speed.max()) if len(speed) else 0.0
    return top if top > 0.5 else 0.5


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Angles (radians) wrapped to ``[-pi, pi)``."""
    return (np.asarray(a, dtype=np.float64) + math.pi) % (2.0 * math.pi) - math.pi


def desired_trajectory(
    pos: np.ndarray,
    vel: np.ndarray,
    facing: float,
    command_world: np.ndarray,
    speed: float,
    halflives: tuple[float, float] = (
        TRAJECTORY_DEFAULTS.velocity_halflife_s,
        TRAJECTORY_DEFAULTS.facing_halflife_s,
    ),
    times: tuple[float, ...] | np.ndarray = TRAJECTORY_DEFAULTS.times_s,
    *,
    acc: np.ndarray | None = None,
    facing_rate: float = 0.0,
    min_command: float = TRAJECTORY_DEFAULTS.min_command,
) -> tuple[np.ndarray, np.ndarray]:
    """Future world positions ``(T, 2)`` (x, z, metres) and headings ``(T,)`` (radians) at
    ``times (T,)`` seconds ahead, if the avatar follows the command.

    ``pos (2,)`` metres and ``vel (2,)`` m/s now (world x, z); ``facing`` heading now, radians;
    ``command_world (2,)`` the command's world direction (only its direction counts; shorter
    than ``min_command`` means come to rest and keep facing); ``speed`` m/s the goal speed;
    ``halflives`` (velocity, facing) seconds. ``acc (2,)`` m/s^2 and ``facing_rate`` rad/s are
    the springs' current rates (zero unless the caller tracks them). Each sample is one exact
    step from now, so the result does not depend on how the times are spaced. The goal facing
    is the command's heading taken the short way round from ``facing``.
    """
    p0 = np.asarray(pos, dtype=np.float64).reshape(2)
    v0 = np.asarray(vel, dtype=np.float64).reshape(2)
    a0 = np.zeros(2) if acc is None else np.asarray(acc, dtype=np.float64).reshape(2)
    u = np.asarray(command_world, dtype=np.float64).reshape(2)
    n = math.hypot(float(u[0]), float(u[1]))
    if n < min_command:
        v_goal = np.zeros(2)
        h_goal = float(facing)
    else:
        v_goal = u * (speed / n)
        h_goal = float(facing) + float(wrap_angle(math.atan2(u[0], u[1]) - facing))
    # Every sample is one exact step from now (velocity_spring_exact and spring_damper_exact
    # written out for all times at once).
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    y = halflife_to_damping(halflives[0]) / 2.0
    j0 = v0 - v_goal
    j1 = a0 + j0 * y
    e = np.exp(-y * t)[:, None]
    tt = t[:, None]
    positions = (
        e * (-j1 / (y * y) - (j0 + j1 * tt) / y) + j1 / (y * y) + j0 / y + v_goal * tt + p0
    )
    yf = halflife_to_damping(halflives[1]) / 2.0
    f0 = float(facing) - h_goal
    f1 = facing_rate + f0 * yf
    facings = np.exp(-yf * t) * (f0 + f1 * t) + h_goal
    return positions, facings
