"""The hostile-input corpus (tests/fuzz) through the real program: every malformed file or
option is one ``error:`` line and exit code 2 (a malformed option may get the usual usage
message instead), a valid one exit 0; never a traceback, and a failed command leaves
nothing half-written.

Every case runs in this process (fast); the cases that are size or hang hazards run again
in a child process limited to 1 GiB of address space and 10 s of processor time, as a user
would meet them. The wall-clock limit is looser (30 s) because the machine running the tests
may be shared; a process blocked on a FIFO uses no processor time and still meets it.
"""

from __future__ import annotations

import contextlib
import io
import os
import resource
import signal
import subprocess
import sys
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from conftest import SHARED_DATA
from fuzz.corpus import HAZARDS, Case, all_cases
from motiontree.cli import main

CASES = all_cases(SHARED_DATA if SHARED_DATA.is_dir() else None)
# Far beyond what any case needs once fixed; only there to turn a hang into a failure.
_IN_PROCESS_TIMEOUT_S = 60
_LIMIT_AS = 1 << 30
_LIMIT_CPU_S = 10
_LIMIT_WALL_S = 30.0


class _Hang(Exception):
    pass


@contextlib.contextmanager
def _deadline(seconds: float) -> Iterator[None]:
    def fire(signum: int, frame: object) -> None:
        raise _Hang(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path below ``folder``: a regular file's bytes, None for anything else."""
    out: dict[str, bytes | None] = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(root) / name
            rel = str(p.relative_to(folder))
            out[rel] = p.read_bytes() if p.is_file() and not p.is_symlink() else None
    return out


def check_outcome(case: Case, code: int, out: str, err: str,
                  before: dict[str, bytes | None], after: dict[str, bytes | None]) -> None:
    """The promise: exit 0 or 2 as ``case.expect`` allows, one error line (or a usage
    message), no traceback, nothing half-written.

    ``scene check`` and ``graph check`` list every problem of a file they could read on
    standard output, one line each, and exit 2 with nothing on standard error."""
    assert "Traceback" not in err, err[-2000:]
    allowed = {"ok": (0,), "error": (2,), "any": (0, 2)}[case.expect]
    assert code in allowed, f"exit code {code}, stderr: {err[-500:]!r}"
    leftovers = [p for p in after if p.endswith(".part")]
    assert not leftovers, f"temporary files left: {leftovers}"
    if code == 2:
        if "Usage:" in err:  # typer's own message for a malformed option
            assert case.reader == "options", err
        elif not err and case.argv[1] == "check":
            lines = out.splitlines()
            assert lines and all(len(line) < 1000 for line in lines), out[:1000]
        else:
            assert err.startswith("error: ") and err.count("\n") == 1, repr(err[:500])
            assert len(err) < 1000, f"a {len(err)}-character error line"
        changed = [p for p, v in before.items() if after.get(p, b"<gone>") != v]
        assert not changed, f"a failed command changed {changed}"
        new = [p for p in after if p not in before and after[p] is not None]
        assert not new, f"a failed command wrote {new}"


def _run_in_process(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = 0
    old_argv = sys.argv
    sys.argv = ["motiontree", *argv]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            with _deadline(_IN_PROCESS_TIMEOUT_S):
                main()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except _Hang:
        raise
    except BaseException:  # noqa: BLE001 - reported as the traceback a user would see
        import traceback

        err.write(traceback.format_exc())
        code = 1
    finally:
        sys.argv = old_argv
    return code, out.getvalue(), err.getvalue()


def test_corpus_is_large_and_covers_every_reader() -> None:
    """At least 1,200 cases, with every reader and malformed options among them."""
    readers = {c.reader for c in CASES}
    need = {"bvh", "spec", "scene_toml", "maze", "movingai", "commands", "stats", "options"}
    if SHARED_DATA.is_dir():
        need.add("scen")
    assert need <= readers
    assert len(CASES) >= 1200


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case_in_process(case: Case, tmp_path: Path) -> None:
    """The case's command answers as promised (see ``check_outcome``)."""
    argv = case.materialize(tmp_path)
    before = _snapshot(tmp_path)
    code, out, err = _run_in_process(argv)
    check_outcome(case, code, out, err, before, _snapshot(tmp_path))


def _limits() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (_LIMIT_AS, _LIMIT_AS))
    resource.setrlimit(resource.RLIMIT_CPU, (_LIMIT_CPU_S, _LIMIT_CPU_S + 1))


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    # One thread per pool: each BLAS or numba thread reserves address space of its own.
    env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               NUMBA_NUM_THREADS="1")
    return env


