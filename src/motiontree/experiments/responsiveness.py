"""How fast a controller answers a key: scripted key changes at random moments, every planner.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians inside (``*_deg`` are degrees); heading 0
  faces +Z, positive toward +X; a world direction's heading is ``atan2(x, z)``.
- Trial: one headless run on a scene whose command log holds one command from the start (or
  none, for a change from standing), then, at a random moment ``t_change``, another: a key 90
  degrees to a random side while walking (``walk90``), 180 degrees while walking (``walk180``),
  90 degrees after standing still (``stand90``), or an analogue stick, pushed up from the start,
  that turns steadily to a random side at ``sweep_rate_deg_s`` for ``sweep_s`` and then stays
  (``sweep``; a stick command has no keys). Commands are camera-space; the world direction each
  asks for is read from the trajectory (the direction handed to the planner).
- Decision latency: from ``t_change`` to the first transition (``metrics.transition_frames``
  with the clip clock of every frame, so motion matching's jumps inside a clip count).
- Turn latency: from ``t_change`` to the first frame whose root heading is within
  ``respond_deg`` of the new key's direction; a trial that never gets there has none.
- Overshoot: how far the root goes on along its old heading after ``t_change`` before it has
  turned (metres; 0 when it never moves that way; ``metrics.overshoot_along``).
- Lateral overshoot: the largest distance of the root from the desired path's line over the
  trial's rest (``metrics.lateral_offset``): after a 90 degree key, how far sideways the avatar
  goes past the new line; after 180 degrees, how wide its U-turn is.
- Desired path: from the root at ``t_change``, the path walked at the graph's walking speed
  (``metrics.walk_speed``) along the command's world direction of every frame: a straight line
  for a key, an arc for a sweep.
- Sweep error: over the sweep (``t_change`` to ``t_change + sweep_s``) the angle between the
  root heading and the stick's world direction, its mean and max (degrees); lag: the shift
  ``s`` in ``[0, max_lag_s]`` for which the heading at ``t + s`` is closest, on average over the
  sweep, to the stick at ``t`` (seconds).
- Foot slide per transition: ``metrics.shown_slides`` of every transition of the trial, from
  the joint positions shown (cm); the trial's mean and max.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.control import BudgetSpec, CommandRecord
from motiontree.experiments.config import RESPONSIVENESS_DEFAULTS, ResponsivenessConfig
from motiontree.experiments.evaluate.planners import planner_run_kwargs
from motiontree.experiments.metrics import (
    FootContacts,
    foot_contacts,
    lateral_offset,
    overshoot_along,
    shown_slides,
    transition_frames,
    walk_speed,
)

KINDS: tuple[str, ...] = ("walk90", "walk180", "stand90", "sweep")
#: Controllers compared, each with the graph it runs on: the clip-level ones on the built-in
#: graph, the trajectory strategy on its decision points.
CONTROLLERS: tuple[tuple[str, str], ...] = (
    ("canned", "builtin:default"),
    ("greedy", "builtin:default"),
    ("fmt1", "builtin:default"),
    ("mm", "builtin:default"),
    ("fmt5", "builtin:default-segments"),
)

_UP = (0.0, 1.0)
_KEYS = {(0.0, 1.0): ("up",), (1.0, 0.0): ("right",), (-1.0, 0.0): ("left",),
         (0.0, -1.0): ("down",)}


def stick_angle(t: float, t_change: float, side: float, cfg: ResponsivenessConfig) -> float:
    """Camera-space angle (radians, clockwise from up) of the sweep's stick at time ``t``."""
    turned = min(max(t - t_change, 0.0), cfg.sweep_s)
    return side * math.radians(cfg.sweep_rate_deg_s) * turned


