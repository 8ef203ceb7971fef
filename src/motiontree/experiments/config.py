"""Every default of the experiments, one frozen dataclass per experiment.

Glossary:
- Frame interval ``interval_ms``: milliseconds between two frames (the inverse of the frame
  rate); the paper's Fig. 9 runs 10 to 70 ms. Experiments accept intervals up to
  ``max_interval_ms`` although the interactive program keeps 15 fps (66.7 ms) as its slowest
  rate: 70 ms is the paper's last point.
- Simulated render cost ``render_ms``: the part of every frame spent drawing; the planner gets
  the rest (the spare time). 5 ms leaves half of a 10 ms frame.
- Budget modes: ``tests`` grants ``tests_per_ms * (interval_ms - render_ms)`` feasibility tests
  a frame (deterministic; ``tests_per_ms`` is calibrated once on the machine, or given);
  ``wall`` grants the real spare time as a deadline (depends on the machine and its load).
- Replay modes: ``path`` forces the recorded clip sequence, so every strategy travels the same
  path; ``closed`` replays the commands and lets each strategy choose its clips.
- Timing: ``real`` advances the animation by the frame interval (clips play at their own rate
  whatever the frame rate, as the program does); ``frame-locked`` advances it by one clip frame
  per render frame whatever the interval (games whose speed is tied to their frame rate).
"""

from __future__ import annotations

from dataclasses import dataclass

from motiontree.control.config import CONTROL_DEFAULTS

BUDGET_MODES = ("tests", "wall")
REPLAY_MODES = ("path", "closed")
TIMINGS = ("real", "frame-locked")


@dataclass(frozen=True)
class NavigationConfig:
    """How the recorded navigation (commands and clip sequence) is made when none is given."""

    scene: str = "builtin:maze"
    graph: str = "builtin:default"
    strategy: int = 1  # the strategy steering while recording
    interval_ms: float = CONTROL_DEFAULTS.interval_s * 1e3
    tests: int = CONTROL_DEFAULTS.tests_per_frame  # per frame while recording (deterministic)
    seconds: float = 120.0  # simulation time limit of the recording
    # Runs recorded for the choice statistics (types 3 and 4) use seeds seed + 1, seed + 2, ...
    # so they are other runs than the evaluated one.
    stats_runs: int = 3
    stats_cell_m: float = 2.0  # side of the statistics grid cells (one corridor width)


@dataclass(frozen=True)
class CalibrationConfig:
    """How the feasibility tests per millisecond of this machine are measured."""

    # A deadline of this much per frame while replaying the start of the navigation.
    budget_ms: float = 2.0
    seconds: float = 6.0  # simulation time replayed
    # The replay is repeated and the median rate kept: on a shared machine single runs
    # differ by tens of per cent.
    repeats: int = 5
    strategy: int = 1
    # Growth must not stop early for the depth cut-off: calibration runs with this cut-off.
    max_depth: int = 64


@dataclass(frozen=True)
class TreeSizeConfig:
    """Fig. 9: mean tree size per strategy and frame interval."""

    strategies: tuple[int, ...] = (0, 1, 2, 3, 4)
    intervals_ms: tuple[float, ...] = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0)
    mode: str = "path"
    budget: str = "tests"
    timing: str = "real"
    render_ms: float = 5.0
    tests_per_ms: float | None = None  # None: calibrate on this machine
    max_depth: int = 6  # PlannerConfig's cut-off
    max_nodes: int = 65536  # PlannerConfig's capacity
    seed: int = 0
    max_interval_ms: float = 100.0


@dataclass(frozen=True)
class PositionsConfig:
    """Fig. 10: the future root positions held in the tree at one frame, per strategy."""

    strategies: tuple[int, ...] = (0, 1, 2, 3, 4)
    interval_ms: float = 40.0
    budget: str = "tests"
    render_ms: float = 5.0
    tests_per_ms: float | None = None
    max_depth: int = 6
    max_nodes: int = 65536
    frame: int | None = None  # None: a frame in a straight corridor (see positions.py)
    seed: int = 0
    # The default frame: the command has pointed the same way, and the avatar with it, for
    # at least this long, while the avatar walks straight on.
    steady_s: float = 2.0
    aligned_deg: float = 20.0


@dataclass(frozen=True)
class VersatileConfig:
    """Fig. 11: how the autopilot's avatar passes the low obstacles of ``builtin:obstacles``."""

    scene: str = "builtin:obstacles"
    graph: str = "builtin:default"
    strategy: int = 1
    interval_ms: float = CONTROL_DEFAULTS.interval_s * 1e3
    tests: int = CONTROL_DEFAULTS.tests_per_frame
    seconds: float = 120.0
    seed: int = 0
    # The avatar passes beside a box it cannot crouch under when its box comes this close.
    beside_m: float = 1.0


NAVIGATION_DEFAULTS = NavigationConfig()
CALIBRATION_DEFAULTS = CalibrationConfig()
TREE_SIZE_DEFAULTS = TreeSizeConfig()
POSITIONS_DEFAULTS = PositionsConfig()
VERSATILE_DEFAULTS = VersatileConfig()


@dataclass(frozen=True)
class ResponsivenessConfig:
    """Defaults of the responsiveness experiment (``experiments.responsiveness``)."""

    scenes: tuple[str, ...] = ("builtin:open", "builtin:corridor")
    trials: int = 6  # per kind of change
    change_after_s: tuple[float, float] = (3.0, 5.0)  # t_change is drawn uniformly in this
    follow_s: float = 4.0  # simulated seconds after the change
    respond_deg: float = 30.0
    # The stick of a sweep turns this fast for this long after the change, then stays.
    sweep_rate_deg_s: float = 90.0
    sweep_s: float = 2.0
    max_lag_s: float = 1.5  # the sweep's lag is looked for up to this shift
    path_before_s: float = 1.0  # paths.csv starts this long before the change
    tests_per_frame: int = CONTROL_DEFAULTS.tests_per_frame
    interval_s: float = CONTROL_DEFAULTS.interval_s


RESPONSIVENESS_DEFAULTS = ResponsivenessConfig()
