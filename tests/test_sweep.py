"""Sweeps: many maps into one append-only table, the same rows on every executor (this
process, a local Dask cluster, a real scheduler with a worker killed, TLS), resume and
``--force``, and the one-line errors. Every port is on 127.0.0.1."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from motiontree.errors import InputError
from motiontree.experiments.evaluate import (
    EVALUATE_DEFAULTS,
    ClusterConfig,
    InlineExecutor,
    open_executor,
)
from motiontree.experiments.sweep import (
    KEY_COLUMNS,
    SWEEP_COLUMNS,
    Budget,
    SweepConfig,
    find_maps,
    open_table,
    parse_budgets,
    parse_cells,
    plan_sweep,
    run_sweep,
)
from strategies import sweep_budgets, table_texts

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO / "src")}

# Two small maps (their obstacles differ, so a run given the other map's scene would show),
# each with its scenario under one of the two names a sweep looks for.
_MAPS = {
    "a": ("@@@@@@@@\n@......@\n@.@@@@.@\n@......@\n@......@\n@@@@@@@@\n", "a.map.scen"),
    "b": ("@@@@@@@@\n@......@\n@...@..@\n@.@....@\n@......@\n@@@@@@@@\n", "b-random-1.scen"),
}
PLANNERS = "canned,fmt1,fmt3"
BUDGETS = "40,150"
ARGS = ["--planners", PLANNERS, "--budgets", BUDGETS, "--problems", "2", "--time-limit", "30"]
ROWS = 2 * 2 * 2 * 3  # maps x budgets x problems x planners


def _write_maps(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, (grid, scen) in _MAPS.items():
        (folder / f"{name}.map").write_text(f"type octile\nheight 6\nwidth 8\nmap\n{grid}")
        (folder / scen).write_text(
            "version 1\n"
            f"0\t{name}.map\t8\t6\t1\t1\t6\t1\t5.00000000\n"
            f"1\t{name}.map\t8\t6\t1\t4\t6\t3\t5.41421356\n")
    return folder


def _config() -> SweepConfig:
    from dataclasses import replace

    base = replace(EVALUATE_DEFAULTS, planners=tuple(PLANNERS.split(",")), problems=2,
                   time_limit_s=30.0)
    return SweepConfig(evaluate=base, cells=(2.5,), budgets=parse_budgets(BUDGETS))


def _table(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _by_key(rows: list[dict[str, str]]) -> dict[tuple[str, ...], dict[str, str]]:
    """Rows by key, wall-clock time aside; fails on a key present twice."""
    out: dict[tuple[str, ...], dict[str, str]] = {}
    for r in rows:
        k = tuple(r[c] for c in KEY_COLUMNS)
        assert k not in out, f"row {k} is in the table twice"
        out[k] = {c: v for c, v in r.items() if c != "wall_s"}
    return out


@pytest.fixture(scope="module")
def maps(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_maps(tmp_path_factory.mktemp("maps"))


@pytest.fixture(scope="module")
def reference(maps: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The sweep run in this process, one run after another: the rows every executor must
    reproduce."""
    out = tmp_path_factory.mktemp("reference")
    plan = plan_sweep([str(maps)], _config())
    outcome = run_sweep(plan, open_table(out), InlineExecutor())
    assert outcome.ran == ROWS and outcome.missing == 0
    rows = _by_key(_table(out / "results.csv"))
    assert len(rows) == ROWS
    # The two maps' runs differ: each run got its own map.
    a = [r for r in rows.values() if r["map"] == "a.map" and r["planner"] == "fmt1"]
    b = [r for r in rows.values() if r["map"] == "b.map" and r["planner"] == "fmt1"]
    assert [r["path_length_m"] for r in a] != [r["path_length_m"] for r in b]
    return rows


def _sweep(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "motiontree", "sweep", *args],
                          capture_output=True, text=True, env=ENV, timeout=timeout)


# ------------------------------------------------------------------------------- parsing


