"""Rays walked backwards (docs/simulation.md, "Coverage"): whether a ray from some robot cell
reaches a cell, asked of the cell itself. The :class:`ArrivalTrie` merges every ray of a
:class:`RayTrie` (the names not defined here are :mod:`beexp.sim.perception.rays`'), walked
back from the cell it reaches to its robot cell, into one tree; :func:`seen_from_reachable`
walks it from a cell over the free cells, skipping where no ray can end on a reachable cell
(:func:`ray_steps` counts how far that is) and where a ray would pass a cell already known to
be seen from none. :mod:`beexp.sim.maps.observable` asks it of the cells the forward traces
leave unseen: a hidden cell is settled by the few rays that could reach it, where a forward
trace needs every origin in range.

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

UNKNOWN = -1  # a cell of seen_from_reachable's ``witness`` not yet settled
SEEN_FROM_NONE = -2  # one that no reachable cell sees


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
        reach: the largest ``|d_row|`` or ``|d_col|``.
        origin_start, origin_nodes: the ``origin`` nodes by their offset, the robot cell's
            from the reached cell: those of ``(d_row, d_col)`` are ``origin_nodes[
            origin_start[k]:origin_start[k + 1]]`` with ``k = (d_row + reach) * (2 reach + 1)
            + d_col + reach`` (:func:`offset_key`), several where rays of several beams join
            the same two cells.
    """

    d_row: np.ndarray
    d_col: np.ndarray
    parent: np.ndarray
    end: np.ndarray
    origin: np.ndarray
    slack: np.ndarray
    origin_box: np.ndarray
    reach: int
    origin_start: np.ndarray
    origin_nodes: np.ndarray

    @classmethod
    def of(cls, trie: RayTrie) -> ArrivalTrie:
        d_row, d_col, parent, origin = _arrivals(trie.d_row, trie.d_col, trie.parent)
        order, end, parent = preordered(parent)
        origin, d_row, d_col = origin[order], d_row[order], d_col[order]
        reach = int(max(np.abs(d_row).max(), np.abs(d_col).max()))
        nodes = np.flatnonzero(origin)
        keys = offset_key(d_row[nodes], d_col[nodes], reach)
        by_key = np.argsort(keys, kind="stable")
        start = np.zeros((2 * reach + 1) ** 2 + 1, np.int64)
        start[1:] = np.cumsum(np.bincount(keys, minlength=(2 * reach + 1) ** 2))
        return cls(d_row, d_col, parent, end, origin, _slack(parent, origin),
                   subtree_boxes(d_row, d_col, parent, origin), reach, start,
                   nodes[by_key].astype(np.int64))  # fmt: skip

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


@numba.njit(cache=True, nogil=True, inline="always")
def offset_key(d_row, d_col, reach):
    """The index of an offset of at most ``reach`` cells in ``(2 reach + 1)²`` slots, row-major
    (:attr:`ArrivalTrie.origin_start`)."""
    return (d_row + reach) * (2 * reach + 1) + d_col + reach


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


@numba.njit(cache=True, nogil=True, inline="always")
def _passes(grid, base, node, offset, side_a, side_b, diagonal, parent):
    """Whether the ray of arrival-trie ``node`` reaches the cell ``base``, by the rule of
    :func:`seen_from_reachable`: the node and each node above it, up to the root, passes."""
    while node > 0:
        if grid[base + offset[node]] != 0:
            return False
        if diagonal[node] and grid[base + side_a[node]] == 1 and grid[base + side_b[node]] == 1:
            return False
        node = parent[node]
    return True


