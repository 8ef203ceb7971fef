"""``motiontree bench``: collision kernel, tree growth and motion matching search speed on
this machine.

The benchmarks are imported when the command runs, not at start.
"""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from motiontree.cli._app import app


@app.command("bench")
def bench(
    graph: str = typer.Option("builtin:default", help="Motion graph spec to benchmark with "
                              "(motion matching is timed on the built-in database and on "
                              "this graph's)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead."),
    quick: bool = typer.Option(False, help="A tenth of the work (a smoke run, noisier)."),
    large_map: Path | None = typer.Option(
        None,
        "--map",
        help="A 512x512 Moving AI map for the large scene, e.g. "
        "../shared/data/movingai/8room_000.map; without it a generated room map is used.",
    ),
) -> None:
    """Measure the collision kernel, the numpy oracle, tree growth, deadline overruns and the
    motion matching search."""
    from motiontree.bench.run import QUICK, BenchConfig, run_bench

    cfg = QUICK if quick else BenchConfig()
    err = Console(stderr=True)

    def say(message: str) -> None:
        err.print(f"[dim]{message}")

    result = run_bench(cfg, graph, large_map, progress=None if as_json else say)
    if as_json:
        print(json.dumps(result, indent=1))
        return
    table = Table(title=f"motiontree bench ({result['library']}, {result['machine']})")
    table.add_column("figure")
    for sc in result["scenes"]:
        table.add_column(f"{sc['scene']} ({sc['boxes']} boxes)", justify="right")
    rows = [
        ("kernel tests/s (one core)", "kernel_tests_per_s", "{:,.0f}"),
        ("numpy oracle tests/s", "oracle_tests_per_s", "{:,.0f}"),
        ("growth tests/s", "tests_per_s", "{:,.0f}"),
        ("growth nodes/s", "nodes_per_s", "{:,.0f}"),
        ("deadline overrun p50 ms", "overrun_p50_ms", "{:.3f}"),
        ("deadline overrun p99 ms", "overrun_p99_ms", "{:.3f}"),
        ("idle-loop overrun p99 ms", "idle_loop_overrun_p99_ms", "{:.3f}"),
    ]
    for label, key, fmt in rows:
        table.add_row(label, *(fmt.format(sc[key]) for sc in result["scenes"]))
    console = Console()
    console.print(table)
    if result["large_map"] == "generated":
        console.print("large map: a generated 512x512 room map (pass --map PATH for a real one)")
    else:
        console.print(f"large map: {result['large_map']}")
    console.print(f"bytes per node: {result['bytes_per_node']}")
    mm = Table(title="motion matching search (median per query, one core)")
    for col in ("database", "frames", "features", "brute us", "k-d tree us", "default"):
        mm.add_column(col, justify="left" if col == "database" else "right")
    for m in result["matching"]:
        mm.add_row(m["graph"], f"{m['frames']:,}", str(m["features"]), f"{m['brute_us']:.1f}",
                   f"{m['kdtree_us']:.1f}", f"{m['default_backend']} {m['default_us']:.1f}")
    console.print(mm)
    c = result["crowd"]
    console.print(f"crowd: {c['avatars']} avatars on {c['scene']} at {c['tests_per_avatar']} "
                  f"tests each: {c['cpu_ms_per_frame']:.1f} CPU ms per frame "
                  f"({c['cpu_ms_per_avatar']:.2f} per avatar, about "
                  f"{c['avatars_per_core_30fps']:.0f} avatars per core at 30 fps), "
                  f"repairs {c['repair_us']:.0f} us")
    d = result["default_tree"]
    tt = Table(title=f"default tree (strategy {d['strategy']}) in the frame loop on "
               f"{d['scene']}, {d['seconds']:g} s per budget")
    for col in ("budget ms", "stopped by budget", "by horizon", "nodes median", "p90", "max",
                "tests", "overrun p99 ms"):
        tt.add_column(col, justify="right")
    for r in d["budgets"]:
        tt.add_row(f"{r['budget_ms']:g}", f"{r['budget_frac']:.0%}", f"{r['cutoff_frac']:.0%}",
                   f"{r['tree_nodes_median']:,.0f}", f"{r['tree_nodes_p90']:,.0f}",
                   f"{r['tree_nodes_max']:,}", f"{r['tests_per_frame_median']:,.0f}",
                   f"{r['overrun_p99_ms']:.2f}")
    console.print(tt)
