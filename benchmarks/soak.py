"""A soak: run ``motiontree run --roam`` or ``motiontree play`` for a long time and watch it.

Two kinds:
- ``run``: ``motiontree run --autopilot --roam --realtime --frame-log`` on a scene (a new
  random reachable goal on every arrival, frames paced in real time, a wall-clock budget).
- ``play``: ``motiontree play --frame-log`` in a virtual X display (Xvfb, started here) with
  scripted random keys (``xdotool``: an arrow-key direction, or none, held for a random while,
  from a seeded generator).

While the command runs, its resident memory (``VmRSS`` in ``/proc/PID/status``, MB = 2**20
bytes) and the machine's 1-minute load average are sampled every ``--sample-s`` seconds into
``rss.csv`` (``t_s, rss_mb, load1``). At the end the command's own frame log is read
(``frames.csv``: each frame's wall-clock length, start to start, in ms) and checked against
the criteria of a soak (``verdict.json``, printed):

- memory: every sample after the first minute within 5 % of the first sample at or after one
  minute (the tree's arrays are preallocated; nothing else may grow);
- frames: none longer than twice the frame interval after the start-up seconds;
- collisions: 0 frames whose avatar box overlaps a scene box or leaves the floor (the
  independent checker, from the command's rows).

``soak.png`` plots RSS and frame time over time (matplotlib, a development dependency).

Run: ``python benchmarks/soak.py run --seconds 3600 --scene MAP --out DIR`` or
``python benchmarks/soak.py play --seconds 3600 --scene MAP --out DIR``; ``--plot-only DIR``
re-checks and re-plots a finished soak. The driver is a script beside the benchmarks, not a
``motiontree`` command: it watches the program from outside as an operator would (Linux
``/proc``, an X server, ``xdotool``), and none of that belongs in the installed program.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class SoakConfig:
    """The soak's criteria and pacing."""

    sample_s: float = 60.0
    reference_after_s: float = 60.0  # memory is compared with its value after this long
    rss_tolerance: float = 0.05
    startup_s: float = 5.0  # frames this early are start-up (kernels compile, first tree)
    overrun_factor: float = 2.0
    fps: float = 30.0
    # Scripted keys: a direction (or none) held for a time uniform in this range, seconds.
    hold_s: tuple[float, float] = (0.5, 4.0)
    idle_share: float = 0.15


SOAK = SoakConfig()
DIRECTIONS = (("Up",), ("Down",), ("Left",), ("Right",), ("Up", "Left"), ("Up", "Right"),
              ("Down", "Left"), ("Down", "Right"))


def rss_mb(pid: int) -> float | None:
    """Resident memory of process ``pid`` in MB (2**20 bytes), None once it has gone."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except (FileNotFoundError, ProcessLookupError):
        return None
    return None


def load1() -> float:
    """The 1-minute load average."""
    with open("/proc/loadavg", encoding="ascii") as f:
        return float(f.read().split()[0])


def sample(proc: subprocess.Popen[bytes], out: Path, every_s: float) -> list[tuple[float, float,
                                                                                 float]]:
    """Sample ``proc``'s RSS and the load every ``every_s`` seconds until it ends; also append
    each sample to ``out`` (CSV, flushed) so a soak in progress can be looked at."""
    rows: list[tuple[float, float, float]] = []
    t0 = time.monotonic()
    with open(out, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(("t_s", "rss_mb", "load1"))
        k = 0
        while True:
            m = rss_mb(proc.pid)
            if m is None or proc.poll() is not None:
                break
            row = (time.monotonic() - t0, m, load1())
            rows.append(row)
            w.writerow((f"{row[0]:.1f}", f"{row[1]:.2f}", f"{row[2]:.2f}"))
            f.flush()
            k += 1
            # Every 5 s through the first minute (to see the start-up), then every every_s.
            elapsed = time.monotonic() - t0
            next_t = 5.0 * k if 5.0 * k < max(every_s, 60.0) else \
                every_s * (math.floor(elapsed / every_s) + 1)
            while proc.poll() is None and time.monotonic() - t0 < next_t:
                time.sleep(0.2)
    return rows


def read_frames(path: Path) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """(wall_s, frame_ms, other columns) of a frame log."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    cols = {k: np.array([float(r[k]) for r in rows]) for k in (rows[0] if rows else {})}
    return cols.get("wall_s", np.zeros(0)), cols.get("frame_ms", np.zeros(0)), cols


