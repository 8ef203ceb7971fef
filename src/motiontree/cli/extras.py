"""The optional extras: which commands need them and the one-line error when one is missing.

Glossary:
- extra: a group of optional dependencies installed with ``pip install 'motiontree[NAME]'``:
  ``viewer`` (panda3d, imageio-ffmpeg: the window, offscreen renders and videos) and ``plots``
  (matplotlib: every PNG figure) and ``cluster`` (dask[distributed]: ``evaluate`` and
  ``sweep`` on several processes or a Dask scheduler). ``all`` is the three. The core
  commands need none of them.
- module: a top-level import name a missing extra leaves unimportable (``panda3d``, and
  ``direct``, the ShowBase package the panda3d wheel also installs).
"""

from __future__ import annotations

import importlib.util

from motiontree.errors import InputError

EXTRA_MODULES: dict[str, tuple[str, ...]] = {
    "viewer": ("panda3d", "direct", "imageio_ffmpeg"),  # direct: panda3d's ShowBase
    "plots": ("matplotlib",),
    "cluster": ("dask", "distributed"),
}
"""Each extra and the top-level modules it installs."""

MODULE_EXTRA: dict[str, str] = {m: extra for extra, ms in EXTRA_MODULES.items() for m in ms}
"""Each optional top-level module and the extra that installs it."""


class MissingExtraError(InputError):
    """A command needs an extra that is not installed; the message says how to install it."""

    def __init__(self, command: str, extra: str) -> None:
        super().__init__(
            f"'motiontree {command}' needs the {extra} extra: pip install 'motiontree[{extra}]'"
        )
        self.command = command
        self.extra = extra


def has_extra(extra: str) -> bool:
    """Whether every module of ``extra`` can be imported (found, not imported: no import cost)."""
    return all(importlib.util.find_spec(m) is not None for m in EXTRA_MODULES[extra])


def require_extra(command: str, extra: str) -> None:
    """Raise ``MissingExtraError`` unless ``extra`` is installed; ``command`` as typed
    after ``motiontree`` (``"library sheets"``)."""
    if not has_extra(extra):
        raise MissingExtraError(command, extra)


def extra_of(exc: ImportError) -> str | None:
    """The extra whose absence raised ``exc`` (an import of one of its modules), else None."""
    name = exc.name or ""
    return MODULE_EXTRA.get(name.split(".")[0])