@numba.njit(cache=True, nogil=True)
def seen_from_reachable(grid, width, targets, offset, side_a, side_b, diagonal, parent, end,
                        origin, slack, box, check, reach, origin_start, origin_nodes, steps,
                        robots, witness):  # fmt: skip
    """Whether a ray from some reachable cell reaches each of ``targets``, by the rule of
    :func:`trace_visible` (``include_blocker``), walked back over an :class:`ArrivalTrie`;
    the answer goes to ``witness``: a reachable cell whose ray reaches the target, or
    :data:`SEEN_FROM_NONE`.

    From a target, a node passes where its cell is free and its step is not a sealed
    diagonal; a ray's last node must stand on a reachable cell. A target is seen as soon as
    a passing ``origin`` node stands on a reachable cell. Before the walk, the witnesses of
    the target's 8 neighbours are tried, each along the rays that join it to the target
    (:attr:`ArrivalTrie.origin_nodes`): a neighbour is mostly seen from where the target is.
    The walk skips a subtree where its node does not pass, or where no ray below it can
    end on a reachable cell: its cell is more ray steps from every reachable cell
    (``steps``) than the rays below it still make (``slack``), or, at a node where ``check``,
    the box of its ``origin`` nodes holds no reachable cell, or its cell is seen from none
    (``witness``): the part of a ray up to any of its cells is a ray of the trie too, so a
    ray that reached the target through that cell would reach the cell. The answers are the
    same in any order of the targets; a target settled before the cells behind it (fewer
    ``steps`` first) prunes their walks.

    Args:
        grid: flat padded grid (:func:`padded_grid`, margin beyond the trie's reach).
        width: the padded grid's columns.
        targets: (m,) int64 flat indices of the cells asked about in ``grid``.
        offset, side_a, side_b, diagonal: :meth:`ArrivalTrie.flat_offsets` of ``width``.
        parent, end, origin, slack, reach, origin_start, origin_nodes: the
            :class:`ArrivalTrie`'s; ``box`` its ``origin_box``.
        check: (n,) bool, the nodes where a box is tested.
        steps: (grid.size,) int64, :func:`ray_steps` from the reachable cells, capped at the
            trie's depth or more (0 exactly at the reachable cells).
        robots: (rows + 1, cols + 1) integer summed-area table of the padded grid's reachable
            cells (as ``unseen`` of :func:`visible_union`).
        witness: (grid.size,) int64, what is known of each cell: a reachable cell that sees
            it, :data:`SEEN_FROM_NONE`, or :data:`UNKNOWN`; the targets' are set.
    """
    for k in range(targets.shape[0]):
        witness[targets[k]] = _witness_of(grid, width, targets[k], offset, side_a, side_b,
                                          diagonal, parent, end, origin, slack, box, check,
                                          reach, origin_start, origin_nodes, steps, robots,
                                          witness)  # fmt: skip


@numba.njit(cache=True, nogil=True)
def _witness_of(grid, width, base, offset, side_a, side_b, diagonal, parent, end, origin, slack,
                box, check, reach, origin_start, origin_nodes, steps, robots, witness):  # fmt: skip
    """A reachable cell whose ray reaches ``base``, or :data:`SEEN_FROM_NONE`: the neighbours'
    witnesses tried, then the walk (:func:`seen_from_reachable`)."""
    row0 = base // width
    col0 = base - row0 * width
    for near in (base - width - 1, base - width, base - width + 1, base - 1, base + 1,
                 base + width - 1, base + width, base + width + 1):  # fmt: skip
        robot = witness[near]
        if robot < 0:
            continue
        d_row = robot // width - row0
        d_col = robot - (robot // width) * width - col0
        if abs(d_row) > reach or abs(d_col) > reach:
            continue
        key = offset_key(d_row, d_col, reach)
        for j in range(origin_start[key], origin_start[key + 1]):
            if _passes(grid, base, origin_nodes[j], offset, side_a, side_b, diagonal, parent):
                return robot
    i, n = 1, offset.shape[0]
    while i < n:
        cell = base + offset[i]
        if grid[cell] != 0 or steps[cell] > slack[i] or witness[cell] == SEEN_FROM_NONE:
            i = end[i]
            continue
        if check[i] and box_count(robots, row0, col0, box[i]) == 0:
            i = end[i]
            continue
        if diagonal[i] and grid[base + side_a[i]] == 1 and grid[base + side_b[i]] == 1:
            i = end[i]
            continue
        if origin[i] and steps[cell] == 0:
            return cell
        i += 1
    return SEEN_FROM_NONE
