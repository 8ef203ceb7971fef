"""What every experiment command shares: the navigation, the statistics, the calibration, the
machine description and the resolved configuration written next to each CSV.

Glossary:
- Output folder: an experiment writes its CSV, the configuration JSON beside it and its PNGs
  into one folder; a default navigation goes to ``navigation/`` in it (``trajectory.csv``,
  ``commands.jsonl``, ``summary.json`` as ``motiontree run`` writes them, and
  ``clip_path.txt``), default statistics to ``choice_stats.json``.
- Without ``force`` an experiment refuses to replace its own earlier outputs, and with it
  replaces only regular files (never a folder, device or link of the same name); this is
  checked for all of an experiment's outputs before any is written.
- Every file is written atomically (``motiontree.io``): a temporary file beside it, renamed
  into place when complete. A failed experiment leaves the files of the steps it finished,
  each complete, and no partial file.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numba
import numpy

from motiontree.control import write_run
from motiontree.errors import InputError
from motiontree.experiments.config import (
    CALIBRATION_DEFAULTS,
    NAVIGATION_DEFAULTS,
    CalibrationConfig,
    NavigationConfig,
)
from motiontree.experiments.navigation import (
    Navigation,
    calibrate_tests_per_ms,
    load_navigation,
    navigation_from_run,
    record_navigation,
)
from motiontree.experiments.record_stats import build_stats
from motiontree.graph import MotionGraph
from motiontree.io import check_regular_file, check_target, write_atomic
from motiontree.planner import ChoiceStats, get_strategy
from motiontree.scene import Scene

Progress = Callable[[int, int], None]


def machine_info() -> dict[str, Any]:
    """``uname -a`` (as ``os.uname`` gives it), the processor count and the Python version."""
    u = os.uname()
    return {
        "uname": f"{u.sysname} {u.nodename} {u.release} {u.version} {u.machine}",
        "nproc": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "processor": platform.processor() or platform.machine(),
    }


def plain(value: Any) -> Any:
    """``value`` as JSON-ready data (dataclasses as dicts, tuples as lists, numpy scalars)."""
    if is_dataclass(value) and not isinstance(value, type):
        return {k: plain(v) for k, v in asdict(value).items()}
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if hasattr(value, "item") and callable(value.item):
        return value.item()
    return value


def check_outputs(out_dir: str | Path, names: Sequence[str], force: bool,
                  create: bool = True) -> Path:
    """The output folder (created with ``create``); ``InputError`` if it is a file or holds one
    of ``names`` already and ``force`` is not given."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("is not a folder", str(out))
    above = next((p for p in out.absolute().parents if p.exists()), None)
    if not out.exists() and above is not None and not above.is_dir():
        raise InputError(f"cannot create the folder: {above} is a file", str(out))
    there = [n for n in names if (out / n).exists() or (out / n).is_symlink()]
    if there and not force:
        raise InputError(f"already holds {', '.join(there)}; use --force to replace them",
                         str(out))
    for n in there:
        check_target(out / n, force)  # only a regular file is ever replaced
    if create:
        out.mkdir(parents=True, exist_ok=True)
    return out


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """Rows of a CSV with a header line, values as text; ``InputError`` naming the file if it
    cannot be read (or is not a regular file: a FIFO would block)."""
    check_regular_file(path, "CSV file")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", str(path)) from None


def write_config(path: str | Path, doc: dict[str, Any]) -> Path:
    """The resolved configuration as JSON, with the command line and the machine."""
    full = {"command": " ".join(["motiontree", *sys.argv[1:]]) if sys.argv else "",
            **plain(doc), "machine": machine_info()}
    return write_atomic(path, json.dumps(full, indent=2) + "\n", force=True)


def resolve_navigation(
    scene: Scene, graph: MotionGraph, out_dir: Path, *, commands: str | Path | None,
    trajectory: str | Path | None, need_path: bool, seed: int,
    nav_config: NavigationConfig = NAVIGATION_DEFAULTS, progress: Progress | None = None,
) -> tuple[Navigation, dict[str, Any]]:
    """The user's recording (``commands``, clip sequence from ``trajectory`` or the
    ``trajectory.csv`` beside it), or an autopilot recording made with ``seed`` and saved in
    ``out_dir/navigation``."""
    if commands is not None:
        nav = load_navigation(commands, trajectory, graph.clipset, need_path)
        return nav, {"source": str(commands), "seconds": nav.seconds,
                     "clip_path": list(nav.clip_path) if nav.clip_path is not None else None}
    run = record_navigation(scene, graph, seed, nav_config, progress)
    if not run.summary["reached_goal"]:
        raise InputError(f"the autopilot did not reach the goal in {nav_config.seconds:g} s "
                         f"(seed {seed}); record a navigation and give --commands")
    folder = out_dir / "navigation"
    write_run(run, folder, force=True)
    write_atomic(folder / "clip_path.txt", "\n".join(run.clip_path) + "\n", force=True)
    nav = navigation_from_run(run, f"autopilot seed {seed}")
    return nav, {
        "source": nav.source, "saved_in": str(folder), "seed": seed,
        "recording": plain(nav_config), "seconds": nav.seconds,
        "frames": run.frames, "time_to_goal_s": run.summary["time_to_goal_s"],
        "clip_changes": len(run.clip_path), "clip_path": list(run.clip_path),
    }


def resolve_stats(
    scene: Scene, graph: MotionGraph, out_dir: Path, strategies: Sequence[int], *,
    stats_path: str | Path | None, seed: int,
    nav_config: NavigationConfig = NAVIGATION_DEFAULTS, progress: Progress | None = None,
) -> tuple[ChoiceStats | None, dict[str, Any]]:
    """Statistics for types 3 and 4 when they are asked for: the given file, or autopilot runs
    with seeds ``seed + 1 ... seed + stats_runs`` (not the evaluated run) saved as
    ``out_dir/choice_stats.json``."""
    if not any(get_strategy(s).needs_stats for s in strategies):
        return None, {"used": False}
    if stats_path is not None:
        stats = ChoiceStats.load(stats_path)
        return stats, {"used": True, "file": str(stats_path), "choices": stats.n_choices}
    seeds = [seed + 1 + i for i in range(nav_config.stats_runs)]
    stats, info = build_stats(scene, graph, autopilot_seeds=seeds, cell_m=nav_config.stats_cell_m,
                              nav_config=nav_config, progress=progress)
    path = out_dir / "choice_stats.json"
    stats.save(path)
    return stats, {"used": True, "file": str(path), "choices": stats.n_choices,
                   "autopilot_seeds": seeds, **info}


def resolve_rate(
    scene: Scene, graph: MotionGraph, nav: Navigation, budget: str, tests_per_ms: float | None,
    config: CalibrationConfig = CALIBRATION_DEFAULTS,
) -> tuple[float | None, dict[str, Any]]:
    """Tests per millisecond for a ``tests`` budget: the given number, or a calibration."""
    if budget != "tests":
        return None, {"used": False}
    if tests_per_ms is not None:
        if not tests_per_ms > 0:
            raise InputError(f"--tests-per-ms must be positive, got {tests_per_ms}")
        return float(tests_per_ms), {"used": True, "given": float(tests_per_ms)}
    cal = calibrate_tests_per_ms(scene, graph, nav, config)
    return float(cal["tests_per_ms"]), {"used": True, "measured": cal,
                                        "clock": "CPU time of the planner's thread"}
