"""Motion along a planned path (§3.5, §4.3.4, §5.1): :class:`Driving`, the env's drive loop,
and its kernels — a decision's drive in one kernel (:func:`drive_steps`) and where one motion
step stops (:func:`advance`). Before every motion step the rest of the path is checked for
having become impassable (§3.5: re-plan "when the current plan becomes invalid";
:func:`beexp.sim.navigation.blocking.path_blocked`).

Every decision makes progress (docs/simulation.md, "Motion"): a re-planned path that is found
blocked again before the robot advanced along it ends the decision (``stalled``) instead of
being re-planned once more. The planner may leave the robot's cell diagonally past an
impassable corner, which the blocked test forbids, so without this rule a robot held back by
the ground truth next to such a corner would re-plan the same path at every motion step until
the budget ran out.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numba
import numpy as np

from beexp.sim.candidates.frontiers import is_frontier_cell
from beexp.sim.maps.world import update_known
from beexp.sim.navigation.blocking import path_blocked
from beexp.sim.navigation.planning import arc_lengths, astar
from beexp.sim.perception.sensing import scan_into
from beexp.sim.records import DriveLog

if TYPE_CHECKING:  # the host's types, for DriveHost's annotations only
    from beexp.sim.decision import DecisionPipeline
    from beexp.sim.episode_state import EpisodeState
    from beexp.sim.maps.world import World
    from beexp.sim.perception.belief import ChangeLog
    from beexp.sim.perception.sensing import Lidar
    from beexp.sim.settings import EnvConfig
    from beexp.sim.uncertainty import Uncertainty

# Why :func:`drive_steps` returned.
ARRIVED, ENDED, BLOCKED, PAUSED = 0, 1, 2, 3

# Why a decision ended (``DecisionRecord.decision_end``): the robot arrived; a re-plan found
# the goal unreachable; a re-planned path was blocked again before the robot advanced along it;
# the ground truth held the robot back where the belief shows nothing; the goal stopped being a
# frontier (``stop_at_seen_goal``); the episode's step budget ran out.
DECISION_ENDS = ("arrived", "unreachable", "stalled", "held_back", "goal_seen", "budget")


@runtime_checkable
class DriveHost(Protocol):
    """What :class:`Driving` needs of the env it is mixed into: the episode's
    :class:`~beexp.sim.episode_state.EpisodeState` (robot, path, tallies), which it advances;
    the belief it scans into and reads (``_log_odds``, ``_known``, ``_changes``, the LiDAR);
    the ground truth; the decision pipeline's costmap and search, to re-plan; the pose error.
    ``_scan`` (one motion step's scan, fused; returns the map-entropy change) and
    ``_compute_coverage`` are the hooks: :class:`beexp.sim.plain.PlainExplorationEnv`
    overrides ``_scan`` with its plain twin."""

    config: EnvConfig
    robot_footprint: np.ndarray
    _state: EpisodeState
    _world: World
    _lidar: Lidar
    _log_odds: np.ndarray
    _known: np.ndarray
    _changes: ChangeLog
    _pipeline: DecisionPipeline
    _uncertainty: Uncertainty
    _occupied_log_odds: float
    _log_odds_thresholds: tuple[float, float, float]

    def _scan(self) -> float: ...

    def _compute_coverage(self) -> float: ...

    def _classes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class Driving:
    """The drive loop of :class:`beexp.sim.env.ExplorationEnv`, a mixin over a
    :class:`DriveHost`: it moves the robot of the episode's ``_state`` (cell, path, motion
    steps, distance; the pose error of ``_uncertainty``), fuses a scan after each motion step
    (``_scan``; the state's map entropy and coverage) and re-plans on the costmap of the
    decision pipeline; what one decision's drive records (motion steps, re-plans, why it ended)
    goes to the :class:`~beexp.sim.records.DriveLog` it is given.

    :meth:`_drive_stepwise` is the loop written out, a kernel call per part of a motion step;
    :meth:`_drive` runs the same loop in one kernel (:func:`drive_steps`) and returns to
    Python only to re-plan: the same episodes, bit for bit (tests/test_motion.py)."""

    def _drive_stepwise(self, path: np.ndarray, log: DriveLog) -> bool:
        """Follow ``path`` to its goal in motion steps, scanning after each (§4.3.4, §5.1).

        A motion step advances exactly ``motion_step_m`` of path (the last one the rest),
        measured along the polyline of cell centres; the robot scans from the path cell
        nearest to where it stopped. Before each step the rest of the path is checked against
        the belief (§3.5: re-plan "when the current plan becomes invalid"): if a cell on it,
        or a corner a diagonal move cuts, has become impassable, A* re-plans to the same goal
        on the current costmap; if the goal is unreachable, or a re-planned path is blocked
        again before the robot advanced along it, the decision ends (:meth:`_replan`). With a
        drifting pose (docs/noise.md) the path's cells are believed cells: the ground truth is
        read at the true ones, and the pose error drifts after each motion step.

        Returns:
            True when the robot arrived at the goal. ``log`` receives the coverage and map
            entropy after each motion step, the re-plans and why the decision ended.
        """
        c, world, state = self.config, self._world, self._state
        goal = (int(path[-1, 0]), int(path[-1, 1]))
        free_l, unk_lo_l, unk_hi_l = self._log_odds_thresholds
        step_cells = c.motion_step_m / c.resolution_m
        arc = arc_lengths(path)  # arc[i]: path length (cells) from path[0] to path[i]
        at, s = 0, 0.0  # the robot's path cell and its exact arc position (cells)
        from_replan = False  # path came from a re-plan of this decision
        while True:
            if self._path_blocked(path[at:]):
                path = self._replan(goal, from_replan, s, log)
                if path is None:
                    return False
                arc, at, s, from_replan = arc_lengths(path), 0, 0.0, True
            uncertainty = self._uncertainty
            offset = uncertainty.pose.offset(c.resolution_m)  # path cells are believed cells
            stop, end, target = advance(path, arc, at, s, step_cells, world.reachable, *offset)
            log.collisions += stop < end
            distance_m = (target - s) * c.resolution_m
            state.path_m += distance_m
            s, at = target, stop
            state.robot = (int(path[at, 0]), int(path[at, 1]))
            uncertainty.moved(state.robot, distance_m, world.reachable)
            state.steps += 1
            state.map_entropy += self._scan()
            state.coverage = self._compute_coverage()
            log.step_coverage.append(state.coverage)
            log.step_entropy.append(state.map_entropy)
            if s >= arc[-1]:
                log.end = "arrived"
                return True
            held_back = stop < end and not self._path_blocked(path[at:])  # by ground truth
            if (
                state.steps >= state.budget
                or held_back
                or c.stop_at_seen_goal
                and not is_frontier_cell(
                    self._log_odds, goal[0], goal[1], free_l, unk_lo_l, unk_hi_l
                )
            ):
                log.end = self._ended_why(goal)  # labelled as drive_steps' ends
                return False

    def _drive(self, path: np.ndarray, log: DriveLog) -> bool:
        """:meth:`_drive_stepwise` with its motion steps in :func:`drive_steps`; the
        changed cells of each call's scans go to the change log as one entry."""
        if self._uncertainty.enabled:  # noisy scans and drift draw per step: the stepwise loop
            return self._drive_stepwise(path, log)
        c, world, state = self.config, self._world, self._state
        goal = (int(path[-1, 0]), int(path[-1, 1]))
        free_l, unk_lo_l, unk_hi_l = self._log_odds_thresholds
        coverage, entropy, changed = self._drive_buffers
        arc, at, s = arc_lengths(path), 0, 0.0
        replanned = False  # the kernel's flag: path was planned just now, do not test it first
        from_replan = False  # path came from a re-plan of this decision
        while True:
            status, at, s, state.steps, state.path_m, state.map_entropy, known, taken, n, held = (
                drive_steps(
                    path,
                    arc,
                    at,
                    s,
                    replanned,
                    c.motion_step_m / c.resolution_m,
                    c.resolution_m,
                    world.reachable,
                    state.steps,
                    state.budget,
                    state.path_m,
                    state.map_entropy,
                    self._log_odds,
                    self.robot_footprint,
                    self._occupied_log_odds,
                    world.occupied,
                    self._lidar.kernel_state,
                    self._known,
                    world.observable_mask,
                    unk_lo_l,
                    unk_hi_l,
                    state.known_observable,
                    len(world.observable),
                    c.stop_at_seen_goal,
                    free_l,
                    coverage,
                    entropy,
                    changed,
                )
            )
            state.known_observable = known
            log.collisions += held
            if n:
                self._changes.append(changed[:n])
            if taken:
                state.robot = (int(path[at, 0]), int(path[at, 1]))
                state.coverage = float(coverage[taken - 1])
                log.step_coverage.extend(coverage[:taken].tolist())
                log.step_entropy.extend(entropy[:taken].tolist())
            if status == BLOCKED:
                path = self._replan(goal, from_replan, s, log)
                if path is None:
                    return False
                arc, at, s, from_replan = arc_lengths(path), 0, 0.0, True
            replanned = status == BLOCKED
            if status == ARRIVED:
                log.end = "arrived"
            elif status == ENDED:
                log.end = self._ended_why(goal)
            if status not in (BLOCKED, PAUSED):
                return status == ARRIVED

    def _ended_why(self, goal: tuple[int, int]) -> str:
        """Why a decision ended before arriving, for both drive loops alike: the budget, else
        the goal seen (``stop_at_seen_goal``; the robot may have been held back as well),
        else held back by ground truth the belief does not show."""
        free_l, unk_lo_l, unk_hi_l = self._log_odds_thresholds
        state = self._state
        if state.steps >= state.budget:
            return "budget"
        if self.config.stop_at_seen_goal and not is_frontier_cell(
            self._log_odds, goal[0], goal[1], free_l, unk_lo_l, unk_hi_l
        ):
            return "goal_seen"
        return "held_back"

    @cached_property
    def _drive_buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per call of :func:`drive_steps`: coverage and map entropy after each motion step,
        the changed cells of its scans (room for ``DRIVE_STEPS`` scans)."""
        nodes = len(self._lidar.trie.d_row)
        return np.empty(DRIVE_STEPS), np.empty(DRIVE_STEPS), np.empty(DRIVE_STEPS * nodes, np.int64)

    def _path_blocked(self, path: np.ndarray) -> bool:
        """Whether the rest of ``path`` crosses a cell the costmap now forbids
        (:func:`beexp.sim.navigation.blocking.path_blocked`)."""
        return path_blocked(
            np.ascontiguousarray(path, np.int64),
            self._log_odds,
            self.robot_footprint,
            self._occupied_log_odds,
        )

    def _replan(
        self, goal: tuple[int, int], replanned: bool, s: float, log: DriveLog
    ) -> np.ndarray | None:
        """Plan to ``goal`` again because the path is blocked with the robot at arc position
        ``s`` of it; ``replanned``: that path came from a re-plan of this decision. The new
        path (also the env's ``_path``), or None when the decision ends: the goal is
        unreachable, or the blocked path was re-planned and the robot has not advanced along
        it (``s == 0``), which would only repeat the same re-plan (:data:`DECISION_ENDS`).
        Each re-plan records the distance driven so far in ``log.replans_at_m``."""
        if replanned and s == 0.0:
            log.end = "stalled"
            return None
        log.replans_at_m.append(self._state.path_m)
        path = self._plan_to(goal)
        if path is None:
            log.end = "unreachable"
        else:
            self._state.path = path
        return path

    def _plan_to(self, goal: tuple[int, int]) -> np.ndarray | None:
        """A* from the robot to ``goal`` on the current costmap; None if unreachable."""
        free, unknown, occupied = self._classes()
        cost = self._pipeline.cost(occupied, free, unknown)
        length, path = astar(cost, self._state.robot, goal, self._pipeline.search)
        return path if math.isfinite(length) else None


DRIVE_STEPS = 32  # motion steps per call of drive_steps at most (its buffers' size)


@numba.njit(cache=True, nogil=True)
def drive_steps(
    path,
    arc,
    at,
    s,
    replanned,
    step_cells,
    resolution_m,
    standable,
    steps,
    budget,
    path_m,
    map_entropy,
    log_odds,
    footprint,
    occupied_log_odds,
    occupied,
    lidar,
    known,
    counted,
    unknown_lo,
    unknown_hi,
    known_counted,
    n_counted,
    stop_at_seen_goal,
    free_log_odds,
    out_coverage,
    out_entropy,
    out_changed,
):
    """The motion steps of :meth:`Driving._drive_stepwise` from path cell ``at`` at arc
    position ``s``, until the robot arrives, the decision ends, the path is blocked (the
    caller re-plans) or the buffers are full (the caller calls again).

    Args:
        path, arc: (k, 2) int64 cells and their arc positions; step_cells: a motion step.
        replanned: ``path`` was just planned, so the first step does not test it (as the
            stepwise loop steps on after a re-plan).
        standable: ground-truth cells the robot may stand on (:func:`advance`).
        steps, budget, path_m, map_entropy: the episode's counts so far and its step budget.
        log_odds: (rows, cols) belief, updated; footprint, occupied_log_odds: the blocked
            test (:func:`path_blocked`); occupied: ground truth; lidar: the LiDAR's
            :attr:`~beexp.sim.perception.sensing.Lidar.kernel_state`.
        known, counted, unknown_lo, unknown_hi, known_counted, n_counted: the coverage count
            (:func:`beexp.sim.maps.world.update_known`) and the number of observable cells.
        stop_at_seen_goal, free_log_odds: the old rule that ends a decision once its goal is
            no frontier cell (:func:`is_frontier_cell`).
        out_coverage, out_entropy: receive the coverage and map entropy after each step;
            out_changed: the changed cells of every scan, in order.

    Returns:
        (status, at, s, steps, path_m, map_entropy, known_counted, steps taken, changed
        cells written, steps the ground truth held back); status ``ARRIVED``, ``ENDED`` (the
        goal not reached), ``BLOCKED`` or ``PAUSED``.
    """
    flat = log_odds.reshape(-1)
    nodes = lidar[0].shape[0]
    goal_row, goal_col = path[-1, 0], path[-1, 1]
    taken = written = held = 0
    while True:
        if taken == out_coverage.shape[0] or written + nodes > out_changed.shape[0]:
            return PAUSED, at, s, steps, path_m, map_entropy, known_counted, taken, written, held
        if not replanned and path_blocked(path[at:], log_odds, footprint, occupied_log_odds):
            return BLOCKED, at, s, steps, path_m, map_entropy, known_counted, taken, written, held
        replanned = False
        stop, end, target = advance(path, arc, at, s, step_cells, standable, 0, 0)
        held += stop < end
        path_m += (target - s) * resolution_m
        s, at = target, stop
        steps += 1
        delta, n = scan_into(occupied, path[at, 0], path[at, 1], lidar, flat, out_changed[written:])
        map_entropy += delta
        cells = out_changed[written : written + n]
        written += n
        known_counted += update_known(flat, cells, known, counted, unknown_lo, unknown_hi)
        out_coverage[taken] = known_counted / n_counted if n_counted else 1.0
        out_entropy[taken] = map_entropy
        taken += 1
        status = -1
        if s >= arc[-1]:
            status = ARRIVED
        elif steps >= budget:
            status = ENDED
        elif stop < end and not path_blocked(path[at:], log_odds, footprint, occupied_log_odds):
            status = ENDED  # held back by ground truth the belief does not show: give up
        elif stop_at_seen_goal and not is_frontier_cell(
            log_odds, goal_row, goal_col, free_log_odds, unknown_lo, unknown_hi
        ):
            status = ENDED
        if status >= 0:
            return status, at, s, steps, path_m, map_entropy, known_counted, taken, written, held


@numba.njit(cache=True, nogil=True)
def advance(path, arc, at, s, step_cells, standable, d_row, d_col):
    """One motion step of ``step_cells`` along ``path`` from arc position ``s`` (cells) at
    path cell ``at`` (:meth:`beexp.sim.env.ExplorationEnv._drive`).

    The robot passes every path cell up to ``s + step_cells`` (the path's end at most) unless
    the ground truth does not let it stand on the next one; it stops at the last cell it may
    stand on, and scans from the path cell nearest to where it stopped.

    Args:
        path: (k, 2) int64 cells; arc: (k,) float64 path length from ``path[0]`` to each.
        standable: (rows, cols) bool ground-truth cells the robot can stand on.
        d_row, d_col: the pose error in cells (:meth:`beexp.sim.navigation.pose.PoseError.
            offset`): path cell ``p`` is the true cell ``p - (d_row, d_col)``.

    Returns:
        (stop, end, target): the path cell it scans from, the last cell the step would pass
        unhindered, and its new arc position (``stop < end``: held back).
    """
    target = min(s + step_cells, arc[-1])
    end = np.searchsorted(arc, target, side="right") - 1  # the last cell passed
    rows, cols = standable.shape
    stop = at
    while stop < end:
        row, col = path[stop + 1, 0] - d_row, path[stop + 1, 1] - d_col
        if not (0 <= row < rows and 0 <= col < cols and standable[row, col]):
            break
        stop += 1
    if stop < end:  # never step onto ground truth the robot cannot stand on
        target = max(arc[stop], s)
    elif end + 1 < arc.shape[0] and arc[end + 1] - target < target - arc[end]:
        stop = end + 1  # stopped nearer to the next cell: scan from there
    return stop, end, target
