"""8-connected shortest paths on the costmap of :mod:`beexp.sim.navigation.costmap` (thesis §3.5).

Moving onto a neighbour ``n'`` costs ``C(n')`` (Eq. 3.14), times √2 for a diagonal move, and
diagonal moves may not cut the corner of an impassable cell — except moves out of the start:
the robot may stand in a cell that became impassable when an obstacle next to it was first
seen, and must be able to leave it (it may always leave, even diagonally, and its own cell's
cost is not charged).

:func:`astar` (octile heuristic, after an exact reachability check) finds one path;
:func:`dijkstra` finds the costs from the robot to many goals in one search — the same costs
A* gives, which the tests check — over the whole grid, and :func:`shortest_paths` the same
search's results for the goals only, with their paths (what the env uses). The searches share
a :class:`SearchWorkspace` that each leaves clean, so a search costs what it visits. The
kernels are :mod:`beexp.sim.navigation.search`; here are the searches' interface, the path geometry
and the plain twins the kernels are tested against.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from beexp.sim.navigation.search import MOVES, SQRT2, moves_path, shortest


class SearchWorkspace:
    """Scratch arrays of the searches on grids of one shape, reused from call to call. Between
    calls they are clean (dist and length ∞, no moves, nothing done or a goal): each search
    resets the cells it touched, so a search costs what it visits, not the map."""

    def __init__(self, shape):
        rows, cols = shape
        n = (rows + 2) * (cols + 2)
        self.shape = (int(rows), int(cols))
        self.arrays = (
            np.full(n, np.inf),  # padded costs; the border stays impassable
            np.full(n, np.inf),  # dist
            np.full(n, np.inf),  # length
            np.full(n, -1, np.int8),  # via: the move (0–7) that reached the cell, −1 none
            np.zeros(n, np.bool_),  # done
            np.zeros(n, np.bool_),  # is_goal
            np.empty(8 * n + 1, np.int64),  # bucket entries: cell (and the touched cells)
            np.empty(8 * n + 1, np.int64),  # bucket entries: next entry
            np.empty(n, np.int64),  # heap search: the binary heap's cells, by slot
            np.empty(n),  # heap search: each slot's key (dist, + the A* bound)
            np.full(n, -1, np.int64),  # heap search: a cell's slot in the heap, −1 none
        )


@dataclass(frozen=True)
class ShortestPaths:
    """Shortest paths from one start to each of m goals (one search).

    Attributes:
        dist: (m,) float64 path cost to each goal (∞: unreachable).
        length: (m,) float64 path length in cells.
        trace: goal index → (k, 2) int64 cells of its path from the start (reachable goals).
    """

    dist: np.ndarray
    length: np.ndarray
    trace: Callable[[int], np.ndarray]


def _workspace(cost: np.ndarray, workspace: SearchWorkspace | None) -> tuple:
    if workspace is None or workspace.shape != cost.shape:
        workspace = SearchWorkspace(cost.shape)
    return workspace.arrays


def _flat(cells, cols: int) -> np.ndarray:
    return np.asarray(cells, np.int64).reshape(-1, 2) @ np.array([cols, 1])


def dijkstra(cost: np.ndarray, start, goals: np.ndarray, workspace: SearchWorkspace = None):
    """Path costs from ``start`` to every goal in one search (stops when all are settled).

    Args:
        cost: (rows, cols) float64 costmap (:mod:`beexp.sim.navigation.costmap`).
        start: (row, col) start cell (its own cost is not charged).
        goals: (m, 2) int64 goal cells.
        workspace: scratch arrays for grids of this shape, to reuse (default: new ones).

    Returns:
        dist: (rows * cols,) float64 path cost (∞ where unreached), exact at every goal.
        length: (rows * cols,) float64 length in cells of the path found to each cell.
        parent: (rows * cols,) int64 predecessor on that path (-1 for none).
    """
    cols = cost.shape[1]
    start_flat = int(start[0]) * cols + int(start[1])
    out = shortest(cost, start_flat, _flat(goals, cols), -1, *_workspace(cost, workspace), True)
    return out[0], out[1], out[2]


def shortest_paths(
    cost: np.ndarray, start, goals: np.ndarray, workspace: SearchWorkspace = None
) -> ShortestPaths:
    """:func:`dijkstra`'s search, with results for the goals only (no pass over the grid)."""
    cols = cost.shape[1]
    start_flat = int(start[0]) * cols + int(start[1])
    flat = _flat(goals, cols)
    *_, dist, length, moves = shortest(
        cost, start_flat, flat, -1, *_workspace(cost, workspace), False
    )
    return ShortestPaths(dist, length, lambda i: moves_path(moves, flat[i], start_flat, cols))


def astar(cost: np.ndarray, start, goal, workspace: SearchWorkspace = None):
    """A* from ``start`` to ``goal`` with the octile heuristic (admissible: every cell ≥ w_min).

    Returns:
        (cost, path): path cost (∞ if unreachable) and the (k, 2) int64 cells from start to
        goal (empty if unreachable).
    """
    cols = cost.shape[1]
    s = int(start[0]) * cols + int(start[1])
    g = int(goal[0]) * cols + int(goal[1])
    goals = np.array([g], np.int64)
    *_, dist, _, moves = shortest(cost, s, goals, g, *_workspace(cost, workspace), False)
    if not np.isfinite(dist[0]):
        return math.inf, np.zeros((0, 2), np.int64)
    return float(dist[0]), moves_path(moves, g, s, cols)


