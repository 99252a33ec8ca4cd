"""The costmap of Eq. 3.14 (thesis §3.5): what a cell costs the planner to enter.

``C(c) = ∞·[occupied or within the robot radius] + w_inflation·(falling with obstacle
distance) + w_unknown·[unknown] + w_unit``; :mod:`beexp.sim.navigation.planning` searches it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from beexp.errors import BeexpError
from beexp.sim.navigation.distance import squared_obstacle_distance


@dataclass(frozen=True)
class PlannerConfig:
    """Costmap weights of Eq. 3.14.

    Attributes:
        robot_radius_m: cells within this distance of an occupied cell are impassable.
        inflation_radius_m: the soft inflation cost falls linearly from ``w_inflation`` at the
            robot radius to 0 at this distance.
        w_inflation: weight of the soft inflation cost.
        w_unknown: extra cost of an unknown cell (only when ``plan_through_unknown``).
        w_unit: cost of every passable cell (> 0; also scales the octile heuristic).
        plan_through_unknown: allow unknown cells in paths at ``+w_unknown`` (Eq. 3.14 gives them
            a finite cost); False: known-free cells only.
    """

    robot_radius_m: float = 0.15
    inflation_radius_m: float = 0.5
    w_inflation: float = 1.0
    w_unknown: float = 5.0
    w_unit: float = 1.0
    plan_through_unknown: bool = True

    def __post_init__(self):
        if self.robot_radius_m < 0 or self.inflation_radius_m < self.robot_radius_m:
            raise BeexpError(
                f"robot_radius_m={self.robot_radius_m}, inflation_radius_m="
                f"{self.inflation_radius_m}: need 0 <= robot radius <= inflation radius"
            )
        if not self.w_unit > 0 or self.w_inflation < 0 or self.w_unknown < 0:
            raise BeexpError(
                f"costmap weights w_unit={self.w_unit}, w_inflation={self.w_inflation}, "
                f"w_unknown={self.w_unknown}: need w_unit > 0 and the others >= 0"
            )


def costmap(occupied, free, unknown, resolution_m: float, config: PlannerConfig) -> np.ndarray:
    """Cell costs of Eq. 3.14, (rows, cols) float64, ``inf`` for impassable cells, computed
    from scratch (the plain twin of :class:`Costmap`, which keeps them up to date).

    Args:
        occupied, free, unknown: (rows, cols) bool belief classes.
        resolution_m: cell size in metres.
        config: weights.
    """
    return _costmap(
        squared_obstacle_distance(occupied),
        free,
        unknown,
        occupied,
        *_weights(resolution_m, config),
    )


def _weights(resolution_m: float, config: PlannerConfig) -> tuple:
    """The costmap kernel's arguments after the belief: radii in cells, then the weights."""
    return (
        config.robot_radius_m / resolution_m,
        config.inflation_radius_m / resolution_m,
        config.w_inflation,
        config.w_unknown,
        config.w_unit,
        config.plan_through_unknown,
    )


UPDATE_SHARE = 8  # update cell by cell when fewer than 1/UPDATE_SHARE of the cells changed


class Costmap:
    """The costmap of Eq. 3.14 of a changing belief, kept up to date from the cells that
    changed.

    A cell's cost depends on its distance to the nearest occupied cell only while that
    distance is within the robot or inflation radius. So squared distances are kept only up
    to ``k = ⌈max(radii)⌉`` cells (``inf`` beyond, where the cost is the same as for any
    larger distance): a newly occupied cell lowers them in its disc of radius ``k``, and the
    cost is recomputed where a distance fell or a cell's class changed; when a cell stops
    being occupied (never in this simulator: a cell's belief only moves toward its ground
    truth, so the occupied set only grows) everything is recomputed. Each call equals
    :func:`costmap` on the same belief exactly (tests/test_costmap.py, test_incremental.py).

    Args:
        shape: (rows, cols) of the belief.
        resolution_m: cell size in metres.
        config: weights.
    """

    def __init__(self, shape, resolution_m: float, config: PlannerConfig):
        self._weights = _weights(resolution_m, config)
        k = math.ceil(max(self._weights[0], self._weights[1]))
        d = np.arange(-k, k + 1)
        d_row, d_col = (a.ravel() for a in np.meshgrid(d, d, indexing="ij"))
        keep = d_row**2 + d_col**2 <= k * k
        self._disc = np.stack([d_row[keep], d_col[keep]], axis=1).astype(np.int64)
        self._occupied = np.zeros(shape, np.bool_)  # the occupied cells the distances know
        self._d2 = np.full(shape, np.inf)  # truncated squared distances, inf beyond k
        self._cost = None  # the last costs, kept for an update

    def __call__(self, occupied, free, unknown, changed=None) -> np.ndarray:
        """Cell costs of the belief with classes ``occupied``, ``free``, ``unknown``; valid
        until the next call (the array is updated in place then).

        Args:
            changed: flat indices of every cell whose class changed since the previous call
                (None: any may have; every cost is recomputed).
        """
        # Updating a cell costs ~10 times a cell of the full pass: update only when few changed.
        few = changed is not None and len(changed) * UPDATE_SHARE < self._d2.size
        if (
            not few
            or self._cost is None
            or not _update(
                np.asarray(changed, np.int64),
                occupied,
                free,
                unknown,
                self._occupied,
                self._d2,
                self._cost,
                self._disc,
                *self._weights,
            )
        ):
            _track_obstacles(occupied, self._occupied, self._d2, self._disc)
            self._cost = _costmap(self._d2, free, unknown, occupied, *self._weights)
        return self._cost


