"""What an episode has changed so far, besides the belief: the robot's cell, its path and goal,
and the episode's tallies (motion and decision steps, distance, collisions, map entropy,
coverage). One object, :class:`EpisodeState`, that the env creates at ``reset`` and the drive
loop (:class:`beexp.sim.navigation.motion.Driving`) advances; the belief (log-odds grid,
known cells, change log) is the env's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class EpisodeState:
    """The robot and the episode's tallies (docs/simulation.md, "Motion").

    Attributes:
        robot: the cell the robot believes it is on (row, col).
        budget: motion steps allowed this episode (``EnvConfig.budget``).
        path: the path the robot follows, (n, 2) int64 cells; at reset its cell alone.
        goal: the candidate it drives to (None before the first decision).
        steps: motion steps so far.
        decisions: decisions so far.
        collisions: motion steps stopped short by the ground truth (docs/noise.md).
        path_m: metres driven.
        map_entropy: the belief's Shannon entropy (nats, Eq. 3.10 summed).
        known_observable: known cells among the map's observable ones.
        coverage: ``known_observable`` over the observable cells (§5.1.1).
    """

    robot: tuple[int, int]
    budget: int
    path: np.ndarray
    map_entropy: float
    goal: tuple[int, int] | None = None
    steps: int = 0
    decisions: int = 0
    collisions: int = 0
    path_m: float = 0.0
    known_observable: int = 0
    coverage: float = 0.0
