"""Every plot of the experiments, drawn with matplotlib's Agg backend from the saved CSVs.

Glossary:
- Top views show the ground with ``x`` to the right and ``z`` growing down the page, as the
  ASCII mazes are written (rows run along +Z); metres on both axes.
- Side views show height ``y`` (metres) against the ground axis, ``x`` or ``z``, closest to the
  avatar's heading.
- Strategy colours are fixed by number (``STRATEGY_COLORS``) in every figure.

Nothing here runs an experiment; each function reads a CSV (or rows read from one) and writes
a PNG. Figures are built on ``matplotlib.figure.Figure`` directly, so no global pyplot state
or display is touched.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from PIL import Image

from motiontree.control import read_trajectory
from motiontree.errors import InputError
from motiontree.experiments.common import read_csv
from motiontree.experiments.tree_size import read_tree_size_csv
from motiontree.io import write_atomic

STRATEGY_COLORS = {0: "#7f7f7f", 1: "#1f77b4", 2: "#17becf", 3: "#d62728", 4: "#9467bd"}
STRATEGY_MARKERS = {0: "o", 1: "s", 2: "D", 3: "^", 4: "v"}
STRATEGY_LABELS = {
    0: "type 0 breadth-first", 1: "type 1 command (re-sorted)", 2: "type 2 command (fixed)",
    3: "type 3 statistics", 4: "type 4 hybrid",
}
KIND_COLORS = {"wall": "#9a9a9a", "beam": "#e08a1e", "table": "#8c5a2b", "leg": "#8c5a2b",
               "low": "#c0392b"}
_DPI = 100


def _save(fig: Figure, out: str | Path) -> Path:
    """Write ``fig`` as a PNG with a 256-colour palette: plots have few colours, and the
    palette keeps the committed figures small."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=_DPI, format="png")
    buf.seek(0)
    with Image.open(buf) as img:
        return _write_palette_png(img, out)


