"""The benchmark package (motiontree.bench): what it reports, which map it says it used, and
that the core never imports it. Rates are only checked to be positive: speed is never a
pass/fail criterion."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from motiontree.bench import benchmark_kernel, generated_room_map, run_bench
from motiontree.bench.run import QUICK
from motiontree.cli import main
from motiontree.motion.clip import ClipSet
from motiontree.scene.collision import CollisionWorld
from strategies import random_walk_clip

BOUNDS = np.array([-4.0, -4.0, 4.0, 4.0])
TINY = replace(
    QUICK,
    kernel_candidates=500,
    kernel_repeats=1,
    growth_trees=1,
    growth_tests=300,
    growth_max_depth=3,
    deadline_frames=3,
    generated_map_cells=64,
    generated_room_cells=16,
    crowd_avatars=2,
    crowd_frames=3,
    crowd_tests=50,
    tree_budgets_ms=(2.0,),
    tree_seconds=1.0,
)


def test_benchmark_kernel_reports_rates_and_agreement():
    """The kernel benchmark returns positive rates and the kernel agrees with the oracle."""
    rng = np.random.default_rng(2)
    clipset = ClipSet.from_clips([random_walk_clip(rng, f"c{i}", 30, 25) for i in range(4)])
    lo = rng.uniform(-4, 4, (40, 3))
    lo[:, 1] = 0.0
    world = CollisionWorld(np.hstack((lo, lo + 0.5)), BOUNDS)
    r = benchmark_kernel(clipset, world, 2000, rng)
    assert r["kernel_per_s"] > 0 and r["numpy_per_s"] > 0
    assert r["agree"] == 1.0
    assert 0.0 <= r["feasible_fraction"] <= r["in_bounds_fraction"] <= 1.0
    assert 0.0 <= r["broad_free_fraction"] <= 1.0


def test_generated_room_map_has_walls_and_doors():
    """The stand-in map is the size asked for, walled every ``room`` cells, with doors."""
    text = generated_room_map(64, 16, rng_seed=1)
    rows = text.splitlines()[4:]
    assert text.startswith("type octile\nheight 64\nwidth 64\nmap\n")
    assert len(rows) == 64 and all(len(r) == 64 for r in rows)
    assert all(rows[i][j] == "@" for i in range(0, 64, 16) for j in range(0, 64, 16)), "corners"
    assert rows[16].count(".") == 4, "one door per room along a wall row"


def test_run_bench_without_a_map_says_it_generated_one():
    """Without a map the large scene is the generated one, and the result says so."""
    out = run_bench(TINY)
    assert out["large_map"] == "generated"
    assert [s["scene"] for s in out["scenes"]] == ["builtin:maze", "generated-room-512.map"]
    for sc in out["scenes"]:
        assert sc["kernel_tests_per_s"] > 0 and sc["tests_per_s"] > 0
        assert sc["kernel_agrees_with_oracle"]
    assert out["tests_per_s"] == out["scenes"][-1]["tests_per_s"]


def test_run_bench_with_a_map_uses_it(tmp_path: Path):
    """A map passed in is the large scene, named by its file."""
    path = tmp_path / "rooms.map"
    path.write_text(generated_room_map(48, 16))
    out = run_bench(TINY, large_map=path)
    assert out["large_map"] == str(path)
    assert out["scenes"][-1]["scene"] == "rooms.map"


def test_cli_bench_missing_map_is_a_one_line_error(monkeypatch, capsys, tmp_path: Path):
    """``motiontree bench --map`` naming no file exits 2 with one ``error:`` line."""
    missing = tmp_path / "nope.map"
    monkeypatch.setattr(sys, "argv", ["motiontree", "bench", "--quick", "--map", str(missing)])
    with pytest.raises(SystemExit) as info:
        main()
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert err.strip() == f"error: {missing}: no such map file"


def test_core_never_imports_the_bench_package():
    """Importing every core layer (and the planner's kernels) leaves motiontree.bench unloaded."""
    code = (
        "import sys, json\n"
        "import motiontree.motion, motiontree.graph, motiontree.scene, motiontree.planner\n"
        "import motiontree.control\n"
        "import motiontree.planner.kernels, motiontree.scene.collision\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith('motiontree.bench'))))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(res.stdout) == []


def test_cli_bench_json_has_the_motion_matching_section(monkeypatch, capsys):
    """``bench --json --graph builtin:full`` times the search on the built-in database and
    on that graph's, with both backends, and gives each database's size."""
    import motiontree.bench.run as bench_run

    monkeypatch.setattr(bench_run, "QUICK", replace(TINY, matching_queries=20))
    monkeypatch.setattr(sys, "argv", ["motiontree", "bench", "--quick", "--json",
                                      "--graph", "builtin:full"])
    with pytest.raises(SystemExit) as info:
        main()
    assert info.value.code in (0, None)
    out = json.loads(capsys.readouterr().out)
    mm = out["matching"]
    assert [m["graph"] for m in mm] == ["builtin:default", "builtin:full"]
    for m in mm:
        assert m["brute_us"] > 0 and m["kdtree_us"] > 0 and m["default_us"] > 0
        assert m["features"] == 27 and m["build_s"] >= 0
        assert m["default_backend"] in ("brute", "kdtree")
    assert mm[1]["frames"] > mm[0]["frames"] > 0


def test_run_bench_times_only_the_builtin_database_for_the_builtin_graph():
    """Benchmarking the built-in graph gives one matching entry, its own."""
    out = run_bench(replace(TINY, matching_queries=10))
    assert [m["graph"] for m in out["matching"]] == ["builtin:default"]


def test_run_bench_reports_the_crowd_section():
    """The crowd figures: positive CPU time per frame and per avatar, and no collision."""
    out = run_bench(TINY)
    c = out["crowd"]
    assert c["avatars"] == 2 and c["cpu_ms_per_frame"] > 0.0
    assert c["avatars_per_core_30fps"] > 0.0
    assert c["collision_frames"] == 0


def test_the_default_tree_section_counts_why_growth_stopped_every_frame():
    """One run per budget; every frame's growth stopped for one of the three reasons, the tree
    has nodes, and nothing collided."""
    from motiontree.bench.tree import tree_budget_section
    from motiontree.graph import load_graph

    d = tree_budget_section(load_graph("builtin:default"), "builtin:open", (1.0, 4.0), 1.0, 0)
    assert d["strategy"] == 5 and [r["budget_ms"] for r in d["budgets"]] == [1.0, 4.0]
    for r in d["budgets"]:
        assert r["frames"] == 31
        assert r["budget_frac"] + r["cutoff_frac"] + r["full_frac"] == pytest.approx(1.0)
        assert r["tree_nodes_max"] >= r["tree_nodes_p90"] >= r["tree_nodes_median"] > 1
        assert r["tests_per_frame_median"] > 0 and r["collisions"] == 0