def test_budgets_and_cells_are_parsed_and_checked():
    """Tests per frame and milliseconds per frame, each labelled as the table shows it; a bad
    or repeated value is a one-line InputError."""
    assert [b.label for b in parse_budgets(" 5, 2000,2ms,0.5ms")] == ["5", "2000", "2ms",
                                                                      "0.5ms"]
    assert parse_budgets("2ms")[0].ms == 2.0 and parse_budgets("7")[0].tests == 7
    for bad in ("0", "-3", "x", "1e3", "nanms", "0ms", "5,5", ""):
        with pytest.raises(InputError, match="--budgets"):
            parse_budgets(bad)
    assert parse_cells("1.25,2.5") == (1.25, 2.5)
    for bad in ("0", "inf", "a", "2,2", ""):
        with pytest.raises(InputError, match="--cells"):
            parse_cells(bad)


def test_maps_are_found_in_folders_globs_and_files(tmp_path):
    """A folder gives its maps sorted, a glob its matches, a file itself; each map gets the
    scenario beside it; no match, no scenario and two maps of one name are errors."""
    d = _write_maps(tmp_path / "m")
    assert find_maps([str(d)]) == [(str(d / "a.map"), str(d / "a.map.scen")),
                                   (str(d / "b.map"), str(d / "b-random-1.scen"))]
    assert find_maps([str(d / "b*.map"), str(d / "a.map")]) == [
        (str(d / "b.map"), str(d / "b-random-1.scen")),
        (str(d / "a.map"), str(d / "a.map.scen"))]
    with pytest.raises(InputError, match="no .map file matches"):
        find_maps([str(d / "z*.map")])
    with pytest.raises(InputError, match="no such map"):
        find_maps([str(d / "z.map")])
    other = _write_maps(tmp_path / "other")
    with pytest.raises(InputError, match="two maps named a.map"):
        find_maps([str(d), str(other / "a.map")])
    (other / "a.map.scen").unlink()
    with pytest.raises(InputError, match="no scenario beside the map"):
        find_maps([str(other / "a.map")])


# ------------------------------------------------------------------------------ executors


