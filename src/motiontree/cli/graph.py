"""``motiontree graph ...``: check, show and export motion graphs (spec files or built-ins)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from motiontree.cli._app import app
from motiontree.cli.options import float_option
from motiontree.errors import InputError
from motiontree.graph import MotionGraph, check_spec, load_graph
from motiontree.graph.build import BUILD_DEFAULTS, build_from_takes, summary_lines, write_spec
from motiontree.io import LIMITS, check_target, write_atomic

graph_app = typer.Typer(
    help="Check, show and export motion graphs (a TOML spec file or builtin:default).",
    no_args_is_help=True,
)
app.add_typer(graph_app, name="graph")

SPEC_HELP = "A graph spec TOML file, or builtin:default."


def summary(graph: MotionGraph) -> str:
    """One line: name, clip and transition counts, total clip time, connectivity."""
    total_s = float(np.sum(graph.clipset.n_frames)) / graph.clipset.fps
    connected = "strongly connected" if graph.is_strongly_connected() else "not strongly connected"
    return (
        f"{graph.name}: {graph.n_clips} clips, {graph.n_edges()} transitions, "
        f"{total_s:.1f} s of motion at {graph.clipset.fps:g} fps, {connected}"
    )


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


@graph_app.command("check")
def check(spec: str = typer.Argument(..., help=SPEC_HELP)) -> None:
    """Validate a graph: print a summary (exit 0) or every problem, one per line (exit 2)."""
    graph, problems = check_spec(spec)
    if problems:
        for p in problems:
            typer.echo(str(p))
        n_err = sum(p.severity == "error" for p in problems)
        n_warn = len(problems) - n_err
        typer.echo(f"{spec}: {_count(n_err, 'error')}, {_count(n_warn, 'warning')}")
        raise typer.Exit(2)
    assert graph is not None
    typer.echo(f"ok: {summary(graph)}")


@graph_app.command("show")
def show(spec: str = typer.Argument(..., help=SPEC_HELP)) -> None:
    """Print a table of the graph's clips and their successors."""
    graph = load_graph(spec)
    table = Table(title=summary(graph))
    for col, justify in (
        ("clip", "left"),
        ("frames", "right"),
        ("duration s", "right"),
        ("displacement m", "right"),
        ("turn deg", "right"),
        ("tags", "left"),
        ("successors", "left"),
    ):
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    for c, clip in enumerate(graph.clipset.clips):
        table.add_row(
            clip.name,
            str(clip.n_frames),
            f"{clip.duration_s:.2f}",
            f"{float(np.hypot(*clip.displacement)):.2f}",
            f"{math.degrees(clip.turn_rad):+.0f}",
            ", ".join(sorted(clip.tags)),
            ", ".join(graph.names[s] for s in graph.successors(c)) or "(none)",
        )
    Console().print(table)


@graph_app.command("export")
def export(
    spec: str = typer.Argument(..., help=SPEC_HELP),
    dot: bool = typer.Option(False, "--dot", help="Write Graphviz DOT text."),
    out: Path | None = typer.Option(None, "--out", help="Write to this file, not stdout."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing --out file."),
) -> None:
    """Export a graph (DOT) to stdout or a file."""
    if not dot:
        raise InputError("choose an export format: --dot")
    if out is not None:
        check_target(out, force)
    text = load_graph(spec).to_dot()
    if out is None:
        typer.echo(text, nl=False)
        return
    write_atomic(out, text, force=force)
    typer.echo(f"wrote {out}")


def _scale_option(text: str) -> str | float:
    if text == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and LIMITS.min_scale <= value <= LIMITS.max_scale):
        raise InputError(
            f"--scale must be 'auto' or a number in [{LIMITS.min_scale:g}, "
            f"{LIMITS.max_scale:g}] (metres per unit), got {text[:40]!r}"
        )
    return value


@graph_app.command("build")
def build(
    takes: list[Path] = typer.Argument(..., help="BVH takes, all on one skeleton."),
    out: Path = typer.Option(..., "--out", help="Graph spec TOML file to write."),
    fps: float = typer.Option(
        BUILD_DEFAULTS.fps, "--fps", help="Frame rate every take is resampled to."
    ),
    scale: str = typer.Option(
        str(BUILD_DEFAULTS.scale), "--scale", help="Metres per BVH unit, or auto."
    ),
    threshold: float = typer.Option(
        BUILD_DEFAULTS.threshold_m,
        "--threshold",
        help="Largest pose distance for a transition, metres.",
    ),
    min_clip_s: float = typer.Option(
        BUILD_DEFAULTS.min_clip_s, "--min-clip-s", help="Shortest clip, seconds."
    ),
    blend_s: float = typer.Option(
        BUILD_DEFAULTS.blend_s, "--blend-s", help="Blend length of transitions, seconds."
    ),
    name: str = typer.Option("", "--name", help="Graph name (default: the file name)."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing --out file."),
) -> None:
    """Build a motion graph from BVH takes (pose distance, cuts, blended transitions, largest
    strongly connected component) and write it as a graph spec."""
    check_target(out, force)
    float_option(fps, "--fps", LIMITS.min_fps, LIMITS.max_fps, unit="frames per second")
    float_option(blend_s, "--blend-s", 0.0, LIMITS.max_blend_s, unit="s")
    float_option(threshold, "--threshold", 0.0, 100.0, lo_open=True, unit="m")
    float_option(min_clip_s, "--min-clip-s", 0.0, 3600.0, lo_open=True, unit="s")
    config = replace(
        BUILD_DEFAULTS,
        fps=fps,
        scale=_scale_option(scale),
        threshold_m=threshold,
        min_clip_s=min_clip_s,
        blend_s=blend_s,
    )
    result = build_from_takes(takes, config, name=name or out.stem)
    for line in summary_lines(result):
        typer.echo(line)
    write_spec(result, out, force=force)
    typer.echo(f"wrote {out}")
