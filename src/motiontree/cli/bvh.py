"""``motiontree bvh ...``: inspect BVH files."""

from __future__ import annotations

import typer

from motiontree.cli._app import app

bvh_app = typer.Typer(help="Inspect BVH motion capture files.", no_args_is_help=True)
app.add_typer(bvh_app, name="bvh")
