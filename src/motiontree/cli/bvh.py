"""``motiontree bvh ...``: inspect BVH files."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

from motiontree.cli._app import app
from motiontree.motion.bvh import detect_tpose, read_bvh
from motiontree.motion.units import detect_units

bvh_app = typer.Typer(help="Inspect BVH motion capture files.", no_args_is_help=True)
app.add_typer(bvh_app, name="bvh")

_UNIT_LABELS = {
    "m": "metres",
    "cm": "centimetres",
    "mm": "millimetres",
    "inch": "inches",
    "cmu": "CMU ASF units (1/0.45 inch)",
}


def bvh_summary(path: Path) -> dict[str, Any]:
    """What ``bvh info`` reports about one file, as plain JSON-ready values."""
    motion = read_bvh(path)
    joints = ~motion.is_end_site
    orders = Counter(
        "".join(c[0] for c in ch if c.endswith("rotation"))
        for ch, real in zip(motion.channels, joints, strict=True)
        if real
    )
    moved = sum(
        1
        for j, ch in enumerate(motion.channels)
        if motion.parents[j] >= 0 and any(c.endswith("position") for c in ch)
    )
    summary: dict[str, Any] = {
        "file": str(path),
        "joints": int(joints.sum()),
        "end_sites": int(motion.is_end_site.sum()),
        "channels": sum(len(ch) for ch in motion.channels),
        "frames": motion.n_frames,
        "fps": motion.fps,
        "duration_s": motion.duration_s,
        "rotation_orders": {k or "none": v for k, v in sorted(orders.items())},
        "non_root_position_channels": moved,
        "tpose_first_frame": detect_tpose(motion),
        "units": None,
        "scale_m_per_unit": None,
        "height_m": None,
    }
    if motion.n_frames > 0:
        guess = detect_units(motion)
        summary.update(units=guess.name, scale_m_per_unit=guess.scale, height_m=guess.height_m)
    return summary


@bvh_app.command("info")
def info(
    file: Path = typer.Argument(..., help="The BVH file."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Skeleton, frame count and rate, duration, units guess and standing height of FILE."""
    s = bvh_summary(file)
    if as_json:
        typer.echo(json.dumps(s))
        return
    table = Table(title=file.name, show_header=False)
    table.add_column("what", style="bold")
    table.add_column("value")
    joints = f"{s['joints']} (+{s['end_sites']} end sites), {s['channels']} channels"
    table.add_row("joints", joints)
    table.add_row("frames", f"{s['frames']} at {s['fps']:g} fps, {s['duration_s']:.3f} s")
    orders = ", ".join(f"{k} x{v}" for k, v in s["rotation_orders"].items())
    table.add_row("rotation orders", orders)
    if s["non_root_position_channels"]:
        table.add_row("position channels", f"on {s['non_root_position_channels']} non-root joints")
    if s["units"] is not None:
        label = _UNIT_LABELS.get(s["units"], s["units"])
        table.add_row("units (guess)", f"{label}, {s['scale_m_per_unit']:.6g} m per unit")
        table.add_row("standing height", f"{s['height_m']:.2f} m")
    table.add_row("T-pose frame 0", "yes" if s["tpose_first_frame"] else "no")
    Console().print(table)
