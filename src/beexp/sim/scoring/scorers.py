"""How a decision ranks its frontier candidates: the scorer of an action (docs/scorers.md).

Every scorer gives each candidate a utility, and the decision takes the candidate of highest
utility (Eq. 4.7) — one arg max for every kind:

| kind | utility of candidate f | thesis |
| --- | --- | --- |
| ``behavioral:α``, ``shannon``, ``renyi:γ`` | gain per metre, I(f) / length of η(x, f) | Eq. 4.6 |
| ``behavioral:α/m^λ`` (any entropy kind) | I(f) / length^λ: λ = 1 is Eq. 4.6, 0 the gain alone | |
| ``nearest`` | − planned path length (m) | the nearest-frontier baseline |
| ``nearest_euclidean`` | − straight-line distance from the robot (m) | |
| ``random`` | 0 for one candidate drawn uniformly, −∞ for the others | the random baseline |

Ties go to the first candidate. A random choice has no utility to report (NaN). The length
power λ is the heuristics' tuning knob beside α (docs/scorers.md, "Tuned heuristic"); a length
below one cell counts as one cell, as in Eq. 4.6's denominator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beexp.errors import BeexpError
from beexp.sim.perception.sensing import SensorModel
from beexp.sim.scoring.entropy import (
    BEHAVIORAL,
    ENTROPY_KINDS,
    RENYI,
    SHANNON,
    check_entropy,
    entropy,
)

NEAREST, NEAREST_EUCLIDEAN, RANDOM = "nearest", "nearest_euclidean", "random"
SCORER_KINDS = (*ENTROPY_KINDS, NEAREST, NEAREST_EUCLIDEAN, RANDOM)
LENGTH_POWER = "/m^"  # the spec's separator before λ: "behavioral:0.5/m^1.5"
MAX_LENGTH_POWER = 10.0


@dataclass(frozen=True)
class Scorer:
    """A scorer: its kind, parameter (α for ``behavioral``, γ for ``renyi``) and, for the
    entropy kinds, the power λ of the path length the gain is divided by (1: Eq. 4.6)."""

    kind: str
    param: float | None = None
    length_power: float = 1.0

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
        power = self.length_power
        if isinstance(power, bool) or not isinstance(power, (int, float)):
            raise BeexpError(f"scorer {self.kind}: length power {power!r} is not a number")
        if power != 1.0 and not self.uses_information:
            raise BeexpError(
                f"scorer {self.kind!r} takes no length power (only "
                f"{', '.join(ENTROPY_KINDS)} do), got {power}"
            )
        if not 0.0 <= power <= MAX_LENGTH_POWER:
            raise BeexpError(
                f"scorer {self.kind}: length power {power} outside [0, {MAX_LENGTH_POWER:g}]"
            )
        object.__setattr__(self, "length_power", float(power))
        if self.kind in (BEHAVIORAL, RENYI):
            # finite at the default clamp; EnvConfig checks again at its own
            check_entropy(self.kind, self.param, SensorModel.log_odds_min, SensorModel.log_odds_max)

    @classmethod
    def parse(cls, spec: str | Scorer) -> Scorer:
        """Parse ``"behavioral:0.2"``, ``"renyi:2"``, ``"shannon"``, ``"nearest"``,
        ``"nearest_euclidean"``, ``"random"``; an entropy kind may end in ``/m^λ``
        (``"behavioral:0.5/m^1.5"``, ``"shannon/m^0"``)."""
        if isinstance(spec, Scorer):
            return spec
        body, separator, power_text = str(spec).partition(LENGTH_POWER)
        kind, _, param = body.partition(":")
        try:
            value = float(param) if param else None
        except ValueError:
            raise BeexpError(f"scorer {spec!r}: parameter {param!r} is not a number") from None
        power = 1.0
        if separator:
            try:
                power = float(power_text)
            except ValueError:
                raise BeexpError(
                    f"scorer {spec!r}: length power {power_text!r} is not a number"
                ) from None
            if not math.isfinite(power):
                raise BeexpError(f"scorer {spec!r}: the length power must be finite")
        return cls(kind.strip(), value, power)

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

    @property
    def information_scorer(self) -> Scorer:
        """The scorer of the same entropy at λ = 1: the row of the env's gain matrices."""
        return Scorer(self.kind, self.param) if self.length_power != 1.0 else self

    def __str__(self) -> str:
        text = self.kind if self.param is None else f"{self.kind}:{float(self.param)!r}"
        if self.length_power != 1.0:
            text += f"{LENGTH_POWER}{self.length_power!r}"
        return text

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
        gain: np.ndarray | None = None,
        cell_m: float = 0.0,
    ) -> np.ndarray:
        """The utility of each of the n candidates (see the module table).

        Args:
            gain_per_metre: (n,) this scorer's Eq. 4.6 row (entropy scorers; else unused).
            path_m: (n,) planned path lengths, metres.
            gain, cell_m: (n,) the information gains I(f) (nats) and the cell side (m), for
                a length power λ != 1 only: the utility is then I(f) / max(length, cell)^λ.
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
        elif self.length_power == 1.0:
            row = gain_per_metre
        else:
            row = gain / np.maximum(path_m, cell_m) ** self.length_power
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
