"""Sweeps: many maps x cell sizes x budgets x planners run into one append-only results table
(``motiontree sweep``).

Glossary:
- Budget (``Budget``): ``"200"`` is 200 feasibility tests per frame (runs repeat exactly);
  ``"2ms"`` is 2 milliseconds of planning per frame (depends on the machine and its load).
- Group: one map at one cell size under one budget, evaluated as ``motiontree evaluate``
  would: the same problems (``plan_evaluation``), seeds and fmt3/fmt4 statistics (leave one
  out over the group's fmt1 runs).
- Row key (``KEY_COLUMNS``): map, problem, planner, budget, cell size, graph and seed; a row
  whose key is in the table already is never run again.
- Table: ``DIR/results.csv``, a header then one line per finished run in the order runs
  finish. Each line is appended by one ``os.write`` on a descriptor opened with
  ``O_APPEND`` and then flushed to disk, so a reader (or a resumed sweep) sees whole lines
  (a value's line breaks are written as spaces, so one line is one row);
  a crash can at worst leave a last line without its line end, which the next sweep cuts
  off (``open_table``) and runs again. One file keeps the table readable by any CSV tool
  while the sweep runs; a file per row would need a merge and thousands of files.
- Outputs: ``results.csv``, ``summary.csv`` (per budget and planner, rewritten at the end)
  and ``sweep.json`` (what the last sweep ran); ``force`` removes these three and nothing
  else.
"""

from __future__ import annotations

import csv
import glob
import io
import json
import math
import os
import stat
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

from motiontree.errors import InputError
from motiontree.experiments.evaluate.config import (
    EVALUATE_DEFAULTS,
    RESULT_COLUMNS,
    STATS_PLANNERS,
    STATS_SOURCE,
    SUMMARY_COLUMNS,
    EvaluateConfig,
)
from motiontree.experiments.evaluate.executors import Executor
from motiontree.experiments.evaluate.files import _cell
from motiontree.experiments.evaluate.planners import planner_configs, shared_configs
from motiontree.experiments.evaluate.running import (
    EvaluationPlan,
    _leave_one_out_stats,
    plan_evaluation,
    plan_setup,
    warm_up,
)
from motiontree.experiments.evaluate.runs import Job, Setup
from motiontree.experiments.evaluate.summary import summarise
from motiontree.io import write_atomic

SWEEP_COLUMNS: tuple[str, ...] = (
    "map", "scen", "cell_m", "budget", "graph",
    *(c for c in RESULT_COLUMNS if c not in ("map", "cell_m")),
)
KEY_COLUMNS: tuple[str, ...] = ("map", "problem", "planner", "budget", "cell_m", "graph", "seed")
SWEEP_SUMMARY_COLUMNS: tuple[str, ...] = ("budget", *SUMMARY_COLUMNS, "errors", "crashes",
                                           "hangs")
SWEEP_OUTPUTS = ("results.csv", "summary.csv", "sweep.json")


class Budget(NamedTuple):
    """A planner budget per frame: ``tests`` feasibility tests or ``ms`` milliseconds."""

    tests: int | None
    ms: float | None

    @property
    def label(self) -> str:
        return f"{self.tests}" if self.tests is not None else f"{self.ms:g}ms"


def parse_budgets(text: str) -> tuple[Budget, ...]:
    """Budgets from ``"5,200,2000,2ms"`` (see the glossary); ``InputError`` for a bad or
    repeated one."""
    out: list[Budget] = []
    for word in (w.strip() for w in text.split(",")):
        if not word:
            continue
        try:
            if word.endswith("ms"):
                ms = float(word.removesuffix("ms"))
                if not (math.isfinite(ms) and 0 < ms <= 1e3):
                    raise ValueError
                b = Budget(None, ms)
            else:
                n = int(word)
                if not 1 <= n <= 10**7:
                    raise ValueError
                b = Budget(n, None)
        except ValueError:
            raise InputError(f"--budgets: {word[:40]!r} is no budget (tests per frame, 1 to "
                             "10000000, like 200, or milliseconds per frame, like 2ms)") from None
        if b.label in (x.label for x in out):
            raise InputError(f"--budgets: {b.label} is named twice")
        out.append(b)
    if not out:
        raise InputError("--budgets: no budget given (like 5,200,2ms)")
    return tuple(out)