def verdict(rss: list[tuple[float, float, float]], clock_s: np.ndarray, frame_ms: np.ndarray,
            collisions: int, interval_ms: float, cfg: SoakConfig = SOAK) -> dict[str, object]:
    """The soak's criteria with their numbers (see the module docstring). ``clock_s``: each
    frame's time on the program's own clock (simulated or session time), which says which
    frames are start-up whatever the wall-clock time they took."""
    t = np.array([r[0] for r in rss])
    m = np.array([r[1] for r in rss])
    load = np.array([r[2] for r in rss])
    after = t >= cfg.reference_after_s - 1e-6
    out: dict[str, object] = {"samples": len(rss)}
    if after.sum() >= 1:
        ref = float(m[after][0])
        dev = (m[after] - ref) / ref
        out.update(rss_reference_mb=ref, rss_reference_t_s=float(t[after][0]),
                   rss_max_mb=float(m.max()), rss_last_mb=float(m[-1]),
                   rss_max_deviation_pct=100.0 * float(np.max(np.abs(dev))),
                   rss_ok=bool(np.all(np.abs(dev) <= cfg.rss_tolerance)))
    else:
        out.update(rss_ok=None, rss_note="the command ended before the first minute")
    late = frame_ms[clock_s >= cfg.startup_s]
    limit = cfg.overrun_factor * interval_ms
    over = int(np.sum(late > limit))
    out.update(
        frames=int(len(frame_ms)), frames_after_startup=int(len(late)),
        interval_ms=interval_ms, startup_s=cfg.startup_s,
        frame_mean_ms=float(np.mean(late)) if len(late) else None,
        frame_p50_ms=float(np.percentile(late, 50)) if len(late) else None,
        frame_p99_ms=float(np.percentile(late, 99)) if len(late) else None,
        frame_max_ms=float(np.max(late)) if len(late) else None,
        frames_over_limit=over, frames_over_limit_pct=100.0 * over / max(1, len(late)),
        frame_limit_ms=limit, frames_ok=over == 0,
        collisions=collisions, collisions_ok=collisions == 0,
        load1_mean=float(np.mean(load)) if len(load) else None,
        load1_max=float(np.max(load)) if len(load) else None,
    )
    return out


