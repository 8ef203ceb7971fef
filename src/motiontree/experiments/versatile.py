"""How the avatar passes the low obstacles of a scene (the paper's Fig. 11).

Glossary:
- Axes: +Y up, ground y = 0, metres, radians; a box is ``[minx, miny, minz, maxx, maxy, maxz]``.
- Obstacle: a scene box that is not a wall (``Scene.kinds``); table legs belong to the table top
  whose footprint holds them. One a person can duck under (``Scene.duck_under``: its bottom at
  least 1 m up: a beam, a table top) is passed *under*; a lower one (a knee-high block) is
  passed *beside*.
- Passing under: the frames whose avatar box overlaps the obstacle's footprint on the ground;
  the moment is the middle one of the longest such stretch; the head height is the lowest top
  of the avatar's box over that stretch.
- Passing beside: the frames whose avatar box comes within ``beside_m`` of the footprint; the
  moment is the closest approach.
- A pass was made by crouching when a ``crouch`` clip plays at the moment, by turning when a
  clip tagged ``turn`` plays during the pass.
- CSV columns (``COLUMNS``); the poses of the moments (``POSE_COLUMNS``: joint positions and
  the avatar's box) go to a second CSV, so the stills are drawn from saved files.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.control import BudgetSpec, ControlConfig, FrameState, run_headless, write_run
from motiontree.errors import InputError
from motiontree.experiments.common import check_outputs, write_config
from motiontree.experiments.config import VersatileConfig
from motiontree.experiments.navigation import FrameBudget, navigation_from_run, replay
from motiontree.experiments.tree_size import write_rows
from motiontree.graph import MotionGraph, load_graph
from motiontree.graph.segments import with_decision_points
from motiontree.io import replacing
from motiontree.motion.clip import ClipSet
from motiontree.planner import get_strategy
from motiontree.scene import Scene, load_scene

COLUMNS: tuple[str, ...] = (
    "obstacle", "kind", "time", "clip", "head_height", "pass", "frame", "x", "z", "heading",
    "clips_during", "crouched", "turned", "clearance_m", "box_min_y", "box_max_y",
    "start_time", "end_time",
)
POSE_COLUMNS: tuple[str, ...] = ("obstacle", "joint", "parent", "x", "y", "z")


def obstacles(scene: Scene) -> list[dict[str, Any]]:
    """The non-wall obstacles of ``scene``: ``{"kind", "boxes" (n, 6), "under" bool,
    "footprint" (minx, minz, maxx, maxz), "bottom_y", "top_y"}``; legs joined to their table."""
    boxes = np.asarray(scene.boxes, dtype=np.float64)
    kinds = scene.kinds
    out: list[dict[str, Any]] = []
    legs = []
    for i, k in enumerate(kinds):
        if k == "wall":
            continue
        if k == "leg":
            legs.append(i)
            continue
        out.append({"kind": k, "boxes": [boxes[i]], "under": bool(scene.duck_under[i])})
    for i in legs:
        b = boxes[i]
        for o in out:
            t = o["boxes"][0]
            if t[0] <= b[0] and b[3] <= t[3] and t[2] <= b[2] and b[5] <= t[5]:
                o["boxes"].append(b)
                break
        else:
            out.append({"kind": "leg", "boxes": [b], "under": False})
    for o in out:
        bs = np.array(o["boxes"])
        o["boxes"] = bs
        top = bs[0]
        o["footprint"] = np.array([top[0], top[2], top[3], top[5]])
        o["bottom_y"] = float(top[1])
        o["top_y"] = float(top[4])
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, end)`` index ranges where ``mask`` is true."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _gap(lo: np.ndarray, hi: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Ground distance ``(F,)`` between boxes ``[lo, hi]`` (xz) and footprint ``fp``."""
    dx = np.maximum(0.0, np.maximum(fp[0] - hi[:, 0], lo[:, 0] - fp[2]))
    dz = np.maximum(0.0, np.maximum(fp[1] - hi[:, 1], lo[:, 1] - fp[3]))
    return np.hypot(dx, dz)


