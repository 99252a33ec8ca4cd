"""The belief's classes: free, unknown and occupied cells by occupancy probability (§4.3.1,
Eq. 3.5), the thresholds every later stage (frontiers, costmap, coverage) reads them with, and
:class:`BeliefView`, the probabilities and classes of a log-odds grid kept up to date from the
cells that changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from beexp.errors import BeexpError
from beexp.sim.perception.memo import memo_slot, new_memo
from beexp.sim.perception.sensing import occupancy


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
    whole grid with :meth:`Thresholds.classify` (one kernel, :func:`_classify_cells`, the
    per-cell twin of it), in time that grows with the changes, not the map.

    Attributes (read-only, (rows, cols), updated in place): ``probability`` float64,
    ``free``, ``unknown``, ``occupied`` bool.
    """

    def __init__(self, log_odds: np.ndarray, thresholds: Thresholds, log: ChangeLog):
        self._log_odds = log_odds  # the env's grid itself, no view: a copied env keeps it
        self._bands = (
            thresholds.free_tol,
            thresholds.unknown_lo,
            thresholds.unknown_hi,
            thresholds.obs_tol,
        )
        self._log = log
        self._place = 0
        self._memo = new_memo(4)
        self._every_cell = np.arange(log_odds.size)
        self.probability = np.empty(log_odds.shape)
        self.free, self.unknown, self.occupied = (np.empty(log_odds.shape, np.bool_) for _ in "fuo")
        self._classify(self._every_cell)

    def refresh(self) -> BeliefView:
        """Apply the changes recorded since the last refresh; returns self."""
        cells, self._place = self._log.since(self._place)
        # The log repeats a cell once per scan that changed it: past a map's worth of
        # entries, one pass over every cell is less work.
        self._classify(self._every_cell if len(cells) > len(self._every_cell) else cells)
        return self

    def _classify(self, cells: np.ndarray) -> None:
        _classify_cells(
            self._log_odds.reshape(-1),
            cells,
            self.probability.reshape(-1),
            self.free.reshape(-1),
            self.unknown.reshape(-1),
            self.occupied.reshape(-1),
            *self._bands,
            *self._memo,
        )


@numba.njit(cache=True, nogil=True)
def _classify_cells(
    log_odds,
    cells,
    probability,
    free,
    unknown,
    occupied,
    free_tol,
    unknown_lo,
    unknown_hi,
    obs_tol,
    memo_keys,
    memo_values,
):
    """Probability (Eq. 3.4) and classes (Eq. 3.5) of the flat ``cells`` from their log odds,
    written into the flat grids: :meth:`Thresholds.classify` of :func:`occupancy`, per cell,
    each distinct log odds evaluated once (a memo, :mod:`beexp.sim.perception.memo`: (p, free,
    unknown, occupied) per value)."""
    for j in cells:
        value = log_odds[j]
        slot, fresh = memo_slot(memo_keys, value)
        if slot < 0 or fresh:
            p = occupancy(value)
            pct = p * 100.0
            is_free, is_occupied = pct <= free_tol, pct >= obs_tol
            is_unknown = pct >= unknown_lo and pct <= unknown_hi
            if slot < 0:  # the memo is full: evaluate every time
                probability[j], free[j], unknown[j], occupied[j] = (
                    p,
                    is_free,
                    is_unknown,
                    is_occupied,
                )
                continue
            memo_values[slot, 0], memo_values[slot, 1] = p, is_free
            memo_values[slot, 2], memo_values[slot, 3] = is_unknown, is_occupied
        probability[j] = memo_values[slot, 0]
        free[j] = memo_values[slot, 1] != 0.0
        unknown[j] = memo_values[slot, 2] != 0.0
        occupied[j] = memo_values[slot, 3] != 0.0
