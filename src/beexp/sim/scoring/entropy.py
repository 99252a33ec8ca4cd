"""Per-cell entropies of a Bernoulli cell with occupancy probability ``p`` (thesis §3.4), the
measures a scorer ranks candidates by (:mod:`beexp.sim.scoring.scorers`):

* Shannon ``H_S(p) = -p ln p - (1-p) ln(1-p)`` (Eq. 3.10),
* Rényi of order γ ``H_R(p) = ln(p^γ + (1-p)^γ) / (1 - γ)``,
* behavioral ``H_B(p) = -w(p) ln w(p) - w(1-p) ln w(1-p)`` with the Prelec weighting
  ``w(p) = exp(-β (-ln p)^α)`` and ``β = (ln 2)^(1-α)`` (Eq. 3.11–3.13),

their kernel codes and per-cell kernel (:func:`cell_entropies`), and the check that a
parameter keeps them finite at a log-odds clamp (:func:`check_entropy`).
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from beexp.errors import BeexpError

LN2 = math.log(2.0)


# The entropies a scorer (beexp.sim.scoring.scorers) can rank candidates by, and their kernel codes.
SHANNON, BEHAVIORAL, RENYI = "shannon", "behavioral", "renyi"
ENTROPY_KINDS = (SHANNON, BEHAVIORAL, RENYI)
_KIND_CODE = {SHANNON: 0, BEHAVIORAL: 1, RENYI: 2}


def entropy(kind: str, param: float | None, p):
    """The per-cell entropy ``kind`` (with α or γ as ``param``), vectorised over ``p``."""
    if kind == SHANNON:
        return shannon_entropy(p)
    if kind == BEHAVIORAL:
        return behavioral_entropy(p, param)
    if kind == RENYI:
        return renyi_entropy(p, param)
    raise BeexpError(f"{kind!r} is not an entropy: allowed {', '.join(ENTROPY_KINDS)}")


def prelec_beta(alpha):
    """β(α) = (ln 2)^(1-α), the fixed point w(½) = ½ of the Bernoulli case (Eq. 3.13)."""
    return LN2 ** (1.0 - np.asarray(alpha, np.float64))


def prelec_weight(p, alpha):
    """Prelec probability weighting w(p) = exp(-β (-ln p)^α) (Eq. 3.12)."""
    p = np.asarray(p, np.float64)
    with np.errstate(divide="ignore"):
        return np.exp(-prelec_beta(alpha) * (-np.log(p)) ** alpha)


def _weighted_term(neg_ln_x, alpha):
    # -w(x) ln w(x) = w(x) · t with t = β (-ln x)^α (Eq. 3.12); 0 at x = 0 (t = ∞) and x = 1.
    with np.errstate(invalid="ignore", over="ignore"):
        t = prelec_beta(alpha) * neg_ln_x**alpha
        return np.where(np.isfinite(t), np.exp(-t) * t, 0.0)


def _log_p_and_q(p):
    """(ln p, ln(1 − p)) to full relative precision: ``1 − p`` is never formed inside a log."""
    with np.errstate(divide="ignore"):
        return np.log(p), np.log1p(-p)


def behavioral_entropy(p, alpha):
    """Behavioral entropy of a Bernoulli cell, H_B(p) in nats (Eq. 3.11 with Eq. 3.12–3.13)."""
    ln_p, ln_q = _log_p_and_q(np.asarray(p, np.float64))
    return _weighted_term(-ln_p, alpha) + _weighted_term(-ln_q, alpha)


def shannon_entropy(p):
    """Shannon entropy of a Bernoulli cell, H_S(p) in nats (Eq. 3.10)."""
    p = np.asarray(p, np.float64)
    ln_p, ln_q = _log_p_and_q(p)
    with np.errstate(invalid="ignore"):
        h = -(p * ln_p + (1.0 - p) * ln_q)
    return np.nan_to_num(h, nan=0.0)


def renyi_entropy(p, gamma):
    """Rényi entropy of order γ ≠ 1 of a Bernoulli cell, ``ln(p^γ + (1−p)^γ) / (1 − γ)`` nats.

    Written as ``log1p(S) / (1 − γ)`` with ``S = p^γ + q^γ − 1 = p·expm1((γ−1) ln p) +
    q·expm1((γ−1) ln q)``, so it keeps full precision for γ near 1 (where S → 0 and the plain
    form loses every digit) and for p near 0 or 1.
    """
    p = np.asarray(p, np.float64)
    q = 1.0 - p
    ln_p, ln_q = _log_p_and_q(p)
    g = float(gamma)
    with np.errstate(invalid="ignore", over="ignore"):
        s = np.where(p > 0, p * np.expm1((g - 1.0) * ln_p), 0.0) + np.where(
            q > 0, q * np.expm1((g - 1.0) * ln_q), 0.0
        )
        # Far from 1 the sum of powers itself is the accurate form (S near −1 would cancel).
        total = np.exp(g * ln_p) + np.exp(g * ln_q)
        return np.where(s > -0.5, np.log1p(s), np.log(total)) / (1.0 - g)


def entropy_codes(scorers) -> tuple[np.ndarray, np.ndarray]:
    """Kernel encoding of entropy scorers: (kinds int64 (K,), params float64 (K,))."""
    kinds = np.array([_KIND_CODE[s.kind] for s in scorers], np.int64)
    params = np.array([1.0 if s.param is None else s.param for s in scorers], np.float64)
    return kinds, params


@numba.njit(cache=True, nogil=True)
def cell_entropy(lo, kind, param):
    # Per-cell entropy from the log odds lo, the scalar twin of shannon_entropy,
    # behavioral_entropy and renyi_entropy: ln p = -log1p(e^-lo), ln q = -log1p(e^lo),
    # p = σ(lo), q = σ(-lo), so neither 1 - p nor a log near 1 loses digits.
    neg_ln_p = math.log1p(math.exp(-lo))
    neg_ln_q = math.log1p(math.exp(lo))
    p = 1.0 / (1.0 + math.exp(-lo))
    q = 1.0 / (1.0 + math.exp(lo))
    if kind == 0:
        return p * neg_ln_p + q * neg_ln_q
    if kind == 1:
        beta = math.exp((1.0 - param) * math.log(LN2))
        t1 = beta * neg_ln_p**param
        t2 = beta * neg_ln_q**param
        return math.exp(-t1) * t1 + math.exp(-t2) * t2
    s = p * math.expm1((1.0 - param) * neg_ln_p) + q * math.expm1((1.0 - param) * neg_ln_q)
    if s > -0.5:
        return math.log1p(s) / (1.0 - param)
    return math.log(math.exp(-param * neg_ln_p) + math.exp(-param * neg_ln_q)) / (1.0 - param)


@numba.njit(cache=True, nogil=True)
def cell_entropies(log_odds, kinds, params):
    """(K, n) entropies of the cells with log odds ``log_odds`` (n,) under K entropy scorers."""
    out = np.empty((kinds.shape[0], log_odds.shape[0]))
    for j in range(log_odds.shape[0]):
        for k in range(kinds.shape[0]):
            out[k, j] = cell_entropy(log_odds[j], kinds[k], params[k])
    return out


# The log odds an entropy is checked at: the clamp's ends, the prior 0 (p = ½, where a
# Rényi entropy of high order underflows) and points between (the beliefs values lie there).
_CHECK_POINTS = 257


def _checked_log_odds(log_odds_min: float, log_odds_max: float) -> np.ndarray:
    return np.concatenate(
        [np.linspace(log_odds_min, log_odds_max, _CHECK_POINTS), [0.0, log_odds_min, log_odds_max]]
    )


@functools.lru_cache(maxsize=4096)
def entropy_is_finite(kind: str, param, log_odds_min: float, log_odds_max: float) -> bool:
    """Whether the kernel's per-cell entropy ``kind`` (α or γ ``param``) is finite at every
    log odds a belief clamped to [log_odds_min, log_odds_max] can hold: what the env sums.

    The behavioral term ``β (−ln p)^α`` grows with −ln p, largest at a clamp's end, and
    overflows there for large α; the Rényi sum ``p^γ + (1−p)^γ`` is smallest at p = ½ and
    underflows to 0 for large γ (a log of 0); beyond |log odds| ≈ 709 every entropy's
    ``exp`` overflows.
    """
    lo = _checked_log_odds(float(log_odds_min), float(log_odds_max))
    kinds = np.array([_KIND_CODE[kind]], np.int64)
    params = np.array([1.0 if param is None else float(param)], np.float64)
    with np.errstate(all="ignore"):
        return bool(np.isfinite(cell_entropies(lo, kinds, params)).all())


def largest_finite_param(kind: str, log_odds_min: float, log_odds_max: float) -> float:
    """The largest α (``behavioral``) or γ (``renyi``) whose entropy is finite on the clamp
    (:func:`entropy_is_finite`), to 4 significant digits rounded down (so it is allowed
    itself); NaN when not even 2 is."""
    good, bad = 2.0, 4.0
    if not entropy_is_finite(kind, good, log_odds_min, log_odds_max):
        return math.nan
    while entropy_is_finite(kind, bad, log_odds_min, log_odds_max):
        good, bad = bad, 2 * bad
        if bad > 1e300:
            return math.inf
    while bad - good > good * 1e-9:
        mid = 0.5 * (good + bad)
        finite = entropy_is_finite(kind, mid, log_odds_min, log_odds_max)
        good, bad = (mid, bad) if finite else (good, mid)
    digits = 10 ** (math.floor(math.log10(good)) - 3)
    return float(f"{math.floor(good / digits) * digits:.4g}")


def largest_finite_clamp() -> float:
    """The largest L such that every entropy is finite on the clamp [−L, L] (Shannon's
    ``exp(|log odds|)`` overflows beyond), to 4 significant digits rounded down."""
    good, bad = 1.0, 2000.0
    while bad - good > 1e-6:
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if entropy_is_finite(SHANNON, None, -mid, mid) else (good, mid)
    return math.floor(good * 10) / 10


def check_entropy(kind: str, param, log_odds_min: float, log_odds_max: float) -> None:
    """Refuse (one-line BeexpError) an entropy that is not finite on the log-odds clamp
    [log_odds_min, log_odds_max] (:func:`entropy_is_finite`), naming the allowed range."""
    if entropy_is_finite(kind, param, log_odds_min, log_odds_max):
        return
    clamp = f"[{float(log_odds_min)}, {float(log_odds_max)}]"
    if not entropy_is_finite(SHANNON, None, log_odds_min, log_odds_max):
        limit = largest_finite_clamp()
        raise BeexpError(
            f"log-odds clamp {clamp}: the entropies overflow beyond ±{limit} log odds; need "
            f"-{limit} <= log_odds_min < 0 < log_odds_max <= {limit}"
        )
    top = largest_finite_param(kind, log_odds_min, log_odds_max)
    name = "alpha" if kind == BEHAVIORAL else "gamma"
    allowed = "(0, {top}]" if kind == BEHAVIORAL else "(0, 1) or (1, {top}]"
    raise BeexpError(
        f"scorer {kind}:{float(param)!r}: {name} must lie in {allowed.format(top=top)} for the "
        f"log-odds clamp {clamp} (beyond, the {kind} entropy of a cell overflows)"
    )
