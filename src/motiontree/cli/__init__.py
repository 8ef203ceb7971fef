"""The ``motiontree`` command. Thin: it parses arguments and calls the layers.

Each command group lives in its own module and registers itself on ``app`` when imported.
"""

from __future__ import annotations

import sys

from motiontree.cli import bench as _bench  # noqa: F401  (registers commands)
from motiontree.cli import bvh as _bvh  # noqa: F401
from motiontree.cli import evaluate as _evaluate  # noqa: F401
from motiontree.cli import experiment as _experiment  # noqa: F401
from motiontree.cli import graph as _graph  # noqa: F401
from motiontree.cli import library as _library  # noqa: F401
from motiontree.cli import play as _play  # noqa: F401
from motiontree.cli import run as _run  # noqa: F401
from motiontree.cli import scene as _scene  # noqa: F401
from motiontree.cli._app import app
from motiontree.errors import InputError


def main() -> None:
    """Entry point: run the app; a user error prints one line and exits with code 2."""
    try:
        app()
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
