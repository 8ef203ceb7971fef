"""Roaming goals: a new random reachable goal whenever the avatar arrives (long runs, soaks).

Glossary:
- Axes: +Y up, ground y = 0, metres; goals are ``(x, z, radius_m)`` on the ground.
- Reachable: a navigation-grid cell (``motiontree.control.autopilot.NavGrid``) that is free
  with the autopilot's route inflation and 8-connected to the avatar's cell through free
  cells; the autopilot's A* finds a route to it.
- Arrival: the root inside the goal circle (rim included), as for a scene's own goal.
- Given up: a goal not reached within ``AutopilotConfig.roam_give_up_s`` seconds of being set;
  the next goal is drawn from where the avatar is.

Goals are drawn from their own generator, so a run with a test-count budget and a seed roams
through the same goals every time.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from motiontree.control.autopilot import Autopilot
from motiontree.control.config import AUTOPILOT_DEFAULTS, AutopilotConfig


class Roamer:
    """Keeps the autopilot walking: on arrival (or after giving up) it gets a new goal.

    ``autopilot``: the simulated player to retarget; ``radius_m``: every goal's radius;
    ``rng``: draws the goals. Call ``update`` once per frame.
    """

    def __init__(self, autopilot: Autopilot, radius_m: float, rng: np.random.Generator,
                 config: AutopilotConfig = AUTOPILOT_DEFAULTS) -> None:
        self.autopilot = autopilot
        self.radius_m = float(radius_m)
        self.rng = rng
        self.config = config
        grid = autopilot.grid
        free = grid.free(config.inflate_m)
        self._free = free
        self._labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
        self.goal = np.asarray(autopilot.goal, dtype=np.float64).copy()
        self.set_at = 0.0
        self.goals_set = 0  # the scene's own goal until ``new_goal`` is called
        self.reached = 0
        self.given_up = 0
        self._time_to_goal_sum = 0.0

    def _draw(self, x: float, z: float) -> tuple[float, float] | None:
        """A random reachable cell centre ``(x, z)`` at a roaming distance from ``(x, z)``."""
        grid = self.autopilot.grid
        here = grid.nearest_free(self._free, *grid.cell_of(x, z))
        if here is None:
            return None
        label = self._labels[here]
        cfg = self.config
        # Only the window of cells within the furthest roaming distance is searched.
        r = int(math.ceil(cfg.roam_max_m / grid.cell_m))
        i0, j0 = max(0, here[0] - r), max(0, here[1] - r)
        win = self._labels[i0 : here[0] + r + 1, j0 : here[1] + r + 1] == label
        idx = np.argwhere(win)
        if len(idx) == 0:
            return None
        ci = (idx[:, 0] + i0 + 0.5) * grid.cell_m + grid.origin[0]
        cj = (idx[:, 1] + j0 + 0.5) * grid.cell_m + grid.origin[1]
        d = np.hypot(ci - x, cj - z)
        ok = (d >= cfg.roam_min_m) & (d <= cfg.roam_max_m)
        pick = np.flatnonzero(ok) if ok.any() else np.flatnonzero(d == d.max())
        k = int(pick[int(self.rng.integers(len(pick)))])
        return float(ci[k]), float(cj[k])

    def new_goal(self, t: float, x: float, z: float) -> None:
        """Set a new goal drawn from ground point ``(x, z)`` at time ``t`` (seconds)."""
        drawn = self._draw(x, z)
        if drawn is None:  # nowhere free: keep the goal (the autopilot heads straight for it)
            drawn = (float(self.goal[0]), float(self.goal[1]))
        self.goal = np.array([drawn[0], drawn[1], self.radius_m], dtype=np.float64)
        self.autopilot.retarget(self.goal, (x, z))
        self.set_at = t
        self.goals_set += 1

    def update(self, t: float, x: float, z: float) -> bool:
        """After the frame at time ``t`` with the root at ``(x, z)``: True when it arrived at the
        goal (a new one is then set); a goal held too long is given up for a new one."""
        if math.hypot(x - self.goal[0], z - self.goal[1]) <= self.goal[2]:
            self.reached += 1
            self._time_to_goal_sum += t - self.set_at
            self.new_goal(t, x, z)
            return True
        if t - self.set_at > self.config.roam_give_up_s:
            self.given_up += 1
            self.new_goal(t, x, z)
        return False

    def describe(self) -> dict[str, float | int | None]:
        """Goals set, reached and given up, and the mean time to reach one (seconds)."""
        return {
            "goals_set": self.goals_set,
            "goals_reached": self.reached,
            "goals_given_up": self.given_up,
            "mean_time_to_goal_s": (self._time_to_goal_sum / self.reached if self.reached
                                    else None),
        }