def _run_limited(case: Case, root: Path) -> str | None:
    """Run ``case`` in a child process under the limits; what went wrong, or None."""
    folder = root / case.name.replace("/", "__")
    folder.mkdir()
    argv = case.materialize(folder)
    before = _snapshot(folder)
    try:
        proc = subprocess.run(
            [sys.executable, "-c", "from motiontree.cli import main; main()", *argv],
            capture_output=True, text=True, timeout=_LIMIT_WALL_S, preexec_fn=_limits,
            env=_child_env(), stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired:
        return f"{case.name}: still running after {_LIMIT_WALL_S} s"
    try:
        check_outcome(case, proc.returncode, proc.stdout, proc.stderr, before,
                      _snapshot(folder))
    except AssertionError as exc:
        return f"{case.name}: {str(exc)[:300]}"
    return None


def test_hazards_in_limited_processes(tmp_path: Path) -> None:
    """Size and hang hazards answer as promised within 10 s of processor time and 1 GiB of
    address space (two child processes at a time); a process killed at a limit fails. The
    built-in graph in segments is built first, into the session's cache the children share:
    building it is a first run's one-off cost (about 8 s of processor time), not a hazard's."""
    from motiontree.graph import load_graph

    load_graph("builtin:default-segments")
    by_name = {c.name: c for c in CASES}
    hazards = [by_name[n] for n in HAZARDS if n in by_name]
    assert len(hazards) >= 30
    with ThreadPoolExecutor(2) as pool:
        problems = [p for p in pool.map(lambda c: _run_limited(c, tmp_path), hazards) if p]
    assert not problems, "\n".join(problems)


def _full_disk(limit_bytes: int) -> None:
    """A file system that is full after ``limit_bytes``: writes beyond fail (EFBIG)."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))


@pytest.mark.parametrize(
    "argv",
    [
        ("scene", "export", "builtin:maze", "--toml", "-o", "{d}/s.toml", "--force"),
        ("run", "--scene", "builtin:open", "--autopilot", "--seconds", "0.5", "--budget-tests",
         "10", "--out", "{d}/out", "--force"),
        ("graph", "export", "builtin:default", "--dot", "--out", "{d}/g.dot", "--force"),
        ("library", "export", "{d}/lib", "--clip", "idle", "--clip", "walk", "--force"),
    ],
    ids=["scene-export", "run", "graph-export", "library-export"],
)
def test_full_disk_is_one_error_and_keeps_the_old_files(argv: tuple[str, ...],
                                                        tmp_path: Path) -> None:
    """When the disk fills up while writing, the command says so in one line (exit 2) and
    the files that were there before are untouched; no partial file is left."""
    (tmp_path / "out").mkdir()
    (tmp_path / "lib").mkdir()
    for rel in ("s.toml", "g.dot", "out/trajectory.csv", "out/summary.json", "lib/walk.bvh"):
        (tmp_path / rel).write_bytes(b"the earlier file\n")
    before = _snapshot(tmp_path)
    args = [a.replace("{d}", str(tmp_path)) for a in argv]
    proc = subprocess.run(
        [sys.executable, "-c", "from motiontree.cli import main; main()", *args],
        capture_output=True, text=True, timeout=120, preexec_fn=lambda: _full_disk(64),
        env=_child_env(), stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 2, proc.stderr[-1000:]
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert "cannot write" in proc.stderr
    assert _snapshot(tmp_path) == before
