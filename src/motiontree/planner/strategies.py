"""Exploration strategies: which leaf of the feasible motion tree grows next.

A strategy is a number and a name (the paper's types 0-4) plus two facts the growth kernel
needs: how a node's priority is made (``base``) and whether the priorities of all nodes are
recomputed every frame with the current command (``refresh``). The leaf with the highest
priority is expanded first; a leaf's priority is the product of the base priorities on its
path to the root.

| number | name          | base priority of a node                         | refresh |
|--------|---------------|-------------------------------------------------|---------|
| 0      | breadth-first | none: shallowest leaf first                     | no      |
| 1      | command       | command matching ``g(alpha)``                   | yes     |
| 2      | command-fixed | command matching, with the command at creation  | no      |
| 3      | statistics    | how often recorded runs chose that clip there   | no      |
| 4      | hybrid        | ``w * command + (1 - w) * statistics``          | yes     |
| 5      | trajectory    | ``exp(time reward - trajectory error)``         | yes     |

Strategy 5 is not the paper's: it rates a node by how far its path's root strays from the
desired trajectory the command asks for (``motion.spring.desired_trajectory``) and grows the
tree to a horizon in seconds, not in clips (see ``PlannerConfig``); it is the default of the
steering the player gets, while the paper's experiments run types 0-4.
"""

from __future__ import annotations

from dataclasses import dataclass

from motiontree.errors import InputError

# Codes the growth kernel understands for a node's base priority.
BASE_DEPTH = 0
BASE_COMMAND = 1
BASE_STATISTICS = 2
BASE_HYBRID = 3
BASE_TRAJECTORY = 4


@dataclass(frozen=True)
class Strategy:
    """One exploration strategy of the registry."""

    number: int
    name: str
    base: int  # one of the BASE_* codes
    refresh: bool  # recompute all priorities with the current command every frame
    needs_stats: bool
    summary: str
    timed: bool = False  # cut off at a horizon in seconds (PlannerConfig.horizon_s), not depth


STRATEGIES: tuple[Strategy, ...] = (
    Strategy(0, "breadth-first", BASE_DEPTH, False, False, "shallowest leaf first"),
    Strategy(1, "command", BASE_COMMAND, True, False, "command matching, re-sorted every frame"),
    Strategy(2, "command-fixed", BASE_COMMAND, False, False, "command matching fixed at creation"),
    Strategy(3, "statistics", BASE_STATISTICS, False, True, "choices seen in recorded runs"),
    Strategy(4, "hybrid", BASE_HYBRID, True, True, "command matching mixed with statistics"),
    Strategy(
        5, "trajectory", BASE_TRAJECTORY, True, False,
        "trajectory matching to a horizon in seconds", timed=True,
    ),
)


#: The strategy the avatar steers with unless told otherwise: trajectory matching on the
#: graph's decision points. The paper's strategies 0-4 stay selectable by number or name.
DEFAULT_STRATEGY = 5


def get_strategy(key: int | str | Strategy) -> Strategy:
    """The strategy with this number or name; ``InputError`` naming the choices otherwise."""
    if isinstance(key, Strategy):
        return key
    for s in STRATEGIES:
        if key == s.number or key == s.name or (isinstance(key, str) and key == str(s.number)):
            return s
    choices = ", ".join(f"{s.number} ({s.name})" for s in STRATEGIES)
    raise InputError(f"unknown strategy {key!r}; choose one of {choices}")