def parse_cells(text: str) -> tuple[float, ...]:
    """Cell sizes in metres from ``"1.5,2.5"``; ``InputError`` for a bad or repeated one."""
    out: list[float] = []
    for word in (w.strip() for w in text.split(",")):
        if not word:
            continue
        try:
            v = float(word)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and 0 < v <= 1e3):
            raise InputError(f"--cells: {word[:40]!r} is no cell size (metres, above 0)")
        if v in out:
            raise InputError(f"--cells: {v:g} is named twice")
        out.append(v)
    if not out:
        raise InputError("--cells: no cell size given (like 1.5,2.5)")
    return tuple(out)


_GLOB_CHARS = frozenset("*?[")


def _scenario_of(map_path: Path) -> Path:
    """The ``.scen`` beside a map: ``NAME.map.scen`` (Moving AI's own naming) or the one
    ``STEM*.scen``; ``InputError`` when there is none or several."""
    own = map_path.with_name(map_path.name + ".scen")
    if own.is_file():
        return own
    found = sorted(p for p in map_path.parent.glob(glob.escape(map_path.stem) + "*.scen")
                   if p.is_file())
    if len(found) == 1:
        return found[0]
    if not found:
        raise InputError(f"no scenario beside the map (looked for {own.name} and "
                         f"{map_path.stem}*.scen)", str(map_path))
    raise InputError(f"several scenarios beside the map ({', '.join(p.name for p in found)}); "
                     "keep one", str(map_path))


def find_maps(patterns: Iterable[str]) -> list[tuple[str, str]]:
    """``(map, scen)`` paths from folders (every ``*.map`` in them), globs and ``.map`` files,
    in the order given (sorted within a folder or glob); ``InputError`` for a pattern that
    finds no map, a map without a scenario, or two maps of one name."""
    maps: list[Path] = []
    for pattern in patterns:
        p = Path(pattern)
        if p.is_dir():
            found = sorted(q for q in p.glob("*.map") if q.is_file())
            if not found:
                raise InputError("the folder holds no .map file", pattern)
        elif _GLOB_CHARS & set(pattern):
            found = sorted(Path(q) for q in glob.glob(pattern) if q.endswith(".map")
                           and Path(q).is_file())
            if not found:
                raise InputError("no .map file matches", pattern)
        elif p.is_file():
            found = [p]
        else:
            raise InputError("no such map file or folder", pattern)
        maps += [q for q in found if q not in maps]
    names: dict[str, Path] = {}
    for m in maps:
        if m.name in names:
            raise InputError(f"two maps named {m.name} ({names[m.name]} and {m}): the results "
                             "table tells maps apart by name", str(m))
        names[m.name] = m
    return [(str(m), str(_scenario_of(m))) for m in maps]


@dataclass(frozen=True)
class SweepConfig:
    """Every default of ``motiontree sweep``: the evaluation settings every group shares
    (``evaluate``; its cell size and budget are replaced per group) and what is swept."""

    evaluate: EvaluateConfig = field(default=EVALUATE_DEFAULTS)
    cells: tuple[float, ...] = (EVALUATE_DEFAULTS.cell_m,)
    budgets: tuple[Budget, ...] = (Budget(EVALUATE_DEFAULTS.budget_tests, None),)


SWEEP_DEFAULTS = SweepConfig()


@dataclass(frozen=True)
class Group:
    """One map at one cell size under one budget (see the glossary)."""

    plan: EvaluationPlan
    budget: Budget

    @property
    def setup(self) -> Setup:
        return plan_setup(self.plan)

    def key(self, index: int, planner: str) -> tuple[str, ...]:
        """The row key of problem ``index`` under ``planner`` (``KEY_COLUMNS``, as written)."""
        p = self.plan
        return tuple(str(_cell(v)) for v in (
            Path(p.map_path).name, p.problems[index].line, planner, self.budget.label,
            p.config.cell_m, p.config.graph, p.seeds[index]))


@dataclass(frozen=True)
class SweepPlan:
    """Every group of a sweep, planned and checked before anything runs."""

    config: SweepConfig
    maps: list[tuple[str, str]]
    groups: list[Group]

    @property
    def rows(self) -> int:
        """Rows of a complete table (fmt1 runs made for statistics alone not counted)."""
        return sum(len(g.plan.problems) * len(g.plan.planners) for g in self.groups)


