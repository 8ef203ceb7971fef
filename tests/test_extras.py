"""The optional extras: the core works without panda3d, matplotlib and dask, and a command that
needs one of them says which extra to install, in one line with exit code 2."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from motiontree.cli import command_name
from motiontree.cli.extras import EXTRA_MODULES, MODULE_EXTRA, extra_of, has_extra
from motiontree.control.config import CONTROL_DEFAULTS

REPO = Path(__file__).resolve().parents[1]
HEAVY = sorted(MODULE_EXTRA)

# Runs the entry point with the heavy modules made unimportable (``sys.modules[name] = None``
# makes ``import name`` raise ModuleNotFoundError), as on a machine with the core alone.
_WITHOUT_EXTRAS = (
    "import sys\n"
    "for name in sys.argv[1].split(','):\n"
    "    sys.modules[name] = None\n"
    "sys.argv = ['motiontree', *sys.argv[2:]]\n"
    "from motiontree.cli import main\n"
    "main()\n"
)


def _without_extras(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", _WITHOUT_EXTRAS, ",".join(HEAVY), *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(REPO / "src")})


def test_importing_the_cli_pulls_in_no_heavy_module():
    """``import motiontree.cli`` (every command module) imports neither panda3d, imageio_ffmpeg
    nor matplotlib."""
    code = ("import sys, motiontree.cli\n"
            f"print(sorted({{m.split('.')[0] for m in sys.modules}} & {set(HEAVY)!r}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(REPO / "src")}, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_every_heavy_module_belongs_to_one_extra():
    """The module table is the inverse of the extras table, and an ImportError of a submodule
    maps to its top-level module's extra."""
    assert {m for ms in EXTRA_MODULES.values() for m in ms} == set(MODULE_EXTRA)
    err = ModuleNotFoundError("No module named 'panda3d.core'", name="panda3d.core")
    assert extra_of(err) == "viewer"
    assert extra_of(ModuleNotFoundError("x", name="matplotlib")) == "plots"
    assert extra_of(ModuleNotFoundError("x", name="distributed.security")) == "cluster"
    assert extra_of(ModuleNotFoundError("x", name="networkx")) is None


def test_the_installed_extras_are_found():
    """In the test environment (``.[all,dev]``) every extra is there."""
    assert has_extra("viewer") and has_extra("plots") and has_extra("cluster")


@pytest.mark.parametrize(("argv", "name"), [
    (["play", "--scene", "builtin:maze"], "play"),
    (["experiment", "all", "--out", "x"], "experiment all"),
    (["evaluate-plots", "a.csv", "b.csv", "--prefix", "p"], "evaluate-plots"),
    (["--help"], ""),
])
def test_command_name_is_the_words_that_name_commands(argv, name):
    """The (sub)command is read from the argument list, stopping at the first other word."""
    assert command_name(argv) == name


@pytest.mark.parametrize(("args", "command", "extra"), [
    (["play"], "play", "viewer"),
    (["demo", "--out", "d.png"], "demo", "viewer"),
    (["library", "render", "sheets"], "library render", "plots"),
    (["evaluate-plots", "r.csv", "--prefix", "p"], "evaluate-plots", "plots"),
    (["experiment", "plot", "."], "experiment plot", "plots"),
    (["sweep", "--maps", "m", "--workers", "2", "--out", "o"], "sweep", "cluster"),
    (["sweep", "--maps", "m", "--scheduler", "tcp://127.0.0.1:8786", "--out", "o"], "sweep",
     "cluster"),
    (["evaluate", "--map", "m", "--scen", "s", "--workers", "2", "--out", "o"], "evaluate",
     "cluster"),
])
def test_a_command_needing_a_missing_extra_names_it(tmp_path, args, command, extra):
    """Without the extras the command prints exactly one line naming the extra, exit code 2,
    and writes nothing."""
    done = _without_extras(*args, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr == (f"error: 'motiontree {command}' needs the {extra} extra: "
                           f"pip install 'motiontree[{extra}]'\n")
    assert list(tmp_path.iterdir()) == []


def test_core_commands_and_help_work_without_the_extras(tmp_path):
    """``--help``, ``graph check`` and ``scene export`` run with the heavy modules missing."""
    assert _without_extras("--help").returncode == 0
    done = _without_extras("graph", "check", "builtin:default")
    assert done.returncode == 0, done.stderr
    out = tmp_path / "maze.toml"
    done = _without_extras("scene", "export", "builtin:maze", "--toml", "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert out.is_file()


def _package_copy(dest: Path) -> Path:
    """The files ``pip install`` needs from this tree, copied to ``dest`` so that the build
    leaves nothing (``build/``, ``*.egg-info``) in the working tree."""
    dest.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, dest / name)
    shutil.copytree(REPO / "src", dest / "src",
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    return dest


def _fresh_venv(path: Path, package: Path) -> Path:
    """A new virtual environment at ``path`` with the core package alone (no extras) installed
    from ``package``; fails in CI, skips elsewhere, when it cannot be made."""
    why = None
    try:
        venv.EnvBuilder(with_pip=True, clear=True).create(path)
        pip = subprocess.run([str(path / "bin" / "python"), "-m", "pip", "install", "-q",
                              "--disable-pip-version-check", str(package)],
                             capture_output=True, text=True, timeout=900)
        if pip.returncode != 0:
            why = f"pip install failed: {pip.stderr.strip().splitlines()[-1:]}"
    except (OSError, subprocess.SubprocessError) as exc:
        why = f"cannot create a virtual environment: {exc}"
    if why is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(why)
        pytest.skip(why)
    return path / "bin" / "motiontree"


def test_the_core_alone_installs_and_runs_headless(tmp_path):
    """A fresh environment with ``pip install <repo>`` (no extras) has no panda3d or
    matplotlib, runs the autopilot headless and writes its outputs, and ``motiontree play``
    there gives the one-line viewer-extra error with exit code 2."""
    exe = _fresh_venv(tmp_path / "venv", _package_copy(tmp_path / "package"))
    python = str(exe.parent / "python")
    for module in HEAVY:
        probe = subprocess.run([python, "-c", f"import {module}"], capture_output=True)
        assert probe.returncode != 0, f"{module} is installed without its extra"
    out = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([str(exe), "run", "--scene", "builtin:maze", "--autopilot",
                           "--seconds", "3", "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    with open(out / "trajectory.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == round(3.0 / CONTROL_DEFAULTS.interval_s) + 1  # frames 0..90
    assert float(rows[-1]["t"]) == pytest.approx(3.0)
    start, end = rows[0], rows[-1]
    moved = math.hypot(float(end["root_x"]) - float(start["root_x"]),
                       float(end["root_z"]) - float(start["root_z"]))
    assert moved > 0.5, "the autopilot did not walk"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == len(rows)
    assert len((out / "commands.jsonl").read_text().splitlines()) == len(rows)
    play = subprocess.run([str(exe), "play"], capture_output=True, text=True, cwd=tmp_path,
                          env=env, timeout=600)
    assert play.returncode == 2
    assert play.stderr == ("error: 'motiontree play' needs the viewer extra: "
                           "pip install 'motiontree[viewer]'\n")
