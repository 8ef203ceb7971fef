"""The autopilot: grid A*, what it thinks passable, path smoothing, and how it presses keys."""

from __future__ import annotations

import heapq
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from motiontree.control import AutopilotConfig, NavGrid, astar, plan_route
from motiontree.control.autopilot import Autopilot, segments_clear, smooth_path, step_costs


def _dijkstra_cost(cost: np.ndarray, start, goal) -> float:
    """Oracle: the same 8-connected, no-corner-cutting graph solved by scipy's Dijkstra."""
    nx, nz = cost.shape
    rows, cols, w = [], [], []
    for i in range(nx):
        for j in range(nz):
            if not np.isfinite(cost[i, j]):
                continue
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    vi, vj = i + di, j + dj
                    if (di, dj) == (0, 0) or not (0 <= vi < nx and 0 <= vj < nz):
                        continue
                    if not np.isfinite(cost[vi, vj]):
                        continue
                    if di and dj and not (np.isfinite(cost[i, vj]) and np.isfinite(cost[vi, j])):
                        continue
                    rows.append(i * nz + j)
                    cols.append(vi * nz + vj)
                    w.append(cost[vi, vj] * (math.sqrt(2) if di and dj else 1.0))
    g = coo_matrix((w, (rows, cols)), shape=(nx * nz, nx * nz)).tocsr()
    d = dijkstra(g, indices=start[0] * nz + start[1])
    return float(d[goal[0] * nz + goal[1]])


_STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


