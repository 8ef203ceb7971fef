"""The ``motiontree`` command. Thin: it parses arguments and calls the layers.

Each command group lives in its own module and registers itself on ``app`` when imported.
No command module imports panda3d or matplotlib at import time: the core commands and
``--help`` work without the ``viewer`` and ``plots`` extras (see ``cli.extras``).
"""

from __future__ import annotations

import sys

from motiontree.cli import bench as _bench  # noqa: F401  (registers commands)
from motiontree.cli import bvh as _bvh  # noqa: F401
from motiontree.cli import crowd as _crowd  # noqa: F401
from motiontree.cli import evaluate as _evaluate  # noqa: F401
from motiontree.cli import experiment as _experiment  # noqa: F401
from motiontree.cli import graph as _graph  # noqa: F401
from motiontree.cli import library as _library  # noqa: F401
from motiontree.cli import play as _play  # noqa: F401
from motiontree.cli import run as _run  # noqa: F401
from motiontree.cli import scene as _scene  # noqa: F401
from motiontree.cli import sweep as _sweep  # noqa: F401
from motiontree.cli._app import app
from motiontree.cli.extras import MissingExtraError, extra_of
from motiontree.errors import InputError


def command_name(argv: list[str]) -> str:
    """The (sub)command named in ``argv`` (the arguments after ``motiontree``), e.g.
    ``"experiment suite"``; empty when it names none."""
    import typer.main

    group = typer.main.get_command(app)
    words: list[str] = []
    for word in argv:
        sub = getattr(group, "commands", {}).get(word)
        if sub is None:
            break
        words.append(word)
        group = sub
    return " ".join(words)


def main() -> None:
    """Entry point: run the app; a user error prints one line and exits with code 2.

    A command that reaches an import of a missing extra (panda3d, matplotlib, ...) gets the
    same one-line error naming the extra, whichever module did the import.
    """
    try:
        try:
            app()
        except ImportError as exc:
            extra = extra_of(exc)
            if extra is None:
                raise
            raise MissingExtraError(command_name(sys.argv[1:]), extra) from None
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
