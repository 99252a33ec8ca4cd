"""The belief's classes: free, unknown and occupied cells by occupancy probability (§4.3.1,
Eq. 3.5), the thresholds every later stage (frontiers, costmap, coverage) reads them with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beexp.errors import BeexpError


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