def _astar_heapq(cost: np.ndarray, start, goal) -> list[tuple[int, int]]:
    """Oracle for the compiled A*: the same search in plain Python with ``heapq``, whose open
    list orders entries by the same ``(f, g, cell)`` tuples, so the two agree cell for cell.
    """
    nx, nz = cost.shape
    if not (np.isfinite(cost[start]) and np.isfinite(cost[goal])):
        return []
    flat = cost.ravel().tolist()
    gi, gj = goal
    s = start[0] * nz + start[1]
    g_target = gi * nz + gj
    best = {s: 0.0}
    came: dict[int, int] = {}
    heap = [(0.0, 0.0, s)]
    closed: set[int] = set()
    inf = math.inf
    while heap:
        _, g, u = heapq.heappop(heap)
        if u in closed:
            continue
        if u == g_target:
            path = [u]
            while u in came:
                u = came[u]
                path.append(u)
            return [(p // nz, p % nz) for p in reversed(path)]
        closed.add(u)
        ui, uj = divmod(u, nz)
        for di, dj in _STEPS:
            vi, vj = ui + di, uj + dj
            if not (0 <= vi < nx and 0 <= vj < nz):
                continue
            v = vi * nz + vj
            c = flat[v]
            if c == inf or v in closed:
                continue
            if di and dj:
                if flat[ui * nz + vj] == inf or flat[vi * nz + uj] == inf:
                    continue
                c *= math.sqrt(2.0)
            ng = g + c
            if ng < best.get(v, inf):
                best[v] = ng
                came[v] = u
                ax, az = abs(vi - gi), abs(vj - gj)
                h = max(ax, az) + (math.sqrt(2.0) - 1.0) * min(ax, az)
                heapq.heappush(heap, (ng + h, ng, v))
    return []


def _path_cost(cost: np.ndarray, path) -> float:
    total = 0.0
    for (ai, aj), (bi, bj) in zip(path, path[1:], strict=False):
        diag = ai != bi and aj != bj
        total += cost[bi, bj] * (math.sqrt(2) if diag else 1.0)
    return total


@st.composite
def cost_grids(draw):
    nx = draw(st.integers(3, 14))
    nz = draw(st.integers(3, 14))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    cost = 1.0 + rng.random((nx, nz)) * draw(st.floats(0, 3))
    cost[rng.random((nx, nz)) < draw(st.floats(0, 0.45))] = np.inf
    start = (draw(st.integers(0, nx - 1)), draw(st.integers(0, nz - 1)))
    goal = (draw(st.integers(0, nx - 1)), draw(st.integers(0, nz - 1)))
    cost[start] = cost[goal] = 1.0
    return cost, start, goal


@settings(max_examples=80)
@given(cost_grids())
def test_astar_is_optimal_and_valid(case):
    """A* finds a path exactly as cheap as Dijkstra's, of adjacent enterable cells, never
    cutting a blocked corner; it returns [] exactly when Dijkstra finds no way."""
    cost, start, goal = case
    path = astar(cost, start, goal)
    best = _dijkstra_cost(cost, start, goal)
    if not np.isfinite(best):
        assert path == []
        return
    assert path[0] == start and path[-1] == goal
    for (ai, aj), (bi, bj) in zip(path, path[1:], strict=False):
        assert max(abs(ai - bi), abs(aj - bj)) == 1
        assert np.isfinite(cost[bi, bj])
        if ai != bi and aj != bj:
            assert np.isfinite(cost[ai, bj]) and np.isfinite(cost[bi, aj])
    assert math.isclose(_path_cost(cost, path), best, rel_tol=1e-9)


@settings(max_examples=120)
@given(cost_grids())
def test_astar_matches_the_python_search_cell_for_cell(case):
    """The compiled A* returns exactly the path of a heapq A* with the same tie-break, so
    routes (and every run that follows one) are the same as before it was compiled."""
    cost, start, goal = case
    assert astar(cost, start, goal) == _astar_heapq(cost, start, goal)


def test_astar_matches_the_python_search_on_a_large_map():
    """Equal paths on a 300 x 300 grid with many equal-cost ties (the open list grows past
    its first allocation), and on its transpose (F-ordered input)."""
    rng = np.random.default_rng(7)
    cost = np.ones((300, 300))
    cost[rng.random(cost.shape) < 0.25] = np.inf
    cost[5, 5] = cost[290, 280] = 1.0
    path = astar(cost, (5, 5), (290, 280))
    assert path and path == _astar_heapq(cost, (5, 5), (290, 280))
    assert astar(cost.T, (5, 5), (280, 290)) == _astar_heapq(np.ascontiguousarray(cost.T),
                                                           (5, 5), (280, 290))


def test_astar_blocked_ends_give_no_path():
    """A blocked start or goal, or a wall across the grid, means no path."""
    cost = np.ones((5, 5))
    cost[2, :] = np.inf
    assert astar(cost, (0, 0), (4, 4)) == []
    cost = np.ones((5, 5))
    cost[4, 4] = np.inf
    assert astar(cost, (0, 0), (4, 4)) == []


def _segments_clear_numpy(grid, free, p0, p1):
    """Oracle for the compiled ``segments_clear``: every sample of every segment at once."""
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
    length = np.hypot(p1[:, 0] - p0[0], p1[:, 1] - p0[1])
    n = max(2, int(math.ceil(float(length.max(initial=0.0)) / (grid.cell_m / 3.0))) + 1)
    s = np.linspace(0.0, 1.0, n)
    pts = p0[None, None, :] + (p1[:, None, :] - p0[None, None, :]) * s[None, :, None]
    nx, nz = grid.shape
    i = np.clip(np.floor((pts[..., 0] - grid.origin[0]) / grid.cell_m).astype(np.int64), 0, nx - 1)
    j = np.clip(np.floor((pts[..., 1] - grid.origin[1]) / grid.cell_m).astype(np.int64), 0, nz - 1)
    return np.all(free[i, j], axis=1)


@settings(max_examples=150)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.floats(0.05, 0.6))
def test_segments_clear_matches_sampling_every_segment_at_once(seed, k, blocked_share):
    """The compiled line-of-sight test agrees with sampling all segments in numpy, segment for
    segment, from inside and outside the grid."""
    rng = np.random.default_rng(seed)
    nx, nz = rng.integers(2, 30, size=2)
    blocked = rng.random((nx, nz)) < blocked_share
    g = NavGrid(np.array([-1.5, 2.0]), 0.25, blocked, np.zeros((nx, nz)))
    free = ~blocked
    p0 = rng.uniform(-3.0, 9.0, size=2)
    p1 = rng.uniform(-3.0, 9.0, size=(k, 2))
    got = segments_clear(g, free, p0, p1)
    assert got.dtype == bool and got.shape == (k,)
    assert np.array_equal(got, _segments_clear_numpy(g, free, p0, p1))


def _route_target_numpy(grid, free, route, cum, progress, p, lookahead_m, reach_m):
    """Oracle for the compiled route following: ``(progress offset of the nearest point,
    its distance, target index)`` computed on whole arrays, with every sight line tested."""
    end = int(np.searchsorted(cum, cum[progress] + lookahead_m, side="right"))
    end = max(end, min(progress + 2, len(route)))
    d = np.hypot(route[progress:end, 0] - p[0], route[progress:end, 1] - p[1])
    k = int(np.argmin(d))
    q0 = progress + k
    end = max(int(np.searchsorted(cum, cum[q0] + lookahead_m, side="right")), q0 + 1)
    idx = np.arange(q0, end)[::-1][::2][::-1]
    ok = _segments_clear_numpy(grid, free, p, route[idx])
    if ok.any():
        target = int(idx[np.flatnonzero(ok)[-1]])
    else:
        target = min(int(np.searchsorted(cum, cum[q0] + reach_m)), len(route) - 1)
    return k, float(d[k]), target


@settings(max_examples=200)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60), st.floats(0.0, 0.5))
def test_route_following_matches_the_array_formulation(seed, n_points, blocked_share):
    """The compiled nearest-point and line-of-sight target of the autopilot agree with the
    array formulation, index for index, on random routes (repeated points included), grids
    and positions on and off the route."""
    from motiontree.control.autopilot import _nearest_ahead, _sight_target

    rng = np.random.default_rng(seed)
    nx, nz = rng.integers(2, 40, size=2)
    blocked = rng.random((nx, nz)) < blocked_share
    g = NavGrid(np.array([-1.0, 0.5]), 0.25, blocked, np.zeros((nx, nz)))
    free = ~blocked
    steps = rng.normal(0.0, 0.3, size=(n_points, 2)) * (rng.random((n_points, 1)) > 0.1)
    route = np.cumsum(steps, axis=0) + rng.uniform(0.0, 6.0, size=2)
    seg = np.hypot(*np.diff(route, axis=0).T) if n_points > 1 else np.zeros(0)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    progress = int(rng.integers(0, n_points))
    p = route[progress] + rng.normal(0.0, 1.0, size=2)
    look, reach = float(rng.uniform(0.5, 5.0)), float(rng.uniform(0.1, 1.5))
    k, d, want = _route_target_numpy(g, free, route, cum, progress, p, look, reach)
    got_k, got_d = _nearest_ahead(route, cum, progress, float(p[0]), float(p[1]), look)
    assert (got_k, got_d) == (k, d)
    got = _sight_target(route, cum, progress + k, float(p[0]), float(p[1]), look, reach, free,
                        -1.0, 0.5, 0.25)
    assert got == want


