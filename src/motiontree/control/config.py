"""Every default of the control layer: frame loop, playback, cameras, input, the autopilot.

Glossary:
- Camera space: ``x`` to the right of the screen, ``y`` up the screen, which on the ground
  means "away from the camera". A command is a ``(2,)`` vector in camera space; zero means
  "come to rest".
- World ground vectors are ``(x, z)`` in metres; headings are radians (0 faces +Z, positive
  turns toward +X).
- Clip frames: playback counts time in frames of the clip set's rate (30 fps), whatever the
  render rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ControlConfig:
    """Defaults of the frame loop, playback, the camera rig and input mapping."""

    # The lowest frame rate a game accepts (15 fps); the frame interval may not exceed 1/min_fps.
    min_fps: float = 15.0
    # Frame interval of headless runs unless told otherwise (30 fps).
    interval_s: float = 1.0 / 30.0
    # Feasibility tests per frame of a deterministic run unless told otherwise (headless runs,
    # the experiments, the evaluation, the viewer's learning run).
    tests_per_frame: int = 200
    # A frame whose other work used up its interval (a slow software renderer) still grows the
    # tree this long, so look-ahead degrades with the machine instead of vanishing.
    min_spare_s: float = 0.002
    # Clip frames over which joint rotations ease from the old clip into the new one; about
    # 0.2 s hides small boundary mismatches without smearing the new clip's motion.
    blend_frames: float = 6.0
    # How far beyond a region's border the avatar must go before the view switches away.
    camera_hysteresis_m: float = 0.75
    # A stick direction within this angle of the one held at a camera switch counts as "the
    # same key still held" (keys differ by 45 degrees, so for keys only the same key counts).
    held_key_tolerance_rad: float = math.radians(10.0)
    # Stick deflections below this are noise, not a command.
    stick_deadzone: float = 0.2
    # The clip the avatar starts with: the first feasible clip carrying one of these tags.
    start_tags: tuple[str, ...] = ("idle", "stay")
    # Compute the drawn joints (forward kinematics) each frame; headless runs may skip it.
    draw_joints: bool = True
    # Frame-time statistics leave out this much start-up (compiling the kernels, first tree).
    startup_s: float = 5.0
    # A paced loop (real time, the window) collects garbage once this far into start-up and
    # freezes what survived (``motiontree.control.heap``); None leaves the collector alone.
    settle_heap_s: float | None = 3.0


@dataclass(frozen=True)
class AutopilotConfig:
    """Defaults of the simulated user (a person at a keyboard steering toward the goal)."""

    # Grid the person "thinks" on, metres per cell.
    cell_m: float = 0.1
    # Keep the planned path this far from anything blocking (a person's half width plus a bit).
    inflate_m: float = 0.35
    # People walk down the middle of a corridor: cells closer than this to an obstacle cost more.
    comfort_m: float = 0.9
    comfort_cost: float = 3.0
    # A box whose bottom is at least this high can be passed under by ducking.
    duck_clearance_m: float = 1.0
    # Line-of-sight checks while walking use a thinner inflation, so a person slightly off the
    # path still sees the next waypoint.
    sight_inflate_m: float = 0.2
    # A waypoint counts as reached within this distance.
    reach_m: float = 0.6
    # Look this far along the path for the furthest visible point to head for.
    lookahead_m: float = 4.0
    # Replan from where the avatar is when it drifts this far from the planned path.
    replan_off_path_m: float = 1.5
    # ... but at most once in this long: where the avatar cannot get onto the route (a cramped
    # corridor whose free cells lie further off than that), planning it again every frame
    # would find the same route each time.
    replan_min_s: float = 0.5
    # Reaction time of a person: uniform in this range, drawn for every change of keys.
    reaction_s: tuple[float, float] = (0.2, 0.3)
    # Keep the held key until another one points better by this much (no key flicker).
    switch_margin_rad: float = math.radians(12.0)
    # Release the keys once the root is this far inside the goal circle (metres from centre
    # relative to its radius, 1.0 = on the rim).
    goal_release_frac: float = 0.5
    # With a key held and no progress for this long, try a neighbouring direction for a while.
    stuck_s: float = 2.5
    unstick_s: float = 1.2
    # Progress below this distance over ``stuck_s`` counts as stuck.
    stuck_progress_m: float = 0.4
    # A person who sees the avatar circle the goal lets go of the keys so that it stops, then
    # steers in again from rest: after ``circling_s`` within ``circling_near_m`` of the goal's
    # rim without arriving (walking in from that far takes about 2 s), the keys are released
    # for ``settle_s``, and the count starts again.
    circling_near_m: float = 2.5
    circling_s: float = 3.0
    settle_s: float = 1.0
    # Roaming (``run --roam``, soaks): each new goal lies this far from the avatar (metres,
    # straight line; nearer only when nothing that far is reachable), and a goal not reached
    # within ``roam_give_up_s`` is given up for the next one.
    roam_min_m: float = 6.0
    roam_max_m: float = 25.0
    roam_give_up_s: float = 90.0


CONTROL_DEFAULTS = ControlConfig()
AUTOPILOT_DEFAULTS = AutopilotConfig()
