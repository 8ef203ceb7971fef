"""Planner defaults, all in one frozen dataclass.

Glossary:
- ``g(alpha) = lo + (hi - lo) * ((1 + cos alpha) / 2) ** power``: the command-matching map
  from the angle ``alpha`` (radians) between the world command and a node's accumulated
  displacement ``v_k`` to its base priority, strictly inside (0, 1) for 0 < lo < hi < 1.
- "stay" (zero command): the base priority is ``lo + (hi - lo) * exp(-(d / stay_scale_m) ** 2)``
  where ``d`` is how far the node's clip ends from where the root clip ends, so clips that
  stay put (idle, turning in place) are grown and chosen first.
- Progress: with a command, ``g(alpha)`` is multiplied by ``1 - w + w * q`` where ``q`` in
  [0, 1] is the node's own clip's speed along the command relative to a typical speed (the
  median ground speed of the clips that move), and ``w = progress_weight``.
  The angle of the accumulated ``v_k`` alone ranks a clip that stops as high as one that
  walks on once the root has moved along the command; ``progress_weight = 0`` gives the
  pure command matching of the paper.
- Selection: a child of the root is scored by ``sum_d depth_weight ** (d - 1) * p_d`` over
  the depths ``d`` of its subtree. With ``selection = "sum"`` ``p_d`` sums the path
  priorities of all its nodes at depth ``d`` (the paper's rule read literally); with "best"
  (the default) it is the best of them. A plain sum rewards a branch for having many
  middling futures (slow crouched steps, whose paths all point alike, outscored walking);
  the best path per depth rewards having a good future that lasts.
- Trajectory matching (strategy 5): the command asks for a desired root trajectory
  (``motion.spring.desired_trajectory``: a critically damped spring on velocity toward the
  command at ``speed_mps``, and on facing), anchored where the root clip ends. A node whose clip
  ends ``T`` seconds after that, at ground position ``p`` facing ``h``, has the error
  ``e = (2 (sqrt(1 + |p - d(T)|^2 / trajectory_sigma_m^2) - 1) + trajectory_heading_weight
  (1 - cos(h - f(T)))) * duration / trajectory_nominal_s`` against the desired position
  ``d(T)`` and facing ``f(T)`` (quadratic in the distance within sigma, linear beyond), and the
  base priority ``exp(time_reward_per_s * duration - e - switch_cost_per_m * cost)``, where
  ``cost`` is the graph's edge cost of switching into the node's clip (a segmented graph's
  exits: pose distance plus a fixed cost; 0 for staying on a motion): the log path
  priority is the time the path reaches minus its summed error, so growth dives along good
  paths (a path that keeps within the error rate is worth growing deeper) and spreads where
  the good ones stop. The tree is cut off ``horizon_s`` seconds below the root's end.
  Selection: among the root's children whose subtree holds an open leaf at least ``safe_s``
  seconds ahead (or as far as any child's reaches, if none does), the one holding the open
  leaf of highest log priority, with ``keep_bonus`` added for the child that continues the
  root's motion (``MotionGraph.continuation``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlannerConfig:
    """How the feasible motion tree is grown, bounded and read."""

    max_nodes: int = 65536  # capacity cap; memory is allocated once at this size
    max_depth: int = 6  # cut-off: nodes deeper than this below the root are not expanded
    g_lo: float = 0.02  # base priority of a clip moving against the command
    g_hi: float = 0.98  # base priority of a clip moving exactly along the command
    g_power: float = 2.0  # sharpness of the fall-off with the angle
    stay_scale_m: float = 0.75  # distance at which a "stay" priority has fallen to 1/e
    progress_weight: float = 0.5  # 0 is the paper's g(alpha) alone; see the module docstring
    depth_weight: float = 0.95  # selection weighs depth d by depth_weight ** (d - 1)
    selection: str = "best"  # "best": best node per depth of a branch; "sum": all its nodes
    hybrid_weight: float = 0.5  # type 4: w * command matching + (1 - w) * statistics
    chunk_s: float = 5e-5  # wall-clock budgets are checked at least this often
    min_command: float = 1e-6  # a command shorter than this means "stay"
    # Trajectory matching (strategy 5; see the module docstring).
    horizon_s: float = 8.0  # timed strategies grow no node ending later than this
    safe_s: float = 3.0  # a choice must be proven free this far ahead, where any choice is
    # Selection adds this to the score of the child going on with the motion playing (timed
    # strategies): near-equal branches must not flip the avatar between two motions.
    keep_bonus: float = 1.0
    time_reward_per_s: float = 4.0
    trajectory_sigma_m: float = 0.5
    trajectory_heading_weight: float = 1.0
    trajectory_nominal_s: float = 0.2  # the error counts per this long a stretch of path
    trajectory_decay_s: float = 2.0  # the error T seconds ahead weighs exp(-T / this)
    trajectory_step_s: float = 1.0 / 30.0  # spacing of the desired trajectory's samples
    speed_mps: float | None = None  # goal speed of a held key; None: the fastest clip's
    trajectory_progress_per_m: float = 20.0  # log priority per metre along the command
    crouch_cost_per_s: float = 1.0  # log priority per second crouching with no key held
    switch_cost_per_m: float = 50.0  # log priority per metre of a graph's edge cost
    # Timed strategies grow a graph's fine edges (a segmented graph's exits) only from nodes
    # ending this close to the root's end; further out a node grows its continuations, and
    # its exits once the avatar has come that close. 0: everywhere.
    fine_s: float = 1.5
    # On graphs with continuations (segmented graphs), timed strategies grow coarse nodes: a
    # whole run of segments as one node, split into segments with exits only near the root:
    # the motion playing is refined this far beyond the root's end, seconds.
    coarse: bool = True
    # A coarse node stands for at most this much of one motion: runs end at fixed points
    # this far apart counted back from the motion's end (a long take is several nodes).
    coarse_max_s: float = 2.5
    refine_s: float = 0.0
