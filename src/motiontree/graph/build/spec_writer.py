"""Writing a build as a graph spec (TOML) that ``graph.spec`` reads back to the same graph."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from motiontree.graph.build.assemble import GraphBuild, graph_of_spec
from motiontree.io import check_target, replacing
from motiontree.toml_writer import toml_float, toml_str


def spec_text(build: GraphBuild, out: Path) -> str:
    """The graph spec TOML of ``build`` for a file at ``out`` (take paths relative to it)."""
    out_dir = out.resolve().parent
    cfg = build.config
    g = build.graph
    n_trans = sum(t.blend_s is None for t in build.spec.transitions)
    lines = [
        f"# Motion graph built by 'motiontree graph build' from {len(build.takes)} take(s):",
        f"# {g.n_clips} clips, {n_trans} blended transitions, and the continuations of each take.",
        "# Clip names are <take>:<first frame>-<end frame> (file frames). Tags were set from",
        '# each clip\'s speed and turn; edit them freely (e.g. tags = ["crouch", "walk"]).',
        "# A clip may be renamed if its transitions are renamed with it.",
        "",
        "[graph]",
        f"name = {toml_str(build.spec.name or out.stem)}",
        f"fps = {toml_float(cfg.fps)}",
        f"scale = {toml_float(build.scale)}  # {build.scale_note}",
        f"blend_s = {toml_float(cfg.blend_s)}",
    ]
    for cs in build.spec.clips:
        assert cs.file is not None and cs.frames is not None
        try:
            rel = os.path.relpath(cs.file, out_dir)
        except ValueError:  # another drive on Windows
            rel = cs.file
        lines += [
            "",
            "[[clip]]",
            f"name = {toml_str(cs.name)}",
            f"file = {toml_str(Path(rel).as_posix())}",
            f"frames = [{cs.frames[0]}, {cs.frames[1]}]",
            "tags = [" + ", ".join(toml_str(t) for t in cs.tags or ()) + "]",
        ]
    for ts, e in zip(build.spec.transitions, build.kept_edges, strict=True):
        lines += ["", "[[transition]]"]
        if e.kind == "continue":
            lines.append("# the take plays on")
        else:
            lines.append(
                f"# pose distance {e.distance_m:.3f} m, foot slide over the blend "
                f"{100 * e.slide_m:.1f} cm"
            )
        lines += [f"from = {toml_str(ts.sources[0])}", f"to = {toml_str(ts.targets[0])}"]
        if ts.blend_s is not None:
            lines.append(f"blend_s = {toml_float(ts.blend_s)}")
    return "\n".join(lines) + "\n"


def write_spec(build: GraphBuild, out: str | Path, force: bool = False) -> Path:
    """Write the spec of ``build`` to ``out`` and check that it loads as built.

    An existing ``out`` is kept unless ``force``, and only a regular file is replaced. The text
    goes to a temporary file beside ``out`` first, is loaded back and compared, then moved into
    place, so a failed write never leaves a half-written spec (``motiontree.io.replacing``).
    Raises ``InputError`` when the file cannot be written.
    """
    from motiontree.graph.spec import parse_spec

    out = check_target(out, force)
    text = spec_text(build, out)
    with replacing([out], force) as (tmp,):
        tmp.write_text(text, encoding="utf-8", newline="\n")
        spec = parse_spec(tmp)
        loaded = graph_of_spec(replace(spec, path=str(out)), build.takes)
        if loaded.names != build.graph.names or loaded.n_edges() != build.graph.n_edges():
            raise RuntimeError("the written spec does not load as the graph built")
    return out
