"""BVH speed: read + forward kinematics, and write, of a 5000-frame, 31-joint file.

Two files of the same motion: the CMU MotionBuilder conversion of trial 01_01 (31 joints, 96
channels, 120 fps, numbers printed with 4 decimals) from the shared test data with its motion
lines repeated to 5000 frames, and that motion as ``write_bvh`` prints it (10 significant
digits, so a longer file). Without the data only the second is timed, on a random motion of a
31-joint chain. Prints the median CPU time of several runs.

Run: ``.venv/bin/python benchmarks/bench_bvh.py [--frames N] [--runs R]``
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from motiontree.motion import Motion, read_bvh, write_bvh
from motiontree.motion.quat import quat_from_euler

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "cmu_bvh"
SOURCE = DATA / "01_01_playground_jumps_turn_around_cgspeed_mb.bvh"


def source_motion(n_frames: int) -> Motion:
    """A 31-joint motion of ``n_frames`` frames (real data when present)."""
    if SOURCE.is_file():
        m = read_bvh(SOURCE)
        idx = np.arange(n_frames) % m.n_frames
        return replace(m, rotations=m.rotations[idx], translations=m.translations[idx])
    rng = np.random.default_rng(0)
    j = 31
    rot = quat_from_euler(rng.uniform(-1.0, 1.0, (n_frames, j, 3)), "ZYX")
    offsets = np.tile([0.0, 5.0, 0.0], (j, 1))
    trans = np.repeat(offsets[None], n_frames, axis=0)
    trans[:, 0] = rng.normal(0.0, 10.0, (n_frames, 3))
    chans = [("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")]
    chans += [("Zrotation", "Yrotation", "Xrotation")] * (j - 1)
    return Motion(
        joint_names=[f"j{i}" for i in range(j)],
        parents=np.arange(-1, j - 1),
        offsets=offsets,
        channels=chans,
        fps=120.0,
        rotations=rot,
        translations=trans,
    )


def real_format_copy(n_frames: int, path: Path) -> bool:
    """Write the source file with its own motion lines repeated to ``n_frames``; False if absent."""
    if not SOURCE.is_file():
        return False
    lines = SOURCE.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("Frames:"))
    data = lines[at + 2 :]
    body = [data[i % len(data)] for i in range(n_frames)]
    head = lines[:at] + [f"Frames: {n_frames}", lines[at + 1]]
    path.write_text("\n".join(head + body) + "\n")
    return True


def median_s(fn, runs: int) -> float:
    """Median CPU time of ``fn`` in seconds (CPU, not wall time, so that other work on a busy
    machine does not count; the code is single-threaded)."""
    times = []
    for _ in range(runs):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5000)
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    motion = source_motion(args.frames)
    joints = int((~motion.is_end_site).sum())
    print(
        f"{args.frames} frames x {joints} joints ({motion.n_joints} with end sites), "
        f"median of {args.runs} runs"
    )
    with tempfile.TemporaryDirectory() as tmp:
        real, written = Path(tmp) / "real.bvh", Path(tmp) / "written.bvh"
        write_bvh(motion, written)
        files = [("as written", written)]
        if real_format_copy(args.frames, real):
            files.insert(0, ("CMU format", real))
        for label, path in files:
            size_mb = path.stat().st_size / 1e6
            read_bvh(path).world_positions()  # warm caches
            t_read = median_s(lambda p=path: read_bvh(p), args.runs)
            t_all = median_s(lambda p=path: read_bvh(p).world_positions(), args.runs)
            print(
                f"  {label:10s} {size_mb:4.1f} MB  read {t_read * 1e3:6.1f} ms"
                f"  read + FK {t_all * 1e3:6.1f} ms"
            )
        t_write = median_s(lambda: write_bvh(motion, written), args.runs)
        print(f"  write {t_write * 1e3:6.1f} ms")


if __name__ == "__main__":
    main()