def test_a_local_cluster_gives_the_same_rows(maps, reference, tmp_path):
    """Two local worker processes (a LocalCluster on 127.0.0.1) write the same rows as one
    process, each once, and each run got its own map (the contexts are shared per map)."""
    plan = plan_sweep([str(maps)], _config())
    with open_executor(ClusterConfig(workers=2)) as ex:
        addresses = [ex.client.scheduler.address, *ex.client.scheduler_info()["workers"]]
        outcome = run_sweep(plan, open_table(tmp_path), ex)
    assert all(a.startswith("tcp://127.0.0.1:") for a in addresses), addresses
    assert outcome.ran == ROWS
    assert _by_key(_table(tmp_path / "results.csv")) == reference


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Cluster:
    """A real ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1, stopped by the
    test (each by its own process id)."""

    def __init__(self, folder: Path, workers: int, tls: list[str] | None = None) -> None:
        self.procs: list[subprocess.Popen[bytes]] = []
        self.folder = folder
        self.tls = tls or []
        info = folder / "scheduler.json"
        self.scheduler = self._start(
            "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
            "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(info),
            *(["--protocol", "tls"] if tls else []), *self.tls)
        deadline = time.monotonic() + 60
        while not info.is_file() or "address" not in info.read_text() or not \
                info.read_text().strip().endswith("}"):
            assert self.scheduler.poll() is None, "the scheduler exited"
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        self.address = json.loads(info.read_text())["address"]
        self.workers = [self._start(
            "distributed.cli.dask_worker", self.address, "--host", "127.0.0.1",
            "--nthreads", "1", "--no-nanny", "--no-dashboard", "--memory-limit", "0",
            "--death-timeout", "60", "--name", f"w{k}", *self.tls) for k in range(workers)]
        self._wait_for_workers(workers)

    def _start(self, module: str, *args: str) -> subprocess.Popen[bytes]:
        p = subprocess.Popen([sys.executable, "-m", module, *args], env=ENV, cwd=self.folder,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.procs.append(p)
        return p

    def _wait_for_workers(self, n: int) -> None:
        from distributed import Client
        from distributed.security import Security

        sec = None
        if self.tls:
            ca, cert, key = self.tls[1::2]
            sec = Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key,
                           require_encryption=True)
        with Client(self.address, security=sec, timeout=30) as client:
            client.wait_for_workers(n, timeout=120)

    def stop(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_a_scheduler_with_a_worker_killed_midway_completes_every_row(maps, reference,
                                                                     tmp_path):
    """Through --scheduler with two workers, one of them killed (SIGKILL) while the sweep
    runs: the sweep still completes, every row present once and equal to the local run."""
    cluster = _Cluster(tmp_path, workers=2)
    try:
        out = tmp_path / "out"
        sweep = subprocess.Popen(
            [sys.executable, "-m", "motiontree", "sweep", "--maps", str(maps), *ARGS,
             "--scheduler", cluster.address, "--out", str(out)],
            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        table = out / "results.csv"
        deadline = time.monotonic() + 240
        while not table.is_file() or len(table.read_text().splitlines()) < 1 + 3:
            assert sweep.poll() is None, sweep.communicate()[1][-2000:]
            assert time.monotonic() < deadline, "no rows came in"
            time.sleep(0.05)
        os.kill(cluster.workers[0].pid, signal.SIGKILL)
        at_kill = len(table.read_text().splitlines()) - 1
        _, err = sweep.communicate(timeout=300)
        assert sweep.returncode == 0, err[-2000:]
        assert cluster.workers[0].wait(timeout=10) == -signal.SIGKILL
        assert at_kill < ROWS, "the sweep was over before the worker was killed"
        assert _by_key(_table(table)) == reference
    finally:
        cluster.stop()


def _certificates(folder: Path) -> list[str]:
    """A CA and a certificate for 127.0.0.1 signed by it (openssl), as Dask's TLS options."""
    openssl = shutil.which("openssl")
    if openssl is None:
        if os.environ.get("CI") == "true":
            pytest.fail("openssl is needed to make the TLS test's certificates")
        pytest.skip("no openssl to make certificates with")

    def run(*args: str) -> None:
        subprocess.run([openssl, *args], cwd=folder, check=True, capture_output=True,
                       timeout=60)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj",
        "/CN=motiontree test CA", "-keyout", "ca.key", "-out", "ca.pem")
    run("req", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=127.0.0.1", "-keyout",
        "node.key", "-out", "node.csr")
    (folder / "san.cnf").write_text("subjectAltName=IP:127.0.0.1\n")
    run("x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
        "-CAcreateserial", "-days", "2", "-extfile", "san.cnf", "-out", "node.pem")
    return ["--tls-ca-file", str(folder / "ca.pem"), "--tls-cert", str(folder / "node.pem"),
            "--tls-key", str(folder / "node.key")]


def test_a_sweep_over_tls_with_certificates_made_here(maps, reference, tmp_path):
    """A scheduler and a worker speaking TLS only on 127.0.0.1: the sweep with the TLS
    options writes the local run's rows; a CA without a certificate is refused (one line,
    exit 2)."""
    tls = _certificates(tmp_path)
    cluster = _Cluster(tmp_path, workers=1, tls=tls)
    try:
        assert cluster.address.startswith("tls://127.0.0.1:")
        out = tmp_path / "out"
        done = _sweep("--maps", str(maps / "a.map"), *ARGS[:2], "--budgets", "40",
                      *ARGS[4:], "--scheduler", cluster.address, *tls, "--out", str(out))
        assert done.returncode == 0, done.stderr[-2000:]
        want = {k: r for k, r in reference.items() if r["map"] == "a.map"
                and r["budget"] == "40"}
        assert _by_key(_table(out / "results.csv")) == want
        plain = _sweep("--maps", str(maps / "a.map"), *ARGS, "--scheduler", cluster.address,
                       "--tls-ca-file", tls[1], "--out", str(tmp_path / "x"))
        assert plain.returncode == 2 and plain.stderr.startswith("error: TLS needs")
    finally:
        cluster.stop()


# ------------------------------------------------------------------------- resume, force


def test_an_interrupted_sweep_resumes_and_force_starts_over(maps, reference, tmp_path, cli):
    """A sweep stopped after 5 rows, then one whose last row was cut off by a crash, then a
    full one: no row twice, the rows already there byte for byte unchanged, the whole table
    equal to the uninterrupted run; --force runs every row again and leaves other files."""
    out = tmp_path / "out"
    base = ["sweep", "--maps", str(maps), *ARGS, "--out", str(out)]
    code, _, err = cli(*base, "--max-runs", "5")
    assert code == 0, err
    assert "ran 5 runs, kept 0 rows" in err
    first = (out / "results.csv").read_bytes()
    assert len(first.splitlines()) == 1 + 5
    # A crash in the middle of a write leaves a row without its line end.
    with open(out / "results.csv", "ab") as f:
        f.write(b"a.map,a.map.scen,2.5,40,builtin:def")
    code, _, err = cli(*base, "--max-runs", "4")
    assert code == 0, err
    second = (out / "results.csv").read_bytes()
    assert second.startswith(first) and len(second.splitlines()) == 1 + 9
    code, _, err = cli(*base)
    assert code == 0, err
    assert f"ran {ROWS - 9} runs, kept 9 rows" in err
    third = (out / "results.csv").read_bytes()
    assert third.startswith(second)
    assert _by_key(_table(out / "results.csv")) == reference
    summary = _table(out / "summary.csv")
    assert [(s["budget"], s["planner"]) for s in summary] == [
        (b, n) for b in BUDGETS.split(",") for n in PLANNERS.split(",")]
    assert all(s["problems"] == "4" and s["crashes"] == "0" for s in summary)
    info = json.loads((out / "sweep.json").read_text())
    assert info["rows_planned"] == ROWS and info["graph"] == "builtin:default"
    code, _, err = cli(*base)  # complete: nothing to run
    assert code == 0 and "ran 0 runs, kept 24 rows" in err
    assert (out / "results.csv").read_bytes() == third
    (out / "notes.txt").write_text("mine")
    code, _, err = cli(*base, "--force", "--max-runs", "2")
    assert code == 0 and "ran 2 runs, kept 0 rows" in err
    assert len((out / "results.csv").read_bytes().splitlines()) == 1 + 2
    assert (out / "notes.txt").read_text() == "mine"



def test_a_groups_statistics_runs_start_once_its_fmt1_runs_are_in(maps, reference, tmp_path):
    """fmt3's statistics come from its group's fmt1 runs; its runs then go ahead of the other
    groups' queued runs, so a sweep stopped after one group's worth of rows has all of that
    group's planners (not the next group's first runs)."""
    plan = plan_sweep([str(maps)], _config())
    per_group = ROWS // len(plan.groups)
    outcome = run_sweep(plan, open_table(tmp_path), InlineExecutor(), max_runs=per_group)
    assert outcome.ran == per_group
    rows = _table(tmp_path / "results.csv")
    first = plan.groups[0]
    assert {(r["map"], r["budget"]) for r in rows} == {(Path(first.plan.map_path).name,
                                                        first.budget.label)}
    assert sorted(r["planner"] for r in rows) == sorted(PLANNERS.split(",") * 2)
    assert all(_by_key([r]).popitem()[1] == reference[tuple(r[c] for c in KEY_COLUMNS)]
               for r in rows)

def test_the_table_header_is_the_sweep_columns_with_the_graph(maps, tmp_path, cli):
    """The table starts with its header; every row names its scenario, budget and graph."""
    code, _, err = cli("sweep", "--maps", str(maps / "b.map"), "--planners", "canned",
                       "--budgets", "40", "--problems", "1", "--time-limit", "30",
                       "--graph", "builtin:default", "--out", str(tmp_path))
    assert code == 0, err
    with open(tmp_path / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == SWEEP_COLUMNS and len(rows) == 2
    row = dict(zip(SWEEP_COLUMNS, rows[1], strict=True))
    assert (row["scen"], row["budget"], row["graph"]) == ("b-random-1.scen", "40",
                                                          "builtin:default")


# ------------------------------------------------------------------------------ bad input


def test_bad_input_is_one_line_with_exit_code_2(maps, tmp_path, cli):
    """An unknown planner, a glob matching nothing, a bad budget, an unreachable scheduler
    (within its short connect timeout), an output folder below a file, a foreign table: one
    'error: ...' line, exit code 2, and nothing written."""
    (tmp_path / "file").write_text("x")
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "results.csv").write_text("planner,problem\nfmt1,3\n")
    ok = ["--maps", str(maps), "--planners", "canned", "--problems", "1"]
    port = _free_port()
    for args, words in (
        (["--maps", str(maps), "--planners", "fmt9", "--out", str(tmp_path / "o")],
         "unknown planner 'fmt9'"),
        (["--maps", str(tmp_path / "nothing*.map"), "--out", str(tmp_path / "o")],
         "no .map file matches"),
        ([*ok, "--budgets", "5,fast", "--out", str(tmp_path / "o")], "'fast' is no budget"),
        ([*ok, "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1",
          "--out", str(tmp_path / "o")], "cannot reach the Dask scheduler"),
        ([*ok, "--scheduler", f"tls://127.0.0.1:{port}", "--out", str(tmp_path / "o")],
         "a tls:// scheduler needs --tls-ca-file"),
        ([*ok, "--scheduler", "nowhere", "--connect-timeout", "1", "--out",
          str(tmp_path / "o")], "cannot reach the Dask scheduler"),
        ([*ok, "--out", str(tmp_path / "file" / "o")], "cannot create the folder"),
        ([*ok, "--out", str(tmp_path / "file")], "is not a folder"),
        ([*ok, "--out", str(foreign)], "not a sweep results table"),
    ):
        started = time.monotonic()
        code, _, err = cli("sweep", *args)
        assert code == 2 and err.startswith("error:") and words in err, (args, err)
        assert len(err.strip().splitlines()) == 1, err
        assert time.monotonic() - started < 30, "the error took too long"
    assert not (tmp_path / "o").exists()
    assert (foreign / "results.csv").read_text() == "planner,problem\nfmt1,3\n"


def test_evaluate_runs_through_a_local_cluster_and_takes_a_graph(maps, tmp_path, cli):
    """'evaluate --workers 2' (a local cluster) writes the rows of one process, and records
    the graph it was given."""
    rows = {}
    for workers in ("1", "2"):
        out = tmp_path / workers
        code, _, err = cli("evaluate", "--map", str(maps / "a.map"), "--scen",
                           str(maps / "a.map.scen"), "--planners", "canned,fmt1",
                           "--problems", "2", "--time-limit", "30", "--workers", workers,
                           "--graph", "builtin:default", "--out", str(out))
        assert code == 0, err
        rows[workers] = [{k: v for k, v in r.items() if k != "wall_s"}
                         for r in _table(out / "results.csv")]
        info = json.loads((out / "evaluation.json").read_text())
        assert info["config"]["graph"] == "builtin:default"
    assert rows["1"] == rows["2"] and len(rows["1"]) == 4
    code, _, err = cli("evaluate", "--map", str(maps / "a.map"), "--scen",
                       str(maps / "a.map.scen"), "--graph", str(tmp_path / "none.toml"),
                       "--out", str(tmp_path / "g"))
    assert code == 2 and err.startswith("error:"), err


# ------------------------------------------------------------------------------ invariants


@given(sweep_budgets())
def test_a_budget_label_reads_back_as_the_same_budget(budget):
    """Every budget's label, as the table shows it, parses back to that budget (to the
    printed precision of milliseconds)."""
    tests, ms = budget
    label = Budget(tests, ms).label
    (back,) = parse_budgets(label)
    assert back.label == label
    assert back.tests == tests
    if ms is not None:
        assert back.ms == pytest.approx(ms, rel=1e-5)


@given(st.lists(st.lists(table_texts(), min_size=len(SWEEP_COLUMNS),
                         max_size=len(SWEEP_COLUMNS)), min_size=1, max_size=4), st.data())
def test_a_row_cut_off_anywhere_is_dropped_and_the_others_kept(tmp_path_factory, rows, data):
    """Appended rows (any text: commas, quotes, line breaks) read back exactly, line breaks as
    spaces; bytes of one more row cut off at any point before its line end are removed from
    the file."""
    out = tmp_path_factory.mktemp("table")
    table = open_table(out)
    for values in rows:
        table.append(dict(zip(SWEEP_COLUMNS, values, strict=True)))
    table.close()
    whole = (out / "results.csv").read_bytes()
    extra = _line_of(["a.map", *["x"] * (len(SWEEP_COLUMNS) - 1)])
    cut = data.draw(st.integers(1, len(extra) - 1))
    with open(out / "results.csv", "ab") as f:
        f.write(extra[:cut])
    back = open_table(out)
    assert [[r[c] for c in SWEEP_COLUMNS] for r in back.rows] == [
        [" ".join(v.splitlines()) for v in values] for values in rows]
    assert (out / "results.csv").read_bytes() == whole


def _line_of(values: list[str]) -> bytes:
    import io

    buf = io.StringIO(newline="")
    csv.writer(buf).writerow(values)
    return buf.getvalue().encode()


def test_a_run_that_raises_is_a_crash_row_not_the_end(maps):
    """A run that raises (here: a planner name the registry does not know) gives a row with
    ``error`` 'crash: ...' and the other runs go on."""
    from motiontree.experiments.evaluate import Job

    plan = plan_sweep([str(maps / "a.map")], _config())
    g = plan.groups[0]
    ex = InlineExecutor()
    shared = ex.share(g.setup)
    p = g.plan
    for name in ("nope", "canned"):
        ex.submit(g.setup, shared, Job(0, p.problems[0], p.headings_rad[0], name, p.seeds[0]))
    (_, (bad, _)), (_, (good, _)) = list(ex.completed())
    assert bad["error"].startswith("crash: ValueError: unknown planner 'nope'")
    assert bad["reached"] is False and good["error"] == ""


def test_a_run_past_its_wall_clock_limit_is_a_hang_row_and_counted(maps):
    """A run that passes its wall-clock limit is stopped there: its row says 'timeout: ...'
    with the limit as its wall time, and the sweep's summary counts it under ``hangs`` (not
    as a crash). The limit here is a microsecond, so the first check stops it."""
    from dataclasses import replace

    from motiontree.experiments.evaluate import Job
    from motiontree.experiments.sweep import sweep_summary

    plan = plan_sweep([str(maps / "a.map")], _config())
    g = plan.groups[0]
    p = g.plan
    assert g.setup.wall_limit_s == p.config.time_limit_s + p.config.timeout_margin_s
    setup = replace(g.setup, wall_limit_s=1e-6)
    ex = InlineExecutor()
    shared = ex.share(setup)
    ex.submit(setup, shared, Job(0, p.problems[0], p.headings_rad[0], "fmt1", p.seeds[0]))
    ex.submit(g.setup, ex.share(g.setup),
              Job(0, p.problems[0], p.headings_rad[0], "canned", p.seeds[0]))
    (_, (hung, _)), (_, (fine, _)) = list(ex.completed())
    assert hung["error"].startswith("timeout: the run passed its wall-clock limit of 1e-06 s")
    assert hung["reached"] is False and hung["wall_s"] == 1e-6
    assert fine["error"] == "" and fine["reached"] is True
    rows = [{c: str({**r, "budget": g.budget.label}.get(c, "")) for c in SWEEP_COLUMNS}
            for r in (hung, fine)]
    s = {x["planner"]: x for x in sweep_summary(rows, plan) if x["budget"] == g.budget.label}
    assert (s["fmt1"]["hangs"], s["fmt1"]["crashes"], s["fmt1"]["errors"]) == (1, 0, 1)
    assert s["canned"]["hangs"] == 0


def test_run_headless_stops_at_its_wall_clock_limit():
    from motiontree.control import RunTimedOut, run_headless

    with pytest.raises(RunTimedOut, match="wall-clock limit of 1e-06 s at frame 0"):
        run_headless("builtin:open", autopilot=True, seconds=20, wall_limit_s=1e-6)
    with pytest.raises(ValueError, match="wall_limit_s must be a positive number"):
        run_headless("builtin:open", autopilot=True, seconds=20, wall_limit_s=0.0)
    done = run_headless("builtin:open", strategy=1, autopilot=True, seconds=2,
                        wall_limit_s=600.0)
    assert done.summary["frames"] > 0