def plot(out: Path, rss: list[tuple[float, float, float]], wall_s: np.ndarray,
         frame_ms: np.ndarray, interval_ms: float, title: str) -> Path:
    """``soak.png``: RSS (and load) and frame time against time, minutes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(2, 1, figsize=(7.0, 4.6), sharex=True, dpi=90)
    t = np.array([r[0] for r in rss]) / 60.0
    a.plot(t, [r[1] for r in rss], "o-", ms=3, color="tab:blue")
    after = [r[1] for r in rss if r[0] >= SOAK.reference_after_s - 1e-6]
    if after:
        ref = after[0]
        a.axhspan(ref * (1 - SOAK.rss_tolerance), ref * (1 + SOAK.rss_tolerance),
                  color="tab:blue", alpha=0.12, label="within 5 % of the value after 1 min")
        a.legend(fontsize=7, loc="lower right")
    a.set_ylabel("RSS (MB)", color="tab:blue")
    a2 = a.twinx()
    a2.plot(t, [r[2] for r in rss], color="tab:gray", lw=0.8)
    a2.set_ylabel("load (1 min)", color="tab:gray")
    a.set_title(title, fontsize=9)
    # One point per second of frames: the worst frame of that second.
    if len(wall_s):
        sec = np.floor(wall_s).astype(np.int64)
        worst = np.full(sec.max() + 1, np.nan)
        np.fmax.at(worst, sec, frame_ms)
        keep = np.isfinite(worst)
        b.plot(np.flatnonzero(keep) / 60.0, worst[keep], lw=0.5, color="tab:red",
               label="worst frame of each second")
    b.axhline(interval_ms, color="k", lw=0.8, ls=":", label="frame interval")
    b.axhline(SOAK.overrun_factor * interval_ms, color="k", lw=0.8, ls="--", label="2x")
    b.set_yscale("log")
    b.set_ylabel("frame time (ms)")
    b.set_xlabel("minutes")
    b.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    path = out / "soak.png"
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    buf.seek(0)
    from PIL import Image

    # A 256-colour palette keeps the picture small enough to commit.
    with Image.open(buf) as img:
        img.convert("RGB").quantize(colors=256).save(path, format="PNG", optimize=True)
    return path


def motiontree() -> list[str]:
    """The ``motiontree`` program beside this Python."""
    exe = Path(sys.executable).with_name("motiontree")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "motiontree.cli"]


def press_keys(display: str, stop: threading.Event, seed: int, cfg: SoakConfig = SOAK,
               log: list[int] | None = None) -> None:
    """Hold random arrow-key directions in the motiontree window on ``display`` until
    ``stop`` is set (seeded; each direction held for a random while)."""
    rng = np.random.default_rng(seed)
    env = {**os.environ, "DISPLAY": display}

    def xdo(*args: str) -> str:
        r = subprocess.run(["xdotool", *args], env=env, capture_output=True, text=True,
                           check=False)
        return r.stdout

    window = ""
    while not stop.is_set() and not window:
        window = xdo("search", "--name", "motiontree").split("\n")[0].strip()
        stop.wait(1.0)
    if window:
        xdo("windowfocus", window)
    held: tuple[str, ...] = ()
    while not stop.is_set():
        if held:
            xdo("keyup", *held)
        held = () if rng.random() < cfg.idle_share else DIRECTIONS[int(rng.integers(8))]
        if held:
            xdo("keydown", *held)
        if log is not None:
            log.append(len(held))
        stop.wait(float(rng.uniform(*cfg.hold_s)))
    if held:
        xdo("keyup", *held)


def free_display() -> str:
    """An X display number no server uses yet."""
    for n in range(90, 200):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return f":{n}"
    raise SystemExit("error: no free X display number between :90 and :199")


def run_soak(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = SoakConfig(sample_s=args.sample_s, fps=args.fps)
    interval_ms = 1e3 / args.fps
    xvfb: subprocess.Popen[bytes] | None = None
    stop = threading.Event()
    keys: threading.Thread | None = None
    env = dict(os.environ)
    if args.kind == "run":
        cmd = [*motiontree(), "run", "--scene", args.scene, "--autopilot", "--roam",
               "--realtime", "--frame-log", "--seconds", str(args.seconds), "--seed",
               str(args.seed), "--interval-ms", repr(interval_ms), "--out", str(out / "run"),
               "--force"]
        if args.budget_tests is not None:
            cmd += ["--budget-tests", str(args.budget_tests)]
        frame_log = out / "run" / "frames.csv"
    else:
        for tool in ("Xvfb", "xdotool"):
            if shutil.which(tool) is None:
                print(f"error: {tool} is not installed (apt-get install xvfb xdotool)",
                      file=sys.stderr)
                return 2
        display = free_display()
        xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "1280x800x24", "-nolisten",
                                 "tcp"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(1.0)
        env["DISPLAY"] = display
        frame_log = out / "play_frames.csv"
        cmd = [*motiontree(), "play", "--scene", args.scene, "--seconds", str(args.seconds),
               "--fps", str(args.fps), "--frame-log", str(frame_log), "--force",
               "--record-dir", str(out), "--avatars", str(args.avatars)]
        keys = threading.Thread(target=press_keys, args=(display, stop, args.seed, cfg),
                                daemon=True)
    print("soak:", " ".join(cmd), flush=True)
    t0 = time.monotonic()
    with open(out / "command.log", "wb") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        if keys is not None:
            keys.start()
        try:
            rss = sample(proc, out / "rss.csv", cfg.sample_s)
            rc = proc.wait()
        finally:
            stop.set()
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(30)
            if keys is not None:
                keys.join(10)
            if xvfb is not None:
                xvfb.terminate()
                xvfb.wait(10)
    wall = time.monotonic() - t0
    if rc != 0 or not frame_log.exists():
        print(f"error: the command ended with exit code {rc} (see {out / 'command.log'})",
              file=sys.stderr)
        return 1
    return finish(out, args.kind, rss, frame_log, interval_ms, cfg, wall, " ".join(cmd))


def late_causes(clock_s: np.ndarray, frame_ms: np.ndarray, cpu_ms: np.ndarray,
                switches: np.ndarray, limit_ms: float, cfg: SoakConfig = SOAK
                ) -> dict[str, object]:
    """Sort the late frames after start-up by what the main thread did in them: the thread
    itself computed for longer than the limit (``late_cpu_over_limit``); it computed less and
    the scheduler took its core away at least once (``late_preempted``); it computed less
    and was never preempted, so it waited (on a sleep, the disk, a renderer's threads:
    ``late_waited``). Also the frame CPU time's p99 and maximum after start-up."""
    after = clock_s >= cfg.startup_s
    late = after & (frame_ms > limit_ms)
    own = late & (cpu_ms > limit_ms)
    pre = late & ~own & (switches > 0)
    cpu = cpu_ms[after]
    return {
        "late_cpu_over_limit": int(np.sum(own)),
        "late_preempted": int(np.sum(pre)),
        "late_waited": int(np.sum(late & ~own & ~pre)),
        "late_cpu_ms": [round(float(c), 1) for c in cpu_ms[late]],
        "late_switches": [int(c) for c in switches[late]],
        "frame_cpu_p99_ms": float(np.percentile(cpu, 99)) if len(cpu) else None,
        "frame_cpu_max_ms": float(np.max(cpu)) if len(cpu) else None,
        "frames_preempted_pct": 100.0 * float(np.mean(switches[after] > 0)) if len(cpu)
        else None,
    }