def plan_sweep(patterns: Sequence[str], config: SweepConfig = SWEEP_DEFAULTS) -> SweepPlan:
    """Find the maps and plan every group (``plan_evaluation`` per map, cell and budget);
    ``InputError`` for any bad input, before anything runs."""
    maps = find_maps(patterns)
    groups = []
    for map_path, scen_path in maps:
        for cell in config.cells:
            first = config.budgets[0]
            base = plan_evaluation(map_path, scen_path, replace(
                config.evaluate, cell_m=cell, budget_tests=first.tests, budget_ms=first.ms))
            # The problems, seeds and headings do not depend on the budget: planned once.
            for b in config.budgets:
                c = replace(base.config, budget_tests=b.tests, budget_ms=b.ms)
                groups.append(Group(replace(base, config=c), b))
    return SweepPlan(config, maps, groups)


def _one_line(v: Any) -> Any:
    """``v`` with line breaks as spaces, so that every line of the table is one row and a
    line cut off is a row cut off (an error message may hold line breaks)."""
    return " ".join(v.splitlines()) if isinstance(v, str) else v


def _line(values: Sequence[Any]) -> bytes:
    """One CSV line (``\r\n`` ends, as ``evaluate``'s files) of ``values``."""
    buf = io.StringIO(newline="")
    csv.writer(buf).writerow([_one_line(_cell(v)) for v in values])
    return buf.getvalue().encode("utf-8")