def detect_passes(scene: Scene, clipset: ClipSet, traj: dict[str, np.ndarray],
                  beside_m: float) -> list[dict[str, Any]]:
    """One row (``COLUMNS``) per obstacle the trajectory passes, in the order passed."""
    lo = np.stack((traj["aabb_min_x"], traj["aabb_min_z"]), axis=1)
    hi = np.stack((traj["aabb_max_x"], traj["aabb_max_z"]), axis=1)
    t = traj["t"]
    tags = {c.name: c.tags for c in clipset.clips}
    rows = []
    for ob in obstacles(scene):
        if ob["kind"] == "leg":
            continue
        fp = ob["footprint"]
        gap = _gap(lo, hi, fp)
        if ob["under"]:
            # Under it: the avatar's box overlaps the footprint with positive area.
            mask = ((lo[:, 0] < fp[2]) & (fp[0] < hi[:, 0])
                    & (lo[:, 1] < fp[3]) & (fp[1] < hi[:, 1]))
        else:
            mask = gap <= beside_m
        runs = _runs(mask)
        if not runs:
            continue
        a, b = max(runs, key=lambda r: r[1] - r[0])
        k = (a + b - 1) // 2 if ob["under"] else a + int(np.argmin(gap[a:b]))
        during = list(dict.fromkeys(str(c) for c in traj["clip"][a:b]))
        clip = str(traj["clip"][k])
        head = float(np.min(traj["aabb_max_y"][a:b])) if ob["under"] else float(
            traj["aabb_max_y"][k])
        clearance = ob["bottom_y"] - head if ob["under"] else float(np.min(gap[a:b]))
        rows.append({
            "kind": ob["kind"], "time": float(t[k]), "clip": clip, "head_height": head,
            "pass": "under" if ob["under"] else "beside", "frame": int(traj["frame"][k]),
            "x": float(traj["root_x"][k]), "z": float(traj["root_z"][k]),
            "heading": float(traj["heading"][k]), "clips_during": " ".join(during),
            "crouched": int("crouch" in tags.get(clip, ())),
            "turned": int(any("turn" in tags.get(c, ()) for c in during)),
            "clearance_m": float(clearance), "box_min_y": ob["bottom_y"],
            "box_max_y": ob["top_y"], "start_time": float(t[a]), "end_time": float(t[b - 1]),
            "_footprint": fp,
        })
    rows.sort(key=lambda r: r["time"])
    count: dict[str, int] = {}
    for r in rows:
        count[r["kind"]] = count.get(r["kind"], 0) + 1
        r["obstacle"] = f"{r['kind']}_{count[r['kind']]}"
    return rows


def run_versatile(
    scene: Scene, graph: MotionGraph, cfg: VersatileConfig,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], Any]:
    """The autopilot run, its passes (``COLUMNS`` rows) and the poses at those moments
    (``POSE_COLUMNS`` rows); also returns the run (``RunResult``)."""
    if get_strategy(cfg.strategy).timed:
        # The run plays the graph's decision points; the passes and the replay read those.
        graph = with_decision_points(graph)
    spec = BudgetSpec(interval_s=cfg.interval_ms / 1e3, tests=cfg.tests)
    run = run_headless(scene, graph, cfg.strategy, spec, autopilot=True, seconds=cfg.seconds,
                       seed=cfg.seed, progress=progress)
    passes = detect_passes(scene, graph.clipset, run.trajectory, cfg.beside_m)
    # The run under a test budget replays to the bit; this time with the joints drawn.
    want = {p["frame"]: p["obstacle"] for p in passes}
    joints: dict[str, np.ndarray] = {}

    def grab(k: int, st: FrameState) -> None:
        if k in want and st.joints is not None:
            joints[want[k]] = np.array(st.joints)

    nav = navigation_from_run(run, "versatile autopilot run")
    budget = FrameBudget("tests", cfg.interval_ms, 0.0, cfg.tests / cfg.interval_ms)
    last = max(want, default=0)
    replay(scene, graph, nav, strategy=cfg.strategy, budget=budget, mode="path",
           stop_frame=last, stop_at_goal=False, on_frame=grab,
           control_config=replace(ControlConfig(), draw_joints=True))
    parents = np.asarray(graph.clipset.clips[0].parents, dtype=np.int64)
    poses = []
    for p in passes:
        js = joints.get(p["obstacle"])
        if js is None:
            continue
        for j, (x, y, z) in enumerate(js):
            poses.append({"obstacle": p["obstacle"], "joint": j, "parent": int(parents[j]),
                          "x": float(x), "y": float(y), "z": float(z)})
    return passes, poses, run


