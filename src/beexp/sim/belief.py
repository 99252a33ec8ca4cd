"""The belief's classes: free, unknown and occupied cells by occupancy probability (§4.3.1,
Eq. 3.5), the thresholds every later stage (frontiers, costmap, coverage) reads them with, and
:class:`BeliefView`, the probabilities and classes of a log-odds grid kept up to date from the
cells that changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beexp.errors import BeexpError
from beexp.sim.sensing import probability


@dataclass(frozen=True)
class Thresholds:
    """Belief classes in percent of occupancy probability (§4.3.1, Eq. 3.5).

    free: p·100 ≤ free_tol; unknown: unknown_lo ≤ p·100 ≤ unknown_hi; occupied: p·100 ≥ obs_tol.
    Cells between the bands are none of the three.
    """

    free_tol: float = 35.0
    unknown_lo: float = 45.0
    unknown_hi: float = 55.0
    obs_tol: float = 70.0

    def __post_init__(self):
        bands = (self.free_tol, self.unknown_lo, self.unknown_hi, self.obs_tol)
        if not (
            0 <= self.free_tol < self.unknown_lo <= 50 <= self.unknown_hi < self.obs_tol <= 100
        ):
            raise BeexpError(
                f"thresholds free_tol/unknown_lo/unknown_hi/obs_tol={bands}: need "
                "0 <= free_tol < unknown_lo <= 50 <= unknown_hi < obs_tol <= 100"
            )

    def classify(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(free, unknown, occupied) bool masks of a probability grid ``p`` in [0, 1]."""
        pct = p * 100.0
        return (
            pct <= self.free_tol,
            (pct >= self.unknown_lo) & (pct <= self.unknown_hi),
            pct >= self.obs_tol,
        )


def percent_to_log_odds(percent: float) -> float:
    """logit(percent / 100), ±inf at 0 and 100."""
    p = percent / 100.0
    if p <= 0.0:
        return -math.inf
    if p >= 1.0:
        return math.inf
    return math.log(p / (1.0 - p))


class ChangeLog:
    """The cells whose log odds changed, scan after scan, in order; each reader keeps its own
    place (:meth:`since`), so every one of them sees every change once (or more: a cell can
    change in several scans, and readers' updates are idempotent)."""

    def __init__(self):
        self._parts: list[np.ndarray] = []
        self._last: tuple[int, int, np.ndarray] | None = None  # readers often ask alike

    def append(self, cells: np.ndarray) -> None:
        """Record ``cells`` (flat indices, copied)."""
        if len(cells):
            self._parts.append(np.array(cells, np.int64))

    def __len__(self) -> int:
        """The place after the last change (for :meth:`since`)."""
        return len(self._parts)

    def since(self, place: int) -> tuple[np.ndarray, int]:
        """(cells recorded after ``place`` — read-only, shared by readers asking alike —,
        the new place)."""
        end = len(self._parts)
        if self._last is None or self._last[:2] != (place, end):
            parts = self._parts[place:]
            cells = (
                parts[0] if len(parts) == 1 else np.concatenate(parts or [np.zeros(0, np.int64)])
            )
            self._last = (place, end, cells)
        return self._last[2], end


class BeliefView:
    """Occupancy probabilities (Eq. 3.4) and classes (Eq. 3.5) of a log-odds grid, brought up
    to date at the cells a :class:`ChangeLog` recorded: the same values as classifying the
    whole grid (numpy gives a cell the same bits whatever the array around it), in time
    that grows with the changes, not the map.

    Attributes (read-only, (rows, cols); a refresh may replace them): ``probability``
    float64, ``free``, ``unknown``, ``occupied`` bool.
    """

    def __init__(self, log_odds: np.ndarray, thresholds: Thresholds, log: ChangeLog):
        self._log_odds = log_odds.reshape(-1)
        self._thresholds = thresholds
        self._log = log
        self._place = 0
        self.probability = probability(log_odds)
        self.free, self.unknown, self.occupied = thresholds.classify(self.probability)

    def refresh(self) -> BeliefView:
        """Apply the changes recorded since the last refresh; returns self."""
        cells, self._place = self._log.since(self._place)
        if len(cells) * 5 > self._log_odds.size:  # many (a cell costs ~5 of a full pass)
            self.probability = probability(self._log_odds.reshape(self.probability.shape))
            self.free, self.unknown, self.occupied = self._thresholds.classify(self.probability)
        elif len(cells):
            p = probability(self._log_odds[cells])
            self.probability.reshape(-1)[cells] = p
            for grid, value in zip(
                (self.free, self.unknown, self.occupied),
                self._thresholds.classify(p),
                strict=True,
            ):
                grid.reshape(-1)[cells] = value
        return self
