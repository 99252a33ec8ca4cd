"""The search kernels of :mod:`beexp.sim.navigation.search` on their own: the indexed binary
heap against a sorted list, the reachability check against the plain graph's connected cells,
the bucket search against the heap search on the same grid, and the path read back from the
moves against the one from the parents. Their interface (:mod:`beexp.sim.navigation.planning`)
is tested against ``scipy.sparse.csgraph`` in ``tests/test_planning.py``."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import breadth_first_order

from beexp.sim.navigation.planning import SearchWorkspace, dijkstra, grid_graph, trace_path
from beexp.sim.navigation.search import (
    _bucket_search,
    _can_reach,
    _clean,
    _grid,
    _heap_search,
    _pop,
    _sift_up,
    moves_path,
    shortest,
)

FAST = settings(max_examples=40, deadline=None, database=None)


def random_costmap(rng, max_side=18, spread=4.0):
    """Costs in [0.5, 0.5 · spread] with a random share of impassable cells."""
    rows, cols = (int(x) for x in rng.integers(1, max_side, 2))
    cost = rng.uniform(0.5, 0.5 * spread, (rows, cols))
    cost[rng.random((rows, cols)) < rng.uniform(0.0, 0.45)] = np.inf
    return cost


def padded_flat(cost) -> np.ndarray:
    """``cost`` with an impassable border, flattened: the kernels' padded grid."""
    return np.pad(cost, 1, constant_values=np.inf).ravel()


def is_clean(workspace: SearchWorkspace) -> bool:
    _, dist, length, via, done, is_goal, *_, pos = workspace.arrays
    return bool(
        np.isinf(dist).all() and np.isinf(length).all() and (via == -1).all()
        and not done.any() and not is_goal.any() and (pos == -1).all()
    )  # fmt: skip


@FAST
@given(
    st.lists(st.floats(0.0, 1e6, allow_nan=False), min_size=1, max_size=120),
    st.lists(st.tuples(st.integers(0, 119), st.floats(0.0, 1.0)), max_size=60),
)
def test_the_indexed_heap_pops_in_key_order_and_tracks_every_position(keys, decreases):
    """Insert every node (``_sift_up`` from the end), lower some keys in place (decrease-key:
    ``_sift_up`` from the node's slot), then pop all: the keys come out sorted, and after every
    operation ``pos`` is the inverse of the heap array (−1 for popped nodes) and each slot's
    key is its node's."""
    n = len(keys)
    key = np.array(keys, np.float64)
    heap, hkey = np.empty(n, np.int64), np.empty(n)
    pos = np.full(n, -1, np.int64)

    def consistent(size):
        return all(pos[heap[i]] == i and hkey[i] == key[heap[i]] for i in range(size))

    for size, node in enumerate(range(n), start=1):
        heap[size - 1], hkey[size - 1] = node, key[node]
        _sift_up(heap, hkey, pos, size - 1)
        assert consistent(size)
    for node, share in decreases:
        node %= n
        key[node] *= share
        hkey[pos[node]] = key[node]
        _sift_up(heap, hkey, pos, pos[node])
        assert consistent(n)
    popped, size = [], n
    while size:
        node, size = _pop(heap, hkey, pos, size)
        popped.append(int(node))
        assert pos[node] == -1 and consistent(size)
    assert sorted(popped) == list(range(n))
    assert [key[p] for p in popped] == sorted(key.tolist())


@FAST
@given(st.integers(0, 2**32 - 1))
def test_can_reach_is_true_exactly_for_the_cells_the_plain_graph_reaches(seed):
    rng = np.random.default_rng(seed)
    cost = random_costmap(rng)
    rows, cols = cost.shape
    width = cols + 2
    start = (int(rng.integers(rows)), int(rng.integers(cols)))
    start_flat = start[0] * cols + start[1]
    reached = np.zeros(rows * cols, bool)
    reached[breadth_first_order(grid_graph(cost, start), start_flat, return_predecessors=False)] = 1
    padded = padded_flat(cost)
    seen = np.zeros(padded.size, np.bool_)
    queue = np.empty(padded.size, np.int64)
    s = (start[0] + 1) * width + start[1] + 1
    for r in range(rows):
        for c in range(cols):
            goal = (r + 1) * width + c + 1
            assert _can_reach(padded, width, s, goal, seen, queue) == reached[r * cols + c]
            assert not seen.any()  # left as it was found