OUTPUTS = ("versatile.csv", "versatile_poses.csv", "versatile.json", "versatile.png")
RENDERERS = ("auto", "offscreen", "matplotlib")
# Size of the offscreen stills, pixels.
_STILL_SIZE = (640, 360)


def render_offscreen(cfg: VersatileConfig, passes: list[dict[str, Any]],
                     out_dir: Path) -> list[Path]:
    """``render_<obstacle>.png`` per pass, drawn by the viewer's offscreen renderer: the viewer
    runs the same autopilot run (same seed, frame rate and test budget) up to each moment.

    Raises whatever the viewer raises when it cannot render here (no Panda3D, no display
    module); the caller falls back to the matplotlib stills.
    """
    # The viewer (Panda3D, an optional extra) loads only when rendered stills are asked for.
    from motiontree.viewer import offscreen
    from motiontree.viewer.config import VIEWER_DEFAULTS
    from motiontree.viewer.session import Session

    fps = 1000.0 / cfg.interval_ms
    vcfg = replace(VIEWER_DEFAULTS, seed=cfg.seed, video_fps=int(round(fps)))
    w, h = _STILL_SIZE
    k = max(1, int(vcfg.video_supersample))
    app = None
    written = []
    try:
        for p in passes:
            session = Session(cfg.scene, cfg.graph, cfg.strategy, min_fps=fps,
                              tests_per_frame=cfg.tests, autopilot=True, seed=cfg.seed,
                              config=vcfg)
            if app is None:
                app = offscreen.open_offscreen(session, (w * k, h * k), vcfg)
            target = out_dir / f"render_{p['obstacle']}.png"
            # Rendered beside the target under a name ending in .png, renamed when complete.
            with replacing([target], force=True, keep_suffix=True) as (tmp,):
                offscreen.render_run(session, tmp, seconds=(p["frame"] + 1) / vcfg.video_fps,
                                     config=vcfg, size=(w, h), app=app)
            written.append(target)
    finally:
        if app is not None:
            app.close()
    return written


def versatile_experiment(
    cfg: VersatileConfig, out_dir: str | Path, *, renderer: str = "auto", force: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """The autopilot run on ``cfg.scene`` (saved in ``run/``), ``versatile.csv`` (one row per
    obstacle passed), ``versatile_poses.csv``, the resolved configuration, the matplotlib stills
    and, when the viewer can render offscreen here, rendered stills, all in ``out_dir``."""
    # matplotlib (through figures) loads only when a figure is drawn
    from motiontree.experiments.figures import plot_versatile

    if renderer not in RENDERERS:
        raise InputError(f"unknown renderer {renderer!r}; choose {', '.join(RENDERERS)}")
    out = check_outputs(out_dir, OUTPUTS, force)
    scene = load_scene(cfg.scene)
    graph = load_graph(cfg.graph)
    passes, poses, run = run_versatile(scene, graph, cfg, progress)
    write_run(run, out / "run", force=True)
    paths = [out / n for n in OUTPUTS]
    write_rows(paths[0], passes, COLUMNS)
    write_rows(paths[1], poses, POSE_COLUMNS)
    stills = [str(p) for p in plot_versatile(paths[0], paths[1], scene, out,
                                             out / "run" / "trajectory.csv")]
    rendered: list[str] = []
    note = "not asked for"
    if renderer != "matplotlib" and passes:
        try:
            rendered = [str(p) for p in render_offscreen(cfg, passes, out)]
            note = "offscreen renderer of the viewer"
        except Exception as exc:  # noqa: BLE001  (any failure of the optional renderer)
            if renderer == "offscreen":
                raise InputError(f"the offscreen renderer failed here ({type(exc).__name__}: "
                                 f"{exc}); use --renderer matplotlib") from None
            note = f"unavailable ({type(exc).__name__}: {exc}); matplotlib stills only"
    doc = {
        "experiment": "versatile", "scene": cfg.scene, "graph": cfg.graph, "config": cfg,
        "renderer": note,
        "run": {k: run.summary[k] for k in ("reached_goal", "time_to_goal_s", "frames",
                                            "collisions", "forced_stops", "clip_changes")},
        "passes": [{k: v for k, v in p.items() if not k.startswith("_")} for p in passes],
        "stills": stills, "rendered": rendered, "outputs": [str(p) for p in paths],
    }
    write_config(paths[2], doc)
    return {"passes": passes, "paths": paths, "stills": stills, "rendered": rendered,
            "config": doc, "run": run}
