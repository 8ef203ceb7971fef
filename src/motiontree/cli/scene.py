"""``motiontree scene ...``: check, show and export scenes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from motiontree.cli._app import app
from motiontree.cli.options import float_option
from motiontree.errors import InputError
from motiontree.io import LIMITS, check_grid, write_atomic
from motiontree.scene import (
    BUILTIN_NAMES,
    Scene,
    load_scene,
    scene_to_ascii,
    scene_to_toml,
    top_view,
    validate_scene,
)
from motiontree.scene.moving import moving_boxes_at, period_text, travel_m

scene_app = typer.Typer(help="Check, show and export scenes.", no_args_is_help=True)
app.add_typer(scene_app, name="scene")

_SCENE_HELP = (f"builtin:NAME ({', '.join(BUILTIN_NAMES)}), a .toml scene, a .txt/.maze ASCII "
               "maze or a Moving AI .map")
_CELL_HELP = "Grid cell size in metres for mazes and .map files (default: file header or 1.5)."
_WALL_HELP = "Wall height in metres for mazes and .map files (default 2.5)."
_MAX_CAMERA_ROWS = 12  # also the most moving boxes listed


def _summary(scene: Scene) -> str:
    w, d = scene.size_m
    moving = f", {scene.moving.n_boxes} moving boxes" if scene.moving.n_boxes else ""
    return (f"{scene.name}: {w:g} m x {d:g} m, {scene.n_boxes} boxes{moving}, "
            f"{len(scene.cameras)} cameras")


@scene_app.command("check")
def check(
    scene: str = typer.Argument(..., help=_SCENE_HELP),
    cell: float | None = typer.Option(None, "--cell", help=_CELL_HELP),
    wall_height: float | None = typer.Option(None, "--wall-height", help=_WALL_HELP),
) -> None:
    """Validate a scene: print OK and a summary, or every problem (exit code 2)."""
    s = load_scene(scene, cell_m=cell, wall_height_m=wall_height, check=False)
    problems = validate_scene(s)
    if problems:
        for p in problems:
            typer.echo(p)
        typer.echo(f"{len(problems)} problem{'s' if len(problems) != 1 else ''}")
        raise typer.Exit(2)
    typer.echo(f"OK {_summary(s)}")


def _xz(v: float, w: float) -> str:
    return f"({v:.2f}, {w:.2f})"


@scene_app.command("show")
def show(
    scene: str = typer.Argument(..., help=_SCENE_HELP),
    cell: float | None = typer.Option(None, "--cell", help=_CELL_HELP),
    wall_height: float | None = typer.Option(None, "--wall-height", help=_WALL_HELP),
    view_cell: float | None = typer.Option(
        None, "--view-cell", help="Metres per character of the top view (default: the grid)."),
) -> None:
    """Print a scene's boxes by kind, bounds, start, goal, cameras and a top view."""
    if view_cell is not None:
        float_option(view_cell, "--view-cell", LIMITS.min_cell_m, LIMITS.max_cell_m, unit="m")
    s = load_scene(scene, cell_m=cell, wall_height_m=wall_height, check=False)
    if view_cell is not None:
        w, d = s.size_m
        check_grid(math.ceil(w / view_cell), math.ceil(d / view_cell),
                   f"the top view at --view-cell {view_cell:g}")
    console = Console(highlight=False)
    b = s.bounds
    info = Table(title=f"Scene {s.name}", show_header=False)
    info.add_row("source", s.source)
    info.add_row("bounds (minx, minz, maxx, maxz)", f"{b[0]:g}, {b[1]:g}, {b[2]:g}, {b[3]:g} m")
    info.add_row("start (x, z), heading",
                 f"{_xz(s.start[0], s.start[1])} m, {math.degrees(s.start[2]):.1f} deg")
    info.add_row("goal (x, z), radius", f"{_xz(s.goal[0], s.goal[1])} m, {s.goal[2]:g} m")
    if s.cell_m is not None:
        info.add_row("grid cell", f"{s.cell_m:g} m")
    console.print(info)

    kinds = Table(title="Boxes by kind")
    for col in ("kind", "count", "duck under", "y from (m)", "y to (m)"):
        kinds.add_column(col, justify="left" if col == "kind" else "right")
    for kind in s.kind_counts():
        rows = [i for i, k in enumerate(s.kinds) if k == kind]
        ys = s.boxes[rows][:, [1, 4]]
        kinds.add_row(kind, str(len(rows)), str(int(s.duck_under[rows].sum())),
                      f"{ys[:, 0].min():.2f}", f"{ys[:, 1].max():.2f}")
    console.print(kinds)
    if s.moving.n_boxes:
        console.print(_moving_table(s))

    cams = Table(title=f"Cameras ({len(s.cameras)})")
    for col in ("name", "position (m)", "target (m)", "fov (deg)", "view heading (deg)",
                "region (m)"):
        cams.add_column(col)
    for cam in s.cameras[:_MAX_CAMERA_ROWS]:
        p, t, r = cam.position, cam.target, cam.region
        cams.add_row(cam.name, f"{p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f}",
                     f"{t[0]:.1f}, {t[1]:.1f}, {t[2]:.1f}", f"{cam.fov_deg:.1f}",
                     f"{math.degrees(cam.view_heading_rad):.0f}",
                     f"{r[0]:g}, {r[1]:g}, {r[2]:g}, {r[3]:g}")
    if len(s.cameras) > _MAX_CAMERA_ROWS:
        cams.caption = f"... and {len(s.cameras) - _MAX_CAMERA_ROWS} more"
    console.print(cams)
    typer.echo("Top view (+X to the right, +Z down; # wall, b beam, t table, l low, p pillar, "
               "T tree, M moving box at time 0, S start, G goal):")
    typer.echo(top_view(s, cell_m=view_cell))


