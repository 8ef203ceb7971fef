"""``motiontree crowd``: many avatars with their own trees in one scene, headless."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from motiontree.cli._app import app
from motiontree.cli.options import float_option, run_length_option, seed_option
from motiontree.errors import InputError

# More avatars than this is a typing error, not a crowd this machine can run.
MAX_AVATARS = 2000


@app.command("crowd")
def crowd(
    scene: str = typer.Option(..., "--scene", help="Scene: builtin:maze, builtin:doors, a "
                              ".toml, an ASCII maze or a Moving AI .map."),
    avatars: int = typer.Option(..., "--avatars", help="How many avatars, each with its own "
                                "tree, sent to random reachable goals."),
    graph: str = typer.Option("builtin:default", "--graph", help="Motion graph spec."),
    strategy: str = typer.Option("1", "--strategy", help="Every tree's exploration strategy "
                                 "0-5 or its name (default 1, command; 5, trajectory, plays "
                                 "the decision points and costs more CPU: docs/CROWDS.md)."),
    seconds: float = typer.Option(60.0, "--seconds", help="Simulated time to run."),
    budget_tests: int | None = typer.Option(None, "--budget-tests",
                                            help="Feasibility tests per frame for the whole "
                                            "crowd (deterministic; default 200 per avatar)."),
    budget_ms: float | None = typer.Option(None, "--budget-ms",
                                           help="Milliseconds of planning per frame for the "
                                           "whole crowd."),
    seed: int = typer.Option(0, "--seed", help="Seed of starts, goals and reaction times."),
    scen: Path | None = typer.Option(None, "--scen", help="Moving AI .scen file for a .map "
                                     "scene: each avatar takes the next problem's start and "
                                     "goal, each arrival the next problem's goal."),
    out: Path = typer.Option(..., "--out", help="Folder for trajectory.csv and summary.json."),
    force: bool = typer.Option(False, "--force", help="Replace earlier output files in --out."),
) -> None:
    """Run a crowd without a window; write the trajectories and a summary whose collisions
    are counted from the trajectories alone."""
    from motiontree.crowd.output import check_crowd_dir, run_crowd, write_crowd
    from motiontree.graph import load_graph
    from motiontree.scene import load_scene

    if budget_tests is not None and budget_ms is not None:
        raise InputError("choose one budget: --budget-tests N or --budget-ms MS")
    if not 1 <= avatars <= MAX_AVATARS:
        raise InputError(f"--avatars must be between 1 and {MAX_AVATARS}, got {avatars}")
    run_length_option(seconds, 1000.0 / 30.0)
    seed_option(seed)
    from motiontree.planner.strategies import get_strategy

    chosen = get_strategy(strategy)
    if budget_ms is not None:
        float_option(budget_ms, "--budget-ms", 0.0, 1e4, unit="ms")
    if budget_tests is not None and budget_tests < 0:
        raise InputError(f"--budget-tests must be 0 or more, got {budget_tests}")
    tests = budget_tests if budget_tests is not None or budget_ms is not None else 200 * avatars
    check_crowd_dir(out, force)
    the_scene = load_scene(scene)
    problems = None
    if scen is not None:
        from motiontree.crowd.goals import problem_poses, scen_problems

        assert the_scene.cell_m is not None
        starts, goals = problem_poses(scen_problems(scen, the_scene), the_scene.cell_m,
                                      float(the_scene.goal[2]))
        problems = (starts, goals[:, :2])
    the_graph = load_graph(graph)
    run = run_crowd(the_scene, the_graph, avatars, seconds, tests=tests, budget_ms=budget_ms,
                    seed=seed, problems=problems, strategy=chosen.number)
    run.summary["scene"] = scene
    if scen is not None:
        run.summary["scen"] = str(scen)
    write_crowd(run, out, force)
    s = run.summary
    c = s["collisions"]
    Console().print(
        f"crowd: {avatars} avatars, {s['sim_seconds']:.1f} s on {scene}: "
        f"{s['collision_frames']} collision frames (walls {c['walls']}, moving {c['moving']}, "
        f"avatars {c['avatars']}), {s['goals_reached']} goals reached, "
        f"{s['forced_stops']} forced stops, {s['cpu_ms_per_frame']:.1f} CPU ms per frame "
        f"({s['ms_per_frame']['mean']:.1f} ms wall); "
        f"written to {out}"
    )
