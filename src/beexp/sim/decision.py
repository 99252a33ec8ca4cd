"""One decision of the env before it is taken: the pipeline that prepares it
(:class:`DecisionPipeline`: candidates, costmap, shortest paths, information gain, thesis
§4.3), what it prepares (:class:`PreparedDecision`), the choice a scorer makes among the
candidates (:func:`choose`, Eq. 4.7), and the goals a decision could not move the robot
toward (:class:`FailedGoals`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from beexp.sim.candidates.frontier_tracking import FrontierTracker
from beexp.sim.navigation.costmap import Costmap
from beexp.sim.navigation.planning import (
    SearchWorkspace,
    ShortestPaths,
    reached_goals,
    shortest_paths,
)
from beexp.sim.perception.belief import ChangeLog
from beexp.sim.scoring.information import InformationGain
from beexp.sim.scoring.scorers import Scorer, check_utility_rows
from beexp.sim.settings import EnvConfig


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


class DecisionPipeline:
    """The stages that prepare a decision from the belief (thesis §4.3): the frontier
    candidates (§4.3.1), the costmap (Eq. 3.14), the shortest paths to the candidates (§3.5)
    and their information gain (Eq. 4.3), each kept incrementally from the episode's change
    log. One per env and map shape; :meth:`start` begins an episode.

    Each stage is a method the plain twin overrides
    (:class:`beexp.sim.plain.PlainDecisionPipeline`), and :meth:`prepare` calls them in one
    order: candidates, cost, distances, information.
    """

    def __init__(self, config: EnvConfig, shape, gain: InformationGain):
        self.config = config
        self.shape = tuple(shape)
        self.gain = gain  # the information gain of the shape (kept gains: per episode)
        self.search = SearchWorkspace(self.shape)

    def start(self, changes: ChangeLog) -> None:
        """A new episode whose scans append to ``changes``."""
        c = self.config
        self.changes = changes
        self.frontiers = FrontierTracker(self.shape, c.frontier)
        self.costmap = Costmap(self.shape, c.resolution_m, c.planner)
        self.failed_goals = FailedGoals()
        self._frontier_place = None  # where each stage stands in the change log (None: the
        self._cost_place = 0  # first call reads every cell)
        self._gain_place = None

    def prepare(self, classes, log_odds, robot, analysis) -> PreparedDecision:
        """The next decision from the belief's ``classes`` (free, unknown, occupied) and
        ``log_odds`` with the robot on ``robot``: the candidates it can reach (less the
        failed goals), their path lengths, gains and gains per metre (Eq. 4.6), and the
        candidate each α of ``analysis`` = (alphas, their gain rows) would choose."""
        c = self.config
        free, unknown, occupied = classes
        candidates = self.candidates(free, unknown, occupied)
        cost = self.cost(occupied, free, unknown)
        paths = self.distances(cost, robot, candidates)
        feasible = reached_goals(candidates, paths.dist, *robot)
        feasible = self.failed_goals.keep(candidates, feasible, robot)
        candidates = candidates[feasible]
        path_m = paths.length[feasible] * c.resolution_m
        gain = self.information(log_odds, occupied, candidates)
        gain_per_metre = gain / np.maximum(path_m, c.resolution_m)  # Eq. 4.6
        check_utility_rows(gain_per_metre, self.gain.scorers)  # never act on a non-finite one
        choices = {}
        if len(candidates):
            alphas, rows = analysis
            best = candidates[np.argmax(gain_per_metre[rows], axis=1)].tolist()
            choices = {a: (r, c) for a, (r, c) in zip(alphas, best, strict=True)}
        return PreparedDecision(
            candidates,
            path_m,
            gain_per_metre,
            lambda i: paths.trace(int(feasible[i])),
            choices,
            gain,
        )

    def candidates(self, free, unknown, occupied) -> np.ndarray:
        """The frontier candidates, (n, 2) int64 cells (§4.3.1)."""
        changed = None
        if self._frontier_place is not None:
            changed, _ = self.changes.since(self._frontier_place)
        self._frontier_place = len(self.changes)
        return self.frontiers(free, unknown, occupied, changed)

    def cost(self, occupied, free, unknown) -> np.ndarray:
        """The costmap of the belief (Eq. 3.14)."""
        changed, self._cost_place = self.changes.since(self._cost_place)
        return self.costmap(occupied, free, unknown, changed)

    def distances(self, cost, robot, candidates) -> ShortestPaths:
        """Shortest paths from ``robot`` to the candidates on ``cost`` (§3.5)."""
        return shortest_paths(cost, robot, candidates, self.search)

    def information(self, log_odds, occupied, candidates) -> np.ndarray:
        """(K, n) information gain of the candidates for every entropy scorer (Eq. 4.3)."""
        changed = None  # the first call of an episode copies the whole belief
        if self._gain_place is not None:
            changed, _ = self.changes.since(self._gain_place)
        self._gain_place = len(self.changes)
        return self.gain(log_odds, occupied, candidates, changed)
