"""The defaults of a graph build (``motiontree graph build``), in one frozen dataclass."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BuildConfig:
    """Every default of ``motiontree graph build``."""

    fps: float = 30.0  # every take is resampled to this rate
    scale: str | float = "auto"  # metres per BVH unit, or "auto" (from the performer's height)
    # Pose distance window; about a quarter second compares how the bodies move, not only
    # where the joints are (8 frames at 30 fps).
    window_s: float = 0.25
    # Window frames are taken at most this often (every 4th frame at 120 fps): frames closer in
    # time add cost, not information.
    window_hz: float = 30.0
    # Largest window distance (RMS over joints and window frames, metres) for a transition.
    # Walking frames of different CMU takes at the same gait phase are 0.01-0.03 m apart,
    # frames half a stride apart about 0.2 m; 0.06 m joins walks at matching phases, also
    # while one of them turns gently, which a graph needs to steer.
    threshold_m: float = 0.06
    # A cell of the distance matrix is a local minimum within this many frames each way.
    minima_radius_s: float = 0.1
    # Shortest clip; cuts of one take lie at least this far apart. About a step: long enough
    # for the planner's tree to look seconds ahead, short enough to change course every step.
    min_clip_s: float = 0.4
    blend_s: float = 0.2  # blend length of the transitions
    # Transitions whose blend slides a planted foot further than this are dropped.
    max_slide_m: float = 0.08
    foot_height_m: float = 0.2  # joints whose median height is below this are feet
    contact_m: float = 0.015  # a foot within this of its lowest height is planted
    # Automatic tags from the root's ground speed (m/s) and the clip's turn.
    idle_speed: float = 0.2  # a clip slower than this on average stays put: idle, stay
    stop_end_speed: float = 0.25  # ... a clip that moves and ends slower than this: stop
    edge_s: float = 0.2  # speeds at a clip's start and end are averaged over this long
    run_speed: float = 2.0  # faster than this on average: run (else walk)
    turn_tag_deg: float = 20.0  # turning further than this: turn, and left or right
    # The summary warns when no clip turns at least this far to one side.
    turn_warn_deg: float = 15.0
    histogram_bin_deg: float = 15.0


BUILD_DEFAULTS = BuildConfig()