def trial_commands(kind: str, t_change: float, side: float, cfg: ResponsivenessConfig
                   ) -> list[CommandRecord]:
    """The command log of one trial: ``side`` +1 turns right, -1 left (camera space)."""
    if kind not in KINDS:
        raise ValueError(f"unknown change {kind!r} (choose from {', '.join(KINDS)})")
    n = int(math.floor((t_change + cfg.follow_s) / cfg.interval_s)) + 1
    out = []
    if kind == "sweep":
        for k in range(n):
            a = stick_angle(k * cfg.interval_s, t_change, side, cfg)
            out.append(CommandRecord(k, k * cfg.interval_s, (math.sin(a), math.cos(a))))
        return out
    before = (0.0, 0.0) if kind == "stand90" else _UP
    after = {"walk90": (side, 0.0), "walk180": (0.0, -1.0), "stand90": (side, 0.0)}[kind]
    for k in range(n):
        t = k * cfg.interval_s
        cmd = before if t < t_change else after
        out.append(CommandRecord(k, t, cmd, _KEYS.get(cmd, ())))
    return out


def _wrap(a: np.ndarray | float) -> np.ndarray:
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def desired_path(traj: dict[str, np.ndarray], k0: int, speed_mps: float) -> np.ndarray:
    """``(N, 2)`` float64 (x, z) metres: the desired path (see the glossary) at every frame from
    ``k0`` on, nan before."""
    n = len(traj["t"])
    out = np.full((n, 2), math.nan)
    if k0 >= n:
        return out
    cmd = np.stack((traj["command_x"], traj["command_z"]), axis=1).astype(np.float64)
    norm = np.hypot(cmd[:, 0], cmd[:, 1])
    unit = np.divide(cmd, norm[:, None], out=np.zeros_like(cmd), where=norm[:, None] > 0)
    # Each frame's step follows the direction held over it.
    steps = speed_mps * np.diff(traj["t"][k0:])[:, None] * unit[k0:-1]
    start = np.array([traj["root_x"][k0], traj["root_z"][k0]], dtype=np.float64)
    out[k0] = start
    out[k0 + 1:] = start + np.cumsum(steps, axis=0)
    return out


def sweep_metrics(traj: dict[str, np.ndarray], k0: int, sweep_s: float, max_lag_s: float
                  ) -> dict[str, float | None]:
    """Mean and max angle (degrees) between heading and stick over the sweep, and the lag (s)."""
    t = traj["t"]
    k1 = int(np.searchsorted(t, t[k0] + sweep_s - 1e-9)) if k0 < len(t) else k0
    if k1 <= k0:
        return {"sweep_mean_deg": None, "sweep_max_deg": None, "sweep_lag_s": None}
    stick = np.arctan2(traj["command_x"], traj["command_z"])
    head = np.asarray(traj["heading"], dtype=np.float64)
    err = np.abs(_wrap(head[k0:k1] - stick[k0:k1]))
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0 / 30.0
    best, lag = math.inf, 0.0
    for m in range(int(round(max_lag_s / dt)) + 1):
        if k1 + m > len(t):
            break
        e = float(np.mean(np.abs(_wrap(head[k0 + m:k1 + m] - stick[k0:k1]))))
        if e < best - 1e-12:
            best, lag = e, m * dt
    return {"sweep_mean_deg": float(np.degrees(err.mean())),
            "sweep_max_deg": float(np.degrees(err.max())), "sweep_lag_s": lag}


def trial_metrics(traj: dict[str, np.ndarray], t_change: float, respond_rad: float,
                  kind: str = "walk90", cfg: ResponsivenessConfig = RESPONSIVENESS_DEFAULTS,
                  switches: np.ndarray | None = None) -> dict[str, float | None]:
    """The metrics of one trial's trajectory (see the glossary), slides aside.

    ``switches``: the trial's transition frames (default: from the clip names alone)."""
    t = traj["t"]
    n = len(t)
    k0 = int(np.searchsorted(t, t_change - 1e-9))
    none: dict[str, float | None] = {
        "decision_s": None, "turn_s": None, "overshoot_m": None, "lateral_m": None,
        "sweep_mean_deg": None, "sweep_max_deg": None, "sweep_lag_s": None}
    if k0 >= n:
        return none
    if switches is None:
        switches = transition_frames(traj["clip"])
    after = switches[switches > k0]
    decision = float(t[after[0]] - t[k0]) if len(after) else None
    if kind == "sweep":
        return {**none, "decision_s": decision,
                **sweep_metrics(traj, k0, cfg.sweep_s, cfg.max_lag_s)}
    ux, uz = float(traj["command_x"][k0]), float(traj["command_z"][k0])
    want = math.atan2(ux, uz)
    near = np.flatnonzero(np.abs(_wrap(traj["heading"][k0:] - want)) <= respond_rad)
    turned = k0 + int(near[0]) if len(near) else None
    stop = (turned if turned is not None else n - 1) + 1
    return {**none, "decision_s": decision,
            "turn_s": None if turned is None else float(t[turned] - t[k0]),
            "overshoot_m": overshoot_along(traj, k0, stop),
            "lateral_m": lateral_offset(traj, k0, n, (ux, uz))}


