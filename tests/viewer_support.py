"""What the offscreen viewer tests share: one app per module and stepping it frame by frame."""

from __future__ import annotations

from collections.abc import Iterator

from motiontree.viewer.app import ViewerApp
from motiontree.viewer.session import Session


def offscreen_app(session: Session, size: tuple[int, int]) -> Iterator[ViewerApp]:
    """An offscreen app on ``session``, closed afterwards (Panda3D allows one ShowBase at a
    time, so a module keeps one for all its tests): ``yield from`` it in a fixture."""
    app = ViewerApp(session, offscreen=True, size=size)
    yield app
    app.close()


def advance(app: ViewerApp, frames: int, dt: float):
    """Step ``app`` by ``frames`` frames of ``dt`` seconds; the last frame's state shown."""
    state = None
    for _ in range(frames):
        state = app.advance(dt) or state
    return state