@numba.njit(cache=True, nogil=True)
def reached_goals(goals, dist, start_row, start_col) -> np.ndarray:
    """Indices of the ``goals`` ((m, 2) int64 cells) a search reached (finite ``dist``),
    the start cell excepted: the feasible frontier candidates of a decision."""
    out = np.empty(goals.shape[0], np.int64)
    n = 0
    for i in range(goals.shape[0]):
        if dist[i] < np.inf and (goals[i, 0] != start_row or goals[i, 1] != start_col):
            out[n] = i
            n += 1
    return out[:n]


@numba.njit(cache=True, nogil=True)
def trace_path(parent: np.ndarray, goal_flat: int, cols: int) -> np.ndarray:
    """Cells (k, 2) int64 from the search start to ``goal_flat`` by following ``parent``."""
    k, node = 1, goal_flat
    while parent[node] >= 0:
        node = parent[node]
        k += 1
    path = np.empty((k, 2), np.int64)
    node = goal_flat
    for i in range(k - 1, -1, -1):
        path[i, 0], path[i, 1] = node // cols, node % cols
        node = parent[node]
    return path


def _move_lengths(path: np.ndarray) -> np.ndarray:
    """(k − 1,) length of each move of a cell path: 1 straight, √2 diagonal."""
    return np.where(np.abs(np.diff(path, axis=0)).sum(axis=1) == 2, SQRT2, 1.0)


def path_length_cells(path: np.ndarray) -> float:
    """Geometric length of a cell path in cells (1 per straight, √2 per diagonal move)."""
    return float(np.sum(_move_lengths(path)))


@numba.njit(cache=True, nogil=True)
def arc_lengths(path: np.ndarray) -> np.ndarray:
    """(k,) path length in cells from ``path[0]`` to each cell of the path (the running sum
    of the move lengths, added in path order as ``np.cumsum`` adds them)."""
    arc = np.zeros(max(path.shape[0], 1))
    for i in range(1, path.shape[0]):
        diagonal = abs(path[i, 0] - path[i - 1, 0]) + abs(path[i, 1] - path[i - 1, 1]) == 2
        arc[i] = arc[i - 1] + (SQRT2 if diagonal else 1.0)
    return arc


def grid_graph(cost: np.ndarray, start=None):
    """The costmap as a ``scipy.sparse`` directed graph, the plain twin the kernels must equal.

    With ``start`` (row, col), that cell gets the kernels' escape edges: out of it even when it
    is impassable itself, and diagonally without the corner rule.
    """
    from scipy.sparse import csr_matrix

    rows, cols = cost.shape
    finite = np.isfinite(cost)
    start = None if start is None else (int(start[0]), int(start[1]))
    src, dst, weight = [], [], []
    for r in range(rows):
        for c in range(cols):
            escape = (r, c) == start
            if not (finite[r, c] or escape):
                continue
            for m, (dr, dc) in enumerate(MOVES):
                rr, cc = r + dr, c + dc
                if not (0 <= rr < rows and 0 <= cc < cols and finite[rr, cc]):
                    continue
                if m >= 4 and not escape and not (finite[r + dr, c] and finite[r, c + dc]):
                    continue
                src.append(r * cols + c)
                dst.append(rr * cols + cc)
                weight.append(cost[rr, cc] * (SQRT2 if m >= 4 else 1.0))
    n = rows * cols
    return csr_matrix((weight, (src, dst)), shape=(n, n))


def astar_plain(cost: np.ndarray, start, goal) -> float:
    """Plain ``heapq`` A* twin of :func:`astar`; returns the path cost."""
    rows, cols = cost.shape
    finite = cost[np.isfinite(cost)]
    w = float(finite.min()) if finite.size else 0.0

    def h(r, c):
        a, b = abs(r - goal[0]), abs(c - goal[1])
        return w * (max(a, b) + (SQRT2 - 1) * min(a, b))

    best = {tuple(start): 0.0}
    heap = [(h(*start), 0.0, tuple(start))]
    closed = set()
    while heap:
        _, g, (r, c) = heapq.heappop(heap)
        if (r, c) in closed:
            continue
        if (r, c) == tuple(goal):
            return g
        closed.add((r, c))
        for m, (dr, dc) in enumerate(MOVES):
            rr, cc = r + dr, c + dc
            if not (0 <= rr < rows and 0 <= cc < cols and np.isfinite(cost[rr, cc])):
                continue
            corner_ok = np.isfinite(cost[r + dr, c]) and np.isfinite(cost[r, c + dc])
            if m >= 4 and (r, c) != tuple(start) and not corner_ok:
                continue
            new = g + cost[rr, cc] * (SQRT2 if m >= 4 else 1.0)
            if new < best.get((rr, cc), math.inf):
                best[(rr, cc)] = new
                heapq.heappush(heap, (new + h(rr, cc), new, (rr, cc)))
    return math.inf
