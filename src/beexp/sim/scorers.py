"""How a decision ranks its frontier candidates: the scorer of an action (DESIGN.md §3).

Every scorer gives each candidate a utility, and the decision takes the candidate of highest
utility (Eq. 4.7) — one arg max for every kind:

| kind | utility of candidate f | thesis |
| --- | --- | --- |
| ``behavioral:α``, ``shannon``, ``renyi:γ`` | gain per metre, I(f) / length of η(x, f) | Eq. 4.6 |
| ``nearest`` | − planned path length (m) | the nearest-frontier baseline |
| ``nearest_euclidean`` | − straight-line distance from the robot (m) | |
| ``random`` | 0 for one candidate drawn uniformly, −∞ for the others | the random baseline |

Ties go to the first candidate. A random choice has no utility to report (NaN).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beexp.errors import BeexpError
from beexp.sim.information import (
    BEHAVIORAL,
    ENTROPY_KINDS,
    RENYI,
    SHANNON,
    check_entropy,
    entropy,
)
from beexp.sim.sensing import SensorModel

NEAREST, NEAREST_EUCLIDEAN, RANDOM = "nearest", "nearest_euclidean", "random"
SCORER_KINDS = (*ENTROPY_KINDS, NEAREST, NEAREST_EUCLIDEAN, RANDOM)


@dataclass(frozen=True)
class Scorer:
    """A scorer: its kind and parameter (α for ``behavioral``, γ for ``renyi``)."""

    kind: str
    param: float | None = None

    def __post_init__(self):
        if self.kind not in SCORER_KINDS:
            raise BeexpError(f"scorer kind {self.kind!r}: allowed {', '.join(SCORER_KINDS)}")
        if self.param is not None and not math.isfinite(self.param):
            raise BeexpError(f"scorer {self.kind}:{self.param}: the parameter must be finite")
        if self.kind == BEHAVIORAL and not (self.param is not None and self.param > 0):
            raise BeexpError(f"behavioral entropy alpha={self.param}: alpha must be > 0")
        if self.kind == RENYI and not (
            self.param is not None and self.param > 0 and self.param != 1
        ):
            raise BeexpError(f"renyi entropy order gamma={self.param}: must be > 0 and != 1")
        if self.kind in (SHANNON, NEAREST, NEAREST_EUCLIDEAN, RANDOM) and self.param is not None:
            raise BeexpError(f"scorer {self.kind!r} takes no parameter, got {self.param}")
        if self.kind in (BEHAVIORAL, RENYI):
            # finite at the default clamp; EnvConfig checks again at its own
            check_entropy(self.kind, self.param, SensorModel.log_odds_min, SensorModel.log_odds_max)

    @classmethod
    def parse(cls, spec: str | Scorer) -> Scorer:
        """Parse ``"behavioral:0.2"``, ``"renyi:2"``, ``"shannon"``, ``"nearest"``,
        ``"nearest_euclidean"``, ``"random"``."""
        if isinstance(spec, Scorer):
            return spec
        kind, _, param = str(spec).partition(":")
        try:
            value = float(param) if param else None
        except ValueError:
            raise BeexpError(f"scorer {spec!r}: parameter {param!r} is not a number") from None
        return cls(kind.strip(), value)

    @property
    def uses_information(self) -> bool:
        return self.kind in ENTROPY_KINDS

    @property
    def reports_utility(self) -> bool:
        """Whether the utility of the chosen candidate means something (not for ``random``)."""
        return self.kind != RANDOM

    @property
    def alpha(self) -> float:
        """The Prelec α this scorer stands for (Shannon is α = 1), NaN for the others."""
        if self.kind == BEHAVIORAL:
            return float(self.param)
        return 1.0 if self.kind == SHANNON else math.nan

    def __str__(self) -> str:
        return self.kind if self.param is None else f"{self.kind}:{float(self.param)!r}"

    def entropy(self, p):
        """The per-cell entropy this scorer sums (Eq. 4.3), vectorised over ``p``."""
        if not self.uses_information:
            raise BeexpError(f"scorer {self} does not use an entropy")
        return entropy(self.kind, self.param, p)

    def utilities(
        self,
        gain_per_metre: np.ndarray | None,
        path_m: np.ndarray,
        euclidean_m,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """The utility of each of the n candidates (see the module table).

        Args:
            gain_per_metre: (n,) this scorer's Eq. 4.6 row (entropy scorers; else unused).
            path_m: (n,) planned path lengths, metres.
            euclidean_m: a callable giving the (n,) straight-line distances (only
                ``nearest_euclidean`` calls it).
            rng: the env's generator (only ``random`` draws from it: one integer).
        """
        if self.kind == RANDOM:
            row = np.full(len(path_m), -np.inf)
            row[int(rng.integers(len(path_m)))] = 0.0
            return row
        if self.kind == NEAREST:
            row = -path_m
        elif self.kind == NEAREST_EUCLIDEAN:
            row = -euclidean_m()
        else:
            row = gain_per_metre
        check_utilities(row, self)
        return row


def check_utilities(utility: np.ndarray, scorer) -> None:
    """Refuse (one-line BeexpError) utilities that are not all finite: no decision is taken
    on a NaN or an infinity (``scorer`` names them in the message; ``random``'s −∞ for the
    candidates it did not draw are its own and never checked). Cheap: one pass over the
    decision's (n,) or (K, n) candidates."""
    utility = np.asarray(utility)
    if utility.size and not np.isfinite(utility).all():
        bad = utility[~np.isfinite(utility)].flat[0]
        raise BeexpError(
            f"scorer {scorer}: a candidate's utility is {bad} (not finite); the decision is "
            "refused (an entropy overflowed, or a path length or belief is not finite)"
        )


def check_utility_rows(utility: np.ndarray, scorers) -> None:
    """:func:`check_utilities` for a decision's (K, n) utilities, row k of ``scorers[k]``
    (the env's entropy scorers, analysis α included), naming the first row with a bad value."""
    utility = np.asarray(utility)
    if utility.size and not np.isfinite(utility).all():
        k = int(np.flatnonzero(~np.isfinite(utility).all(axis=1))[0])
        check_utilities(utility[k], scorers[k])