def _room(boxes, bounds=(0, 0, 10, 10)):
    return np.array(boxes, dtype=np.float64).reshape(-1, 6), np.array(bounds, dtype=np.float64)


def test_boxes_one_can_duck_under_are_passable():
    """A beam at 1.25 m (bottom >= 1 m) does not block; a 0.9 m high bottom or a low box does."""
    boxes, bounds = _room([
        [2, 1.25, 0, 3, 1.45, 10],   # beam across the room
        [5, 0.9, 0, 6, 2.0, 10],     # hangs too low to duck under
        [8, 0.0, 0, 9, 0.5, 10],     # knee-high block
    ])
    g = NavGrid.from_boxes(boxes, bounds, cell_m=0.1)
    i_beam, _ = g.cell_of(2.5, 5)
    i_low_hang, _ = g.cell_of(5.5, 5)
    i_knee, _ = g.cell_of(8.5, 5)
    assert not g.blocked[i_beam].any()
    assert g.blocked[i_low_hang].all()
    assert g.blocked[i_knee].all()


def test_clearance_measures_the_distance_to_walls_and_floor_edge():
    """Clearance grows away from a wall and the floor's edge counts as a wall."""
    boxes, bounds = _room([[4, 0, 0, 5, 2.5, 10]])
    g = NavGrid.from_boxes(boxes, bounds, cell_m=0.1)
    i, j = g.cell_of(6.05, 5.05)
    assert math.isclose(g.clearance[i, j], 1.0, abs_tol=0.06)
    i, j = g.cell_of(0.05, 5.05)
    assert g.clearance[i, j] < 0.1
    assert (g.clearance[g.blocked] == 0).all()


