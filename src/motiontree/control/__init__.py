"""The control layer: the per-frame step, the one frame loop (``FrameDriver``), cameras,
playback, input, autopilot, record/replay.

Camera space everywhere here: ``x`` right on the screen, ``y`` up the screen (away from the
camera on the ground); world ground vectors are ``(x, z)`` metres, +Y up. See
``docs/CONTROLS.md`` for the keys and the held-key rule.
"""

from motiontree.control.autopilot import Autopilot, AutopilotDecision, NavGrid, astar, plan_route
from motiontree.control.budget import BudgetSpec, check_interval, frame_budget
from motiontree.control.cameras import CameraRig, camera_to_world, camera_yaw, world_to_camera
from motiontree.control.config import (
    AUTOPILOT_DEFAULTS,
    CONTROL_DEFAULTS,
    AutopilotConfig,
    ControlConfig,
)
from motiontree.control.controller import Controller, FrameState
from motiontree.control.driver import (
    TRAJECTORY_COLUMNS,
    AutopilotCommands,
    Command,
    CommandSource,
    FrameDriver,
    LogCommands,
)
from motiontree.control.input import (
    DIRECTION_KEYS,
    best_direction,
    direction_keys,
    direction_vector,
    keys_to_command,
    stick_to_command,
)
from motiontree.control.playback import Playback, PoseSample
from motiontree.control.recording import CommandLog, CommandRecord, read_commands, write_commands
from motiontree.control.runner import (
    OUTPUT_FILES,
    RunResult,
    RunTimedOut,
    check_output_dir,
    read_trajectory,
    run_headless,
    trajectory_collisions,
    write_run,
    write_trajectory,
)

__all__ = [
    "AUTOPILOT_DEFAULTS",
    "CONTROL_DEFAULTS",
    "DIRECTION_KEYS",
    "OUTPUT_FILES",
    "TRAJECTORY_COLUMNS",
    "Autopilot",
    "AutopilotCommands",
    "AutopilotConfig",
    "AutopilotDecision",
    "BudgetSpec",
    "CameraRig",
    "Command",
    "CommandLog",
    "CommandRecord",
    "CommandSource",
    "ControlConfig",
    "Controller",
    "FrameDriver",
    "FrameState",
    "LogCommands",
    "NavGrid",
    "Playback",
    "PoseSample",
    "RunResult",
    "RunTimedOut",
    "astar",
    "best_direction",
    "camera_to_world",
    "camera_yaw",
    "check_interval",
    "check_output_dir",
    "direction_keys",
    "direction_vector",
    "frame_budget",
    "keys_to_command",
    "plan_route",
    "read_commands",
    "read_trajectory",
    "run_headless",
    "stick_to_command",
    "trajectory_collisions",
    "world_to_camera",
    "write_commands",
    "write_run",
    "write_trajectory",
]
