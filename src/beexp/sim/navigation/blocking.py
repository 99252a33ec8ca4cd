"""Whether the rest of a planned path has become impassable (§3.5: re-plan "when the current
plan becomes invalid"), checked before every motion step (:mod:`beexp.sim.navigation.motion`).

A path is blocked when a cell on it after the first, or a corner cell that one of its diagonal
moves cuts, lies within the robot radius of a cell believed occupied (Eq. 3.14). Beliefs are
monotone (free cells are never hit, occupied ones never passed), so a cell that was passable
stays passable unless an obstacle appears near it. :func:`path_blocked` is the kernel the env
calls; :func:`path_blocked_plain` its plain numpy twin.
"""

from __future__ import annotations

import numba
import numpy as np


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


def path_blocked_plain(path, log_odds, footprint, occupied_log_odds) -> bool:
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
