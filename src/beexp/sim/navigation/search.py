"""The numba kernels of the 8-connected shortest-path searches of
:mod:`beexp.sim.navigation.planning` (thesis §3.5): an indexed binary heap, the searches over a
padded grid (a heap search with an optional octile A* heuristic, and a bucket search for costs of a
small spread), the exact reachability check and the path read back from the moves.
:mod:`beexp.sim.navigation.planning` is their interface; its docstring states the move costs and the
corner rule they implement.
"""

from __future__ import annotations

import math

import numba
import numpy as np

SQRT2 = math.sqrt(2.0)
MAX_BUCKET_SPREAD = 64.0  # largest/least cell cost up to which dijkstra uses buckets
MOVES = np.array([(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)], np.int64)


@numba.njit(cache=True, nogil=True)
def _sift_up(heap, hkey, pos, i):
    """Move the entry at slot ``i`` of an indexed binary heap up to its place. ``heap[j]`` is
    the node at slot ``j``, ``hkey[j]`` its key (kept beside it, so a comparison reads one
    array) and ``pos[node]`` its slot."""
    node, key = heap[i], hkey[i]
    while i > 0:
        up = (i - 1) >> 1
        if hkey[up] <= key:
            break
        heap[i], hkey[i] = heap[up], hkey[up]
        pos[heap[i]] = i
        i = up
    heap[i], hkey[i] = node, key
    pos[node] = i