def finish(out: Path, kind: str, rss: list[tuple[float, float, float]], frame_log: Path,
           interval_ms: float, cfg: SoakConfig, wall: float, command: str) -> int:
    wall_s, frame_ms, cols = read_frames(frame_log)
    # The program's clock: simulated time of a run (frame k at k intervals), session time of
    # play; the first cfg.startup_s of it are start-up.
    clock_s = cols["t"] if "t" in cols else cols.get("frame", np.zeros(0)) * interval_ms / 1e3
    if kind == "run":
        summary = json.loads((frame_log.parent / "summary.json").read_text(encoding="utf-8"))
        collisions = int(summary["collisions"]) + int(summary["out_of_bounds"])
        extra = {"roam": summary.get("roam"), "forced_stops": summary["forced_stops"],
                 "budget": summary["budget"], "mean_tree_size": summary["mean_tree_size"]}
    else:
        collisions = int(cols["collision"].sum() + cols["out_of_bounds"].sum()) if len(
            wall_s) else 0
        extra = {"forced_stops": int(cols["forced_stop"].sum()) if len(wall_s) else 0}
    v = verdict(rss, clock_s, frame_ms, collisions, interval_ms, cfg)
    if "source_ms" in cols and len(wall_s):
        # Why the late frames were late: the frame's own work took too long (and of that, how
        # often the simulated player's route planning, which a person at the keys would not
        # cost the frame), or the work was done in time and the process woke up late (the
        # machine busy with other work).
        after = clock_s >= cfg.startup_s
        limit = float(v["frame_limit_ms"])  # type: ignore[arg-type]
        late = after & (frame_ms > limit)
        work = cols["work_ms"]
        own = frame_ms - cols["source_ms"]
        v["late_work_over_limit"] = int(np.sum(late & (work > limit)))
        v["late_woke_late"] = int(np.sum(late & (work <= limit)))
        v["frames_over_limit_without_player"] = int(np.sum(after & (own > limit)))
        v["player_max_ms"] = float(np.max(cols["source_ms"]))
        v["planner_overrun_max_ms"] = float(np.max(cols["overrun_ms"][after]))
    if "cpu_ms" in cols and len(wall_s):
        v.update(late_causes(clock_s, frame_ms, cols["cpu_ms"], cols["switches"],
                             float(v["frame_limit_ms"]), cfg))  # type: ignore[arg-type]
    if "task_ms" in cols and len(wall_s):
        # Where the window's late frames went: the frame task's parts, and the rest of the
        # frame (Panda3D rendering and swapping), for the first 50 of them.
        late = (clock_s >= cfg.startup_s) & (frame_ms > float(v["frame_limit_ms"]))  # type: ignore[arg-type]
        parts = ("overlay_ms", "tick_ms", "draw_ms", "task_ms")
        v["late_parts_ms"] = [
            {"t_s": round(float(clock_s[i]), 2), "frame_ms": round(float(frame_ms[i]), 1),
             **{p: round(float(cols[p][i]), 1) for p in parts},
             "render_ms": round(float(frame_ms[i] - cols["task_ms"][i]), 1)}
            for i in np.flatnonzero(late)[:50]]
    v.update(kind=kind, wall_s=wall, command=command, config=asdict(cfg), **extra)
    (out / "verdict.json").write_text(json.dumps(v, indent=2) + "\n", encoding="utf-8")
    title = (f"{kind}: RSS {v.get('rss_reference_mb', float('nan')):.0f} MB after 1 min, "
             f"max deviation {v.get('rss_max_deviation_pct', float('nan')):.2f} %; "
             f"{v['frames_over_limit']} frames > {v['frame_limit_ms']:.0f} ms")
    plot(out, rss, wall_s, frame_ms, interval_ms, title)
    print_verdict(v)
    return 0


