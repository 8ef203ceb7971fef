"""``motiontree library ...``: list, export and draw the built-in procedural motion library.

Each command imports the library (about 0.1 s) and matplotlib when it runs, so the other
commands start without them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from motiontree.cli._app import app
from motiontree.cli.extras import require_extra
from motiontree.errors import InputError
from motiontree.io import check_target, replacing

library_app = typer.Typer(help="The built-in procedural motion library.", no_args_is_help=True)
app.add_typer(library_app, name="library")


def _clips_named(names: list[str] | None):  # type: ignore[no-untyped-def]
    from motiontree.motion.library import builtin_clips

    clips = builtin_clips(full=True, segment_turns=True)
    if not names:
        return clips
    known = {c.name: c for c in clips}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputError(
            f"unknown clip {unknown[0]!r}; built-in clips are: {', '.join(sorted(known))}"
        )
    return [known[n] for n in names]


SHOW_HEADERS = (
    "clip",
    "from",
    "to",
    "frames",
    "s",
    "dx",
    "dz",
    "turn",
    "head top",
    "slide max",
    "slide mean",
    "tags",
)


def library_rows() -> list[tuple[str, ...]]:
    """One row of ``SHOW_HEADERS`` per built-in clip (``FULL_CLIP_TABLE`` order), measured."""
    from motiontree.motion.library import CLIP_INFO, builtin_clips, clip_stats

    rows: list[tuple[str, ...]] = []
    for clip in builtin_clips(full=True, segment_turns=True):
        s = clip_stats(clip)
        info = CLIP_INFO[clip.name]
        rows.append(
            (
                clip.name,
                info.start,
                info.end,
                str(s.frames),
                f"{s.duration_s:.2f}",
                f"{s.displacement_m[0]:+.2f}",
                f"{s.displacement_m[1]:+.2f}",
                f"{s.turn_deg:+.1f}",
                f"{s.head_top_min_m:.2f}-{s.head_top_max_m:.2f}",
                f"{100 * s.slide_max_m:.2f}",
                f"{100 * s.slide_mean_m:.2f}",
                ",".join(info.tags),
            )
        )
    return rows


@library_app.command("show")
def show(
    markdown: bool = typer.Option(
        False, "--markdown", help="Print a Markdown table (the one in docs/LIBRARY.md)."
    ),
) -> None:
    """Print the built-in clips with measured displacement, turn, head height and foot sliding."""
    from rich.console import Console
    from rich.table import Table

    rows = library_rows()
    if markdown:
        print("| " + " | ".join(SHOW_HEADERS) + " |")
        print("|" + "---|" * len(SHOW_HEADERS))
        for row in rows:
            print("| " + " | ".join(row) + " |")
        return
    table = Table(title="built-in motion library (30 fps; metres, degrees, cm)")
    for col in SHOW_HEADERS:
        left = col in ("clip", "from", "to", "tags")
        table.add_column(col, justify="left" if left else "right", no_wrap=True)
    for row in rows:
        table.add_row(*row)
    console = Console()
    if not console.is_terminal:
        # Piped output has no width to fit; keep every row on one line.
        console = Console(width=160)
    console.print(table)


_FORCE = typer.Option(False, "--force", help="Replace files of the same names in the folder.")


@library_app.command("export")
def export(
    directory: Path = typer.Argument(..., help="Folder to write one BVH file per clip into."),
    clip: list[str] = typer.Option(None, "--clip", help="Only these clips (repeatable)."),
    force: bool = _FORCE,
) -> None:
    """Write each built-in clip as a BVH file (metres, Y up, 30 fps), e.g. to open in Blender.

    Every file is written before any is renamed into place; an existing file is replaced only
    with --force (and never a folder or device of the same name)."""
    from motiontree.motion.bvh import format_bvh
    from motiontree.motion.library import builtin_motions

    clips = _clips_named(clip)
    targets = _targets(directory, [f"{c.name}.bvh" for c in clips], force)
    motions = builtin_motions(full=True, segment_turns=True)
    _make_folder(directory)
    with replacing(targets, force) as temps:
        for c, tmp in zip(clips, temps, strict=True):
            motion = motions[c.name]
            # The extra last frame belongs to the successor; the file holds the clip's own
            # frames.
            tmp.write_text(format_bvh(motion.frames(0, motion.n_frames - 1)), encoding="utf-8")
    print(f"wrote {len(clips)} BVH files to {directory}")


@library_app.command("render")
def render(
    directory: Path = typer.Argument(..., help="Folder to write one PNG contact sheet per clip."),
    clip: list[str] = typer.Option(None, "--clip", help="Only these clips (repeatable)."),
    frames: int = typer.Option(6, "--frames", min=2, max=24, help="Poses per sheet."),
    force: bool = _FORCE,
) -> None:
    """Draw each clip as stick figures from the side, the front and above (PNG per clip).

    Every sheet is drawn before any is renamed into place; an existing file is replaced only
    with --force."""
    require_extra("library render", "plots")
    clips = _clips_named(clip)
    targets = _targets(directory, [f"{c.name}.png" for c in clips], force)
    _make_folder(directory)
    with replacing(targets, force) as temps:
        for c, tmp in zip(clips, temps, strict=True):
            render_contact_sheet(c, tmp, frames)
    print(f"wrote {len(clips)} contact sheets to {directory}")



def _targets(directory: Path, names: list[str], force: bool) -> list[Path]:
    """The files ``names`` in ``directory`` if they may be written: the folder is a folder or
    can be made one, and each is absent or (with ``force``) a regular file."""
    if directory.exists() and not directory.is_dir():
        raise InputError("is not a folder", str(directory))
    above = next((p for p in directory.absolute().parents if p.exists()), None)
    if not directory.exists() and above is not None and not above.is_dir():
        raise InputError(f"cannot create the folder: {above} is a file", str(directory))
    paths = [directory / n for n in names]
    there = [p.name for p in paths if p.exists() or p.is_symlink()]
    if there and not force:
        shown = ", ".join(there[:3]) + (f" and {len(there) - 3} more" if len(there) > 3 else "")
        raise InputError(f"already holds {shown}; use --force to replace them", str(directory))
    for p in paths:
        if p.exists() or p.is_symlink():
            check_target(p, force)
    return paths


def _make_folder(directory: Path) -> None:
    """Create ``directory`` (and its parents); ``InputError`` naming it if that fails."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"cannot create folder: {exc.strerror or exc}", path=str(directory)
        ) from None