def test_route_keeps_the_inflation_from_walls_and_passes_a_gap():
    """Through a 1.6 m gap in a wall, every route cell keeps more than 0.35 m clearance."""
    boxes, bounds = _room([[0, 0, 4.9, 4.2, 2.5, 5.1], [5.8, 0, 4.9, 10, 2.5, 5.1]])
    g = NavGrid.from_boxes(boxes, bounds, cell_m=0.1)
    route = plan_route(g, (1.0, 1.0), (9.0, 9.0))
    assert len(route) > 10
    cells = [g.cell_of(x, z) for x, z in route]
    assert all(g.clearance[c] > 0.35 for c in cells)
    crossing = route[np.argmin(np.abs(route[:, 1] - 5.0))]
    assert 4.2 + 0.35 < crossing[0] < 5.8 - 0.35


def test_route_ducks_under_a_beam_rather_than_go_round():
    """A beam one can duck under is on the route when it is the short way."""
    boxes, bounds = _room([[0, 1.25, 4.5, 10, 1.45, 5.5], [0, 0, 7, 9, 2.5, 7.2]], (0, 0, 10, 10))
    g = NavGrid.from_boxes(boxes, bounds, cell_m=0.1)
    route = plan_route(g, (5.0, 1.0), (5.0, 6.2))
    assert len(route) and route[:, 1].max() <= 6.3
    assert np.max(np.abs(route[:, 0] - 5.0)) < 0.5


def test_smoothed_waypoints_see_each_other():
    """Each smoothed waypoint has a clear straight line to the next, and fewer points remain."""
    boxes, bounds = _room([[3, 0, 0, 4, 2.5, 7], [6, 0, 3, 7, 2.5, 10]])
    g = NavGrid.from_boxes(boxes, bounds, cell_m=0.1)
    free = g.free(0.35)
    route = plan_route(g, (1.0, 1.0), (9.0, 1.0))
    wps = smooth_path(g, free, route)
    assert 3 <= len(wps) < len(route) / 5
    assert np.allclose(wps[0], route[0]) and np.allclose(wps[-1], route[-1])
    for a, b in zip(wps, wps[1:], strict=False):
        assert segments_clear(g, free, a, b[None])[0]


def test_step_costs_prefer_the_middle_of_corridors():
    """Cells near walls cost more than cells far from them; blocked cells are infinite."""
    boxes, bounds = _room([[4, 0, 0, 5, 2.5, 10]])
    g = NavGrid.from_boxes(boxes, bounds, cell_m=0.1)
    c = step_costs(g, g.free(0.35), 0.9, 3.0)
    assert np.isinf(c[g.cell_of(4.5, 5)])
    assert c[g.cell_of(5.5, 5)] > c[g.cell_of(7.5, 5)] == 1.0


# -- key pressing ---------------------------------------------------------------------------

def _open_scene(start=(5.0, 1.0, 0.0), goal=(5.0, 9.0, 1.0)):
    return SimpleNamespace(boxes=np.zeros((0, 6)), bounds=np.array([0, 0, 10, 10.0]),
                           start=np.array(start), goal=np.array(goal))


def _drive(pilot, positions, yaw, dt=1 / 30, t0=0.0):
    out = []
    for k, p in enumerate(positions):
        out.append((t0 + k * dt, pilot.decide(t0 + k * dt, np.array(p), yaw)))
    return out


def test_first_key_comes_after_a_reaction_time():
    """The goal is straight up the screen: "up" is pressed 0.2-0.3 s after the start."""
    pilot = Autopilot(_open_scene(), rng=np.random.default_rng(1))
    seq = _drive(pilot, [(5.0, 1.0)] * 15, yaw=0.0)
    first = next(t for t, d in seq if d.keys)
    assert 0.2 <= first <= 0.3 + 1 / 30
    assert seq[-1][1].keys == ("up",)


def test_keys_are_camera_relative():
    """Seen by a camera looking along +X, a goal toward +Z is to the right of the screen."""
    pilot = Autopilot(_open_scene(), rng=np.random.default_rng(2))
    seq = _drive(pilot, [(5.0, 1.0)] * 15, yaw=math.pi / 2)
    assert seq[-1][1].keys == ("right",)


def test_diagonal_goal_holds_a_diagonal_key():
    """A goal up and to the left on screen is steered with up+left."""
    scene = _open_scene(start=(8.0, 1.0, 0.0), goal=(2.0, 7.0, 0.5))
    pilot = Autopilot(scene, rng=np.random.default_rng(3))
    seq = _drive(pilot, [(8.0, 1.0)] * 15, yaw=0.0)
    # Camera along +Z: +X is screen left, so the goal toward -X and +Z is up and right.
    assert set(seq[-1][1].keys) == {"up", "right"}


