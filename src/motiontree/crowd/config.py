"""Every default of the crowd (``CrowdConfig``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CrowdConfig:
    """Defaults of ``motiontree.crowd`` (see the package glossary for the terms)."""

    # Frames of a committed clip per published box: each box is the union of its frames and the
    # next chunk's first frame, so a neighbour tested between two frames still meets it.
    chunk_frames: int = 6
    # Published intervals are widened by this much on both sides (seconds): start times are sums
    # of frame steps and float32 clip ends, equal only to rounding.
    time_pad_s: float = 1e-3
    # A stand-still reservation lasts this long (seconds): for any run, forever.
    hold_s: float = 1e6
    # A reservation is checked against moving boxes this far ahead (seconds): a door closing on
    # an avatar stuck for longer than this is the one collision the rule does not exclude.
    hold_moving_horizon_s: float = 20.0
    # An avatar's tree is tested against the commitments whose boxes come within this distance
    # (metres) of its root: beyond the reach of a tree a few clips deep. The commit check itself
    # tests against every commitment.
    reach_m: float = 12.0
    # Capacity of each avatar's tree (nodes): a crowd holds many trees.
    max_nodes: int = 8192
    # Random starts and goals: at least this far from other avatars' starts and from the start.
    start_separation_m: float = 1.5
    goal_min_distance_m: float = 4.0
    # Attempts at drawing a start or goal before giving up.
    draw_attempts: int = 2000
    # An avatar at its goal gets a new one (False: it stays there).
    new_goals: bool = True
    # Stalled: asked to move, yet within stall_m of where it was stall_s ago; jams are counted
    # in squares of jam_cell_m.
    stall_s: float = 2.0
    stall_m: float = 0.5
    jam_cell_m: float = 2.0


CROWD_DEFAULTS = CrowdConfig()
