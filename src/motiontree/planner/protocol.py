"""What the frame loop needs of a planner: the seam every controller plugs into.

The feasible motion tree (``motiontree.planner.Planner``), the canned table and the one-step
greedy choice (``motiontree.experiments.baselines``) and the motion matching controller all
satisfy ``MotionPlanner``; ``motiontree.control.Controller`` drives nothing else.

Glossary:
- Ground pose: ``(3,)`` float64 ``(x, z, heading)``, metres and radians, world frame.
- Root clip: the clip the avatar is playing; the planner knows it from ``reset`` and from its
  own ``select_next`` answers.
- Decision: at the end of the root clip the loop asks ``select_next``; a planner that can also
  leave a clip before its end (``InterruptingPlanner``) is asked ``interrupt`` once per frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import numpy as np

    from motiontree.planner.budget import Budget
    from motiontree.planner.fmt import GrowReport, Selection


@runtime_checkable
class MotionPlanner(Protocol):
    """Chooses the clip to play next; the frame loop calls these methods and nothing else."""

    @property
    def name(self) -> str:
        """A short name for summaries and the HUD (``fmt1``, ``canned``, ``mm``)."""
        ...

    @property
    def size(self) -> int:
        """Nodes in the look-ahead tree (1 for planners that keep none)."""
        ...

    def reset(self, clip: int, pose: np.ndarray) -> None:
        """Start over with ``clip`` playing from ground pose ``pose (3,)``; ``ValueError`` when
        that clip collides there."""
        ...

    def set_command(self, u_world: np.ndarray) -> None:
        """The player's command as a world direction ``(2,)`` (x, z); zero means come to rest."""
        ...

    def select_next(self, force_clip: int | None = None) -> Selection:
        """The clip to start where the root clip ends (``force_clip``: replay a recorded one)."""
        ...

    def grow(self, budget: Budget) -> GrowReport:
        """Use this frame's spare time, ``budget``, to look ahead."""
        ...


@runtime_checkable
class InterruptingPlanner(MotionPlanner, Protocol):
    """A planner that may leave the root clip before it ends (motion matching, decision points
    inside clips)."""

    def interrupt(self, clip: int, frame: float, pose: np.ndarray) -> Selection | None:
        """Called once per frame with the clip playing, its clip time in frames and the ground
        pose shown; a ``Selection`` to switch to now (its ``frame`` says where in its clip to
        start), or ``None`` to play on."""
        ...


@runtime_checkable
class TimedPlanner(MotionPlanner, Protocol):
    """A planner whose collision tests depend on time (moving boxes, other avatars): the frame
    loop tells it when its root clip started."""

    def set_root_time(self, t_s: float) -> None:
        """The world time (seconds) at which the root clip's frame 0 was shown (for a held
        pose: as if the root clip ends now)."""
        ...