def test_a_change_of_direction_waits_for_the_reaction_time():
    """When the way to go turns, the new key follows 0.2-0.3 s later, not at once."""
    pilot = Autopilot(_open_scene(), rng=np.random.default_rng(4))
    seq = _drive(pilot, [(5.0, 1.0)] * 15, yaw=0.0)
    assert seq[-1][1].keys == ("up",)
    t0 = seq[-1][0] + 1 / 30
    # The avatar now stands level with the goal, 4 m toward +X: the goal is screen right.
    seq2 = _drive(pilot, [(9.0, 9.0)] * 15, yaw=0.0, t0=t0)
    change = next(t for t, d in seq2 if d.keys != ("up",))
    assert 0.2 - 1e-9 <= change - t0 <= 0.3 + 1 / 30
    assert seq2[-1][1].keys == ("right",)


def test_keys_are_released_inside_the_goal():
    """Once the avatar is well inside the goal circle, no key is held."""
    pilot = Autopilot(_open_scene(), rng=np.random.default_rng(5))
    _drive(pilot, [(5.0, 1.0)] * 15, yaw=0.0)
    seq = _drive(pilot, [(5.0, 9.1)] * 15, yaw=0.0, t0=1.0)
    assert seq[0][1].at_goal
    assert seq[-1][1].keys == ()


def test_circling_the_goal_without_closing_in_releases_the_keys_then_steers_again():
    """An avatar that circles the goal 1.5 m from its centre (outside its 1.25 m circle) gets
    the keys released after ``circling_s`` and a reaction time, for ``settle_s``; then it is
    steered again. One that walks straight in at 0.9 m/s (slower than the library's walk) is
    never released: it crosses the 2.5 m before the rim in 2.8 s."""
    cfg = AutopilotConfig()
    goal = (5.0, 5.0, 1.25)
    pilot = Autopilot(_open_scene(start=(5.0, 3.5, 0.0), goal=goal), cfg,
                      np.random.default_rng(6))
    dt = 1 / 30
    circle = [(5.0 + 1.5 * math.sin(k * dt), 5.0 - 1.5 * math.cos(k * dt)) for k in range(240)]
    seq = _drive(pilot, circle, yaw=0.0, dt=dt)
    held = [t for t, d in seq if d.keys]
    released = [t for t, d in seq if not d.keys and t > held[0]]
    assert released, "the keys were never released while circling"
    first = released[0]
    lo, hi = cfg.reaction_s
    # The clock starts at the first frame near the goal (t = 0 here).
    assert cfg.circling_s + lo - 1e-9 <= first <= cfg.circling_s + hi + dt
    # 8 s of circling: released at about 3 s, steered from about 4 s, released again at 7 s.
    assert pilot.settles == 2
    again = [t for t in held if t > first]
    assert again and again[0] >= first + cfg.settle_s - hi - 1e-9

    straight = Autopilot(_open_scene(start=(5.0, 0.5, 0.0), goal=goal), cfg,
                         np.random.default_rng(6))
    walk = [(5.0, 0.5 + 0.9 * k * dt) for k in range(150)]  # near from 0.8 s, rim at 3.6 s
    seq = _drive(straight, walk, yaw=0.0, dt=dt)
    assert straight.settles == 0
    assert all(d.keys for t, d in seq if 0.4 < t < 3.6)


def test_a_route_the_avatar_cannot_get_onto_is_planned_again_twice_a_second_at_most():
    """An avatar 3 m inside a thick wall (free floor starts 3.35 m away) is always off any
    route it gets; the route is planned again at most once per ``replan_min_s``, not every
    frame (a maze at 1.25 m cells put avatars there: 157 plans in 157 frames)."""
    cfg = AutopilotConfig()
    scene = SimpleNamespace(boxes=np.array([[0.0, 0.0, 0.0, 4.0, 2.0, 10.0]]),
                            bounds=np.array([0, 0, 10, 10.0]), start=np.array((6.0, 5.0, 0.0)),
                            goal=np.array((8.0, 9.0, 0.5)))
    pilot = Autopilot(scene, cfg, np.random.default_rng(7))
    before = pilot.replans
    seconds = 2.0
    _drive(pilot, [(1.0, 5.0)] * int(seconds * 30), yaw=0.0)
    made = pilot.replans - before
    assert 1 <= made <= seconds / cfg.replan_min_s + 1


