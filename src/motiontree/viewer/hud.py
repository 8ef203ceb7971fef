"""The heads-up display: frame rate, planner budget and use, the controller (tree size and
strategy, or motion matching's searches and jumps), clip, camera, forced stops; a status
badge, a transient message line and the help line with the keys.

Glossary:
- Text sits in Panda3D's aspect-corrected 2D layer, anchored to the window's corners, so it
  keeps its place at any window shape; ``scale`` is the text height in those units (the
  window is 2 units high).
"""

from __future__ import annotations

from typing import Any

from direct.gui.OnscreenText import OnscreenText
from panda3d.core import TextNode

from motiontree.viewer.config import VIEWER_DEFAULTS, ViewerConfig

_PANEL_BG = (0.05, 0.06, 0.09, 0.55)
_TEXT = (0.97, 0.97, 0.95, 1.0)
_SHADOW = (0.0, 0.0, 0.0, 0.7)


def status_lines(session: Any, fps: float, camera_name: str) -> list[str]:
    """The HUD's panel text, one string per line (no Panda3D needed; tests read it)."""
    st = session.last
    stats = session.last_stats
    strat = session.strategy
    if stats is None:
        budget = "planner -"
    elif stats.deterministic:
        budget = f"planner {stats.used_tests} of {stats.budget_tests} tests"
    else:
        budget = f"planner {stats.used_s * 1e3:4.1f} of {stats.budget_s * 1e3:4.1f} ms"
    tree = st.tree_size if st is not None else 0
    clip = st.clip_name if st is not None else "-"
    how = "by hand" if session.manual_camera is not None else "auto"
    forced = session.controller.forced_stops
    name = getattr(session, "controller_name", "fmt")
    if name == "fmt":
        who = f"controller fmt    tree {tree} nodes    strategy {strat.number} {strat.name}"
    else:
        planner = session.controller.planner
        who = (f"controller {name} (motion matching)    searches "
               f"{getattr(planner, 'searches', 0)}    jumps {getattr(planner, 'jumps', 0)}")
    crowd = getattr(session, "crowd", None)
    others = f"    avatars {len(crowd.avatars)} (O: their trees)" if crowd is not None else ""
    return [
        f"{fps:4.0f} fps    {budget}",
        who,
        f"clip {clip}    camera {camera_name} ({how})",
        f"forced stops {forced}    t {session.t:5.1f} s{others}",
    ]


def badge_text(session: Any) -> str:
    """Top-right status: recording, paused, autopilot or goal reached."""
    parts = []
    if session.reached_t is not None:
        parts.append(f"GOAL in {session.reached_t:.1f} s")
    if session.recording_path is not None:
        parts.append(f"REC {session.recording_path.name}")
    if session.paused:
        parts.append("PAUSED (N: one frame)")
    if session.autopilot is not None:
        keys = "+".join(session.autopilot_keys) or "no key"
        parts.append(f"AUTOPILOT holds {keys} - arrows/WASD take over")
    return "\n".join(parts)


class Hud:
    """The HUD nodes of an app (a ``ShowBase`` with its corner anchors)."""

    def __init__(self, app: Any, config: ViewerConfig = VIEWER_DEFAULTS) -> None:
        self.config = config
        s = config.hud_scale
        self.panel = OnscreenText(
            text="", parent=app.a2dTopLeft, pos=(0.05, -0.08), scale=s, fg=_TEXT,
            shadow=_SHADOW, bg=_PANEL_BG, align=TextNode.ALeft, mayChange=True,
        )
        self.badge = OnscreenText(
            text="", parent=app.a2dTopRight, pos=(-0.05, -0.08), scale=s, fg=(1.0, 0.85, 0.3, 1),
            shadow=_SHADOW, bg=_PANEL_BG, align=TextNode.ARight, mayChange=True,
        )
        self.message = OnscreenText(
            text="", parent=app.a2dTopCenter if hasattr(app, "a2dTopCenter") else app.aspect2d,
            pos=(0.0, -0.36), scale=s * 1.1, fg=(1.0, 1.0, 1.0, 1.0), shadow=_SHADOW,
            bg=_PANEL_BG, align=TextNode.ACenter, wordwrap=34, mayChange=True,
        )
        self.help = OnscreenText(
            text=config.hud_help, parent=app.a2dBottomCenter, pos=(0.0, 0.04), scale=s * 0.8,
            fg=(0.92, 0.92, 0.9, 1.0), shadow=_SHADOW, bg=_PANEL_BG, align=TextNode.ACenter,
            mayChange=True,
        )
        for t in (self.panel, self.badge, self.message, self.help):
            t.textNode.setCardAsMargin(0.5, 0.5, 0.3, 0.2)

    def update(self, session: Any, fps: float, camera_name: str) -> None:
        texts = (
            (self.panel, "\n".join(status_lines(session, fps, camera_name))),
            (self.badge, badge_text(session)),
            (self.message, session.current_message()),
        )
        for node, text in texts:
            # Laying out text costs; most frames change only a number or nothing.
            if node.getText() != text:
                node.setText(text)
                if not text:
                    node.hide()
                else:
                    node.show()

    @property
    def text(self) -> str:
        """Everything the HUD shows now, for tests."""
        return "\n".join(t.getText() for t in (self.panel, self.badge, self.message, self.help))
