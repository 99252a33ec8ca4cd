"""Motion along a planned path: where one motion step stops (:func:`advance`), and whether
the rest of the path has become impassable (§3.5: re-plan "when the current plan becomes
invalid"), checked before every motion step.

A path is blocked when a cell on it after the first, or a corner cell that one of its diagonal
moves cuts, lies within the robot radius of a cell believed occupied (Eq. 3.14). Beliefs are
monotone (free cells are never hit, occupied ones never passed), so a cell that was passable
stays passable unless an obstacle appears near it. :func:`path_blocked` is the kernel the env
calls; :func:`path_blocked_reference` its plain numpy twin.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def advance(path, arc, at, s, step_cells, standable):
    """One motion step of ``step_cells`` along ``path`` from arc position ``s`` (cells) at
    path cell ``at`` (:meth:`beexp.sim.env.ExplorationEnv._drive`).

    The robot passes every path cell up to ``s + step_cells`` (the path's end at most) unless
    the ground truth does not let it stand on the next one; it stops at the last cell it may
    stand on, and scans from the path cell nearest to where it stopped.

    Args:
        path: (k, 2) int64 cells; arc: (k,) float64 path length from ``path[0]`` to each.
        standable: (rows, cols) bool ground-truth cells the robot can stand on.

    Returns:
        (stop, end, target): the path cell it scans from, the last cell the step would pass
        unhindered, and its new arc position (``stop < end``: held back).
    """
    target = min(s + step_cells, arc[-1])
    end = np.searchsorted(arc, target, side="right") - 1  # the last cell passed
    stop = at
    while stop < end and standable[path[stop + 1, 0], path[stop + 1, 1]]:
        stop += 1
    if stop < end:  # never step onto ground truth the robot cannot stand on
        target = max(arc[stop], s)
    elif end + 1 < arc.shape[0] and arc[end + 1] - target < target - arc[end]:
        stop = end + 1  # stopped nearer to the next cell: scan from there
    return stop, end, target


@numba.njit(cache=True, nogil=True)
def _near_occupied(row, col, log_odds, footprint, occupied_log_odds):
    rows, cols = log_odds.shape
    for k in range(footprint.shape[0]):
        r, c = row + footprint[k, 0], col + footprint[k, 1]
        if 0 <= r < rows and 0 <= c < cols and log_odds[r, c] >= occupied_log_odds:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def path_blocked(path, log_odds, footprint, occupied_log_odds) -> bool:
    """Whether ``path`` ((n, 2) int64 cells, from the robot's on) is blocked.

    Args:
        path: the rest of the path; its first cell (the robot's) is not checked.
        log_odds: (rows, cols) float64 belief.
        footprint: (k, 2) int64 offsets within the robot radius.
        occupied_log_odds: the log odds from which a cell counts as occupied.
    """
    n = path.shape[0]
    for i in range(1, n):
        if _near_occupied(path[i, 0], path[i, 1], log_odds, footprint, occupied_log_odds):
            return True
    for i in range(n - 1):
        dr, dc = path[i + 1, 0] - path[i, 0], path[i + 1, 1] - path[i, 1]
        if abs(dr) + abs(dc) == 2 and (
            _near_occupied(path[i, 0] + dr, path[i, 1], log_odds, footprint, occupied_log_odds)
            or _near_occupied(path[i, 0], path[i, 1] + dc, log_odds, footprint, occupied_log_odds)
        ):
            return True
    return False


def path_blocked_reference(path, log_odds, footprint, occupied_log_odds) -> bool:
    """Plain numpy twin of :func:`path_blocked`."""
    if len(path) < 2:
        return False
    steps = path[1:] - path[:-1]
    diagonal = np.abs(steps).sum(axis=1) == 2
    corners = np.concatenate(
        [
            path[:-1][diagonal] + steps[diagonal] * np.array([1, 0]),
            path[:-1][diagonal] + steps[diagonal] * np.array([0, 1]),
        ]
    )
    cells = np.concatenate([path[1:], corners])
    near = (cells[:, None, :] + footprint[None, :, :]).reshape(-1, 2)
    rows, cols = log_odds.shape
    inside = (near[:, 0] >= 0) & (near[:, 0] < rows) & (near[:, 1] >= 0) & (near[:, 1] < cols)
    near = near[inside]
    return bool(np.any(log_odds[near[:, 0], near[:, 1]] >= occupied_log_odds))
