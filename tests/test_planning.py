"""Tests of beexp.sim.navigation.costmap and .planning: obstacle distances, the Eq. 3.14 costmap,
Dijkstra and A*.

Kernels are compared with scipy (exact Euclidean distance transform, csgraph Dijkstra on
``grid_graph``) and with the plain ``heapq`` A* twin on seeded random costmaps with impassable
cells; paths are checked move by move against the 8-connected, no-corner-cutting definition.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

from beexp.errors import BeexpError
from beexp.sim.navigation.costmap import PlannerConfig, costmap
from beexp.sim.navigation.distance import disk_offsets, obstacle_distance
from beexp.sim.navigation.planning import (
    SQRT2,
    SearchWorkspace,
    astar,
    astar_plain,
    dijkstra,
    grid_graph,
    path_length_cells,
    reached_goals,
    shortest_paths,
    trace_path,
)

FAST = settings(max_examples=40, deadline=None, database=None)


def random_costmap(rng, max_side=22, p_inf=None):
    rows, cols = (int(x) for x in rng.integers(1, max_side, 2))
    cost = rng.uniform(0.5, 4.0, (rows, cols))
    p_inf = rng.uniform(0.0, 0.4) if p_inf is None else p_inf
    cost[rng.random((rows, cols)) < p_inf] = np.inf
    return cost


def random_finite_cell(rng, cost):
    cells = np.argwhere(np.isfinite(cost))
    return tuple(int(x) for x in cells[rng.integers(len(cells))])


def path_cost(cost, path):
    """Σ cost(next) · (1 or √2) over the moves of ``path``, validating each move.

    The module's definition: a move enters a passable neighbour; a diagonal move needs both
    orthogonal cells passable, except a move out of the start (the robot may always leave its
    own cell); the start's own cost is not charged.
    """
    total = 0.0
    for i, ((r0, c0), (r1, c1)) in enumerate(
        zip(path[:-1].tolist(), path[1:].tolist(), strict=True)
    ):
        dr, dc = r1 - r0, c1 - c0
        assert max(abs(dr), abs(dc)) == 1, "not an 8-neighbour move"
        assert np.isfinite(cost[r1, c1]), "path enters an impassable cell"
        if dr and dc and i > 0:
            assert np.isfinite(cost[r0 + dr, c0]) and np.isfinite(cost[r0, c0 + dc]), (
                "diagonal move cuts a corner"
            )
        total += cost[r1, c1] * (SQRT2 if dr and dc else 1.0)
    return total


def definition_graph(cost, start):
    """The search graph written from the module docstring, as a dense-free scipy matrix."""
    from scipy.sparse import coo_matrix

    rows, cols = cost.shape
    finite = np.isfinite(cost)
    src, dst, weight = [], [], []
    for r in range(rows):
        for c in range(cols):
            leaving_start = (r, c) == tuple(start)
            if not (finite[r, c] or leaving_start):
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if (dr, dc) == (0, 0) or not (0 <= rr < rows and 0 <= cc < cols):
                        continue
                    if not finite[rr, cc]:
                        continue
                    diagonal = dr != 0 and dc != 0
                    if diagonal and not leaving_start and not (finite[rr, c] and finite[r, cc]):
                        continue
                    src.append(r * cols + c)
                    dst.append(rr * cols + cc)
                    weight.append(cost[rr, cc] * (SQRT2 if diagonal else 1.0))
    n = rows * cols
    return coo_matrix((weight, (src, dst)), shape=(n, n)).tocsr()


def reference_costs(cost, start):
    cols = cost.shape[1]
    return csgraph_dijkstra(definition_graph(cost, start), indices=start[0] * cols + start[1])


def random_cell(rng, cost):
    return (int(rng.integers(cost.shape[0])), int(rng.integers(cost.shape[1])))


# ----------------------------------------------------------------------------- distances


def test_obstacle_distance_equals_scipy_edt():
    rng = np.random.default_rng(1)
    for _ in range(150):
        rows, cols = (int(x) for x in rng.integers(1, 40, 2))
        occupied = rng.random((rows, cols)) < rng.uniform(0.001, 0.4)
        if not occupied.any():
            occupied[rng.integers(rows), rng.integers(cols)] = True
        got = obstacle_distance(occupied)
        expected = ndimage.distance_transform_edt(~occupied)
        np.testing.assert_array_equal(got, expected)
        assert np.all(got[occupied] == 0.0)


def test_obstacle_distance_single_obstacle_closed_form():
    occupied = np.zeros((9, 13), bool)
    occupied[2, 10] = True
    r, c = np.indices(occupied.shape)
    np.testing.assert_array_equal(
        obstacle_distance(occupied), np.sqrt((r - 2.0) ** 2 + (c - 10.0) ** 2)
    )


def test_obstacle_distance_without_obstacles_is_inf():
    for shape in [(1, 1), (1, 7), (6, 1), (10, 12)]:
        d = obstacle_distance(np.zeros(shape, bool))
        assert d.shape == shape and np.all(np.isinf(d))


def test_disk_offsets():
    for radius in (0.0, 1.0, 1.5, 2.2, 4.0):
        offsets = disk_offsets(radius)
        expected = {
            (dr, dc) for dr in range(-5, 6) for dc in range(-5, 6) if math.hypot(dr, dc) <= radius
        }
        assert {(int(a), int(b)) for a, b, _ in offsets} == expected
        np.testing.assert_allclose(offsets[:, 2], np.hypot(offsets[:, 0], offsets[:, 1]))


# ----------------------------------------------------------------------------- costmap


def test_costmap_rules_on_random_beliefs():
    rng = np.random.default_rng(2)
    for i in range(40):
        shape = tuple(int(x) for x in rng.integers(2, 35, 2))
        cls = rng.choice(4, size=shape, p=[0.6, 0.2, 0.1, 0.1])
        free, unknown, occupied = cls == 0, cls == 1, cls == 2
        resolution = float(rng.choice([0.05, 0.1, 0.2]))
        radius_m = float(rng.uniform(0.0, 0.4))
        config = PlannerConfig(
            robot_radius_m=radius_m,
            inflation_radius_m=radius_m + float(rng.uniform(0.0, 0.8)),
            w_inflation=float(rng.uniform(0.0, 3.0)),
            w_unknown=float(rng.uniform(0.0, 8.0)),
            w_unit=float(rng.uniform(0.1, 2.0)),
            plan_through_unknown=bool(i % 2),
        )
        cost = costmap(occupied, free, unknown, resolution, config)
        assert cost.shape == shape and cost.dtype == np.float64
        dist = np.full(shape, np.inf)
        if occupied.any():
            dist = ndimage.distance_transform_edt(~occupied)
        within = dist <= radius_m / resolution
        assert np.all(np.isinf(cost[occupied]))
        assert np.all(np.isinf(cost[within]))
        assert np.all(np.isinf(cost[~(free | unknown)]))
        if config.plan_through_unknown:
            passable = (free | unknown) & ~occupied & ~within
        else:
            assert np.all(np.isinf(cost[unknown]))
            passable = free & ~occupied & ~within
        assert np.all(np.isfinite(cost[passable]))
        np.testing.assert_array_equal(np.isfinite(cost), passable)
        assert np.all(cost[passable] >= config.w_unit)
        # Soft inflation: among passable cells of one kind, cost never rises with distance.
        for kind in (free, unknown):
            sel = passable & kind
            order = np.argsort(dist[sel], kind="stable")
            d, c = dist[sel][order], cost[sel][order]
            assert np.all(np.diff(c)[np.diff(d) > 0] <= 1e-12)
            reach = config.inflation_radius_m / resolution
            far = d >= reach
            extra = config.w_unknown if (kind is unknown) else 0.0
            np.testing.assert_allclose(c[far], config.w_unit + extra, rtol=1e-12)


def test_costmap_closed_values_around_one_obstacle():
    shape = (15, 15)
    occupied = np.zeros(shape, bool)
    occupied[7, 7] = True
    free = ~occupied
    unknown = np.zeros(shape, bool)
    config = PlannerConfig(robot_radius_m=0.15, inflation_radius_m=0.5, w_inflation=1.0, w_unit=1.0)
    cost = costmap(occupied, free, unknown, 0.1, config)  # radius 1.5 cells, reach 5 cells
    assert np.isinf(cost[7, 7]) and np.isinf(cost[7, 8]) and np.isinf(cost[8, 8])  # d ≤ √2
    assert cost[7, 9] == pytest.approx(1.0 + (5 - 2) / 3.5, rel=1e-12)  # d = 2
    assert cost[7, 11] == pytest.approx(1.0 + (5 - 4) / 3.5, rel=1e-12)  # d = 4
    assert cost[7, 12] == 1.0 and cost[7, 14] == 1.0  # d ≥ 5
    assert cost[7, 9] > cost[7, 10] > cost[7, 11] > cost[7, 12]
    # "Within the robot radius" includes the radius itself: radius 2 cells, d = 2 is impassable.
    wide = PlannerConfig(robot_radius_m=0.2, inflation_radius_m=0.6, w_inflation=2.0)
    cost = costmap(occupied, free, unknown, 0.1, wide)
    assert np.isinf(cost[7, 9]) and np.isinf(cost[5, 7]) and np.isinf(cost[9, 7])  # d = 2
    assert np.isfinite(cost[8, 9])  # d = √5
    assert cost[7, 10] == pytest.approx(1.0 + 2.0 * (6 - 3) / 4, rel=1e-12)  # d = 3
    assert cost[7, 13] == 1.0  # d = 6


def test_costmap_unknown_cells():
    shape = (6, 6)
    occupied = np.zeros(shape, bool)
    unknown = np.zeros(shape, bool)
    unknown[:, 3:] = True
    free = ~unknown
    base = dict(robot_radius_m=0.0, inflation_radius_m=0.0, w_unknown=5.0, w_unit=2.0)
    closed = costmap(
        occupied, free, unknown, 0.1, PlannerConfig(**base, plan_through_unknown=False)
    )
    assert np.all(np.isinf(closed[unknown])) and np.all(closed[free] == 2.0)
    through = costmap(occupied, free, unknown, 0.1, PlannerConfig(**base))  # the default
    assert np.all(through[unknown] == 7.0) and np.all(through[free] == 2.0)


@pytest.mark.parametrize(
    "kwargs, value",
    [
        (dict(robot_radius_m=-0.1), "-0.1"),
        (dict(robot_radius_m=0.6, inflation_radius_m=0.5), "0.6"),
        (dict(w_unit=0.0), "0.0"),
        (dict(w_unit=-1.0), "-1.0"),
        (dict(w_inflation=-0.5), "-0.5"),
        (dict(w_unknown=-2.0), "-2.0"),
    ],
)
def test_planner_config_validation(kwargs, value):
    with pytest.raises(BeexpError) as err:
        PlannerConfig(**kwargs)
    assert "\n" not in str(err.value)
    assert value in str(err.value)


# ----------------------------------------------------------------------------- searches


def test_grid_graph_equals_the_definition():
    rng = np.random.default_rng(30)
    for _ in range(40):
        cost = random_costmap(rng, max_side=15)
        start = random_cell(rng, cost)
        got = grid_graph(cost, start)
        expected = definition_graph(cost, start)
        assert (got != expected).nnz == 0
        no_start = grid_graph(cost)
        assert (no_start != definition_graph(cost, (-9, -9))).nnz == 0


def test_dijkstra_equals_scipy_csgraph_at_the_goals():
    rng = np.random.default_rng(3)
    for i in range(80):
        cost = random_costmap(rng)
        if i % 4 == 0:  # integer cost ratios: many keys exactly on bucket boundaries
            cost = np.where(np.isfinite(cost), np.ceil(cost), np.inf)
        rows, cols = cost.shape
        start = random_finite_cell(rng, cost) if i % 2 else random_cell(rng, cost)
        reference = reference_costs(cost, start)
        n_goals = int(rng.integers(0, rows * cols + 1))
        goals = np.argwhere(np.ones_like(cost, bool))[rng.permutation(rows * cols)[:n_goals]]
        dist, length, parent = dijkstra(cost, start, goals.astype(np.int64))
        assert dist.shape == length.shape == parent.shape == (rows * cols,)
        flat = goals[:, 0] * cols + goals[:, 1]
        np.testing.assert_allclose(dist[flat], reference[flat], rtol=1e-9)


def test_dijkstra_to_all_cells_equals_csgraph_everywhere():
    rng = np.random.default_rng(4)
    for i in range(30):
        cost = random_costmap(rng, max_side=30)
        if i % 3 == 0:  # a wide cost range: many buckets
            cost = np.where(np.isfinite(cost), np.exp(rng.uniform(-4, 3, cost.shape)), np.inf)
        start = random_cell(rng, cost)
        dist, length, parent = dijkstra(cost, start, np.argwhere(np.ones_like(cost, bool)))
        np.testing.assert_allclose(dist, reference_costs(cost, start), rtol=1e-9)
        s = start[0] * cost.shape[1] + start[1]
        assert dist[s] == 0.0 and length[s] == 0.0 and parent[s] == -1


def test_dijkstra_on_a_real_costmap():
    rng = np.random.default_rng(44)
    occupied = rng.random((60, 60)) < 0.04
    cls = rng.random((60, 60))
    unknown = (cls < 0.2) & ~occupied
    free = ~occupied & ~unknown
    for through in (False, True):
        cost = costmap(occupied, free, unknown, 0.1, PlannerConfig(plan_through_unknown=through))
        start = random_finite_cell(rng, cost)
        goals = np.argwhere(np.isfinite(cost))[::7]
        dist, _, _ = dijkstra(cost, start, goals)
        flat = goals[:, 0] * 60 + goals[:, 1]
        np.testing.assert_allclose(dist[flat], reference_costs(cost, start)[flat], rtol=1e-9)


def test_trace_path_from_dijkstra_parents():
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(50):
        cost = random_costmap(rng, max_side=25, p_inf=0.2)
        rows, cols = cost.shape
        start = random_cell(rng, cost)
        goals = np.argwhere(np.isfinite(cost))[:: max(1, int(np.isfinite(cost).sum()) // 8)]
        dist, length, parent = dijkstra(cost, start, goals)
        for g in goals:
            flat = int(g[0] * cols + g[1])
            if not np.isfinite(dist[flat]):
                continue
            path = trace_path(parent, flat, cols)
            assert tuple(path[0]) == start and tuple(path[-1]) == tuple(g)
            assert path_cost(cost, path) == pytest.approx(dist[flat], rel=1e-9, abs=1e-12)
            assert path_length_cells(path) == pytest.approx(length[flat], rel=1e-12, abs=1e-12)
            checked += 1
    assert checked > 100


def test_astar_equals_dijkstra_and_the_plain_twin():
    rng = np.random.default_rng(6)
    reachable = unreachable = 0
    for _ in range(60):
        cost = random_costmap(rng, max_side=25)
        rows, cols = cost.shape
        start = random_cell(rng, cost)
        dist, _, _ = dijkstra(cost, start, np.argwhere(np.ones_like(cost, bool)))
        for _ in range(6):
            goal = (int(rng.integers(rows)), int(rng.integers(cols)))
            c, path = astar(cost, start, goal)
            ref = astar_plain(cost, start, goal)
            d = dist[goal[0] * cols + goal[1]]
            if math.isinf(d):
                assert math.isinf(c) and math.isinf(ref)
                assert path.shape == (0, 2)
                unreachable += 1
                continue
            reachable += 1
            assert c == pytest.approx(d, rel=1e-9) and ref == pytest.approx(d, rel=1e-9)
            assert path.dtype == np.int64 and path.shape[1] == 2
            assert tuple(path[0]) == start and tuple(path[-1]) == goal
            assert path_cost(cost, path) == pytest.approx(c, rel=1e-9, abs=1e-12)
    assert reachable > 100 and unreachable > 10


@FAST
@given(st.integers(0, 2**32 - 1))
def test_a_reused_workspace_is_left_clean_and_goal_results_equal_the_full_ones(seed):
    """Searches of every kind through one workspace give what fresh workspaces give, and
    shortest_paths' goal results and paths are dijkstra's at the goals."""
    rng = np.random.default_rng(seed)
    shape = tuple(int(x) for x in rng.integers(2, 25, 2))
    workspace = SearchWorkspace(shape)
    for _ in range(6):
        cost = random_costmap(rng, p_inf=float(rng.uniform(0, 0.5)))
        cost = np.resize(cost, shape)
        if rng.random() < 0.2:
            cost[rng.random(shape) < 0.5] = rng.uniform(100, 300)  # too spread for buckets
        start = random_cell(rng, cost)
        goals = np.array([random_cell(rng, cost) for _ in range(int(rng.integers(0, 6)))])
        goals = goals.reshape(-1, 2).astype(np.int64)
        fresh = dijkstra(cost, start, goals)
        for got, want in zip(dijkstra(cost, start, goals, workspace), fresh, strict=True):
            np.testing.assert_array_equal(got, want)
        paths = shortest_paths(cost, start, goals, workspace)
        flat = goals @ np.array([shape[1], 1])
        np.testing.assert_array_equal(paths.dist, fresh[0][flat])
        np.testing.assert_array_equal(paths.length, fresh[1][flat])
        for i, g in enumerate(flat):
            if np.isfinite(paths.dist[i]):
                np.testing.assert_array_equal(paths.trace(i), trace_path(fresh[2], g, shape[1]))
        goal = random_cell(rng, cost)
        c, path = astar(cost, start, goal, workspace)
        c_fresh, path_fresh = astar(cost, start, goal)
        assert c == c_fresh or (math.isnan(c) and math.isnan(c_fresh))
        np.testing.assert_array_equal(path, path_fresh)
    dist, length, via, done, is_goal = workspace.arrays[1:6]
    pos = workspace.arrays[-1]  # the heap's slots
    assert np.isinf(dist).all() and np.isinf(length).all()
    assert (via == -1).all() and not done.any() and not is_goal.any() and (pos == -1).all()


@FAST
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.6))
def test_astar_reaches_exactly_the_cells_the_graph_reaches(seed, p_inf):
    """A* skips its search when the goal is unreachable (a breadth-first check): it must
    agree with scipy's reachability on the kernels' graph, impassable starts included."""
    rng = np.random.default_rng(seed)
    cost = random_costmap(rng, max_side=18, p_inf=p_inf)
    rows, cols = cost.shape
    start = random_cell(rng, cost)
    dist = csgraph_dijkstra(grid_graph(cost, start), indices=start[0] * cols + start[1])
    for _ in range(8):
        goal = random_cell(rng, cost)
        c, path = astar(cost, start, goal)
        reached = bool(np.isfinite(dist[goal[0] * cols + goal[1]]))
        assert math.isfinite(c) == reached, (start, goal)
        assert len(path) > 0 if reached else path.shape == (0, 2)


@FAST
@given(st.integers(0, 2**32 - 1))
def test_astar_on_uniform_open_grid_is_octile_distance(seed):
    rng = np.random.default_rng(seed)
    rows, cols = (int(x) for x in rng.integers(1, 30, 2))
    w = float(rng.uniform(0.5, 3.0))
    cost = np.full((rows, cols), w)
    start = (int(rng.integers(rows)), int(rng.integers(cols)))
    goal = (int(rng.integers(rows)), int(rng.integers(cols)))
    a, b = abs(start[0] - goal[0]), abs(start[1] - goal[1])
    c, path = astar(cost, start, goal)
    assert c == pytest.approx(w * (max(a, b) + (SQRT2 - 1) * min(a, b)), rel=1e-12)
    assert len(path) == max(a, b) + 1


def test_astar_closed_cases():
    cost = np.ones((5, 5))
    c, path = astar(cost, (2, 2), (2, 2))
    assert c == 0.0 and path.tolist() == [[2, 2]]
    # A full wall: unreachable.
    walled = cost.copy()
    walled[:, 2] = np.inf
    c, path = astar(walled, (0, 0), (4, 4))
    assert math.isinf(c) and path.shape == (0, 2)
    assert math.isinf(astar_plain(walled, (0, 0), (4, 4)))
    # An impassable goal is unreachable.
    c, path = astar(np.where(np.eye(5, dtype=bool), np.inf, 1.0), (0, 1), (3, 3))
    assert math.isinf(c) and path.shape == (0, 2)


def test_corner_rule_and_start_escape():
    inf = np.inf
    # Two impassable cells touching at a corner seal the diagonal between them...
    sealed = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, inf], [1.0, inf, 1.0]])
    c, path = astar(sealed, (0, 0), (2, 2))
    assert math.isinf(c) and path.shape == (0, 2)
    assert math.isinf(dijkstra(sealed, (0, 0), np.array([[2, 2]]))[0][8])
    # ...but the robot may always leave its own cell, diagonally too.
    c, path = astar(sealed, (1, 1), (2, 2))
    assert c == pytest.approx(SQRT2) and path.tolist() == [[1, 1], [2, 2]]
    assert dijkstra(sealed, (1, 1), np.array([[2, 2]]))[0][8] == pytest.approx(SQRT2)
    # One impassable side also forbids the diagonal away from the start: go around.
    one_side = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, inf, 1.0]])
    c, path = astar(one_side, (0, 0), (2, 2))
    assert c == pytest.approx(2.0 + SQRT2)
    assert path_cost(one_side, path) == pytest.approx(c)
    for a, b in zip(path[:-1].tolist(), path[1:].tolist(), strict=True):
        assert not (a == [1, 1] and b == [2, 2]), "cut the corner of (2, 1)"
    # An impassable start cell can be left, but not re-entered, and costs nothing.
    trapped = np.ones((3, 3))
    trapped[1, 1] = inf
    dist, length, parent = dijkstra(trapped, (1, 1), np.argwhere(np.ones((3, 3), bool)))
    assert dist[4] == 0.0 and dist[1] == 1.0 and dist[0] == pytest.approx(SQRT2)
    np.testing.assert_allclose(dist, reference_costs(trapped, (1, 1)), rtol=1e-12)
    c, path = astar(trapped, (1, 1), (2, 0))
    assert c == pytest.approx(SQRT2) and path.tolist() == [[1, 1], [2, 0]]
    # Walled in: everything but the start is unreachable.
    boxed = np.full((3, 3), inf)
    boxed[0, 0] = 1.0
    boxed[1, 1] = 1.0
    boxed[0, 1] = boxed[1, 0] = inf
    c, _ = astar(boxed, (1, 1), (0, 0))
    assert c == pytest.approx(SQRT2)  # out of the start, the corner rule does not apply


def test_dijkstra_start_costs_zero_on_an_all_impassable_costmap():
    cost = np.full((3, 3), np.inf)
    c, path = astar(cost, (1, 1), (1, 1))
    assert c == 0.0 and path.tolist() == [[1, 1]]
    dist, length, parent = dijkstra(cost, (1, 1), np.array([[1, 1]], np.int64))
    assert dist[4] == 0.0 and length[4] == 0.0


def test_dijkstra_with_no_goals_and_unreachable_goals():
    cost = np.ones((4, 6))
    cost[:, 3] = np.inf
    dist, length, parent = dijkstra(cost, (0, 0), np.array([[3, 5], [0, 1]], np.int64))
    assert math.isinf(dist[3 * 6 + 5]) and dist[1] == 1.0 and length[1] == 1.0
    assert parent[0] == -1 and parent[1] == 0
    dist, _, _ = dijkstra(cost, (0, 0), np.zeros((0, 2), np.int64))
    assert dist[0] == 0.0


def test_path_length_cells():
    assert path_length_cells(np.array([[0, 0]])) == 0.0
    path = np.array([[0, 0], [1, 1], [1, 2], [2, 3], [3, 3]])
    assert path_length_cells(path) == pytest.approx(2 + 2 * SQRT2, rel=1e-15)


@FAST
@given(st.integers(0, 2**32 - 1))
def test_reached_goals_are_the_finite_ones_but_the_start(seed):
    rng = np.random.default_rng(seed)
    goals = rng.integers(0, 4, (int(rng.integers(0, 12)), 2)).astype(np.int64)
    dist = np.where(rng.random(len(goals)) < 0.3, np.inf, rng.random(len(goals)))
    start = tuple(int(v) for v in rng.integers(0, 4, 2))
    expected = np.flatnonzero(np.isfinite(dist) & np.any(goals != start, axis=1))
    np.testing.assert_array_equal(reached_goals(goals, dist, *start), expected)
