"""The env with every hot kernel replaced by its plain twin.

``PlainExplorationEnv`` (its decisions prepared by ``PlainDecisionPipeline``) runs the same
decision and motion loop as :class:`beexp.sim.env.ExplorationEnv`, but scans with per-beam
marching and Eq. 3.3 written out, finds frontiers with cell loops and
``scipy.ndimage.label``, computes the costmap from scratch, plans with
``scipy.sparse.csgraph.dijkstra`` and scores with closed-form entropies. It exists to measure
what the kernels buy (``make bench``) and as a readable statement of the pipeline; equal-cost
path ties may be broken differently, so trajectories need not match step for step.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

from beexp.errors import BeexpError
from beexp.sim.candidates.frontiers import frontier_mask_plain, representative_candidates_plain
from beexp.sim.decision import DecisionPipeline
from beexp.sim.env import ExplorationEnv
from beexp.sim.navigation.costmap import costmap
from beexp.sim.navigation.motion import Driving
from beexp.sim.navigation.planning import ShortestPaths, grid_graph, path_length_cells, trace_path
from beexp.sim.perception.rays import trace_visible_plain
from beexp.sim.perception.sensing import integrate_scan_plain, shannon_map_entropy
from beexp.sim.scoring.information import information_gain_plain


class PlainDecisionPipeline(DecisionPipeline):
    """:class:`~beexp.sim.decision.DecisionPipeline` on the plain twins of its stages."""

    def candidates(self, free, unknown, occupied):
        c = self.config.frontier
        mask = frontier_mask_plain(free, unknown, occupied, c)
        labels, _ = ndimage.label(mask, np.ones((3, 3), bool))
        cells = np.argwhere(mask).astype(np.int64)
        return representative_candidates_plain(
            cells, labels[mask].astype(np.int64) - 1, c.block_cells(mask.shape)
        )

    def cost(self, occupied, free, unknown):
        c = self.config
        return costmap(occupied, free, unknown, c.resolution_m, c.planner)

    def distances(self, cost, robot, candidates):
        cols = cost.shape[1]
        start = robot[0] * cols + robot[1]
        dist, predecessors = csgraph_dijkstra(
            grid_graph(cost, robot), indices=start, return_predecessors=True
        )
        parent = np.where(predecessors < 0, -1, predecessors).astype(np.int64)
        goals = [int(row) * cols + int(col) for row, col in candidates]
        paths = [trace_path(parent, g, cols) if np.isfinite(dist[g]) else None for g in goals]
        length = np.array([np.inf if p is None else path_length_cells(p) for p in paths])
        return ShortestPaths(dist[goals], length, lambda i: paths[i])

    def information(self, log_odds, occupied, candidates):
        return information_gain_plain(
            log_odds, occupied, candidates, self.gain.scorers, self.gain.trie
        )


class PlainExplorationEnv(ExplorationEnv):
    """:class:`~beexp.sim.env.ExplorationEnv` on the plain twins of its kernels."""

    _drive = Driving._drive_stepwise  # the drive loop in Python, scanning with _scan below

    def __init__(self, render_mode=None, **kwargs):
        super().__init__(render_mode, **kwargs)
        if self._uncertainty.enabled:
            raise BeexpError(
                "the plain env has the thesis' exact sensor and known pose: set the noise to 0"
            )

    @cached_property
    def _pipeline(self) -> PlainDecisionPipeline:
        return PlainDecisionPipeline(self.config, self.shape, self._gain)

    def _scan(self) -> float:
        occupied = self._world.occupied
        cells = trace_visible_plain(occupied, *self._state.robot, self._lidar.trie, True)
        before = shannon_map_entropy(self._log_odds)
        old = self._log_odds.copy()
        self._log_odds[...] = integrate_scan_plain(
            self._log_odds, sorted(cells), occupied, self._lidar.model
        )
        self._changes.append(np.flatnonzero(self._log_odds != old))
        _, lo, hi = self._log_odds_thresholds
        known = self._log_odds.reshape(-1)[self._world.observable]
        self._state.known_observable = int(np.count_nonzero((known < lo) | (known > hi)))
        return shannon_map_entropy(self._log_odds) - before
