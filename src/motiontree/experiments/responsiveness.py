"""How fast a controller answers a key: scripted key changes at random moments, every planner.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians inside (``*_deg`` are degrees); heading 0
  faces +Z, positive toward +X; a world direction's heading is ``atan2(x, z)``.
- Trial: one headless run on a scene whose command log holds one key from the start (or none,
  for a change from standing), then, at a random moment ``t_change``, another key: 90 degrees
  to a random side while walking (``walk90``), 180 degrees while walking (``walk180``), or 90
  degrees after standing still (``stand90``). Keys are camera-space; the world direction each
  asks for is read from the trajectory (the direction handed to the planner).
- Decision latency: from ``t_change`` to the first frame whose motion is not the one playing
  at ``t_change``: its clip's base name (a segment ``walk@12`` or a transition
  ``walk@6<idle@3`` counts as ``walk``) differs. Motion matching's jumps within one clip do not
  show in a trajectory's clip column, so its figure is an upper bound.
- Turn latency: from ``t_change`` to the first frame whose root heading is within
  ``respond_deg`` of the new key's direction; a trial that never gets there has none.
- Overshoot: how far the root goes on along its old heading after ``t_change`` before it has
  turned (metres; 0 when it never moves that way).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.control import BudgetSpec, CommandRecord, run_headless
from motiontree.experiments.config import RESPONSIVENESS_DEFAULTS, ResponsivenessConfig
from motiontree.experiments.evaluate.planners import planner_run_kwargs

KINDS: tuple[str, ...] = ("walk90", "walk180", "stand90")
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


def trial_commands(kind: str, t_change: float, side: float, cfg: ResponsivenessConfig
                   ) -> list[CommandRecord]:
    """The command log of one trial: ``side`` +1 turns right, -1 left (camera space)."""
    if kind not in KINDS:
        raise ValueError(f"unknown change {kind!r} (choose from {', '.join(KINDS)})")
    before = (0.0, 0.0) if kind == "stand90" else _UP
    after = {"walk90": (side, 0.0), "walk180": (0.0, -1.0), "stand90": (side, 0.0)}[kind]
    n = int(math.floor((t_change + cfg.follow_s) / cfg.interval_s)) + 1
    out = []
    for k in range(n):
        t = k * cfg.interval_s
        cmd = before if t < t_change else after
        out.append(CommandRecord(k, t, cmd, _KEYS.get(cmd, ())))
    return out


def _base(name: str) -> str:
    return name.split("<", 1)[0].split("@", 1)[0]


def _wrap(a: np.ndarray | float) -> np.ndarray:
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def trial_metrics(traj: dict[str, np.ndarray], t_change: float, respond_rad: float
                  ) -> dict[str, float | None]:
    """Decision latency, turn latency (s) and overshoot (m) of one trial's trajectory."""
    t = traj["t"]
    k0 = int(np.searchsorted(t, t_change - 1e-9))
    if k0 >= len(t):
        return {"decision_s": None, "turn_s": None, "overshoot_m": None}
    ux, uz = float(traj["command_x"][k0]), float(traj["command_z"][k0])
    want = math.atan2(ux, uz)
    clips = [_base(str(c)) for c in traj["clip"]]
    decision = next((t[j] - t[k0] for j in range(k0 + 1, len(t)) if clips[j] != clips[k0]), None)
    near = np.flatnonzero(np.abs(_wrap(traj["heading"][k0:] - want)) <= respond_rad)
    turned = k0 + int(near[0]) if len(near) else None
    h0 = float(traj["heading"][k0])
    d_old = np.array([math.sin(h0), math.cos(h0)])
    stop = (turned if turned is not None else len(t) - 1) + 1
    xz = np.stack((traj["root_x"][k0:stop], traj["root_z"][k0:stop]), axis=1)
    along = (xz - xz[0]) @ d_old
    return {
        "decision_s": None if decision is None else float(decision),
        "turn_s": None if turned is None else float(t[turned] - t[k0]),
        "overshoot_m": float(max(0.0, along.max())),
    }


def run_responsiveness(
    cfg: ResponsivenessConfig = RESPONSIVENESS_DEFAULTS,
    controllers: Sequence[tuple[str, str]] = CONTROLLERS,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """One row per controller and trial: the change, its moment and the three metrics."""
    rng = np.random.default_rng(seed)
    trials = [
        (kind, float(rng.uniform(*cfg.change_after_s)), float(rng.choice([-1.0, 1.0])))
        for kind in KINDS
        for _ in range(cfg.trials)
    ]
    spec = BudgetSpec(interval_s=cfg.interval_s, tests=cfg.tests_per_frame)
    rows: list[dict[str, Any]] = []
    total = len(trials) * len(controllers)
    done = 0
    for name, graph in controllers:
        # Strategy 5 is not in the evaluation's registry (it wants a graph of decision points).
        kwargs = {"strategy": 5} if name == "fmt5" else planner_run_kwargs(name)
        for i, (kind, t_change, side) in enumerate(trials):
            cmds = trial_commands(kind, t_change, side, cfg)
            res = run_headless(cfg.scene, graph, budget=spec, commands=cmds,
                               seconds=t_change + cfg.follow_s, stop_at_goal=False, **kwargs)
            m = trial_metrics(res.trajectory, t_change, math.radians(cfg.respond_deg))
            rows.append({"controller": name, "graph": graph, "trial": i, "kind": kind,
                         "t_change_s": t_change, "side": side, **m,
                         "collisions": int(res.summary["collisions"])})
            done += 1
            if progress is not None:
                progress(done, total)
    return rows


COLUMNS = ("controller", "graph", "trial", "kind", "t_change_s", "side", "decision_s",
           "turn_s", "overshoot_m", "collisions")


def write_rows(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """The rows as CSV (empty cells for metrics a trial has none of)."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in COLUMNS})


def summarise(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per controller and kind: trials, median decision and turn latency, median overshoot,
    turns never completed, collision frames."""
    out = []
    order = {c: i for i, (c, _) in enumerate(CONTROLLERS)}
    keys = sorted({(r["controller"], r["kind"]) for r in rows},
                  key=lambda k: (order.get(k[0], len(order)), k[1]))
    for name, kind in keys:
        sel = [r for r in rows if r["controller"] == name and r["kind"] == kind]

        def med(col: str, sel: list[dict[str, Any]] = sel) -> float | None:
            v = [r[col] for r in sel if r[col] is not None]
            return float(np.median(v)) if v else None

        out.append({"controller": name, "kind": kind, "trials": len(sel),
                    "decision_s": med("decision_s"), "turn_s": med("turn_s"),
                    "overshoot_m": med("overshoot_m"),
                    "unanswered": sum(r["turn_s"] is None for r in sel),
                    "collisions": sum(r["collisions"] for r in sel)})
    return out