@numba.njit(cache=True, nogil=True)
def _update(
    changed,
    occupied,
    free,
    unknown,
    known,
    d2,
    cost,
    disc,
    radius,
    reach,
    w_inflation,
    w_unknown,
    w_unit,
    through_unknown,
):
    """Bring ``d2`` and ``cost`` up to the belief at the ``changed`` cells: a newly occupied
    cell lowers the distances in its disc (and the costs where they fell), every changed cell
    gets its cost again. Returns False, having changed nothing, if a known occupied cell is no
    longer occupied (the caller recomputes everything)."""
    rows, cols = d2.shape
    weights = (radius, reach, w_inflation, w_unknown, w_unit, through_unknown)
    for j in changed:
        r, c = j // cols, j % cols
        if known[r, c] and not occupied[r, c]:
            return False
    for j in changed:
        r, c = j // cols, j % cols
        if occupied[r, c] and not known[r, c]:
            known[r, c] = True
            for k in range(disc.shape[0]):
                rr, cc = r + disc[k, 0], c + disc[k, 1]
                if 0 <= rr < rows and 0 <= cc < cols:
                    value = float(disc[k, 0] ** 2 + disc[k, 1] ** 2)
                    if value < d2[rr, cc]:
                        d2[rr, cc] = value
                        cost[rr, cc] = _cell_cost(
                            d2[rr, cc], free[rr, cc], unknown[rr, cc], occupied[rr, cc], weights
                        )
        cost[r, c] = _cell_cost(d2[r, c], free[r, c], unknown[r, c], occupied[r, c], weights)
    return True


@numba.njit(cache=True, nogil=True)
def _stamp(d2, row, col, disc):
    rows, cols = d2.shape
    for k in range(disc.shape[0]):
        r, c = row + disc[k, 0], col + disc[k, 1]
        if 0 <= r < rows and 0 <= c < cols:
            d2[r, c] = min(d2[r, c], float(disc[k, 0] ** 2 + disc[k, 1] ** 2))


@numba.njit(cache=True, nogil=True)
def _track_obstacles(occupied, known, d2, disc):
    """Bring the truncated squared distances ``d2`` of the occupied cells ``known`` up to
    ``occupied``: stamp the discs of new cells; recompute everything if a cell was removed."""
    rows, cols = occupied.shape
    removed = False
    for r in range(rows):
        for c in range(cols):
            if occupied[r, c] and not known[r, c]:
                _stamp(d2, r, c, disc)
                known[r, c] = True
            elif known[r, c] and not occupied[r, c]:
                removed = True
    if removed:
        d2[:] = np.inf
        for r in range(rows):
            for c in range(cols):
                known[r, c] = occupied[r, c]
                if occupied[r, c]:
                    _stamp(d2, r, c, disc)


@numba.njit(cache=True, nogil=True)
def _cell_cost(d2, free, unknown, occupied, weights):
    """Eq. 3.14 for one cell of the given classes at squared obstacle distance ``d2``
    (``weights``: the tuple of :func:`_weights`)."""
    radius, reach, w_inflation, w_unknown, w_unit, through_unknown = weights
    d = math.sqrt(d2)
    passable = free or (through_unknown and unknown)
    if not passable or occupied or d <= radius:
        return np.inf
    value = w_unit
    if reach > radius and d < reach:
        value += w_inflation * (reach - d) / (reach - radius)
    if through_unknown and unknown:
        value += w_unknown
    return value


@numba.njit(cache=True, nogil=True)
def _costmap(
    d2, free, unknown, occupied, radius, reach, w_inflation, w_unknown, w_unit, through_unknown
):
    """Eq. 3.14 from the squared obstacle distances ``d2`` (exact where the radii need them)."""
    rows, cols = d2.shape
    weights = (radius, reach, w_inflation, w_unknown, w_unit, through_unknown)
    cost = np.empty((rows, cols))
    for r in range(rows):
        for c in range(cols):
            cost[r, c] = _cell_cost(d2[r, c], free[r, c], unknown[r, c], occupied[r, c], weights)
    return cost
