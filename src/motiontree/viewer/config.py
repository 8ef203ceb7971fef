"""Every default of the viewer: window, renderers, colours, avatar build, overlay, HUD, video.

Glossary:
- Sizes of things in the scene are metres; screen sizes are pixels; colours are linear RGBA in
  [0, 1]; times are seconds (``_ms`` names are milliseconds).
- Display module: a Panda3D rendering back end (``pandagl`` needs a GPU driver and a window
  system, ``p3tinydisplay`` is pure software, ``p3headlessgl`` is OpenGL through EGL/Mesa).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from motiontree.control.config import CONTROL_DEFAULTS

RGBA = tuple[float, float, float, float]


def _kind_colours() -> dict[str, RGBA]:
    return {
        "wall": (0.72, 0.74, 0.80, 1.0),
        "beam": (0.93, 0.72, 0.20, 1.0),
        "table": (0.62, 0.44, 0.28, 1.0),
        "leg": (0.45, 0.31, 0.20, 1.0),
        "low": (0.28, 0.56, 0.72, 1.0),
        "pillar": (0.62, 0.62, 0.66, 1.0),
        "tree": (0.30, 0.55, 0.30, 1.0),
        "water": (0.25, 0.45, 0.75, 1.0),
    }


@dataclass(frozen=True)
class ViewerConfig:
    """Defaults of the interactive program, the offscreen renderer and the demo."""

    # Window and video size in pixels; 960 x 540 is small enough for software rendering at
    # 30 fps and still shows the HUD sharply.
    window_size: tuple[int, int] = (960, 540)
    video_size: tuple[int, int] = (960, 540)
    video_fps: int = 30
    # Render this many times larger offscreen and average down (anti-aliasing for renderers
    # without multisampling); 1 turns it off.
    video_supersample: int = 2
    video_quality: int = 6  # imageio-ffmpeg quality 1-10 (6: x264 crf 20)
    video_preset: str = "veryfast"  # x264 speed preset: encoding keeps up with rendering
    # Multisampling of the window (anti-aliasing; 0 turns it off). Off by default: Mesa's
    # software renderer (llvmpipe, what a machine without a GPU has) takes about twice as long
    # for a frame with 4 samples as with none; a machine with a GPU can afford 4.
    multisamples: int = 0
    # Wall-clock times of this many recent frames are kept for the HUD's and the summary's
    # frame rate (a bounded record: a long session holds no more than a short one).
    frame_history: int = 9000
    # On screen, the driver's record of clips played and choices made is handed over and
    # dropped every this many frames (nothing in a window reads it; bounded memory).
    history_drain_frames: int = 300
    # A crowd in the viewer (``play --avatars N``): placing the others around the player at
    # the scene's start is tried this many times before the crowd places everyone at random;
    # the others' figures have capsules of this many sides (fewer vertices to pose each
    # frame) and wear these shirts and trousers.
    crowd_place_attempts: int = 3
    # On screen each avatar of a crowd grows its tree for at least this long a frame
    # (seconds; about 130 tests), even when the frame has no spare time left. At 0.3 ms a
    # crowd of 30 had 9 ms of the frame as a floor and ran at 24-27 fps; the crowd runs of
    # docs/CROWDS.md give each avatar 100 tests a frame.
    crowd_min_growth_s: float = 1e-4
    # On screen a crowd's step runs on a second thread while Panda3D renders the frame before
    # it (the renderer lets go of Python's lock): the step's Python and the software
    # renderer's work then share the two cores instead of following each other.
    crowd_step_beside_render: bool = True
    crowd_capsule_segments: int = 6
    # Other avatars are posed (their joints computed) only when their root is in the picture
    # or this much of the picture's half size beyond its edges.
    sight_margin: float = 0.35
    crowd_clothes: tuple[tuple[RGBA, RGBA], ...] = (
        ((0.16, 0.42, 0.80, 1.0), (0.22, 0.22, 0.26, 1.0)),
        ((0.20, 0.62, 0.32, 1.0), (0.30, 0.26, 0.20, 1.0)),
        ((0.92, 0.74, 0.18, 1.0), (0.18, 0.22, 0.34, 1.0)),
        ((0.56, 0.30, 0.70, 1.0), (0.24, 0.24, 0.24, 1.0)),
        ((0.14, 0.66, 0.68, 1.0), (0.36, 0.30, 0.26, 1.0)),
        ((0.95, 0.52, 0.20, 1.0), (0.20, 0.26, 0.40, 1.0)),
        ((0.90, 0.90, 0.88, 1.0), (0.28, 0.30, 0.36, 1.0)),
    )
    # Others' trees (key O): at most this many points of each, drawn without ghosts.
    other_tree_points: int = 200
    # Display modules tried in order.
    onscreen_displays: tuple[str, ...] = ("pandagl", "p3tinydisplay")
    offscreen_displays: tuple[str, ...] = ("p3tinydisplay", "p3headlessgl")
    # The frame rate the planner's spare time is computed from (at least 15 fps).
    min_fps: float = 30.0
    # A real frame longer than this (a hiccup) advances the simulation by this much only.
    max_dt_s: float = 0.1
    # Offscreen runs grow the tree by a fixed test count per frame so the video is reproducible.
    headless_tests: int = CONTROL_DEFAULTS.tests_per_frame
    # The demo: scene, how long the run may last, and how long to keep filming at the goal.
    demo_scene: str = "builtin:obstacles"
    demo_seconds: float = 75.0
    demo_linger_s: float = 2.5
    # The demo video's crowd scene, after the single avatar's run: this many avatars (the
    # autopilot steering the one the camera follows) for this long on this scene, the others'
    # trees drawn.
    demo_crowd_scene: str = "builtin:doors"
    demo_crowd_avatars: int = 10
    demo_crowd_seconds: float = 10.0
    demo_crowd_intro: str = ("A crowd: every avatar grows its own tree and never steps into "
                             "what another has committed to, nor into the door or the cart.")
    # The line shown for the first seconds of a run.
    intro_s: float = 5.0
    demo_intro: str = ("The autopilot steers to the green goal. Dots: where the look-ahead "
                       "tree can take the avatar; green: the branch it will take.")
    play_intro: str = "Arrows or WASD steer, relative to the camera. Reach the green goal."
    # Autopilot seed (reaction times).
    seed: int = 0
    # Command logs written by the record key: never an existing name.
    record_pattern: str = "commands_{:03d}.jsonl"

    # Look.
    background: RGBA = (0.55, 0.66, 0.78, 1.0)
    ambient: RGBA = (0.48, 0.49, 0.54, 1.0)
    sun: RGBA = (0.78, 0.74, 0.66, 1.0)
    sun_hpr_deg: tuple[float, float, float] = (-35.0, -58.0, 0.0)  # Panda heading, pitch, roll
    fill: RGBA = (0.18, 0.20, 0.26, 1.0)
    fill_hpr_deg: tuple[float, float, float] = (140.0, -30.0, 0.0)
    kind_colours: dict[str, RGBA] = field(default_factory=_kind_colours)
    other_kind_colour: RGBA = (0.70, 0.55, 0.60, 1.0)
    floor_colours: tuple[RGBA, RGBA] = ((0.86, 0.84, 0.78, 1.0), (0.77, 0.75, 0.69, 1.0))
    floor_line_colour: RGBA = (0.62, 0.60, 0.55, 1.0)
    floor_tile_m: float = 1.0
    # The floor texture's minification: bilinear within the nearest mipmap level and no
    # anisotropic filtering. Trilinear filtering with 4x anisotropy made the floor alone cost
    # about 8 ms a frame in llvmpipe, for a checker that looks the same from a game camera.
    floor_trilinear: bool = False
    floor_anisotropy: int = 1
    surround_colour: RGBA = (0.36, 0.40, 0.36, 1.0)
    surround_margin_m: float = 30.0
    # Box tops are drawn this much darker than their sides, so from a high camera the floor
    # of the corridors stands out against the tops of the walls.
    box_top_shade: float = 0.80
    # Boxes one can duck under (beams, table tops) are drawn see-through, so the avatar stays
    # visible under them from a high camera.
    duck_under_alpha: float = 0.55
    # Boxes standing between the camera and the avatar are faded to this, as games do.
    occluder_alpha: float = 0.4
    goal_colour: RGBA = (0.20, 0.85, 0.35, 1.0)

    # Camera: the designer camera keeps its direction and is moved along with the avatar
    # (``camera_follow`` 0: stays put, 1: keeps the avatar where the designer's target is),
    # smoothed over ``camera_smooth_s``; its field of view is the designer's times
    # ``camera_zoom``. Moving without turning keeps "up the screen" exactly the rig's yaw.
    camera_follow: float = 0.85
    camera_zoom: float = 0.55
    camera_smooth_s: float = 0.35
    camera_focus_height_m: float = 0.9

    # The avatar: a shirt, trousers and skin; capsule radii per body part, metres.
    avatar_colour: RGBA = (0.88, 0.16, 0.14, 1.0)
    trouser_colour: RGBA = (0.20, 0.24, 0.36, 1.0)
    skin_colour: RGBA = (0.93, 0.76, 0.62, 1.0)
    hair_colour: RGBA = (0.28, 0.18, 0.11, 1.0)
    shadow_alpha: float = 0.45
    shadow_radius_m: float = 0.42
    radius_torso_m: float = 0.13
    radius_hip_m: float = 0.09
    radius_thigh_m: float = 0.075
    radius_shin_m: float = 0.058
    radius_foot_m: float = 0.045
    radius_upper_arm_m: float = 0.052
    radius_forearm_m: float = 0.044
    radius_neck_m: float = 0.05
    radius_head_m: float = 0.115
    capsule_segments: int = 12
    # A neck bone longer than this is mostly upper chest (see ``avatar.bone_segments``).
    neck_max_m: float = 0.16

    # Tree overlay: ghosts of sampled clip frames and future root positions.
    max_ghosts: int = 14
    ghost_bone_width_m: float = 0.035
    ghost_colour: RGBA = (0.85, 0.90, 1.0, 0.16)
    ghost_best_colour: RGBA = (0.55, 1.0, 0.60, 0.22)
    max_points: int = 1500
    point_size_m: float = 0.055
    best_point_size_m: float = 0.12
    best_colour: RGBA = (0.30, 1.0, 0.40, 1.0)
    path_width_m: float = 0.05
    point_alpha: float = 0.7
    # On screen the overlay is rebuilt every this many frames (it costs the planner time);
    # offscreen video rebuilds it every frame.
    overlay_every_frames: int = 2
    # On screen the overlay is not rebuilt while the tree's size, root and the command stay
    # the same, for up to this many frames.
    overlay_max_age_frames: int = 15
    # On screen the tree is not copied for drawing in a frame that chooses the next clip, for
    # up to this many frames in a row.
    overlay_max_put_off_frames: int = 3
    # Heights above the floor, so flat things never fight it for depth: the shadow and the
    # goal's disc lowest, the tree's points above them.
    shadow_lift_m: float = 0.012
    overlay_lift_m: float = 0.022

    # HUD.
    hud_scale: float = 0.048
    hud_help: str = (
        "arrows/WASD steer   0-5 strategy   M controller   T tree   P pause   N step   "
        "C camera   G autopilot   R record   O others' trees   Q quit"
    )


VIEWER_DEFAULTS = ViewerConfig()