class _Runner:
    """Runs trials with the shown joints and clip clocks kept, loading each scene, graph and
    motion matching database once. The frame loop is ``run_headless``'s (``FrameDriver``)."""

    def __init__(self) -> None:
        self._scenes: dict[str, Any] = {}
        self._graphs: dict[str, Any] = {}
        self._db: dict[str, Any] = {}
        self._feet: dict[str, FootContacts] = {}

    def scene(self, spec: str) -> Any:
        if spec not in self._scenes:
            from motiontree.scene import load_scene

            self._scenes[spec] = load_scene(spec)
        return self._scenes[spec]

    def graph(self, spec: str) -> Any:
        if spec not in self._graphs:
            from motiontree.graph import load_graph

            self._graphs[spec] = load_graph(spec)
            self._feet[spec] = foot_contacts(self._graphs[spec].clipset)
        return self._graphs[spec]

    def feet(self, spec: str) -> FootContacts:
        self.graph(spec)
        return self._feet[spec]

    def run(self, name: str, scene_spec: str, graph_spec: str, commands: list[CommandRecord],
            seconds: float, spec: BudgetSpec) -> tuple[dict[str, np.ndarray], np.ndarray,
                                                       np.ndarray, int]:
        """Trajectory, shown joints ``(N, J, 3)``, clip clocks ``(N,)`` and collision frames."""
        from motiontree.control import CONTROL_DEFAULTS, LogCommands, trajectory_collisions
        from motiontree.control.controller import Controller
        from motiontree.control.driver import FrameDriver
        from motiontree.control.recording import CommandLog
        from motiontree.experiments.evaluate.planners import MATCHING_PLANNERS
        from motiontree.planner import Planner
        from motiontree.scene.collision import CollisionWorld

        scene, graph = self.scene(scene_spec), self.graph(graph_spec)
        if name in MATCHING_PLANNERS and graph_spec not in self._db:
            from motiontree.matching import MATCHING_DEFAULTS, database_build

            self._db[graph_spec] = database_build(graph, MATCHING_DEFAULTS)
        # Strategy 5 is not in the evaluation's registry (it wants a graph of decision points).
        kwargs: dict[str, Any] = ({"strategy": 5} if name == "fmt5"
                                  else planner_run_kwargs(name, None, self._db.get(graph_spec)))
        world = CollisionWorld(scene.boxes, scene.bounds)
        factory = kwargs.get("planner_factory")
        planner = (factory(graph, world) if factory is not None else
                   Planner(graph, world, kwargs.get("planner_config"),
                           strategy=kwargs["strategy"]))
        ctrl = Controller(graph, scene, planner, CONTROL_DEFAULTS)
        log = CommandLog(commands)
        dt = spec.interval_s
        frames = min(int(math.floor(seconds / dt + 1e-9)),
                     int(math.floor(log.end_s / dt + 1e-9))) + 1
        driver = FrameDriver(ctrl, spec.budget, LogCommands(log), step_s=dt)
        joints: list[np.ndarray] = []
        clock: list[float] = []

        def keep(_k: int, st: Any) -> None:
            joints.append(st.joints)
            clock.append(st.clip_time)

        driver.run(frames, stop_at_goal=False, on_frame=keep)
        traj = driver.trajectory()
        hit, out = trajectory_collisions(traj, scene.boxes, scene.bounds)
        return traj, np.asarray(joints), np.asarray(clock), int(hit.sum() + out.sum())