def _moving_table(s: Scene) -> Table:
    mv = s.moving
    table = Table(title=f"Moving boxes ({mv.n_boxes})")
    for col in ("#", "kind", "size x, y, z (m)", "path", "at time 0 (min corner, m)",
                "travel (m)"):
        table.add_column(col, justify="right" if col in ("#", "travel (m)") else "left")
    at0 = moving_boxes_at(mv, 0.0)
    for m in range(min(mv.n_boxes, _MAX_CAMERA_ROWS)):
        sz, p = mv.size[m], at0[m]
        table.add_row(str(m), mv.kinds[m], f"{sz[0]:g}, {sz[1]:g}, {sz[2]:g}",
                      period_text(mv, m), f"{p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}",
                      f"{travel_m(mv, m):.2f}")
    if mv.n_boxes > _MAX_CAMERA_ROWS:
        table.caption = f"... and {mv.n_boxes - _MAX_CAMERA_ROWS} more"
    return table


@scene_app.command("export")
def export(
    scene: str = typer.Argument(..., help=_SCENE_HELP),
    as_json: bool = typer.Option(False, "--json", help="JSON: boxes, start, goal, cameras."),
    as_toml: bool = typer.Option(False, "--toml", help="The TOML scene format."),
    as_ascii: bool = typer.Option(False, "--ascii", help="An ASCII maze on the grid."),
    out: Path | None = typer.Option(None, "--out", "-o", help="Write here instead of stdout."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing --out file."),
    cell: float | None = typer.Option(None, "--cell", help=_CELL_HELP),
    wall_height: float | None = typer.Option(None, "--wall-height", help=_WALL_HELP),
) -> None:
    """Write a scene as JSON (metres, degrees), TOML or an ASCII maze."""
    if as_json + as_toml + as_ascii != 1:
        raise InputError("choose exactly one of --json, --toml, --ascii")
    if out is not None and out.exists() and not force:
        raise InputError("exists; pass --force to overwrite it", path=str(out))
    s = load_scene(scene, cell_m=cell, wall_height_m=wall_height)
    if as_json:
        text = json.dumps(s.to_json_dict()) + "\n"
    elif as_toml:
        text = scene_to_toml(s)
    else:
        if s.moving.n_boxes:
            typer.echo(f"error: {s.source}: an ASCII maze cannot hold the scene's "
                       f"{s.moving.n_boxes} moving boxes (use --toml or --json)", err=True)
            raise typer.Exit(2)
        text = scene_to_ascii(s)
    if out is None:
        typer.echo(text, nl=False)
    else:
        write_atomic(out, text, force=force)