def _bones(parents: np.ndarray) -> list[tuple[int, int]]:
    return [(int(p), j) for j, p in enumerate(parents) if p >= 0]


def render_contact_sheet(clip, path: Path, n_poses: int = 6) -> None:  # type: ignore[no-untyped-def]
    """Save a PNG of ``clip``: ``n_poses`` poses from the side and the front, and a top view.

    Side view: forward (clip +Z) to the right, up; front view: the body's left (+X) to the
    right as the camera sees it from in front. The top view shows the root path, every ball
    of the foot position (dots: in contact) and the drawn poses. Left limbs blue, right red.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from motiontree.motion.library import CONTACT_HEIGHT_M, DEFAULT_GAIT

    pos = clip.positions.astype(np.float64)
    names = list(clip.joint_names)
    bones = _bones(clip.parents)
    picks = np.linspace(0, clip.n_frames - 1, n_poses).round().astype(int)

    def colour(j: int) -> str:
        n = names[j]
        return "tab:blue" if n.startswith("Left") else "tab:red" if n.startswith("Right") else "k"

    fig = plt.figure(figsize=(2.2 * n_poses, 9.0))
    grid = fig.add_gridspec(3, n_poses, height_ratios=[1.0, 1.0, 1.3])
    top = DEFAULT_GAIT.top_margin_m
    head = names.index("Head_End")
    for k, f in enumerate(picks):
        p = pos[f]
        centre = p[0]
        for row, (ax_h, sign, label) in enumerate(((2, 1.0, "side"), (0, 1.0, "front"))):
            ax = fig.add_subplot(grid[row, k])
            for a, b in bones:
                ax.plot(
                    sign * (p[[a, b], ax_h] - centre[ax_h]), p[[a, b], 1], color=colour(b), lw=2
                )
            ax.scatter(
                sign * (p[head, ax_h] - centre[ax_h]),
                p[head, 1] + top * 0.5,
                s=180,
                facecolors="none",
                edgecolors="k",
            )
            ax.axhline(0.0, color="0.5", lw=1)
            ax.axhline(1.2, color="tab:orange", lw=0.8, ls="--")
            ax.set_xlim(-0.9, 0.9)
            ax.set_ylim(-0.05, 1.9)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([0, 0.5, 1.0, 1.5] if k == 0 else [])
            ax.set_title(f"{label} f{f}", fontsize=8)
    ax = fig.add_subplot(grid[2, :])
    ax.plot(clip.root_track[:, 0], clip.root_track[:, 1], color="k", lw=1, label="root")
    for side, col in (("Left", "tab:blue"), ("Right", "tab:red")):
        toe = pos[:, names.index(f"{side}ToeBase")]
        low = toe[:, 1] < CONTACT_HEIGHT_M
        ax.plot(toe[:, 0], toe[:, 2], color=col, lw=0.6, alpha=0.6)
        ax.scatter(toe[low, 0], toe[low, 2], s=6, color=col)
    for f in picks:
        for a, b in bones:
            ax.plot(pos[f, [a, b], 0], pos[f, [a, b], 2], color=colour(b), lw=0.8, alpha=0.7)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, body's left at frame 0)")
    ax.set_ylabel("z (m, forward at frame 0)")
    ax.invert_xaxis()  # seen from above with +Z up the page, +X (the left) is to the left
    end = clip.end_pose
    ax.set_title(
        f"{clip.name}: {clip.n_frames} frames, end pose dx={end[0]:+.2f} dz={end[1]:+.2f} "
        f"turn={np.rad2deg(end[2]):+.1f} deg",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=80, format="png")
    plt.close(fig)