def _write_palette_png(img: Image.Image, out: str | Path) -> Path:
    """``img`` as a 256-colour PNG at ``out``, written atomically (``motiontree.io``): a
    regular file there is replaced (the experiments check ``--force`` before they start)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    img.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(
        buf, format="PNG", optimize=True)
    return write_atomic(out, buf.getvalue(), force=True)


def shrink_png(src: str | Path, out: str | Path) -> Path:
    """Copy the picture ``src`` to ``out`` as a 256-colour PNG (rendered stills for the docs)."""
    with Image.open(src) as img:
        return _write_palette_png(img, out)


def draw_tree_size(ax: Any, rows: Sequence[dict[str, Any]], title: str | None = None) -> None:
    """One line per strategy: mean tree size against frame interval."""
    top = 0.0
    for s in sorted({int(r["strategy"]) for r in rows}):
        rs = sorted((r for r in rows if int(r["strategy"]) == s), key=lambda r: r["interval_ms"])
        x = [r["interval_ms"] for r in rs]
        y = [r["mean_tree_size"] for r in rs]
        top = max(top, *y)
        ax.plot(x, y, marker=STRATEGY_MARKERS.get(s, "o"), ms=4.5, lw=1.5, mfc="none",
                color=STRATEGY_COLORS.get(s, "k"), label=STRATEGY_LABELS.get(s, f"type {s}"))
    ax.set_xlabel("frame interval (ms)")
    ax.set_ylabel("mean tree size (nodes)")
    # Room above the lines for the legend.
    ax.set_ylim(0, 1.25 * top if top > 0 else 1.0)
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)


def _limit_note(rows: Sequence[dict[str, Any]]) -> str:
    cut = max((r.get("frac_cutoff", 0.0) for r in rows), default=0.0)
    full = max((r.get("frac_full", 0.0) for r in rows), default=0.0)
    notes = []
    if cut > 0.5:
        notes.append(f"depth cut-off stops growth in up to {cut:.0%} of frames")
    if full > 0.5:
        notes.append(f"capacity stops growth in up to {full:.0%} of frames")
    return "; ".join(notes)


def plot_tree_size(csv_path: str | Path, out: str | Path, title: str | None = None) -> Path:
    """``tree_size.png`` from a ``tree_size.csv`` (like the paper's Fig. 9)."""
    rows = read_tree_size_csv(csv_path)
    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.add_subplot(1, 1, 1)
    r0 = rows[0]
    draw_tree_size(ax, rows, title or f"tree size: {r0['mode']} replay, {r0['budget']} budget")
    ax.legend(fontsize=8, loc="best")
    note = _limit_note(rows)
    if note:
        ax.text(0.02, 0.02, note, transform=ax.transAxes, fontsize=7, color="#a33")
    fig.tight_layout()
    return _save(fig, out)


def plot_tree_size_panels(panels: Sequence[tuple[str | Path, str]], out: str | Path,
                          ncols: int = 2) -> Path:
    """Several ``tree_size.csv`` side by side, one panel each ``(csv, title)``, one legend."""
    n = len(panels)
    nrows = int(math.ceil(n / ncols))
    fig = Figure(figsize=(5.0 * ncols, 3.6 * nrows + 0.5))
    axes = []
    for i, (path, title) in enumerate(panels):
        ax = fig.add_subplot(nrows, ncols, i + 1)
        rows = read_tree_size_csv(path)
        draw_tree_size(ax, rows, title)
        note = _limit_note(rows)
        if note:
            ax.text(0.02, 0.03, note, transform=ax.transAxes, fontsize=7, color="#a33")
        axes.append(ax)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return _save(fig, out)


def draw_walls(ax: Any, scene: Any, window: Sequence[float] | None = None) -> None:
    """Box footprints of ``scene`` on a top view (``x`` right, ``z`` down)."""
    for b, k in zip(scene.boxes, scene.kinds, strict=True):
        if window is not None and (b[3] < window[0] or b[0] > window[2] or b[5] < window[1]
                                   or b[2] > window[3]):
            continue
        low = k != "wall"
        ax.add_patch(Rectangle((b[0], b[2]), b[3] - b[0], b[5] - b[2], lw=0,
                               color=KIND_COLORS.get(k, "#555"), alpha=0.55 if low else 1.0))
    bd = scene.bounds
    ax.add_patch(Rectangle((bd[0], bd[1]), bd[2] - bd[0], bd[3] - bd[1], fill=False, lw=0.8,
                           color="#444"))


def _top_axes(ax: Any, window: Sequence[float]) -> None:
    ax.set_xlim(window[0], window[2])
    ax.set_ylim(window[3], window[1])  # z grows down the page
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.tick_params(labelsize=7)


def plot_positions(csv_path: str | Path, scene: Any, out: str | Path,
                   info: dict[str, Any] | None = None) -> Path:
    """One top-view panel per strategy: where the clips of the tree's nodes end, coloured by
    depth, over the scene's walls (like the paper's Fig. 10)."""
    rows = read_csv(csv_path)
    if not rows:
        raise InputError("the positions table has no rows", str(csv_path))
    strategies = list(dict.fromkeys(int(r["strategy"]) for r in rows))
    ex = np.array([float(r["end_x"]) for r in rows])
    ez = np.array([float(r["end_z"]) for r in rows])
    sx = np.array([float(r["start_x"]) for r in rows])
    sz = np.array([float(r["start_z"]) for r in rows])
    depth = np.array([int(r["depth"]) for r in rows])
    strat = np.array([int(r["strategy"]) for r in rows])
    pad = 1.5
    window = [min(ex.min(), sx.min()) - pad, min(ez.min(), sz.min()) - pad,
              max(ex.max(), sx.max()) + pad, max(ez.max(), sz.max()) + pad]
    # A square window, so that every panel has the same scale and shape.
    cx, cz = (window[0] + window[2]) / 2, (window[1] + window[3]) / 2
    half = max(window[2] - window[0], window[3] - window[1]) / 2
    window = [cx - half, cz - half, cx + half, cz + half]
    # Keep the square on the floor where the floor is large enough.
    bd = scene.bounds
    for lo_i, hi_i, lo_b, hi_b in ((0, 2, bd[0] - 0.5, bd[2] + 0.5), (1, 3, bd[1] - 0.5,
                                                                        bd[3] + 0.5)):
        if window[hi_i] - window[lo_i] <= hi_b - lo_b:
            shift = max(0.0, lo_b - window[lo_i]) - max(0.0, window[hi_i] - hi_b)
            window[lo_i] += shift
            window[hi_i] += shift
    n = len(strategies)
    fig = Figure(figsize=(2.9 * n + 0.9, 3.6), layout="constrained")
    vmax = max(1, int(depth.max()))
    sc = None
    for i, s in enumerate(strategies):
        ax = fig.add_subplot(1, n, i + 1)
        draw_walls(ax, scene, window)
        m = strat == s
        order = np.argsort(-depth[m])  # shallow nodes drawn last, on top
        sc = ax.scatter(ex[m][order], ez[m][order], c=depth[m][order], s=3, cmap="viridis",
                        vmin=0, vmax=vmax, lw=0, rasterized=True)
        root = np.flatnonzero(m & (depth == 0))
        if info and "root" in info:
            x0, z0 = info["root"][0], info["root"][2]
        elif len(root):
            x0, z0 = sx[root[0]], sz[root[0]]
        else:
            x0 = z0 = float("nan")
        ax.plot([x0], [z0], marker="*", ms=10, color="#d62728", mec="k", mew=0.5)
        if info and "command_world" in info:
            u = np.asarray(info["command_world"], dtype=np.float64)
            if np.hypot(*u) > 0:
                u = 2.0 * u / np.hypot(*u)
                ax.annotate("", xy=(x0 + u[0], z0 + u[1]), xytext=(x0, z0),
                            arrowprops={"arrowstyle": "-|>", "color": "#d62728", "lw": 1.6})
        _top_axes(ax, window)
        ax.set_title(f"{STRATEGY_LABELS.get(s, f'type {s}')}\n{int(m.sum())} nodes", fontsize=9)
        if i:
            ax.set_ylabel("")
    if sc is not None:
        cb = fig.colorbar(sc, ax=fig.axes, shrink=0.8, pad=0.01)
        cb.set_label("depth below the root", fontsize=8)
        cb.ax.tick_params(labelsize=7)
    frame = rows[0]["frame"]
    t = float(rows[0]["t"])
    fig.suptitle(f"future root positions in the tree at frame {frame} (t = {t:.2f} s); "
                 "star: avatar, arrow: command", fontsize=10)
    return _save(fig, out)


def _stick(ax: Any, pts: np.ndarray, parents: np.ndarray, a: int, b: int, color: str) -> None:
    for j, p in enumerate(parents):
        if p >= 0:
            ax.plot([pts[j, a], pts[p, a]], [pts[j, b], pts[p, b]], color=color, lw=1.4)
    ax.plot(pts[:, a], pts[:, b], ".", color=color, ms=2.5)


def draw_still(fig: Figure, row: dict[str, str], pose_rows: Sequence[dict[str, str]],
               scene: Any, slot: tuple[int, int, int],
               trajectory: dict[str, np.ndarray] | None = None) -> None:
    """A top view and a side view of one pass (``versatile.csv`` row, its pose rows) into
    subplots ``slot`` and ``slot + 1`` of ``fig``; with the run's ``trajectory`` the top view
    shows the root's track, the pass itself in bold."""
    nrows, ncols, k = slot
    pts = np.array([[float(p["x"]), float(p["y"]), float(p["z"])] for p in pose_rows])
    parents = np.array([int(p["parent"]) for p in pose_rows], dtype=np.int64)
    x, z, h = float(row["x"]), float(row["z"]), float(row["heading"])
    top = fig.add_subplot(nrows, ncols, k)
    win = [x - 3.0, z - 3.0, x + 3.0, z + 3.0]
    draw_walls(top, scene, win)
    if trajectory is not None:
        tt = trajectory["t"]
        near = np.abs(tt - float(row["time"])) <= 6.0
        on = (tt >= float(row["start_time"])) & (tt <= float(row["end_time"]))
        top.plot(trajectory["root_x"][near], trajectory["root_z"][near], color="#888", lw=0.9)
        top.plot(trajectory["root_x"][on], trajectory["root_z"][on], color="#e377c2", lw=2.2)
    if len(pts):
        _stick(top, pts, parents, 0, 2, "#1f4e9c")
    top.annotate("", xy=(x + 0.8 * math.sin(h), z + 0.8 * math.cos(h)), xytext=(x, z),
                 arrowprops={"arrowstyle": "->", "color": "#1f4e9c"})
    _top_axes(top, win)
    top.set_title(f"{row['obstacle']} ({row['pass']}) at {float(row['time']):.1f} s\n"
                  f"top view: {row['clip']}", fontsize=8)
    side = fig.add_subplot(nrows, ncols, k + 1)
    along_x = abs(math.sin(h)) >= abs(math.cos(h))
    a = 0 if along_x else 2
    centre = x if along_x else z
    lateral = z if along_x else x
    for b, kind in zip(scene.boxes, scene.kinds, strict=True):
        lat_lo, lat_hi = (b[2], b[5]) if along_x else (b[0], b[3])
        lo, hi = (b[0], b[3]) if along_x else (b[2], b[5])
        # Only what stands across the avatar's line: walls beside it would hide the view.
        if kind == "wall" or not (lat_lo - 0.6 <= lateral <= lat_hi + 0.6):
            continue
        if hi < centre - 3 or lo > centre + 3:
            continue
        side.add_patch(Rectangle((lo, b[1]), hi - lo, b[4] - b[1], lw=0,
                                 color=KIND_COLORS.get(kind, "#555"), alpha=0.8))
    if len(pts):
        _stick(side, pts, parents, a, 1, "#1f4e9c")
    head = float(row["head_height"])
    side.axhline(head, color="#1f4e9c", lw=0.8, ls="--")
    side.axhline(0.0, color="#444", lw=1.0)
    side.set_xlim(centre - 3.0, centre + 3.0)
    side.set_ylim(-0.05, 2.3)
    side.set_aspect("equal")
    side.tick_params(labelsize=7)
    side.set_xlabel(f"{'x' if along_x else 'z'} (m)")
    side.set_ylabel("y (m)")
    side.set_title(f"side view: head {head:.2f} m, box {float(row['box_min_y']):.2f}-"
                   f"{float(row['box_max_y']):.2f} m", fontsize=8)


def plot_versatile(csv_path: str | Path, poses_path: str | Path, scene: Any,
                   out_dir: str | Path, trajectory_path: str | Path | None = None) -> list[Path]:
    """One still per pass (``still_<obstacle>.png``) and all of them in ``versatile.png``;
    ``trajectory_path``: the run's ``trajectory.csv`` for the tracks."""
    rows = read_csv(csv_path)
    poses = read_csv(poses_path)
    traj = read_trajectory(trajectory_path) if trajectory_path is not None else None
    out_dir = Path(out_dir)
    written = []
    for r in rows:
        fig = Figure(figsize=(7.2, 3.2))
        draw_still(fig, r, [p for p in poses if p["obstacle"] == r["obstacle"]], scene, (1, 2, 1),
                   traj)
        fig.tight_layout()
        written.append(_save(fig, out_dir / f"still_{r['obstacle']}.png"))
    if rows:
        fig = Figure(figsize=(7.2, 3.0 * len(rows)))
        for i, r in enumerate(rows):
            draw_still(fig, r, [p for p in poses if p["obstacle"] == r["obstacle"]], scene,
                       (len(rows), 2, 2 * i + 1), traj)
        fig.tight_layout()
        written.append(_save(fig, out_dir / "versatile.png"))
    return written