class Table:
    """The append-only results table of a sweep (see the glossary); ``rows``: those read
    when it was opened, as text."""

    def __init__(self, path: Path, rows: list[dict[str, str]]) -> None:
        self.path = path
        self.rows = rows
        self.keys = {tuple(r[c] for c in KEY_COLUMNS) for r in rows}
        self._fd: int | None = None

    def append(self, row: dict[str, Any]) -> None:
        """Append one row (``SWEEP_COLUMNS``) with one write, flushed to disk."""
        data = _line([row.get(c, "") for c in SWEEP_COLUMNS])
        if self._fd is None:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            if os.fstat(self._fd).st_size == 0:
                self._write(_line(SWEEP_COLUMNS))
        self._write(data)

    def _write(self, data: bytes) -> None:
        assert self._fd is not None
        try:
            n = os.write(self._fd, data)
            os.fsync(self._fd)
        except OSError as exc:
            raise InputError(f"cannot write: {exc.strerror or exc}", str(self.path)) from None
        if n != len(data):
            raise InputError(f"cannot write: only {n} of {len(data)} bytes of a row were "
                             "written (disk full?)", str(self.path))

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _check_ours(path: Path) -> bool:
    """Whether ``path`` exists; ``InputError`` when it is anything but a regular file."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    if not stat.S_ISREG(st.st_mode):
        raise InputError("is not a regular file; a sweep writes and removes only its own "
                         "files", str(path))
    return True


def check_sweep_dir(out_dir: str | Path) -> Path:
    """``out_dir`` if a sweep may write there (a folder or nothing yet, its three outputs
    regular files if present); ``InputError`` otherwise. Creates nothing."""
    out = Path(out_dir)
    for parent in (out, *out.parents):
        if parent.exists():
            if not parent.is_dir():
                raise InputError("is not a folder" if parent == out else
                                 f"cannot create the folder: {parent} is a file", str(out))
            break
    for name in SWEEP_OUTPUTS:
        _check_ours(out / name)
    return out


def open_table(out_dir: str | Path, force: bool = False) -> Table:
    """The results table in ``out_dir`` (created with the folder if needed), with the rows
    already there; ``force`` removes the sweep's own outputs first. A last line without its
    line end (a write cut off by a crash) is removed. ``InputError`` for a file that is not
    a sweep's results table."""
    out = check_sweep_dir(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror or exc}", str(out)) from None
    path = out / "results.csv"
    if force:
        for name in SWEEP_OUTPUTS:
            if _check_ours(out / name):
                (out / name).unlink()
    if not _check_ours(path):
        return Table(path, [])
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        keep = data.rfind(b"\n") + 1
        with open(path, "rb+") as f:
            f.truncate(keep)
        data = data[:keep]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("not a sweep results table (not UTF-8); use another --out or "
                         "--force", str(path)) from None
    reader = csv.reader(io.StringIO(text, newline=""))
    header = next(reader, None)
    if header is None:
        return Table(path, [])
    if tuple(header) != SWEEP_COLUMNS:
        raise InputError("not a sweep results table of this version (its header differs); "
                         "use another --out or --force", str(path), 1)
    rows = []
    for n, values in enumerate(reader, start=2):
        if len(values) != len(SWEEP_COLUMNS):
            raise InputError(f"a row has {len(values)} fields, not {len(SWEEP_COLUMNS)}",
                             str(path), n)
        rows.append(dict(zip(SWEEP_COLUMNS, values, strict=True)))
    return Table(path, rows)


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did: rows run now, rows kept from before, every row of the table (as
    text) and its summary."""

    ran: int
    kept: int
    missing: int  # rows of the plan still not in the table (``max_runs`` stopped the sweep)
    rows: list[dict[str, str]]
    summary: list[dict[str, Any]]


def run_sweep(
    plan: SweepPlan,
    table: Table,
    executor: Executor,
    *,
    max_runs: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepOutcome:
    """Run every row of ``plan`` that ``table`` lacks, appending each as it finishes;
    ``max_runs``: stop after that many rows (a later sweep resumes);
    ``progress(done, total)`` after each run.

    A group whose fmt3/fmt4 rows are missing runs all its fmt1 runs (again, if their rows are
    there) for the statistics, and then its fmt3/fmt4 runs. Runs are sent to ``executor``
    all at once; a group's fmt3/fmt4 runs are sent when its last fmt1 run is in, at a higher
    priority than the runs still queued, so they start next.
    """
    kept = sum(1 for g in plan.groups for i in range(len(g.plan.problems))
               for n in g.plan.planners if g.key(i, n) in table.keys)
    shared: dict[tuple[str, float], Any] = {}
    pending: dict[int, tuple[int, int, str, bool]] = {}  # ticket: group, problem, planner, row
    waiting: dict[int, int] = {}  # group: fmt1 runs still out before its fmt3/fmt4
    choices: dict[int, dict[int, list[Any]]] = {}
    later: dict[int, list[tuple[int, str]]] = {}
    warmed = False

    def submit(gi: int, i: int, name: str, stats: Any, priority: int = 0) -> None:
        nonlocal warmed
        g = plan.groups[gi]
        setup = g.setup
        job = Job(i, g.plan.problems[i], g.plan.headings_rad[i], name, g.plan.seeds[i], stats)
        if executor.warm_cache and not warmed:
            warm_up(setup, job)
            warmed = True
        where = (setup.map_path, setup.cell_m)
        if where not in shared:
            shared[where] = executor.share(setup)
        ticket = executor.submit(setup, shared[where], job, priority)
        pending[ticket] = (gi, i, name, name in g.plan.planners)

    total = 0
    for gi, g in enumerate(plan.groups):
        p = g.plan
        todo = [(i, n) for i in range(len(p.problems)) for n in p.planners
                if g.key(i, n) not in table.keys]
        second = [(i, n) for i, n in todo if n in STATS_PLANNERS]
        first = [(i, n) for i, n in todo if n not in STATS_PLANNERS]
        if second:
            have = {i for i, n in first if n == STATS_SOURCE}
            first += [(i, STATS_SOURCE) for i in range(len(p.problems)) if i not in have]
            waiting[gi] = len(p.problems)
            later[gi] = second
            choices[gi] = {}
        total += len(first) + len(second)
        for i, n in first:
            submit(gi, i, n, None)
    done = ran = 0
    if progress is not None:
        progress(0, total)
    for ticket, (row, ch) in executor.completed():
        gi, i, name, recorded = pending.pop(ticket)
        g = plan.groups[gi]
        if recorded and g.key(i, name) not in table.keys:
            table.append(_sweep_row(g, row))
            table.keys.add(g.key(i, name))
            ran += 1
        done += 1
        if progress is not None:
            progress(done, total)
        if max_runs is not None and ran >= max_runs:
            break
        if name == STATS_SOURCE and gi in waiting:
            choices[gi][i] = ch
            waiting[gi] -= 1
            if waiting[gi] == 0:
                p = g.plan
                from motiontree.scene.formats import read_movingai_map

                bounds = read_movingai_map(p.map_path, p.config.cell_m).bounds.tolist()
                # Ahead of the other groups' first runs, so that a sweep stopped half way
                # has every planner of the groups it finished.
                for j, n in later.pop(gi):
                    submit(gi, j, n, _leave_one_out_stats(choices[gi], j, p.clip_names,
                                                          bounds, p.config.cell_m), priority=1)
    table.close()
    rows = _ordered(plan, open_table(table.path.parent).rows)
    return SweepOutcome(ran, kept, plan.rows - kept - ran, rows, sweep_summary(rows, plan))


def _sweep_row(g: Group, row: dict[str, Any]) -> dict[str, Any]:
    out = {c: row.get(c, "" if c == "error" else math.nan) for c in RESULT_COLUMNS}
    out.update(scen=Path(g.plan.scen_path).name, budget=g.budget.label, graph=g.plan.config.graph)
    return out


def _ordered(plan: SweepPlan, rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """The rows of ``plan`` in its order (group, problem, planner); other rows of the table
    (an earlier sweep's) after them as they are."""
    rank: dict[tuple[str, ...], int] = {}
    for g in plan.groups:
        for i in range(len(g.plan.problems)):
            for n in g.plan.planners:
                rank.setdefault(g.key(i, n), len(rank))
    keyed = [(rank.get(tuple(r[c] for c in KEY_COLUMNS), len(rank) + k), r)
             for k, r in enumerate(rows)]
    return [r for _, r in sorted(keyed, key=lambda t: t[0])]


def sweep_summary(rows: Sequence[dict[str, str]], plan: SweepPlan) -> list[dict[str, Any]]:
    """One row per budget and planner (``SWEEP_SUMMARY_COLUMNS``) over every map and cell size:
    ``summarise``'s columns (a problem is one map's problem at one cell size), and the rows
    with an error and with a crash."""
    budgets = list(dict.fromkeys([b.label for b in plan.config.budgets]
                                 + [r["budget"] for r in rows]))
    planners = list(dict.fromkeys([*plan.config.evaluate.planners,
                                   *(r["planner"] for r in rows)]))
    out = []
    for b in budgets:
        mine: list[dict[str, Any]] = [
            {**r, "problem": (r["map"], r["cell_m"], r["problem"])}
            for r in rows if r["budget"] == b]
        for s in summarise(mine, [n for n in planners if any(r["planner"] == n for r in mine)]):
            errors = [r["error"] for r in mine if r["planner"] == s["planner"] and r["error"]]
            out.append({"budget": b, **s, "errors": len(errors),
                        "crashes": sum(e.startswith("crash:") for e in errors),
                        "hangs": sum(e.startswith("timeout:") for e in errors)})
    return out


def write_summary(outcome: SweepOutcome, plan: SweepPlan, out_dir: str | Path,
                  executor: dict[str, Any]) -> list[Path]:
    """``summary.csv`` and ``sweep.json`` (what was swept, on what) beside the table, each
    written whole and renamed into place."""
    out = Path(out_dir)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(SWEEP_SUMMARY_COLUMNS)
    for s in outcome.summary:
        writer.writerow([_cell(s.get(c, "")) for c in SWEEP_SUMMARY_COLUMNS])
    c = plan.config
    info = {
        "maps": [m for m, _ in plan.maps],
        "scenarios": [s for _, s in plan.maps],
        "cells_m": list(c.cells),
        "budgets": [b.label for b in c.budgets],
        "planners": list(c.evaluate.planners),
        "graph": c.evaluate.graph,
        "evaluate_config": {k: v for k, v in asdict(c.evaluate).items()
                            if k not in ("cell_m", "budget_tests", "budget_ms", "workers")},
        "planner_configs": planner_configs(c.evaluate.planners),
        "shared_configs": shared_configs(),
        "executor": executor,
        "rows_planned": plan.rows,
        "rows_kept": outcome.kept,
        "rows_run": outcome.ran,
        "rows_missing": outcome.missing,
        "groups": [{"map": Path(g.plan.map_path).name, "cell_m": g.plan.config.cell_m,
                    "budget": g.budget.label, "problems": [p.line for p in g.plan.problems],
                    "skipped_too_long": g.plan.skipped} for g in plan.groups],
        "deterministic": all(b.tests is not None for b in c.budgets),
    }
    paths = [out / "summary.csv", out / "sweep.json"]
    write_atomic(paths[0], buf.getvalue(), force=True)
    write_atomic(paths[1], json.dumps(info, indent=2) + "\n", force=True)
    return paths
