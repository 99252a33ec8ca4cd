"""One decision of the env before it is taken: the prepared candidates and their scores
(:class:`PreparedDecision`), the choice a scorer makes among them (:func:`choose`, Eq. 4.7),
and the goals a decision could not move the robot toward (:class:`FailedGoals`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from beexp.sim.scoring.scorers import Scorer


@dataclass
class PreparedDecision:
    """What the env prepared for the next decision: feasible candidates and their scores."""

    candidates: np.ndarray  # (n, 2) int64, reachable frontier candidates
    path_m: np.ndarray  # (n,) float64 planned path length
    gain_per_metre: np.ndarray  # (K, n) float64, IG / path length per entropy scorer (Eq. 4.6)
    path_to: Callable[[int], np.ndarray]  # candidate index → its planned path, (k, 2) cells
    alpha_choices: dict = field(default_factory=dict)  # α → candidate (row, col)
    gain: np.ndarray | None = None  # (K, n) float64, IG (nats) per entropy scorer


def choose(
    scorer: Scorer,
    decision: PreparedDecision,
    entropy_scorers: tuple[Scorer, ...],
    euclidean_m: Callable[[], np.ndarray],
    rng: np.random.Generator,
    resolution_m: float,
) -> tuple[int | None, float]:
    """The candidate ``scorer`` picks — the arg max of its utilities (Eq. 4.7,
    :meth:`beexp.sim.scoring.scorers.Scorer.utilities`) — and that utility (NaN when the scorer
    reports none); (None, NaN) when there is no candidate.

    ``entropy_scorers`` name the rows of ``decision.gain_per_metre`` and ``decision.gain``;
    ``euclidean_m()`` gives the straight-line distance to each candidate, on demand."""
    if len(decision.candidates) == 0:
        return None, math.nan
    per_metre = gain = None
    if scorer.uses_information:
        row = entropy_scorers.index(scorer.information_scorer)
        per_metre, gain = decision.gain_per_metre[row], decision.gain[row]
    utilities = scorer.utilities(per_metre, decision.path_m, euclidean_m, rng, gain, resolution_m)
    pick = int(np.argmax(utilities))
    return pick, float(utilities[pick]) if scorer.reports_utility else math.nan


class FailedGoals:
    """The goals a decision could not move the robot toward, while the robot stays on the
    cell where they failed: the same belief would choose them again, so they are no
    candidates until the robot has moved (docs/simulation.md, "Motion")."""

    def __init__(self):
        self.goals: set[tuple[int, int]] = set()
        self.at: tuple[int, int] | None = None  # the robot's cell when they failed

    def add(self, goal: tuple[int, int], robot: tuple[int, int]) -> None:
        """``goal``'s decision ended (held back, stalled or unreachable) with the robot still
        on ``robot``; a goal failed from another cell starts the set afresh."""
        if self.at != robot:
            self.goals, self.at = set(), robot
        self.goals.add(goal)

    def keep(self, candidates: np.ndarray, feasible: np.ndarray, robot) -> np.ndarray:
        """``feasible`` (indices into ``candidates``) less the failed goals while the robot
        is on their cell; once it has moved, every goal counts again."""
        if not self.goals:
            return feasible
        if self.at != robot:
            self.goals, self.at = set(), None
            return feasible
        keep = [(int(candidates[i, 0]), int(candidates[i, 1])) not in self.goals for i in feasible]
        return feasible[np.asarray(keep, bool)]
