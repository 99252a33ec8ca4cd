"""Rays walked backwards (docs/simulation.md, "Coverage"): whether a ray from some robot cell
reaches a cell, asked of the cell itself. The :class:`ArrivalTrie` merges every ray of a
:class:`RayTrie` (the names not defined here are :mod:`beexp.sim.perception.rays`'), walked
back from the cell it reaches to its robot cell, into one tree; :func:`seen_from_reachable`
walks it from a cell over the free cells, skipping where no ray can end on a reachable cell
(:func:`ray_steps` counts how far that is). :mod:`beexp.sim.maps.observable` asks it of the
cells the forward traces leave unseen: a hidden cell is settled by the few rays that could
reach it, where a forward trace needs every origin in range.

Flat indices are into a :func:`padded_grid`, as in :func:`visible_union`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from beexp.sim.perception.rays import (
    RayTrie,
    box_count,
    preordered,
    step_offsets,
    subtree_boxes,
)


@dataclass(frozen=True)
class ArrivalTrie:
    """Every ray of a :class:`RayTrie` walked backwards, from the cell it reaches to the robot
    cell it starts from, merged into one tree rooted at the reached cell and kept in
    depth-first preorder (as :class:`SubtreeTrie`). A pass over it from a cell finds whether
    any robot cell's ray reaches that cell (:func:`seen_from_reachable`): the question
    :mod:`beexp.sim.maps.observable` asks of the cells that the forward traces leave unseen.

    Every trie node but the origin ends one ray: walked back from that node, the ray's cells
    are its ancestors' offsets minus its own, and its last node (``origin``) is where the robot
    stands. A ray of Bresenham cells makes one step to one of the 8 neighbours per node, so a
    node's ``depth`` is the number of steps from the reached cell.

    Attributes:
        d_row, d_col: (n,) int64, each node's offset from the reached cell; node 0 is it.
        parent: (n,) int64, parent node (``-1`` for node 0).
        end: (n,) int64, one past the last descendant of each node.
        origin: (n,) bool, the node is a ray's robot cell.
        slack: (n,) int64, the most steps from the node to an ``origin`` node below it (the
            node itself included), ``-1`` where there is none.
        origin_box: (n, 4) int64, the bounding box of the ``origin`` nodes below each node
            (the node itself included) as in :meth:`SubtreeTrie.boxes`; ``(0, -1, 0, -1)``, an
            empty box, where there is none.
    """

    d_row: np.ndarray
    d_col: np.ndarray
    parent: np.ndarray
    end: np.ndarray
    origin: np.ndarray
    slack: np.ndarray
    origin_box: np.ndarray

    @classmethod
    def of(cls, trie: RayTrie) -> ArrivalTrie:
        d_row, d_col, parent, origin = _arrivals(trie.d_row, trie.d_col, trie.parent)
        order, end, parent = preordered(parent)
        origin, d_row, d_col = origin[order], d_row[order], d_col[order]
        return cls(d_row, d_col, parent, end, origin, _slack(parent, origin),
                   subtree_boxes(d_row, d_col, parent, origin))  # fmt: skip

    def flat_offsets(self, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`SubtreeTrie.flat_offsets`: a step's two side cells are the same whichever
        way the ray is walked."""
        return step_offsets(self.d_row, self.d_col, self.parent, width)


@numba.njit(cache=True, nogil=True)
def _arrivals(d_row, d_col, parent):
    """(d_row, d_col, parent, origin) of the :class:`ArrivalTrie` of a trie's arrays, parents
    first: each node's ray back to the origin inserted step by step into a tree whose nodes
    have at most 9 children, one per step (a ray's step is to one of the 8 neighbours)."""
    n = parent.shape[0]
    capacity = 16 * n  # about the nodes of a 360° scan's trie; grown where it is not enough
    child = np.full((capacity, 9), -1, np.int32)
    out_row, out_col = np.zeros(capacity, np.int64), np.zeros(capacity, np.int64)
    out_parent, origin = np.full(capacity, -1, np.int64), np.zeros(capacity, np.bool_)
    count = 1
    for i in range(1, n):
        node, b, a = 0, i, parent[i]
        while True:  # the step from ray node b back to its parent a
            step = (d_row[a] - d_row[b] + 1) * 3 + d_col[a] - d_col[b] + 1
            if child[node, step] >= 0:
                node = child[node, step]
            else:
                if count == capacity:  # grow every array twofold
                    capacity *= 2
                    child = _grown(child, capacity, -1)
                    out_row, out_col = _grown(out_row, capacity, 0), _grown(out_col, capacity, 0)
                    out_parent = _grown(out_parent, capacity, -1)
                    origin = _grown(origin, capacity, False)
                child[node, step] = count
                out_row[count] = d_row[a] - d_row[i]
                out_col[count] = d_col[a] - d_col[i]
                out_parent[count] = node
                node = count
                count += 1
            if a == 0:
                break
            b, a = a, parent[a]
        origin[node] = True
    return out_row[:count], out_col[:count], out_parent[:count], origin[:count]