PATH_COLUMNS = ("controller", "scene", "trial", "kind", "side", "t_rel_s", "x", "z", "heading",
                "command_x", "command_z", "desired_x", "desired_z")


def run_responsiveness(
    cfg: ResponsivenessConfig = RESPONSIVENESS_DEFAULTS,
    controllers: Sequence[tuple[str, str]] = CONTROLLERS,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    kinds: Sequence[str] = KINDS,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """One row per scene, controller and trial (the change, its moment and the metrics), and
    the paths: one row per frame from ``path_before_s`` before the change (``PATH_COLUMNS``).

    The same change moments and sides serve every scene and controller.
    """
    rng = np.random.default_rng(seed)
    trials = [
        (kind, float(rng.uniform(*cfg.change_after_s)), float(rng.choice([-1.0, 1.0])))
        for kind in kinds
        for _ in range(cfg.trials)
    ]
    spec = BudgetSpec(interval_s=cfg.interval_s, tests=cfg.tests_per_frame)
    runner = _Runner()
    rows: list[dict[str, Any]] = []
    paths: list[dict[str, Any]] = []
    total = len(trials) * len(controllers) * len(cfg.scenes)
    done = 0
    for scene in cfg.scenes:
        for name, graph in controllers:
            g = runner.graph(graph)
            speed, _ = walk_speed(g.clipset)
            sizes = {str(c): int(f) for c, f in zip(g.clipset.names, g.clipset.n_frames,
                                                    strict=True)}
            for i, (kind, t_change, side) in enumerate(trials):
                cmds = trial_commands(kind, t_change, side, cfg)
                traj, joints, clock, hits = runner.run(name, scene, graph, cmds,
                                                       t_change + cfg.follow_s, spec)
                switches = transition_frames(traj["clip"], clock, traj["hold"].astype(bool),
                                             sizes, g.clipset.fps * cfg.interval_s)
                m = trial_metrics(traj, t_change, math.radians(cfg.respond_deg), kind, cfg,
                                  switches)
                slides = 100.0 * shown_slides(joints, switches, runner.feet(graph))
                rows.append({"scene": scene, "controller": name, "graph": graph, "trial": i,
                             "kind": kind, "t_change_s": t_change, "side": side, **m,
                             "transitions": len(slides),
                             "slide_cm": float(slides.mean()) if len(slides) else None,
                             "slide_max_cm": float(slides.max()) if len(slides) else None,
                             "collisions": hits})
                paths.extend(_path_rows(traj, t_change, speed, cfg, name, scene, i, kind, side))
                done += 1
                if progress is not None:
                    progress(done, total)
    return rows, paths


def _path_rows(traj: dict[str, np.ndarray], t_change: float, speed: float,
               cfg: ResponsivenessConfig, name: str, scene: str, trial: int, kind: str,
               side: float) -> list[dict[str, Any]]:
    t = traj["t"]
    k0 = int(np.searchsorted(t, t_change - 1e-9))
    want = desired_path(traj, k0, speed)
    first = int(np.searchsorted(t, t_change - cfg.path_before_s - 1e-9))
    return [{"controller": name, "scene": scene, "trial": trial, "kind": kind, "side": side,
             "t_rel_s": float(t[k] - t_change), "x": float(traj["root_x"][k]),
             "z": float(traj["root_z"][k]), "heading": float(traj["heading"][k]),
             "command_x": float(traj["command_x"][k]), "command_z": float(traj["command_z"][k]),
             "desired_x": None if k < k0 else float(want[k, 0]),
             "desired_z": None if k < k0 else float(want[k, 1])}
            for k in range(first, len(t))]


COLUMNS = ("scene", "controller", "graph", "trial", "kind", "t_change_s", "side", "decision_s",
           "turn_s", "overshoot_m", "lateral_m", "sweep_mean_deg", "sweep_max_deg",
           "sweep_lag_s", "transitions", "slide_cm", "slide_max_cm", "collisions")
SUMMARY_COLUMNS = ("scene", "controller", "kind", "trials", "decision_s", "turn_s",
                   "overshoot_m", "lateral_m", "sweep_mean_deg", "sweep_max_deg", "sweep_lag_s",
                   "slide_cm", "slide_max_cm", "unanswered", "collisions")


def write_rows(rows: Sequence[dict[str, Any]], path: str | Path,
               columns: Sequence[str] = COLUMNS) -> None:
    """The rows as CSV (empty cells for metrics a trial has none of)."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(columns))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r[k]) for k in columns})


def summarise(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per scene, controller and kind: trials, the median of every metric (the max of the
    slide maxima), turns never completed (key kinds), collision frames."""
    out = []
    order = {c: i for i, (c, _) in enumerate(CONTROLLERS)}
    kind_order = {k: i for i, k in enumerate(KINDS)}
    scene_order = {s: i for i, s in enumerate(dict.fromkeys(r["scene"] for r in rows))}
    keys = sorted({(r["scene"], r["controller"], r["kind"]) for r in rows},
                  key=lambda k: (scene_order[k[0]], order.get(k[1], len(order)),
                                 kind_order.get(k[2], len(kind_order))))
    for scene, name, kind in keys:
        sel = [r for r in rows
               if r["scene"] == scene and r["controller"] == name and r["kind"] == kind]

        def med(col: str, sel: list[dict[str, Any]] = sel) -> float | None:
            v = [r[col] for r in sel if r.get(col) is not None]
            return float(np.median(v)) if v else None

        maxima = [r["slide_max_cm"] for r in sel if r.get("slide_max_cm") is not None]
        out.append({"scene": scene, "controller": name, "kind": kind, "trials": len(sel),
                    **{c: med(c) for c in ("decision_s", "turn_s", "overshoot_m", "lateral_m",
                                           "sweep_mean_deg", "sweep_max_deg", "sweep_lag_s",
                                           "slide_cm")},
                    "slide_max_cm": max(maxima) if maxima else None,
                    "unanswered": (0 if kind == "sweep"
                                   else sum(r["turn_s"] is None for r in sel)),
                    "collisions": sum(r["collisions"] for r in sel)})
    return out


def plot_paths(paths_csv: str | Path, out_dir: str | Path, prefix: str = "paths",
               margin_m: float = 0.75) -> list[Path]:
    """One figure per scene of ``paths.csv``: a panel per kind (rows) and controller (columns),
    each trial's root path (solid) and its desired path (dashed), in the frame of the change:
    the root at the change at the origin, the command before it up (standing: the heading),
    turns to the left mirrored so every trial turns right. A dot marks the change, a cross the
    end; walls are grey."""
    from matplotlib.figure import Figure

    from motiontree.experiments.common import read_csv
    from motiontree.experiments.figures import _save
    from motiontree.scene import load_scene

    rows = read_csv(paths_csv)
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    written = []
    for scene in scenes:
        boxes = load_scene(scene).boxes
        mine = [r for r in rows if r["scene"] == scene]
        names = list(dict.fromkeys(r["controller"] for r in mine))
        kinds = [k for k in KINDS if any(r["kind"] == k for r in mine)]
        fig = Figure(figsize=(2.6 * len(names), 2.6 * len(kinds)))
        axes = fig.subplots(len(kinds), len(names), squeeze=False, sharex=True, sharey=True)
        seen: list[np.ndarray] = []  # every point drawn, to fix the common view
        firsts: dict[tuple[int, int], Sequence[dict[str, str]]] = {}
        for ri, kind in enumerate(kinds):
            for ci, name in enumerate(names):
                ax = axes[ri][ci]
                sel = [r for r in mine if r["kind"] == kind and r["controller"] == name]
                trials = [[r for r in sel if r["trial"] == i]
                          for i in dict.fromkeys(r["trial"] for r in sel)]
                for one in trials:
                    seen.extend(_draw_trial(ax, one))
                if trials:
                    firsts[(ri, ci)] = trials[0]
                ax.set_aspect("equal", adjustable="box")
                ax.grid(True, lw=0.3, alpha=0.5)
                if ri == 0:
                    ax.set_title(name, fontsize=9)
                if ci == 0:
                    ax.set_ylabel(f"{kind}\nahead (m)", fontsize=8)
                if ri == len(kinds) - 1:
                    ax.set_xlabel("to the turn's side (m)", fontsize=8)
                ax.tick_params(labelsize=7)
        if seen:
            pts = np.concatenate(seen)
            lo, hi = np.nanmin(pts, axis=0) - margin_m, np.nanmax(pts, axis=0) + margin_m
            axes[0][0].set_xlim(lo[0], hi[0])
            axes[0][0].set_ylim(lo[1], hi[1])
        for (ri, ci), first_trial in firsts.items():
            if len(boxes):
                _draw_walls(axes[ri][ci], first_trial, boxes)
        fig.suptitle(f"responsiveness on {scene}: root paths (solid) against the desired paths "
                     "(dashed) from the change (dot)", fontsize=9)
        fig.tight_layout()
        tag = scene.split(":", 1)[-1].replace("/", "_")
        written.append(_save(fig, Path(out_dir) / f"{prefix}_{tag}.png"))
    return written


def _change_frame(rows: Sequence[dict[str, str]]) -> Callable[[np.ndarray], np.ndarray] | None:
    """The map from world ``(n, 2)`` (x, z) to a trial's frame of the change (see
    ``plot_paths``), or None when the trial ends before its change."""
    t = np.array([float(r["t_rel_s"]) for r in rows])
    k0 = int(np.searchsorted(t, -1e-9))
    if k0 >= len(t):
        return None
    # "Ahead" is the command held before the change (the heading when there was none).
    before = rows[k0 - 1] if k0 > 0 else rows[k0]
    cx, cz = float(before["command_x"]), float(before["command_z"])
    h = math.atan2(cx, cz) if math.hypot(cx, cz) > 0 else float(rows[k0]["heading"])
    side = float(rows[k0]["side"])
    origin = np.array([float(rows[k0]["x"]), float(rows[k0]["z"])])
    fwd = np.array([math.sin(h), math.cos(h)])
    # A right turn (side +1, camera space) turns the heading negative: toward -X of the body.
    right = np.array([-math.cos(h), math.sin(h)])

    def local(p: np.ndarray) -> np.ndarray:
        rel = np.asarray(p, dtype=np.float64).reshape(-1, 2) - origin
        return np.stack((side * (rel @ right), rel @ fwd), axis=1)

    return local


def _draw_walls(ax: Any, rows: Sequence[dict[str, str]], boxes: np.ndarray) -> None:
    """The footprints of the scene's boxes in the frame of the change of trial ``rows``,
    without widening the panel's view (a straight corridor's walls are the same lines in
    every trial's frame)."""
    from matplotlib.patches import Polygon

    local = _change_frame(rows)
    if local is None:
        return
    ax.set_autoscale_on(False)
    for b in np.asarray(boxes, dtype=np.float64).reshape(-1, 6):
        corners = local(np.array([(b[0], b[2]), (b[3], b[2]), (b[3], b[5]), (b[0], b[5])]))
        ax.add_patch(Polygon(corners, closed=True, facecolor="#c8c8c8", edgecolor="none",
                             zorder=0))


def _draw_trial(ax: Any, rows: Sequence[dict[str, str]]) -> list[np.ndarray]:
    """One trial's path and desired path, in the frame of its change (see ``plot_paths``); the
    points drawn."""
    local = _change_frame(rows)
    if local is None:
        return []
    t = np.array([float(r["t_rel_s"]) for r in rows])
    k0 = int(np.searchsorted(t, -1e-9))
    xz = np.array([(float(r["x"]), float(r["z"])) for r in rows])
    got = local(xz)
    line = ax.plot(got[:, 0], got[:, 1], lw=0.9)[0]
    want = np.array([(float(r["desired_x"]), float(r["desired_z"])) for r in rows[k0:]
                     if r["desired_x"] != ""]).reshape(-1, 2)
    w = local(want)
    if len(w):
        ax.plot(w[:, 0], w[:, 1], ls="--", lw=0.7, color=line.get_color(), alpha=0.8)
    ax.plot([0.0], [0.0], "o", ms=2.5, color=line.get_color())
    ax.plot(got[-1:, 0], got[-1:, 1], "x", ms=3.5, color=line.get_color())
    return [got, w]
