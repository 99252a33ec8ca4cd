"""Tests of beexp.sim.perception.arrivals: the arrival trie against the rays it walks back,
``ray_steps`` against a plain breadth-first count, and ``seen_from_reachable`` against the
per-beam trace from every robot cell on seeded random grids, its witnesses included."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.sim.perception.arrivals import (
    SEEN_FROM_NONE,
    UNKNOWN,
    ArrivalTrie,
    offset_key,
    ray_steps,
    seen_from_reachable,
)
from beexp.sim.perception.rays import build_ray_trie, padded_grid, trace_visible_plain
from support.tries import root_path

FAST = settings(max_examples=60, deadline=None, database=None)


@pytest.mark.parametrize(("n_beams", "range_cells"), [(1, 3.0), (24, 4.5), (90, 7.0)])
def test_the_arrival_trie_holds_every_ray_walked_back_and_nothing_else(n_beams, range_cells):
    trie = build_ray_trie(n_beams, range_cells)
    a = ArrivalTrie.of(trie)
    rays = set()  # each node's ray, as offsets from the cell it reaches, back to the robot cell
    for node in range(1, len(trie.parent)):
        path = root_path(trie, node)[::-1]
        rays.add(tuple((r - path[0][0], c - path[0][1]) for r, c in path))
    walked, ends = set(), set()
    for node in range(len(a.parent)):
        path = root_path(a, node)
        walked.add(tuple(path))
        if a.origin[node]:
            ends.add(tuple(path))
    assert ends == rays  # the origin nodes end exactly the rays walked back
    assert walked == {ray[:k] for ray in rays for k in range(1, len(ray) + 1)}  # no other node
    depth = np.array([len(root_path(a, i)) - 1 for i in range(len(a.parent))])
    for i in range(len(a.parent)):
        below = np.arange(i, a.end[i])  # the subtree, contiguous (preorder)
        assert np.all(a.parent[below[1:]] >= i) and a.parent[i] < i
        origins = below[a.origin[below]]
        assert a.slack[i] == depth[origins].max() - depth[i]
        rows, cols = a.d_row[origins], a.d_col[origins]
        assert tuple(a.origin_box[i]) == (rows.min(), rows.max(), cols.min(), cols.max())
    assert a.reach == max(np.abs(a.d_row).max(), np.abs(a.d_col).max())
    listed = []  # the origin nodes by offset: each under its own offset, once
    for d_row in range(-a.reach, a.reach + 1):
        for d_col in range(-a.reach, a.reach + 1):
            k = offset_key(d_row, d_col, a.reach)
            nodes = a.origin_nodes[a.origin_start[k] : a.origin_start[k + 1]]
            assert np.all(a.d_row[nodes] == d_row) and np.all(a.d_col[nodes] == d_col)
            listed += nodes.tolist()
    assert sorted(listed) == np.flatnonzero(a.origin).tolist()


def plain_ray_steps(grid, seeds, cap):
    """Breadth first over the padded grid, the step rule of :func:`trace_visible` spelt out."""
    rows, cols = grid.shape
    steps = {int(s): 0 for s in seeds}
    frontier = list(steps)
    while frontier:
        following = []
        for cell in frontier:
            r, c = divmod(cell, cols)
            if steps[cell] >= cap:
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if (dr, dc) == (0, 0) or grid[rr, cc] != 0 or rr * cols + cc in steps:
                        continue
                    if dr and dc and grid[r + dr, c] == 1 and grid[r, c + dc] == 1:
                        continue
                    steps[rr * cols + cc] = steps[cell] + 1
                    following.append(rr * cols + cc)
        frontier = following
    out = np.full(grid.size, cap + 1, np.int64)
    for cell, count in steps.items():
        out[cell] = count
    return out


@FAST
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.5), st.integers(1, 12))
def test_ray_steps_are_the_breadth_first_counts(seed, density, cap):
    rng = np.random.default_rng(seed)
    occupied = rng.random((15, 18)) < density
    grid = padded_grid(occupied, 2)
    free = np.flatnonzero(grid.reshape(-1) == 0)
    seeds = rng.choice(free, min(3, len(free)), replace=False) if len(free) else free
    expected = plain_ray_steps(grid, seeds, cap)
    assert ray_steps(grid.reshape(-1), grid.shape[1], seeds.astype(np.int64), cap).tolist() == (
        expected.tolist()
    )


@FAST
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.45), st.integers(4, 100), st.floats(1.5, 8.0),
       st.sampled_from([1, 16]), st.booleans())  # fmt: skip
def test_seen_from_reachable_is_whether_some_robot_cell_traces_the_cell(
    seed, density, n_beams, range_cells, checked, known
):
    """Every free cell of a random grid asked about in a random order, against the per-beam
    trace from every robot cell: the cells seen, each with a robot cell that sees it. With
    boxes tested at every node and at large subtrees only; with ``known``, the robot cells
    given as their own witnesses and some hidden cells not asked about given as seen from
    none (what :func:`compute_observable` knows before it asks)."""
    rng = np.random.default_rng(seed)
    occupied = rng.random((22, 25)) < density
    robots = ~occupied & (rng.random(occupied.shape) < 0.1)
    trie = build_ray_trie(n_beams, range_cells)
    seen_from = {}
    for r, c in np.argwhere(robots):
        seen_from[int(r) * occupied.shape[1] + int(c)] = trace_visible_plain(
            occupied, int(r), int(c), trie, True
        )
    seen = set().union(*seen_from.values())
    a = ArrivalTrie.of(trie)
    margin = int(max(np.abs(trie.d_row).max(), np.abs(trie.d_col).max())) + 1
    grid = padded_grid(occupied, margin)
    height, width = grid.shape
    inner = np.zeros(grid.shape, np.bool_)
    inner[margin:-margin, margin:-margin] = robots
    origins = np.flatnonzero(inner.reshape(-1))
    steps = ray_steps(grid.reshape(-1), width, origins, margin)
    table = np.zeros((height + 1, width + 1), np.int64)
    table[1:, 1:] = inner.cumsum(axis=0).cumsum(axis=1)

    def padded(r, c):
        return (int(r) + margin) * width + int(c) + margin

    witness = np.full(grid.size, UNKNOWN, np.int64)
    cells = rng.permutation(np.argwhere(~occupied & ~robots))
    if known:
        witness[origins] = origins
        hidden = [(r, c) for r, c in cells if r * occupied.shape[1] + c not in seen]
        given_hidden = hidden[: len(hidden) // 2]
        witness[[padded(r, c) for r, c in given_hidden]] = SEEN_FROM_NONE
        cells = np.array([cell for cell in cells.tolist() if tuple(cell) not in given_hidden])
    cells = cells.reshape(-1, 2)
    targets = np.array([padded(r, c) for r, c in cells], np.int64)
    check = (a.end - np.arange(len(a.end))) >= checked
    seen_from_reachable(grid.reshape(-1), width, targets, *a.flat_offsets(width), a.parent,
                        a.end, a.origin, a.slack, a.origin_box, check, a.reach, a.origin_start,
                        a.origin_nodes, steps, table, witness)  # fmt: skip
    flat = [int(r) * occupied.shape[1] + int(c) for r, c in cells]
    assert [witness[t] >= 0 for t in targets] == [cell in seen for cell in flat]
    assert np.all(witness[targets] != UNKNOWN)
    for target, cell in zip(targets, flat, strict=True):
        if witness[target] >= 0:  # a robot cell that sees it
            row, col = divmod(int(witness[target]), width)
            assert cell in seen_from[(row - margin) * occupied.shape[1] + col - margin]
