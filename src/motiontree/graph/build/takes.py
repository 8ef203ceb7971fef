"""The takes of a build: BVH files read in metres at the build's frame rate.

Glossary:
- Take: one BVH file read in metres at the build's ``fps``. Build frames count frames at that
  rate; the spec written counts the file's own frames (``frames = [a, b]``).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motiontree.errors import InputError
from motiontree.graph.build.config import BUILD_DEFAULTS, BuildConfig
from motiontree.graph.spec import Take


@dataclass(frozen=True, eq=False)
class BuildTake:
    """One take of a build."""

    path: Path  # resolved
    name: str  # unique short name, used in clip names
    take: Take  # metres, at the build's fps
    first: int  # first usable build frame (1 after a converter's T-pose)
    positions: np.ndarray  # (F, J, 3) float64 world joint positions, metres

    @property
    def n_frames(self) -> int:
        return self.take.motion.n_frames

    def file_frame(self, k: int) -> int:
        """The file frame of build frame ``k``."""
        return round(k * self.take.file_fps / self.take.motion.fps)

    def build_frame(self, a: int) -> int:
        """The build frame the spec loader maps file frame ``a`` to."""
        return min(round(a * self.take.motion.fps / self.take.file_fps), self.n_frames - 1)

    def representable(self) -> np.ndarray:
        """``(F,)`` bool: build frames a spec can name exactly (all of them unless the take is
        upsampled)."""
        k = np.arange(self.n_frames)
        back = np.array([self.build_frame(self.file_frame(int(i))) for i in k])
        ok = back == k
        ok &= np.array([self.file_frame(int(i)) < self.take.file_frames for i in k])
        return ok


def _skeleton_difference(
    names_a: Sequence[str], parents_a: np.ndarray, names_b: Sequence[str], parents_b: np.ndarray
) -> str:
    if len(names_a) != len(names_b):
        return f"{len(names_a)} joints, not {len(names_b)}"
    for j, (x, y) in enumerate(zip(names_a, names_b, strict=True)):
        if x != y:
            return f"joint {j} is {x!r}, not {y!r}"
    j = int(np.flatnonzero(np.asarray(parents_a) != np.asarray(parents_b))[0])

    def parent(p: int) -> str:
        return "no parent" if p < 0 else repr(names_a[p])

    mine, theirs = parent(int(parents_a[j])), parent(int(parents_b[j]))
    return f"joint {names_a[j]!r} hangs from {mine}, not {theirs}"


def read_takes(
    paths: Sequence[str | Path], config: BuildConfig = BUILD_DEFAULTS
) -> tuple[list[BuildTake], float, str]:
    """Read the takes at ``config.fps`` in metres; returns them, the scale (metres per file
    unit) and a note on how it was chosen.

    With ``scale = "auto"`` each take's unit is detected from the performer's height and the
    most common unit is used for all (they share a skeleton). Raises ``InputError`` for a file
    that cannot be read, no files, the same file twice, or a take whose skeleton (joint names
    and hierarchy) differs from the first take's: one line naming the file and the difference.
    """
    from motiontree.graph.spec import read_take
    from motiontree.motion import units

    if not paths:
        raise InputError("graph build needs at least one BVH take")
    raw: list[tuple[Path, str, Take]] = []
    seen: dict[Path, str] = {}
    for p in paths:
        shown = str(p)
        path = Path(p)
        if not path.is_file():
            raise InputError("no such BVH file", path=shown)
        resolved = path.resolve()
        if resolved in seen:
            raise InputError(f"the same take is given twice (also as {seen[resolved]})", shown)
        seen[resolved] = shown
        raw.append((resolved, shown, read_take(resolved, 1.0, config.fps)))
    _, ref_shown, ref = raw[0]
    ref_m = ref.motion
    for _, shown, take in raw[1:]:
        m = take.motion
        if list(m.joint_names) != list(ref_m.joint_names) or not np.array_equal(
            m.parents, ref_m.parents
        ):
            diff = _skeleton_difference(m.joint_names, m.parents, ref_m.joint_names, ref_m.parents)
            raise InputError(
                f"skeleton differs from the first take {ref_shown} ({diff}); all takes of one "
                "build must share a skeleton",
                path=shown,
            )
    if config.scale == "auto":
        guesses = [units.detect_units(t.motion) for _, _, t in raw]
        counts = Counter((g.name, g.scale) for g in guesses)
        (unit, scale), n = counts.most_common(1)[0]
        note = f"detected: {unit} ({scale:g} m per unit)"
        if n < len(guesses):
            note += f", the unit of {n} of {len(guesses)} takes"
    else:
        scale = float(config.scale)
        if not (math.isfinite(scale) and scale > 0.0):
            raise InputError(f"--scale must be 'auto' or a positive number, got {config.scale}")
        note = f"given: {scale:g} m per unit"

    takes: list[BuildTake] = []
    used: Counter[str] = Counter()
    for path, _, take in raw:
        metres = Take(take.motion.scaled(scale), take.file_frames, take.file_fps, take.tpose)
        stem = path.stem
        used[stem] += 1
        name = stem if used[stem] == 1 else f"{stem}_{used[stem]}"
        takes.append(
            BuildTake(
                path=path,
                name=name,
                take=metres,
                first=1 if take.tpose else 0,
                positions=metres.motion.world_positions(),
            )
        )
    return takes, scale, note