def search_with(kernel: str, cost, start_flat: int, goals: np.ndarray):
    """(dist, length, via) over the padded grid of one ``kernel`` search to ``goals``, in a
    fresh workspace, and whether the workspace is clean again after ``_clean``."""
    workspace = SearchWorkspace(cost.shape)
    padded, dist, length, via, done, is_goal, entry_cell, entry_next, *heap = workspace.arrays
    cols = cost.shape[1]
    width, offsets, remaining, s, least, largest = _grid(
        cost, start_flat, goals, padded, dist, length, is_goal
    )
    if kernel == "bucket":
        args = (least, largest, padded, dist, length, via, done, is_goal, entry_cell, entry_next)
        touched = _bucket_search(offsets, remaining, s, *args)
    else:
        args = (padded, dist, length, via, done, is_goal, entry_cell, *heap)
        touched = _heap_search(cols, width, offsets, remaining, s, -1, 0.0, *args)
    found = dist.copy(), length.copy(), via.copy()
    _clean(entry_cell, touched, goals, cols, dist, length, via, done, is_goal)
    return found, is_clean(workspace)


@FAST
@given(st.integers(0, 2**32 - 1), st.sampled_from([1.0, 4.0, 64.0]))
def test_the_bucket_search_and_the_heap_search_settle_the_same_costs(seed, spread):
    """Over every cell as a goal, Dial's buckets and the binary heap give the same cost and
    length to every cell (the moves may differ between equal-cost paths), and each leaves its
    workspace clean."""
    rng = np.random.default_rng(seed)
    cost = random_costmap(rng, spread=spread)
    rows, cols = cost.shape
    if not np.isfinite(cost).any():
        cost[0, 0] = 1.0
    start_flat = int(rng.integers(rows * cols))
    goals = np.arange(rows * cols, dtype=np.int64)
    (b_dist, b_length, _), b_clean = search_with("bucket", cost, start_flat, goals)
    (h_dist, h_length, _), h_clean = search_with("heap", cost, start_flat, goals)
    assert b_clean and h_clean
    np.testing.assert_allclose(b_dist, h_dist, rtol=1e-12)
    reached = np.isfinite(h_dist)
    np.testing.assert_array_equal(np.isfinite(b_dist), reached)
    # equal-cost paths may differ in length only where costs tie; with random real costs
    # they do not
    np.testing.assert_allclose(b_length[reached], h_length[reached], rtol=1e-12)


@FAST
@given(st.integers(0, 2**32 - 1), st.sampled_from(["bucket", "heap"]))
def test_goals_on_impassable_cells_change_nothing_the_search_settles(seed, kernel):
    """Adding goals on impassable cells (never settled: no move enters one) leaves every
    array of the search as it is without them, cell for cell, moves included: the same cells
    settled in the same order, and no flood of the map waiting for them. A goal on the
    start is settled even where the start is impassable."""
    rng = np.random.default_rng(seed)
    cost = random_costmap(rng)
    rows, cols = cost.shape
    start_flat = int(rng.integers(rows * cols))
    cells = np.arange(rows * cols, dtype=np.int64)
    passable = cells[np.isfinite(cost.ravel())]
    goals = rng.choice(passable, size=min(len(passable), int(rng.integers(0, 5))), replace=False)
    blocked = cells[~np.isfinite(cost.ravel()) & (cells != start_flat)]
    extra = np.concatenate([goals, rng.permutation(blocked)]).astype(np.int64)
    without, clean = search_with(kernel, cost, start_flat, goals.astype(np.int64))
    with_blocked, clean_too = search_with(kernel, cost, start_flat, extra)
    assert clean and clean_too
    for got, want in zip(with_blocked, without, strict=True):
        np.testing.assert_array_equal(got, want)
    cost.ravel()[start_flat] = np.inf
    (dist, _, _), _ = search_with(kernel, cost, start_flat, np.array([start_flat], np.int64))
    s = (start_flat // cols + 1) * (cols + 2) + start_flat % cols + 1
    assert dist[s] == 0.0


@FAST
@given(st.integers(0, 2**32 - 1))
def test_moves_path_reads_back_the_path_of_the_parents(seed):
    """The path :func:`moves_path` follows from the padded moves is the one
    :func:`trace_path` follows from the unpadded parents of the same search."""
    rng = np.random.default_rng(seed)
    cost = random_costmap(rng)
    rows, cols = cost.shape
    start = (int(rng.integers(rows)), int(rng.integers(cols)))
    start_flat = start[0] * cols + start[1]
    goals = np.argwhere(np.ones_like(cost, bool)).astype(np.int64)
    dist, _, parent = dijkstra(cost, start, goals)
    flat_goals = np.arange(rows * cols, dtype=np.int64)
    *_, moves = shortest(cost, start_flat, flat_goals, -1, *SearchWorkspace(cost.shape).arrays,
                         False)  # fmt: skip
    for goal in np.flatnonzero(np.isfinite(dist)):
        np.testing.assert_array_equal(
            moves_path(moves, goal, start_flat, cols), trace_path(parent, int(goal), cols)
        )