def print_verdict(v: dict[str, object]) -> None:
    def ok(flag: object) -> str:
        return "n/a" if flag is None else ("PASS" if flag else "FAIL")

    print(f"memory:     {ok(v.get('rss_ok'))}  reference {v.get('rss_reference_mb', 0):.1f} MB "
          f"at {v.get('rss_reference_t_s', 0):.0f} s, max {v.get('rss_max_mb', 0):.1f} MB, "
          f"last {v.get('rss_last_mb', 0):.1f} MB, max deviation "
          f"{v.get('rss_max_deviation_pct', 0):.2f} % (limit 5 %)")
    print(f"frames:     {ok(v['frames_ok'])}  {v['frames_over_limit']} of "
          f"{v['frames_after_startup']} over {v['frame_limit_ms']:.1f} ms after "
          f"{v['startup_s']:.0f} s of start-up "
          f"({v['frames_over_limit_pct']:.3f} %); p50 {v['frame_p50_ms']:.1f} ms, p99 "
          f"{v['frame_p99_ms']:.1f} ms, max {v['frame_max_ms']:.1f} ms")
    if "late_cpu_over_limit" in v:
        print(f"            by CPU time: {v['late_cpu_over_limit']} computed past the limit, "
              f"{v['late_preempted']} preempted, {v['late_waited']} waited; frame CPU p99 "
              f"{v['frame_cpu_p99_ms']:.1f} ms, max {v['frame_cpu_max_ms']:.1f} ms")
    if "late_work_over_limit" in v:
        print(f"            late: {v['late_work_over_limit']} by the frame's own work, "
              f"{v['late_woke_late']} woke up late (a busy machine); "
              f"{v['frames_over_limit_without_player']} remain without the simulated "
              f"player's route planning")
    print(f"collisions: {ok(v['collisions_ok'])}  {v['collisions']}")
    print(f"load:       mean {v['load1_mean']:.2f}, max {v['load1_max']:.2f} (2 cores)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("kind", choices=("run", "play"))
    p.add_argument("--scene", default="builtin:maze")
    p.add_argument("--seconds", type=float, default=3600.0)
    p.add_argument("--sample-s", type=float, default=SOAK.sample_s)
    p.add_argument("--fps", type=float, default=SOAK.fps)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--avatars", type=int, default=1,
                   help="play: the player and this many minus one autopilot avatars")
    p.add_argument("--budget-tests", type=int, default=None,
                   help="run: a test-count budget instead of the wall-clock one")
    p.add_argument("--out", required=True)
    p.add_argument("--plot-only", action="store_true",
                   help="check and plot the finished soak in --out again")
    args = p.parse_args(argv)
    if args.plot_only:
        out = Path(args.out)
        with open(out / "rss.csv", newline="", encoding="utf-8") as f:
            rss = [(float(r["t_s"]), float(r["rss_mb"]), float(r["load1"]))
                   for r in csv.DictReader(f)]
        log = out / "run" / "frames.csv" if args.kind == "run" else out / "play_frames.csv"
        cfg = SoakConfig(sample_s=args.sample_s, fps=args.fps)
        return finish(out, args.kind, rss, log, 1e3 / args.fps, cfg, float("nan"), "")
    return run_soak(args)


if __name__ == "__main__":
    sys.exit(main())
