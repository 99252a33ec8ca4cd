"""Motion along a planned path (§3.5, §4.3.4, §5.1): :class:`Driving`, the env's drive loop,
and its kernels — where one motion step stops (:func:`advance`) and whether the rest of the
path has become impassable (§3.5: re-plan "when the current plan becomes invalid"), checked
before every motion step.

A path is blocked when a cell on it after the first, or a corner cell that one of its diagonal
moves cuts, lies within the robot radius of a cell believed occupied (Eq. 3.14). Beliefs are
monotone (free cells are never hit, occupied ones never passed), so a cell that was passable
stays passable unless an obstacle appears near it. :func:`path_blocked` is the kernel the env
calls; :func:`path_blocked_reference` its plain numpy twin.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from beexp.sim.frontiers import is_frontier_cell
from beexp.sim.planning import arc_lengths, astar


class Driving:
    """The drive loop of :class:`beexp.sim.env.ExplorationEnv`, a mixin: it moves the env's
    robot (``_robot``, ``_path``, ``_steps``, ``_path_m``, ``_replans``), fuses its scans
    (``_scan``, ``_map_entropy``, ``_coverage``) and plans on its costmap (``_cost``)."""

    def _drive(self, path: np.ndarray, step_coverage: list, step_entropy: list) -> bool:
        """Follow ``path`` to its goal in motion steps, scanning after each (§4.3.4, §5.1).

        A motion step advances exactly ``motion_step_m`` of path (the last one the rest),
        measured along the polyline of cell centres; the robot scans from the path cell
        nearest to where it stopped. Before each step the rest of the path is checked against
        the belief (§3.5: re-plan "when the current plan becomes invalid"): if a cell on it,
        or a corner a diagonal move cuts, has become impassable, A* re-plans to the same goal
        on the current costmap; if the goal is unreachable the decision ends.

        Returns:
            True when the robot arrived at the goal.
        """
        c = self.config
        goal = (int(path[-1, 0]), int(path[-1, 1]))
        free_l, unk_lo_l, unk_hi_l = self._log_odds_thresholds
        step_cells = c.motion_step_m / c.resolution_m
        arc = arc_lengths(path)  # arc[i]: path length (cells) from path[0] to path[i]
        at, s = 0, 0.0  # the robot's path cell and its exact arc position (cells)
        while True:
            if self._path_blocked(path[at:]):
                self._replans += 1
                path = self._plan_to(goal)
                if path is None:
                    return False
                self._path = path
                arc, at, s = arc_lengths(path), 0, 0.0
            stop, end, target = advance(path, arc, at, s, step_cells, self._world.reachable)
            self._path_m += (target - s) * c.resolution_m
            s, at = target, stop
            self._robot = (int(path[at, 0]), int(path[at, 1]))
            self._steps += 1
            self._map_entropy += self._scan()
            self._coverage = self._compute_coverage()
            step_coverage.append(self._coverage)
            step_entropy.append(self._map_entropy)
            if s >= arc[-1]:
                return True
            if self._steps >= self._budget:
                return False
            if stop < end and not self._path_blocked(path[at:]):
                return False  # held back by ground truth the belief does not show: give up
            if c.stop_at_seen_goal and not is_frontier_cell(
                self._log_odds, goal[0], goal[1], free_l, unk_lo_l, unk_hi_l
            ):
                return False

    def _path_blocked(self, path: np.ndarray) -> bool:
        """Whether the rest of ``path`` crosses a cell the costmap now forbids
        (:func:`beexp.sim.motion.path_blocked`)."""
        return path_blocked(
            np.ascontiguousarray(path, np.int64),
            self._log_odds,
            self.robot_footprint,
            self._occupied_log_odds,
        )

    def _plan_to(self, goal: tuple[int, int]) -> np.ndarray | None:
        """A* from the robot to ``goal`` on the current costmap; None if unreachable."""
        free, unknown, occupied = self._classes()
        cost = self._cost(occupied, free, unknown)
        length, path = astar(cost, self._robot, goal, self._search_space)
        return path if math.isfinite(length) else None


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
