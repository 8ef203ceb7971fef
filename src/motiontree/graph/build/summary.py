"""The build's summary for the command line: counts, turn histogram and warnings."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from motiontree.graph.build.assemble import GraphBuild
from motiontree.graph.build.config import BUILD_DEFAULTS
from motiontree.graph.model import MotionGraph


def turn_histogram(
    graph: MotionGraph, bin_deg: float = BUILD_DEFAULTS.histogram_bin_deg
) -> list[tuple[float, float, int]]:
    """Clips per bin of their turn: ``(low_deg, high_deg, count)`` over bins of ``bin_deg``
    from the sharpest right turn to the sharpest left turn (positive is left)."""
    turns = np.degrees(graph.clipset.end_pose[:, 2])
    lo = math.floor(turns.min() / bin_deg - 0.5) + 0.5
    hi = math.ceil(turns.max() / bin_deg - 0.5) + 0.5
    edges = np.arange(lo, hi + 1e-9, 1.0) * bin_deg
    if len(edges) < 2:
        edges = np.array([lo, lo + 1.0]) * bin_deg
    counts, _ = np.histogram(turns, bins=edges)
    return [
        (float(a), float(b), int(n)) for a, b, n in zip(edges[:-1], edges[1:], counts, strict=True)
    ]


def build_warnings(build: GraphBuild) -> list[str]:
    """What the user should know about the graph built: missing turn directions, no clip to
    stop or stand on, validation warnings."""
    cfg = build.config
    g = build.graph
    out = []
    turns = np.degrees(g.clipset.end_pose[:, 2])
    if not np.any(turns >= cfg.turn_warn_deg):
        out.append(
            f"no clip turns left by {cfg.turn_warn_deg:g} degrees or more: the graph cannot "
            "serve a 'left' command well; add takes that turn left"
        )
    if not np.any(turns <= -cfg.turn_warn_deg):
        out.append(
            f"no clip turns right by {cfg.turn_warn_deg:g} degrees or more: the graph cannot "
            "serve a 'right' command well; add takes that turn right"
        )
    if not any({"idle", "stay", "stop"} & c.tags for c in g.clipset.clips):
        out.append(
            "no clip stays put or stops (tags idle, stay, stop): the avatar cannot come to "
            "rest, and the planner has no clip to fall back on when every branch is blocked"
        )
    out += [p.message for p in build.problems]
    return out


def summary_lines(build: GraphBuild) -> list[str]:
    """The build's summary for people, one line each (the CLI prints them)."""
    cfg = build.config
    g = build.graph
    kept_frames = int(np.sum(g.clipset.n_frames))
    kept_edges = build.kept_edges
    trans = [e for e in kept_edges if e.kind == "transition"]
    lines = [
        f"takes: {len(build.takes)}, {build.frames_in} frames at {cfg.fps:g} fps "
        f"({build.frames_in / cfg.fps:.1f} s); scale {build.scale_note}",
        f"pose distance: {build.candidates} candidate transitions (local minima below "
        f"{cfg.threshold_m:g} m) in {build.timings_s.get('distance', 0.0):.2f} s",
        f"cut: {len(build.clips)} clips of at least {cfg.min_clip_s:g} s, "
        f"{sum(e.kind == 'transition' for e in build.edges)} transitions kept after cutting"
        + (
            f" ({build.slide_dropped} more left out: a foot slid over {100 * cfg.max_slide_m:g} cm)"
            if build.slide_dropped
            else ""
        ),
        f"kept (largest strongly connected component): {g.n_clips} clips, {len(trans)} "
        f"transitions + {len(kept_edges) - len(trans)} continuations, "
        f"{kept_frames / cfg.fps:.1f} s of motion "
        f"({100 * kept_frames / max(1, build.frames_in):.0f}% of the frames in)",
    ]
    if trans:
        slides = np.array([e.slide_m for e in trans]) * 100
        lines.append(
            f"foot slide over a blend of {cfg.blend_s:g} s: median {np.median(slides):.1f} cm, "
            f"max {slides.max():.1f} cm (the takes themselves: median "
            f"{100 * build.take_slide_m:.1f} cm over as many frames)"
        )
    by_reason: dict[str, list[str]] = {}
    for clip, why in build.dropped:
        by_reason.setdefault(why, []).append(clip)
    for why, clips in sorted(by_reason.items(), key=lambda kv: -len(kv[1])):
        shown = ", ".join(clips[:4]) + (f" and {len(clips) - 4} more" if len(clips) > 4 else "")
        lines.append(f"dropped {len(clips)} clip(s), {why}: {shown}")
    used = Counter(build.takes[build.clips[int(c)].take].name for c in build.kept)
    lost = [t.name for t in build.takes if t.name not in used]
    if lost:
        lines.append("takes with no clip kept: " + ", ".join(lost))
    tags = Counter(t for c in g.clipset.clips for t in c.tags)
    lines.append("tags: " + ", ".join(f"{t} {n}" for t, n in sorted(tags.items())))
    lines.append("turn per clip (degrees, + is left):")
    hist = turn_histogram(g, cfg.histogram_bin_deg)
    top = max(n for _, _, n in hist) or 1
    for lo, hi, n in hist:
        bar = "#" * max(1 if n else 0, round(30 * n / top))
        lines.append(f"  {lo:+6.0f} .. {hi:+6.0f}  {n:3d} {bar}")
    lines.append(f"built in {build.timings_s.get('total', 0.0):.2f} s")
    lines += [f"warning: {w}" for w in build_warnings(build)]
    return lines
