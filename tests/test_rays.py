"""Tests of beexp.sim.perception.rays: Bresenham rays, the ray trie
and its subtree order, and ray casting (``trace_visible``, ``visible_union``), each kernel
checked against its plain twin on seeded random grids and against closed forms (empty grid,
straight and diagonal walls, sealed and open corners).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.errors import BeexpError
from beexp.sim.perception.rays import (
    SubtreeTrie,
    bresenham,
    build_ray_trie,
    padded_grid,
    trace_visible,
    trace_visible_plain,
    visible_union,
)
from beexp.sim.perception.sensing import Lidar, SensorModel
from support.tries import root_path

FAST = settings(max_examples=60, deadline=None, database=None)


# ----------------------------------------------------------------------------- helpers


def kernel_visible(blocked, row, col, trie, include_blocker):
    """Run :func:`trace_visible` once with fresh scratch; returns the list of flat cells."""
    stamp = np.zeros(blocked.size, np.int64)
    out = np.empty(len(trie.d_row), np.int64)
    n = trace_visible(
        blocked, row, col, trie.d_row, trie.d_col, trie.parent, include_blocker, stamp, 1, out
    )
    return out[:n].tolist()


def random_grid(rng, max_side=24):
    rows, cols = (int(x) for x in rng.integers(1, max_side, 2))
    blocked = rng.random((rows, cols)) < rng.uniform(0.0, 0.6)
    return blocked


# ----------------------------------------------------------------------------- bresenham


@FAST
@given(st.integers(-40, 40), st.integers(-40, 40))
def test_bresenham_matches_the_line_definition(d_row, d_col):
    cells = bresenham(d_row, d_col)
    n = max(abs(d_row), abs(d_col))
    # Ends included, one cell per step along the major axis.
    assert cells[0] == (0, 0)
    assert cells[-1] == (d_row, d_col)
    assert len(cells) == n + 1
    assert len(set(cells)) == len(cells)
    for (r0, c0), (r1, c1) in zip(cells, cells[1:], strict=False):
        assert max(abs(r1 - r0), abs(c1 - c0)) == 1  # consecutive cells are 8-neighbours
        # Both coordinates move monotonically toward the end.
        assert (r1 - r0) * d_row >= 0 and (c1 - c0) * d_col >= 0
    # Every cell lies within half a cell of the ideal line along the minor axis.
    for r, c in cells:
        if abs(d_col) >= abs(d_row):
            assert abs(r - c * d_row / d_col if d_col else r) <= 0.5 + 1e-12
        else:
            assert abs(c - r * d_col / d_row) <= 0.5 + 1e-12


@FAST
@given(st.integers(-30, 30), st.integers(-30, 30))
def test_bresenham_count_is_symmetric(d_row, d_col):
    expected = max(abs(d_row), abs(d_col)) + 1
    for a, b in [
        (d_row, d_col),
        (-d_row, d_col),
        (d_row, -d_col),
        (-d_row, -d_col),
        (d_col, d_row),
    ]:
        assert len(bresenham(a, b)) == expected


def test_bresenham_small_cases():
    assert bresenham(0, 0) == [(0, 0)]
    assert bresenham(0, 3) == [(0, 0), (0, 1), (0, 2), (0, 3)]
    assert bresenham(-2, 0) == [(0, 0), (-1, 0), (-2, 0)]
    assert bresenham(3, 3) == [(0, 0), (1, 1), (2, 2), (3, 3)]
    assert bresenham(-2, 2) == [(0, 0), (-1, 1), (-2, 2)]


# ----------------------------------------------------------------------------- ray trie


@FAST
@given(st.integers(1, 400), st.floats(0.3, 25.0))
def test_ray_trie_properties(n_beams, range_cells):
    trie = build_ray_trie(n_beams, range_cells)
    n = len(trie.d_row)
    assert trie.parent[0] == -1 and trie.d_row[0] == 0 and trie.d_col[0] == 0
    assert np.all(trie.parent[1:] >= 0)
    assert np.all(trie.parent[1:] < np.arange(1, n))  # parents before children
    step = np.maximum(
        np.abs(trie.d_row[1:] - trie.d_row[trie.parent[1:]]),
        np.abs(trie.d_col[1:] - trie.d_col[trie.parent[1:]]),
    )
    assert np.all(step == 1)  # every edge is one 8-neighbour step

    beams = trie.beams
    assert len(beams) == n_beams
    # Index the trie by (parent, offset) and walk every beam from the root.
    child = {}
    for i in range(1, n):
        key = (int(trie.parent[i]), int(trie.d_row[i]), int(trie.d_col[i]))
        assert key not in child, "two children of one node share an offset"
        child[key] = i
    for beam in beams:
        node = 0
        for r, c in beam[1:]:
            node = child[(node, r, c)]
        assert root_path(trie, node) == beam
    # Every node is a prefix of some beam: the node count is the number of distinct prefixes.
    prefixes = {tuple(beam[:k]) for beam in beams for k in range(1, len(beam) + 1)}
    assert n == len(prefixes)
    total = sum(len(b) for b in beams)
    if n_beams >= 2:
        assert n < total
    else:
        assert n == total


def test_ray_trie_rejects_bad_arguments():
    for n_beams in (0, -3):
        with pytest.raises(BeexpError) as err:
            build_ray_trie(n_beams, 5.0)
        assert "\n" not in str(err.value) and str(n_beams) in str(err.value)
    with pytest.raises(BeexpError):
        build_ray_trie(8, 0.0)
    with pytest.raises(BeexpError):
        Lidar(0, 5.0, SensorModel(), 100)


# ----------------------------------------------------------------------------- ray casting


def test_trace_visible_matches_the_plain_twin_on_random_grids():
    rng = np.random.default_rng(20240601)
    for _ in range(150):
        trie = build_ray_trie(int(rng.integers(1, 90)), float(rng.uniform(0.3, 14.0)))
        blocked = random_grid(rng)
        rows, cols = blocked.shape
        row, col = int(rng.integers(-2, rows + 2)), int(rng.integers(-2, cols + 2))
        for include_blocker in (True, False):
            got = kernel_visible(blocked, row, col, trie, include_blocker)
            assert len(got) == len(set(got)), "kernel reported a cell twice"
            assert set(got) == trace_visible_plain(blocked, row, col, trie, include_blocker)


def test_trace_visible_stamp_token_semantics():
    rng = np.random.default_rng(7)
    blocked = rng.random((20, 30)) < 0.2
    trie = build_ray_trie(72, 9.0)
    stamp = np.zeros(blocked.size, np.int64)
    out = np.empty(len(trie.d_row), np.int64)
    args = (blocked, 10, 15, trie.d_row, trie.d_col, trie.parent, True, stamp)
    n1 = trace_visible(*args, 1, out)
    first = set(out[:n1].tolist())
    assert n1 > 0
    # Same token again: every cell is already stamped, nothing is reported.
    assert trace_visible(*args, 1, out) == 0
    # A new token sees the same set again.
    n3 = trace_visible(*args, 2, out)
    assert set(out[:n3].tolist()) == first


def test_empty_grid_sees_every_beam_cell_clipped_to_the_grid():
    rng = np.random.default_rng(3)
    for _ in range(40):
        rows, cols = (int(x) for x in rng.integers(1, 30, 2))
        trie = build_ray_trie(int(rng.integers(1, 120)), float(rng.uniform(0.5, 20.0)))
        row, col = int(rng.integers(rows)), int(rng.integers(cols))
        expected = {
            (row + r) * cols + (col + c)
            for beam in trie.beams
            for r, c in beam
            if 0 <= row + r < rows and 0 <= col + c < cols
        }
        blocked = np.zeros((rows, cols), bool)
        for include_blocker in (True, False):
            assert set(kernel_visible(blocked, row, col, trie, include_blocker)) == expected


@FAST
@given(st.integers(1, 200), st.floats(1.0, 20.0), st.integers(3, 20), st.integers(0, 2**32 - 1))
def test_nothing_behind_a_full_straight_wall_is_visible(n_beams, range_cells, wall, seed):
    rng = np.random.default_rng(seed)
    rows, cols = 25, 25
    blocked = rng.random((rows, cols)) < 0.05
    blocked[:, wall] = True
    row, col = int(rng.integers(rows)), int(rng.integers(wall))
    trie = build_ray_trie(n_beams, range_cells)
    for include_blocker in (True, False):
        cells = kernel_visible(blocked, row, col, trie, include_blocker)
        seen_cols = [j % cols for j in cells]
        assert all(c <= wall for c in seen_cols)
        if not include_blocker:
            assert all(c < wall for c in seen_cols)
    # Transposed: a full row wall, origin above it.
    blocked_t = np.ascontiguousarray(blocked.T)
    cells = kernel_visible(blocked_t, col, row, trie, True)
    assert all(j // cols <= wall for j in cells)


@FAST
@given(st.integers(1, 200), st.floats(1.0, 25.0), st.integers(6, 30), st.integers(0, 2**32 - 1))
def test_sealed_diagonal_wall_blocks_every_beam(n_beams, range_cells, s, seed):
    """Cells on r + c = s touch only at corners; no beam may slip between them."""
    rng = np.random.default_rng(seed)
    rows = cols = 20
    r, c = np.indices((rows, cols))
    blocked = r + c == s
    origins = np.argwhere(r + c < s)
    row, col = (int(x) for x in origins[rng.integers(len(origins))])
    trie = build_ray_trie(n_beams, range_cells)
    for include_blocker in (True, False):
        cells = kernel_visible(blocked, row, col, trie, include_blocker)
        sums = [j // cols + j % cols for j in cells]
        assert all(x <= s for x in sums)
        if not include_blocker:
            assert all(x < s for x in sums)


def test_sealed_corner_and_open_corner():
    trie = build_ray_trie(8, 4.0)  # beams at multiples of 45°, one along (+1, +1)
    assert [(1, 1), (2, 2), (3, 3)] == trie.beams[7][1:]
    blocked = np.zeros((10, 10), bool)
    blocked[5, 6] = blocked[6, 5] = True  # two cells touching at the (+1, +1) corner
    seen = set(kernel_visible(blocked, 5, 5, trie, True))
    assert 6 * 10 + 6 not in seen and 7 * 10 + 7 not in seen
    blocked[6, 5] = False  # one side open: the diagonal passes
    seen = set(kernel_visible(blocked, 5, 5, trie, True))
    assert {6 * 10 + 6, 7 * 10 + 7, 8 * 10 + 8} <= seen


def test_single_obstacle_hit_reported_only_with_include_blocker():
    trie = build_ray_trie(4, 6.0)  # beams right, up, left, down
    blocked = np.zeros((11, 11), bool)
    blocked[5, 8] = True
    with_hit = set(kernel_visible(blocked, 5, 5, trie, True))
    without = set(kernel_visible(blocked, 5, 5, trie, False))
    assert with_hit - without == {5 * 11 + 8}
    assert {5 * 11 + 6, 5 * 11 + 7} <= without
    assert not {5 * 11 + 9, 5 * 11 + 10} & with_hit


def test_the_subtree_order_keeps_every_ray_and_makes_subtrees_contiguous():
    trie = build_ray_trie(90, 7.0)
    t = SubtreeTrie.of(trie)

    def paths(d_row, d_col, parent):  # each node as its ray from the origin
        out = []
        for i in range(len(parent)):
            path, node = [], i
            while node >= 0:
                path.append((int(d_row[node]), int(d_col[node])))
                node = parent[node]
            out.append(tuple(path))
        return sorted(out)

    assert paths(t.d_row, t.d_col, t.parent) == paths(trie.d_row, trie.d_col, trie.parent)
    for i in range(len(t.parent)):
        inside = np.arange(i + 1, t.end[i])
        assert np.all(t.parent[inside] >= i) and t.parent[i] < i  # parents first
        below = {i}  # the nodes in [i, end) are exactly i's descendants
        for j in range(i + 1, len(t.parent)):
            if t.parent[j] in below:
                below.add(j)
        assert below == set(range(i, int(t.end[i])))


@FAST
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.4), st.integers(8, 120), st.floats(1.5, 9.0))
def test_visible_union_is_the_union_over_poses(seed, density, n_beams, range_cells):
    """With every cell wanted and none seen yet, the kernel marks every visible cell."""
    rng = np.random.default_rng(seed)
    occupied = rng.random((30, 30)) < density
    trie = build_ray_trie(n_beams, range_cells)
    t = SubtreeTrie.of(trie)
    poses = rng.integers(0, 30, (12, 2)).astype(np.int64)
    margin = t.reach + 1
    grid = padded_grid(occupied, margin)
    height, width = grid.shape
    origins = ((poses[:, 0] + margin) * width + poses[:, 1] + margin).astype(np.int64)
    unseen = np.zeros((height + 1, width + 1), np.int64)
    unseen[1:, 1:] = np.ones(grid.shape, np.int64).cumsum(axis=0).cumsum(axis=1)
    check = np.ones(len(t.end), np.bool_)
    seen = np.zeros(grid.size, np.bool_)
    visible_union(grid.reshape(-1), width, origins, *t.flat_offsets(width), t.end, t.boxes(),
                  check, unseen, seen)  # fmt: skip
    inside = seen.reshape(grid.shape)[margin:-margin, margin:-margin]
    expected = set()
    for r, c in poses:
        expected |= trace_visible_plain(
            occupied, int(r), int(c), build_ray_trie(n_beams, range_cells), True
        )
    assert set(np.flatnonzero(inside).tolist()) == expected


def test_a_subtree_box_holds_every_descendant():
    t = SubtreeTrie.of(build_ray_trie(90, 7.0))
    box = t.boxes()
    for i in range(len(t.parent)):
        rows, cols = t.d_row[i : t.end[i]], t.d_col[i : t.end[i]]
        assert tuple(box[i]) == (rows.min(), rows.max(), cols.min(), cols.max())
