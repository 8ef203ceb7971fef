"""The files of an evaluation: its output folder, ``results.csv``, ``summary.csv``,
``evaluation.json`` and the plots.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.errors import InputError
from motiontree.experiments.common import check_outputs, read_csv
from motiontree.experiments.evaluate.config import OUTPUT_FILES, RESULT_COLUMNS, SUMMARY_COLUMNS
from motiontree.experiments.evaluate.running import Evaluation
from motiontree.io import replacing


def check_output_dir(out_dir: str | Path, force: bool = False) -> Path:
    """``out_dir`` if the evaluation may write there, else ``InputError`` (a file, or earlier
    results without ``force``)."""
    return check_outputs(out_dir, OUTPUT_FILES, force, create=False)


def _cell(v: Any) -> Any:
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        return "" if not math.isfinite(float(v)) else repr(float(v))
    return v


def write_csv(path: str | Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> None:
    """Rows as CSV with the given columns; non-finite floats are empty fields."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell(r.get(c, "")) for c in columns])


def read_results(path: str | Path) -> list[dict[str, str]]:
    """A ``results.csv``; ``InputError`` naming a missing column."""
    rows = read_csv(path)
    if rows:
        missing = [c for c in ("planner", "problem", "reached", "time_ratio") if c not in rows[0]]
        if missing:
            raise InputError(f"not an evaluation results file (missing {', '.join(missing)})",
                             str(path), 1)
    return rows


def write_evaluation(result: Evaluation, out_dir: str | Path, force: bool = False,
                     plots: bool = True) -> list[Path]:
    """Write results.csv, summary.csv, evaluation.json and (with ``plots``) the two plots."""
    out = check_output_dir(out_dir, force)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror or exc}", str(out)) from None
    paths = [out / "results.csv", out / "summary.csv", out / "evaluation.json"]
    # All three are written completely before any replaces an earlier one (motiontree.io).
    with replacing(paths, force) as (results, summary, info):
        write_csv(results, result.rows, RESULT_COLUMNS)
        write_csv(summary, result.summary, SUMMARY_COLUMNS)
        info.write_text(json.dumps(result.info, indent=2) + "\n", encoding="utf-8")
    if plots:
        from motiontree.experiments.evaluate_plots import plot_evaluation

        paths += plot_evaluation(paths[0], out)
    return paths
