"""A gamepad's left stick as a camera-space command, when one is connected.

Glossary:
- Stick axes ``left_x`` (right positive) and ``left_y`` (up positive), each in [-1, 1]; the
  session applies the dead zone and maps the deflection to a command in camera space.
- Pads are found at start and when Panda3D reports ``connect-device`` / ``disconnect-device``.
"""

from __future__ import annotations

from typing import Any

from panda3d.core import InputDevice


class Gamepad:
    """Polls the first connected gamepad's left stick for an app (a ``ShowBase``)."""

    def __init__(self, app: Any) -> None:
        self.app = app
        self.device: Any = None
        self._find()
        app.accept("connect-device", lambda _dev: self._find())
        app.accept("disconnect-device", lambda _dev: self._find())

    def _find(self) -> None:
        pads = self.app.devices.getDevices(InputDevice.DeviceClass.gamepad)
        self.device = pads[0] if len(pads) else None

    def poll(self, session: Any) -> None:
        """Hand the stick's deflection to ``session`` (nothing without a pad)."""
        if self.device is None or not self.device.connected:
            return
        x = self.device.findAxis(InputDevice.Axis.left_x)
        y = self.device.findAxis(InputDevice.Axis.left_y)
        if x is None or y is None:
            return
        session.set_stick(float(x.value), float(y.value))
