"""The costmap of Eq. 3.14 (thesis §3.5): what a cell costs the planner to enter.

``C(c) = ∞·[occupied or within the robot radius] + w_inflation·(falling with obstacle
distance) + w_unknown·[unknown] + w_unit``; :mod:`beexp.sim.planning` searches it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from beexp.errors import BeexpError
from beexp.sim.distance import obstacle_distance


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
    """Cell costs of Eq. 3.14, (rows, cols) float64, ``inf`` for impassable cells.

    Args:
        occupied, free, unknown: (rows, cols) bool belief classes.
        resolution_m: cell size in metres.
        config: weights.
    """
    return _costmap(
        obstacle_distance(occupied),
        free,
        unknown,
        occupied,
        config.robot_radius_m / resolution_m,
        config.inflation_radius_m / resolution_m,
        config.w_inflation,
        config.w_unknown,
        config.w_unit,
        config.plan_through_unknown,
    )


@numba.njit(cache=True, nogil=True)
def _costmap(
    dist, free, unknown, occupied, radius, reach, w_inflation, w_unknown, w_unit, through_unknown
):
    rows, cols = dist.shape
    cost = np.empty((rows, cols))
    for r in range(rows):
        for c in range(cols):
            d = dist[r, c]
            passable = free[r, c] or (through_unknown and unknown[r, c])
            if not passable or occupied[r, c] or d <= radius:
                cost[r, c] = np.inf
                continue
            value = w_unit
            if reach > radius and d < reach:
                value += w_inflation * (reach - d) / (reach - radius)
            if through_unknown and unknown[r, c]:
                value += w_unknown
            cost[r, c] = value
    return cost