@numba.njit(cache=True, nogil=True)
def _grown(array, capacity, fill):
    out = np.full((capacity,) + array.shape[1:], fill, array.dtype)
    out[: array.shape[0]] = array
    return out


@numba.njit(cache=True, nogil=True)
def _slack(parent, origin):
    """:attr:`ArrivalTrie.slack` of a parents-first tree: the deepest origin below each node,
    less the node's depth."""
    n = parent.shape[0]
    depth = np.zeros(n, np.int64)
    for i in range(1, n):
        depth[i] = depth[parent[i]] + 1
    deepest = np.where(origin, depth, -1)
    for i in range(n - 1, 0, -1):
        if deepest[i] > deepest[parent[i]]:
            deepest[parent[i]] = deepest[i]
    return np.where(deepest >= 0, deepest - depth, -1)


@numba.njit(cache=True, nogil=True)
def ray_steps(grid, width, seeds, cap):
    """(grid.size,) int64: the fewest ray steps from each cell of a :func:`padded_grid` to a
    ``seeds`` cell, ``cap + 1`` where it is more than ``cap`` (or none). A step is a ray's: to
    one of the 8 neighbours, a free one, not a diagonal between two occupied cells touching at
    a corner (:func:`trace_visible`); every cell of a ray but its last is free, and its steps
    can be walked either way, so a ray from a seed to a cell is at least this long."""
    steps = np.full(grid.shape[0], cap + 1, np.int64)
    queue = np.empty(grid.shape[0], np.int64)
    tail = 0
    for s in seeds:
        steps[s] = 0
        queue[tail] = s
        tail += 1
    head = 0
    while head < tail:  # breadth first: each cell is queued once, at its final count
        cell = queue[head]
        head += 1
        if steps[cell] >= cap:
            continue
        for d_row in (-1, 0, 1):
            for d_col in (-1, 0, 1):
                near = cell + d_row * width + d_col
                if grid[near] != 0 or steps[near] <= steps[cell] + 1:
                    continue
                if d_row != 0 and d_col != 0:
                    if grid[cell + d_row * width] == 1 and grid[cell + d_col] == 1:
                        continue
                steps[near] = steps[cell] + 1
                queue[tail] = near
                tail += 1
    return steps


@numba.njit(cache=True, nogil=True)
def seen_from_reachable(grid, width, targets, offset, side_a, side_b, diagonal, end, origin,
                        slack, box, check, steps, robots, out):  # fmt: skip
    """Whether a ray from some reachable cell reaches each of ``targets``, by the rule of
    :func:`trace_visible` (``include_blocker``), walked back over an :class:`ArrivalTrie`.

    From a target, a node passes where its cell is free and its step is not a sealed
    diagonal; a ray's last node must stand on a reachable cell. A subtree is skipped where
    its node does not pass, or where no ray below it can end on a reachable cell: its cell is
    more ray steps from every reachable cell (``steps``) than the rays below it still make
    (``slack``), or, at a node where ``check``, the box of its ``origin`` nodes holds no
    reachable cell. A target is seen as soon as a passing ``origin`` node stands on a
    reachable cell.

    Args:
        grid: flat padded grid (:func:`padded_grid`, margin beyond the trie's reach).
        width: the padded grid's columns.
        targets: (m,) int64 flat indices of the cells asked about in ``grid``.
        offset, side_a, side_b, diagonal: :meth:`ArrivalTrie.flat_offsets` of ``width``.
        end, origin, slack: the :class:`ArrivalTrie` arrays; ``box`` its ``origin_box``.
        check: (n,) bool, the nodes where a box is tested.
        steps: (grid.size,) int64, :func:`ray_steps` from the reachable cells, capped at the
            trie's depth or more (0 exactly at the reachable cells).
        robots: (rows + 1, cols + 1) int64 summed-area table of the padded grid's reachable
            cells (as ``unseen`` of :func:`visible_union`).
        out: (m,) bool, set to the answers.
    """
    n = offset.shape[0]
    for k in range(targets.shape[0]):
        base = targets[k]
        row0 = base // width
        col0 = base - row0 * width
        found = False
        i = 1
        while i < n:
            cell = base + offset[i]
            if grid[cell] != 0 or steps[cell] > slack[i]:
                i = end[i]
                continue
            if check[i] and box_count(robots, row0, col0, box[i]) == 0:
                i = end[i]
                continue
            if diagonal[i] and grid[base + side_a[i]] == 1 and grid[base + side_b[i]] == 1:
                i = end[i]
                continue
            if origin[i] and steps[cell] == 0:
                found = True
                break
            i += 1
        out[k] = found