@numba.njit(cache=True, nogil=True)
def _pop(heap, hkey, pos, size):
    """Remove and return the node of least key from an indexed binary heap of ``size``."""
    top = heap[0]
    pos[top] = -1
    size -= 1
    if size == 0:
        return top, 0
    node, key = heap[size], hkey[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and hkey[child + 1] < hkey[child]:
            child += 1
        if key <= hkey[child]:
            break
        heap[i], hkey[i] = heap[child], hkey[child]
        pos[heap[i]] = i
        i = child
    heap[i], hkey[i] = node, key
    pos[node] = i
    return top, size


@numba.njit(cache=True, nogil=True)
def _grid(cost, start, goals, padded, dist, length, is_goal):
    """Search state in a clean workspace: ``cost`` padded with an impassable border (no
    bounds checks), the goal mask, the start.

    A goal on an impassable cell (other than the start) is left out of the mask: no move
    enters it, so it is never settled, and waiting for it would flood everything reachable.
    Its results stay ∞ either way, and the search settles the same cells in the same order
    up to its last reachable goal.

    Returns the row width, the 8 neighbour offsets, the number of goals to settle, the
    padded start and the least and largest finite cost ((∞, −∞) when no cell is passable).
    """
    rows, cols = cost.shape
    width = cols + 2
    least, largest = np.inf, -np.inf
    for r in range(rows):
        for c in range(cols):
            value = cost[r, c]
            padded[(r + 1) * width + c + 1] = value
            least = min(least, value)  # branch-free: inf never lowers the least
            largest = max(largest, value if value < np.inf else -np.inf)
    offsets = np.empty(8, np.int64)
    for m in range(8):
        offsets[m] = MOVES[m, 0] * width + MOVES[m, 1]
    s = (start // cols + 1) * width + start % cols + 1
    remaining = 0
    for g in goals:
        gp = (g // cols + 1) * width + g % cols + 1
        if not is_goal[gp] and (padded[gp] < np.inf or gp == s):
            is_goal[gp] = True
            remaining += 1
    dist[s] = 0.0
    length[s] = 0.0
    return width, offsets, remaining, s, least, largest


@numba.njit(cache=True, nogil=True)
def _clean(touched, count, goals, cols, dist, length, via, done, is_goal):
    """Reset the cells a search touched (``touched[:count]``, padded) and its goals."""
    for i in range(count):
        j = touched[i]
        dist[j] = np.inf
        length[j] = np.inf
        via[j] = -1
        done[j] = False
    width = cols + 2
    for g in goals:
        is_goal[(g // cols + 1) * width + g % cols + 1] = False


@numba.njit(cache=True, nogil=True)
def _corner_cut(padded, node, nxt, m, start):
    """Whether diagonal move ``m`` from ``node`` to ``nxt`` cuts an impassable corner.

    Moves out of the start may (see the module docstring).
    """
    if m < 4 or node == start:
        return False
    return padded[nxt - MOVES[m, 1]] == np.inf or padded[node + MOVES[m, 1]] == np.inf


@numba.njit(cache=True, nogil=True)
def _unpad(dist, length, via, rows, cols):
    """The padded search arrays as flat (rows * cols) dist, length and parent arrays of the
    original grid (a cell's parent is the cell its move ``via`` came from)."""
    width = cols + 2
    out_dist = np.empty(rows * cols)
    out_length = np.empty(rows * cols)
    out_parent = np.empty(rows * cols, np.int64)
    back = np.empty(8, np.int64)
    for m in range(8):
        back[m] = MOVES[m, 0] * cols + MOVES[m, 1]
    for r in range(rows):
        for c in range(cols):
            i = (r + 1) * width + c + 1
            j = r * cols + c
            out_dist[j] = dist[i]
            out_length[j] = length[i]
            m = via[i]
            out_parent[j] = -1 if m < 0 else j - back[m]
    return out_dist, out_length, out_parent


@numba.njit(cache=True, nogil=True)
def _can_reach(padded, width, start, goal, seen, queue):
    """Whether the searches can reach ``goal`` from ``start`` (padded flat indices): a
    breadth-first search from the goal over 4-connected passable cells that meets a passable
    8-neighbour of the start. Exact for the search's moves: a diagonal move needs both corner
    cells passable, so it joins 4-connected cells, and only moves out of the start, which may
    go to any passable neighbour, are exempt. ``seen`` (bool) is left as it was found;
    ``queue`` is scratch."""
    if goal == start:
        return True
    if padded[goal] == np.inf:
        return False
    seen[goal] = True
    queue[0] = goal
    head, tail = 0, 1
    found = False
    while head < tail and not found:
        node = queue[head]
        head += 1
        d = abs(node - start)
        if d == 1 or d == width - 1 or d == width or d == width + 1:
            found = True
            break
        for nxt in (node - width, node + width, node - 1, node + 1):
            if padded[nxt] < np.inf and not seen[nxt]:
                seen[nxt] = True
                queue[tail] = nxt
                tail += 1
    for i in range(tail):
        seen[queue[i]] = False
    return found


@numba.njit(cache=True, nogil=True)
def _heap_search(
    cols,
    width,
    offsets,
    remaining,
    s,
    target,
    h_weight,
    padded,
    dist,
    length,
    via,
    done,
    is_goal,
    touched,
    heap,
    hkey,
    pos,
):
    """Dijkstra / A* with an indexed binary heap; A* when ``target >= 0`` (octile heuristic
    × ``h_weight``, after a reachability check). Each cell is at most once in the heap
    (decrease-key). ``heap``, ``hkey`` and ``pos`` (−1 everywhere) are the heap's arrays
    (:func:`_sift_up`), kept in the workspace and ``pos`` left as found: a search pays for the
    cells it touches, not for the map. Returns the number of cells touched (listed in
    ``touched``)."""
    touched[0] = s
    count = 1
    if target >= 0:
        goal = (target // cols + 1) * width + target % cols + 1
        if not _can_reach(padded, width, s, goal, done, touched[1:]):
            return count  # unreachable: no search floods the map
    tr, tc = (target // cols, target % cols) if target >= 0 else (0, 0)
    heap[0], hkey[0] = s, 0.0
    pos[s] = 0
    size = 1
    while size > 0 and remaining > 0:
        node, size = _pop(heap, hkey, pos, size)
        done[node] = True
        if is_goal[node]:
            remaining -= 1
        # the node's offsets from the target in rows and columns (one division per node, not
        # two per neighbour; a settled node is inside the border, so a neighbour's are these
        # plus its move: the same integers, so the same keys)
        node_row = node // width
        node_dr, node_dc = node_row - 1 - tr, node - node_row * width - 1 - tc
        for m in range(8):
            nxt = node + offsets[m]
            if padded[nxt] == np.inf or done[nxt] or _corner_cut(padded, node, nxt, m, s):
                continue
            new = dist[node] + padded[nxt] * (1.0 if m < 4 else SQRT2)
            if new < dist[nxt]:
                if dist[nxt] == np.inf:
                    touched[count] = nxt
                    count += 1
                dist[nxt] = new
                length[nxt] = length[node] + (1.0 if m < 4 else SQRT2)
                via[nxt] = m
                h = 0.0
                if target >= 0:
                    a, b = abs(node_dr + MOVES[m, 0]), abs(node_dc + MOVES[m, 1])
                    h = h_weight * (max(a, b) + (SQRT2 - 1.0) * min(a, b))
                if pos[nxt] < 0:
                    heap[size], hkey[size] = nxt, new + h
                    size += 1
                    _sift_up(heap, hkey, pos, size - 1)
                else:  # a lower key for the same cell: decrease-key
                    hkey[pos[nxt]] = new + h
                    _sift_up(heap, hkey, pos, pos[nxt])
    for i in range(count):  # pos as found (the other arrays: _clean)
        pos[touched[i]] = -1
    return count


@numba.njit(cache=True, nogil=True)
def _bucket_search(
    offsets,
    remaining,
    s,
    bucket_width,
    longest_edge,
    padded,
    dist,
    length,
    via,
    done,
    is_goal,
    entry_cell,
    entry_next,
):
    """Multi-goal Dijkstra with a bucket queue (Dial's algorithm for real weights).

    Buckets are ``bucket_width`` wide, no wider than the least edge cost, so no cell can be
    improved by another cell of its own bucket: every cell of the current bucket is final and
    buckets need no ordering inside (exact costs, no heap). Stops once every goal is settled.
    Keys in the queue span less than one longest edge (``longest_edge``: the largest finite
    cell cost), so a ring of buckets suffices; its size is a power of two, so a bucket's place
    in it is a mask, not a division. Returns the number of entries (every touched cell is
    among ``entry_cell[:entries]``).
    """
    ring = 1
    while ring < int(longest_edge * SQRT2 / bucket_width) + 2:
        ring *= 2
    mask = ring - 1
    head = np.full(ring, -1, np.int64)  # bucket b: a linked list of entries (cell, next)
    entry_cell[0], entry_next[0], head[0] = s, -1, 0
    entries = pending = 1
    b = 0
    while pending > 0 and remaining > 0:
        e = head[b & mask]
        head[b & mask] = -1
        while e >= 0:
            node = entry_cell[e]
            e = entry_next[e]
            pending -= 1
            if done[node]:  # a stale entry: the cell was settled from an earlier bucket
                continue
            done[node] = True
            if is_goal[node]:
                remaining -= 1
            node_dist, node_length = dist[node], length[node]
            for m in range(8):
                nxt = node + offsets[m]
                # No test for an impassable (new = inf) or settled (final dist <= new) cell:
                # neither passes ``new < dist``, and the unpredictable branches cost ~20 %.
                new = node_dist + padded[nxt] * (1.0 if m < 4 else SQRT2)
                if not new < dist[nxt] or _corner_cut(padded, node, nxt, m, s):
                    continue
                dist[nxt] = new
                length[nxt] = node_length + (1.0 if m < 4 else SQRT2)
                via[nxt] = m
                k = max(int(new / bucket_width), b + 1)  # > b as width <= least edge
                entry_cell[entries] = nxt
                entry_next[entries] = head[k & mask]
                head[k & mask] = entries
                entries += 1
                pending += 1
        b += 1
    return entries


@numba.njit(cache=True, nogil=True)
def shortest(
    cost,
    start,
    goals,
    target,
    padded,
    dist,
    length,
    via,
    done,
    is_goal,
    entry_cell,
    entry_next,
    heap,
    hkey,
    pos,
    full,
):
    """One search in a clean workspace, its results, and the workspace cleaned again.

    The bucket Dijkstra unless costs are too spread for buckets (or nothing is passable), or
    ``target >= 0``: A* to that cell with the octile heuristic × the least cost.

    Returns (dist, length, parent) over the grid when ``full``, else empty ones; the goals'
    dist and length; the padded moves (a copy, for :func:`_moves_path`, when not ``full``).
    """
    rows, cols = cost.shape
    width, offsets, remaining, s, least, largest = _grid(
        cost, start, goals, padded, dist, length, is_goal
    )
    if target < 0 and least < np.inf and largest <= MAX_BUCKET_SPREAD * least:
        touched = _bucket_search(
            offsets,
            remaining,
            s,
            least,
            largest,
            padded,
            dist,
            length,
            via,
            done,
            is_goal,
            entry_cell,
            entry_next,
        )
    else:
        h_weight = least if least < np.inf else 0.0
        touched = _heap_search(
            cols,
            width,
            offsets,
            remaining,
            s,
            target,
            h_weight if target >= 0 else 0.0,
            padded,
            dist,
            length,
            via,
            done,
            is_goal,
            entry_cell,
            heap,
            hkey,
            pos,
        )
    goal_dist = np.empty(goals.shape[0])
    goal_length = np.empty(goals.shape[0])
    for i in range(goals.shape[0]):
        g = (goals[i] // cols + 1) * width + goals[i] % cols + 1
        goal_dist[i], goal_length[i] = dist[g], length[g]
    if full:
        out_dist, out_length, out_parent = _unpad(dist, length, via, rows, cols)
        moves = np.empty(0, np.int8)
    else:
        out_dist, out_length = np.empty(0), np.empty(0)
        out_parent = np.empty(0, np.int64)
        moves = via.copy()
    _clean(entry_cell, touched, goals, cols, dist, length, via, done, is_goal)
    return out_dist, out_length, out_parent, goal_dist, goal_length, moves


@numba.njit(cache=True, nogil=True)
def moves_path(moves, goal, start, cols) -> np.ndarray:
    """Cells (k, 2) int64 from ``start`` to ``goal`` (flat cells of the grid) by following the
    padded ``moves`` back from the goal."""
    width = cols + 2
    back = np.empty(8, np.int64)
    for m in range(8):
        back[m] = MOVES[m, 0] * width + MOVES[m, 1]
    s = (start // cols + 1) * width + start % cols + 1
    node = (goal // cols + 1) * width + goal % cols + 1
    k = 1
    while node != s:
        node -= back[moves[node]]
        k += 1
    path = np.empty((k, 2), np.int64)
    node = (goal // cols + 1) * width + goal % cols + 1
    for i in range(k - 1, -1, -1):
        path[i, 0], path[i, 1] = node // width - 1, node % width - 1
        if i:
            node -= back[moves[node]]
    return path