def test_same_key_in_a_new_camera_is_pressed_again():
    """After a camera switch the held key keeps the old frame (the held-key rule); when the
    same key is right for the new camera but wrong in the old frame, it is released and
    pressed again so that the new camera's frame applies."""
    scene = _open_scene(start=(9.0, 1.0, 0.0), goal=(9.0, 9.0, 0.5))
    pilot = Autopilot(scene, rng=np.random.default_rng(6))
    seq = _drive(pilot, [(9.0, 1.0)] * 15, yaw=0.0)
    assert seq[-1][1].keys == ("up",)
    # Now the goal lies toward +X and the camera looks along +X: "up" again, but the held
    # "up" still means +Z.
    seq = _drive(pilot, [(1.0, 9.0)] * 40, yaw=math.pi / 2, t0=1.0)
    keys = [d.keys for _, d in seq]
    assert keys[0] == ("up",) and keys[-1] == ("up",)
    assert () in keys


def test_held_key_that_still_works_is_kept_after_a_switch():
    """A key held in the old camera's frame that still points the right way is not changed."""
    scene = _open_scene(start=(1.0, 1.0, 0.0), goal=(9.0, 1.0, 0.5))
    pilot = Autopilot(scene, rng=np.random.default_rng(7))
    # Camera looking +Z: the goal toward +X is screen left.
    seq = _drive(pilot, [(1.0, 1.0)] * 15, yaw=0.0)
    assert seq[-1][1].keys == ("left",)
    seq = _drive(pilot, [(1.0, 1.0)] * 30, yaw=math.pi / 2, t0=1.0)
    assert all(d.keys == ("left",) for _, d in seq)


def test_autopilot_knows_nothing_of_motion_or_planner():
    """The simulated user reads the scene only: no motion library, graph or planner imports."""
    src = (Path(__file__).resolve().parents[1] / "src" / "motiontree" / "control"
           / "autopilot.py").read_text()
    for mod in ("motiontree.motion", "motiontree.graph", "motiontree.planner"):
        assert mod not in src


def test_config_defaults_are_human_like():
    """Reaction time and path inflation defaults match a person at a keyboard."""
    cfg = AutopilotConfig()
    assert cfg.reaction_s == (0.2, 0.3)
    assert cfg.inflate_m == 0.35 and cfg.duck_clearance_m == 1.0


# -- whole runs on the built-in scenes ----------------------------------------------------

def _autopilot_run(scene_name: str, seconds: float = 150.0):
    from motiontree.control import BudgetSpec, run_headless
    from motiontree.scene import load_scene

    scene = load_scene(scene_name)
    result = run_headless(scene, "builtin:default", 1, BudgetSpec(tests=200), autopilot=True,
                          seconds=seconds)
    return scene, result


def test_autopilot_reaches_the_maze_goal_without_collisions():
    """On builtin:maze the simulated player gets the avatar to the goal in time, touching
    nothing (collisions counted from the trajectory rows)."""
    _, result = _autopilot_run("builtin:maze")
    s = result.summary
    assert s["reached_goal"] and s["time_to_goal_s"] < 150.0
    assert s["collisions"] == 0 and s["out_of_bounds"] == 0


def test_autopilot_crosses_the_obstacle_course_crouching_under_a_low_obstacle():
    """On builtin:obstacles the avatar reaches the goal without collisions, and at some frame
    it plays a crouched clip with its root under a box one can duck under."""
    scene, result = _autopilot_run("builtin:obstacles")
    s = result.summary
    assert s["reached_goal"] and s["collisions"] == 0 and s["out_of_bounds"] == 0
    traj = result.trajectory
    low = scene.boxes[scene.duck_under]
    assert len(low)
    x, z = traj["root_x"][:, None], traj["root_z"][:, None]
    inside = ((low[None, :, 0] <= x) & (x <= low[None, :, 3])
              & (low[None, :, 2] <= z) & (z <= low[None, :, 5]))
    under = inside.any(axis=1)
    crouched = np.array([str(c).startswith("crouch") for c in traj["clip"]])
    assert (under & crouched).any()
    # Under a box, the top of the avatar's box stays below the box's bottom.
    rows, boxes = np.nonzero(inside)
    assert np.all(traj["aabb_max_y"][rows] <= low[boxes, 1])
