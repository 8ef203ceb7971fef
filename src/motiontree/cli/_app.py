"""The root typer app and shared helpers for command modules."""

from __future__ import annotations

import typer

app = typer.Typer(
    name="motiontree",
    help="Intelligent third-person control of a mocap-driven avatar (feasible motion tree).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
