"""Choice statistics for the statistics and hybrid strategies (types 3 and 4).

Recorded navigation in one environment says which clip was chosen after which, and where.
``ChoiceStats`` turns those choices into two smoothed probability tables:

- ``cell_p (n_cells, C)``: how often clip ``c`` started in ground cell ``i`` (a square grid of
  ``cell_m`` metres anchored at ``origin``), normalised per cell;
- ``trans_p (C, C)``: how often clip ``b`` followed clip ``a``, normalised per ``a``.

A node's statistic is the mean of the two, or ``trans_p`` alone where its cell has no data.
Both use add-``smoothing`` counts so an unseen choice keeps a small, non-zero chance.

The JSON file (``motiontree experiment record-stats`` writes one) holds the clip names, the
grid and the raw counts, so it can be merged with more runs and re-normalised.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from motiontree.errors import InputError
from motiontree.io import (
    LIMITS,
    check_float,
    check_grid,
    check_int,
    parse_json,
    quote,
    read_text,
    write_atomic,
)


@dataclass(frozen=True, eq=False)
class ChoiceStats:
    """Counts of clip choices and the probability tables the growth kernel reads."""

    clip_names: tuple[str, ...]
    origin: np.ndarray  # (2,) float64, metres: the (x, z) corner of cell (0, 0)
    cell_m: float
    shape: np.ndarray  # (2,) int64: cells along x and z
    cell_counts: np.ndarray  # (nx * nz, C) float64
    trans_counts: np.ndarray  # (C, C) float64
    smoothing: float = 0.5

    @property
    def n_choices(self) -> int:
        return int(self.trans_counts.sum())

    def tables(self) -> tuple[np.ndarray, np.ndarray]:
        """``(cell_p, trans_p)`` float32; a cell row with no data is all zeros (use ``trans_p``)."""
        c = len(self.clip_names)
        trans = self.trans_counts + self.smoothing
        trans_p = trans / trans.sum(axis=1, keepdims=True)
        seen = self.cell_counts.sum(axis=1, keepdims=True)
        cell_p = np.where(
            seen > 0, (self.cell_counts + self.smoothing) / (seen + self.smoothing * c), 0.0
        )
        return cell_p.astype(np.float32), trans_p.astype(np.float32)

    def for_clips(self, clip_names: Sequence[str]) -> ChoiceStats:
        """The same statistics re-indexed for another clip order; unknown clips get no counts."""
        if tuple(clip_names) == self.clip_names:
            return self
        idx = {n: i for i, n in enumerate(self.clip_names)}
        cols = np.array([idx.get(n, -1) for n in clip_names])
        have = cols >= 0
        c = len(clip_names)
        cell = np.zeros((self.cell_counts.shape[0], c))
        cell[:, have] = self.cell_counts[:, cols[have]]
        trans = np.zeros((c, c))
        trans[np.ix_(have, have)] = self.trans_counts[np.ix_(cols[have], cols[have])]
        return ChoiceStats(
            tuple(clip_names), self.origin, self.cell_m, self.shape, cell, trans, self.smoothing
        )

    @staticmethod
    def from_choices(
        records: Iterable[tuple[float, float, str, str]],
        clip_names: Sequence[str],
        bounds: Sequence[float] | np.ndarray,
        cell_m: float = 2.0,
        smoothing: float = 0.5,
    ) -> ChoiceStats:
        """Count choices ``(x, z, parent clip name, chosen clip name)``, ``(x, z)`` being where the
        chosen clip started, over a grid covering ``bounds = (minx, minz, maxx, maxz)``."""
        names = tuple(clip_names)
        idx = {n: i for i, n in enumerate(names)}
        origin = np.array([bounds[0], bounds[1]], dtype=np.float64)
        shape = np.maximum(
            np.ceil((np.array([bounds[2], bounds[3]]) - origin) / cell_m).astype(np.int64), 1
        )
        cell = np.zeros((int(shape[0] * shape[1]), len(names)))
        trans = np.zeros((len(names), len(names)))
        for x, z, parent, child in records:
            if parent not in idx or child not in idx:
                raise InputError(f"choice {parent!r} -> {child!r} names a clip not in the graph")
            a, b = idx[parent], idx[child]
            trans[a, b] += 1
            ix = int(np.clip((x - origin[0]) // cell_m, 0, shape[0] - 1))
            iz = int(np.clip((z - origin[1]) // cell_m, 0, shape[1] - 1))
            cell[ix * shape[1] + iz, b] += 1
        return ChoiceStats(names, origin, float(cell_m), shape, cell, trans, smoothing)

    def merged(self, other: ChoiceStats) -> ChoiceStats:
        """Counts of both (same grid and clips required)."""
        if (
            other.clip_names != self.clip_names
            or other.cell_m != self.cell_m
            or not (
                np.array_equal(other.shape, self.shape) and np.allclose(other.origin, self.origin)
            )
        ):
            raise InputError("statistics to merge must share clips and grid")
        return ChoiceStats(
            self.clip_names,
            self.origin,
            self.cell_m,
            self.shape,
            self.cell_counts + other.cell_counts,
            self.trans_counts + other.trans_counts,
            self.smoothing,
        )

    def save(self, path: str | Path) -> None:
        """Write the counts as JSON (sparse: only non-zero cells)."""
        cells = {
            str(i): {self.clip_names[j]: float(v) for j, v in enumerate(row) if v}
            for i, row in enumerate(self.cell_counts)
            if row.any()
        }
        trans = {
            self.clip_names[i]: {self.clip_names[j]: float(v) for j, v in enumerate(row) if v}
            for i, row in enumerate(self.trans_counts)
            if row.any()
        }
        doc = {
            "format": "motiontree-choice-stats",
            "version": 1,
            "clips": list(self.clip_names),
            "origin": self.origin.tolist(),
            "cell_m": self.cell_m,
            "shape": self.shape.tolist(),
            "smoothing": self.smoothing,
            "cells": cells,
            "transitions": trans,
        }
        write_atomic(path, json.dumps(doc, indent=1) + "\n", force=True)

    @staticmethod
    def load(path: str | Path) -> ChoiceStats:
        """Read a statistics file; ``InputError`` naming the file for anything malformed.

        Sizes are checked before the tables are allocated: the grid against
        ``LIMITS.max_grid_cells``, grid cells times clips against ``LIMITS.max_table_entries``;
        every number must be finite and in range (``cell_m`` in metres, counts >= 0).
        """
        p = str(path)
        doc = parse_json(read_text(path, "statistics file", LIMITS.max_document_bytes), p)
        if not isinstance(doc, dict) or doc.get("format") != "motiontree-choice-stats":
            raise InputError("not a motiontree statistics file (format key missing)", path=p)

        def fail(message: str) -> NoReturn:
            raise InputError(f"malformed statistics file: {message}", path=p)

        for key in ("clips", "shape", "origin", "cell_m", "cells", "transitions"):
            if key not in doc:
                fail(f"missing key {key!r}")
        clips = doc["clips"]
        if not isinstance(clips, list) or not all(isinstance(n, str) for n in clips):
            fail("'clips' must be a list of clip names")
        names = tuple(clips)
        idx = {n: i for i, n in enumerate(names)}
        if len(idx) != len(names):
            fail("'clips' names a clip twice")
        shape_v = doc["shape"]
        if not isinstance(shape_v, list) or len(shape_v) != 2:
            fail("'shape' must be two cell counts [nx, nz]")
        nx, nz = (check_int(v, "'shape'", 1, LIMITS.max_grid_cells, source=p) for v in shape_v)
        check_grid(nx, nz, "the statistics grid", source=p)
        if nx * nz * max(len(names), 1) > LIMITS.max_table_entries:
            fail(f"{nx * nz} cells x {len(names)} clips are more than the limit of "
                 f"{LIMITS.max_table_entries} table entries")
        origin_v = doc["origin"]
        if not isinstance(origin_v, list) or len(origin_v) != 2:
            fail("'origin' must be two numbers [x, z]")
        lim = LIMITS.max_coordinate_m
        origin = np.array([check_float(v, "'origin'", -lim, lim, unit="m", source=p)
                           for v in origin_v], dtype=np.float64)
        cell_m = check_float(doc["cell_m"], "'cell_m'", LIMITS.min_cell_m, LIMITS.max_cell_m,
                             unit="m", source=p)
        smoothing = check_float(doc.get("smoothing", 0.5), "'smoothing'", 0.0, 1e6,
                                lo_open=True, source=p)

        def counts(table: Any, what: str, row_index: Callable[[str], int],
                   out: np.ndarray) -> None:
            if not isinstance(table, dict):
                fail(f"{what!r} must be an object")
            for key, row in table.items():
                i = row_index(key)
                if not isinstance(row, dict):
                    fail(f"{what!r} row {quote(key)} must be an object")
                for n, v in row.items():
                    if n not in idx:
                        fail(f"{what!r} row {quote(key)} names unknown clip {quote(n)}")
                    out[i, idx[n]] = check_float(v, f"count {what}[{quote(key)}][{quote(n)}]",
                                                 0.0, 1e15, source=p)

        def cell_index(key: str) -> int:
            if not key.isdigit() or len(key) > LIMITS.max_digits or int(key) >= nx * nz:
                fail(f"'cells' key {quote(key)} is not a cell index below {nx * nz}")
            return int(key)

        def clip_index(key: str) -> int:
            if key not in idx:
                fail(f"'transitions' names unknown clip {quote(key)}")
            return idx[key]

        cell = np.zeros((nx * nz, len(names)))
        counts(doc["cells"], "cells", cell_index, cell)
        trans = np.zeros((len(names), len(names)))
        counts(doc["transitions"], "transitions", clip_index, trans)
        return ChoiceStats(names, origin, cell_m, np.array([nx, nz], dtype=np.int64), cell,
                           trans, smoothing)
