"""Tests of beexp.sim.scoring.entropy: per-cell entropies and Prelec weighting, checked against
the closed forms of Eq. 3.10–3.13 (H_B(½) = ln 2, α = 1 is Shannon, Rényi limits), against
50-digit mpmath references, against a table of H_B values recomputed from the formula, and the
numba kernel against the vectorised scorers.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.sim.perception.sensing import logit, probability
from beexp.sim.scoring.entropy import (
    behavioral_entropy,
    cell_entropies,
    entropy_codes,
    prelec_beta,
    prelec_weight,
    renyi_entropy,
    shannon_entropy,
)
from beexp.sim.scoring.scorers import Scorer

FAST = settings(max_examples=80, deadline=None, database=None)
LN2 = math.log(2.0)
ALPHAS = st.floats(0.05, 20.0)
PROBS = st.floats(1e-6, 1.0 - 1e-6)


def shannon_closed(p):
    """H_S(p) = −p ln p − (1−p) ln(1−p), 0 at the ends (Eq. 3.10), written out in Python."""
    return -sum(x * math.log(x) for x in (p, 1.0 - p) if x > 0)


def behavioral_closed(p, alpha):
    """H_B(p) = −w(p) ln w(p) − w(1−p) ln w(1−p), w(p) = exp(−β(−ln p)^α), β = (ln 2)^(1−α)."""
    beta = LN2 ** (1.0 - alpha)
    total = 0.0
    for x, ln_x in (
        (p, math.log(p) if p > 0 else 0.0),
        (1.0 - p, math.log1p(-p) if p < 1 else 0.0),
    ):
        if 0.0 < x < 1.0:
            w = math.exp(-beta * (-ln_x) ** alpha)
            if w > 0.0:
                total -= w * math.log(w)
    return total


# ----------------------------------------------------------------------------- closed forms


@FAST
@given(ALPHAS)
def test_behavioral_entropy_at_one_half_is_ln2(alpha):
    assert float(behavioral_entropy(0.5, alpha)) == pytest.approx(LN2, rel=1e-12)


@FAST
@given(ALPHAS)
def test_prelec_fixed_point_at_one_half(alpha):
    assert float(prelec_weight(0.5, alpha)) == pytest.approx(0.5, rel=1e-12)
    assert float(prelec_beta(alpha)) == pytest.approx(LN2 ** (1.0 - alpha), rel=1e-12)


@FAST
@given(st.floats(1e-300, 1.0), ALPHAS)
def test_prelec_weight_matches_formula(p, alpha):
    beta = LN2 ** (1.0 - alpha)
    expected = math.exp(-beta * (-math.log(p)) ** alpha)
    assert float(prelec_weight(p, alpha)) == pytest.approx(expected, rel=1e-12, abs=1e-300)


def test_prelec_weight_ends():
    for alpha in (0.2, 1.0, 5.0):
        assert float(prelec_weight(0.0, alpha)) == 0.0
        assert float(prelec_weight(1.0, alpha)) == 1.0


@FAST
@given(st.floats(0.0, 1.0))
def test_alpha_one_is_shannon(p):
    expected = shannon_closed(p)
    assert float(behavioral_entropy(p, 1.0)) == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert float(shannon_entropy(p)) == pytest.approx(expected, rel=1e-12, abs=1e-15)


@FAST
@given(PROBS, ALPHAS)
def test_behavioral_entropy_matches_its_definition(p, alpha):
    expected = behavioral_closed(p, alpha)
    assert float(behavioral_entropy(p, alpha)) == pytest.approx(expected, rel=1e-9, abs=1e-15)
    assert 0.0 <= float(behavioral_entropy(p, alpha)) <= LN2 + 1e-15


def complement_pair(p):
    """(p', q') with q' = 1 − p' exactly in floating point (Sterbenz: 1 − q' is exact for
    q' ≥ ½), so a symmetry test checks the function, not the rounding of ``1 − p``."""
    q = 1.0 - min(p, 1.0 - p)
    return 1.0 - q, q


@FAST
@given(PROBS, ALPHAS, st.floats(0.05, 10.0).filter(lambda g: abs(g - 1.0) > 1e-9))
def test_entropies_are_symmetric(p, alpha, gamma):
    p, q = complement_pair(p)
    for f in (
        lambda x: behavioral_entropy(x, alpha),
        shannon_entropy,
        lambda x: renyi_entropy(x, gamma),
    ):
        assert float(f(q)) == pytest.approx(float(f(p)), rel=1e-13, abs=1e-300)


# Accuracy against 50-digit references (mpmath), over p ∈ [1e-12, 1 − 1e-12] on a log scale at
# both ends and γ up to 1e-9 from 1, where the plain forms lose digits.
mp.mp.dps = 50
TAIL_PROBS = st.one_of(
    st.floats(-12.0, math.log10(0.5)).map(lambda e: 10.0**e),
    st.floats(-12.0, math.log10(0.5)).map(lambda e: 1.0 - 10.0**e),
)
NEAR_ONE_GAMMAS = st.one_of(
    st.floats(-9.0, -1.0).map(lambda e: 1.0 + 10.0**e),
    st.floats(-9.0, -1.0).map(lambda e: 1.0 - 10.0**e),
    st.floats(0.05, 10.0).filter(lambda g: abs(g - 1.0) > 1e-3),
)


def mp_shannon(p):
    p = mp.mpf(p)
    return -(p * mp.log(p) + (1 - p) * mp.log(1 - p))


def mp_behavioral(p, alpha):
    p, alpha = mp.mpf(p), mp.mpf(alpha)
    beta = mp.log(2) ** (1 - alpha)
    total = mp.mpf(0)
    for x in (p, 1 - p):
        t = beta * (-mp.log(x)) ** alpha
        total += mp.exp(-t) * t
    return total


def mp_renyi(p, gamma):
    p, gamma = mp.mpf(p), mp.mpf(gamma)
    return mp.log(p**gamma + (1 - p) ** gamma) / (1 - gamma)


def close(value, reference, rel=1e-12):
    return abs(float(value) - reference) <= rel * abs(reference) + 1e-300


@FAST
@given(TAIL_PROBS)
def test_shannon_entropy_is_accurate(p):
    assert close(shannon_entropy(p), mp_shannon(p))


@FAST
@given(TAIL_PROBS, st.floats(0.05, 20.0))
def test_behavioral_entropy_is_accurate(p, alpha):
    assert close(behavioral_entropy(p, alpha), mp_behavioral(p, alpha))


@FAST
@given(TAIL_PROBS, NEAR_ONE_GAMMAS)
def test_renyi_entropy_is_accurate(p, gamma):
    assert close(renyi_entropy(p, gamma), mp_renyi(p, gamma))


@FAST
@given(st.floats(-27.0, 27.0), NEAR_ONE_GAMMAS, st.floats(0.05, 20.0))
def test_cell_entropy_kernel_is_accurate_from_log_odds(lo, gamma, alpha):
    """The kernel takes log odds: p = σ(l) exactly in 50 digits, every entropy to 1e-12."""
    p = 1 / (1 + mp.exp(-mp.mpf(lo)))
    kinds, params = entropy_codes(
        [Scorer("shannon"), Scorer("behavioral", alpha), Scorer("renyi", gamma)]
    )
    got = cell_entropies(np.array([lo]), kinds, params)[:, 0]
    assert close(got[0], mp_shannon(p))
    assert close(got[1], mp_behavioral(p, alpha))
    assert close(got[2], mp_renyi(p, gamma))


def test_entropies_vanish_at_certainty():
    for p in (0.0, 1.0):
        assert float(shannon_entropy(p)) == 0.0
        for alpha in (0.2, 1.0, 5.0):
            assert float(behavioral_entropy(p, alpha)) == 0.0


# Closed-form entropies at p_free = 0.3: "seen once" is σ(logit 0.3) = 0.3, the clamp σ(−4)
# (docs/calibration.md).
ALPHA_COLUMNS = (0.2, 0.5, 1.0, 2.0, 5.0)
TABLE_SEEN_ONCE = (0.688, 0.669, 0.611, 0.411, 0.025)
# The formula gives H_B(σ(−4); 2) = 0.000475, which rounds to 0.000, not 0.001.
FORMULA_AT_CLAMP = (0.607, 0.415, 0.090, 0.000, 0.000)


@pytest.mark.parametrize("alpha, value", list(zip(ALPHA_COLUMNS, TABLE_SEEN_ONCE, strict=True)))
def test_design_table_free_seen_once(alpha, value):
    p = float(probability(np.float64(logit(0.3))))
    h = float(behavioral_entropy(p, alpha))
    assert round(h, 3) == value
    assert h == pytest.approx(behavioral_closed(p, alpha), rel=1e-12)


@pytest.mark.parametrize("alpha, value", list(zip(ALPHA_COLUMNS, FORMULA_AT_CLAMP, strict=True)))
def test_design_table_at_clamp(alpha, value):
    p = float(probability(np.float64(-4.0)))
    assert round(p, 3) == 0.018
    h = float(behavioral_entropy(p, alpha))
    assert round(h, 3) == value
    assert h == pytest.approx(behavioral_closed(p, alpha), rel=1e-9, abs=1e-18)


# The clamp of simulation version 2 (±20, docs/calibration.md): a free cell seen 24 times.
FORMULA_AT_WIDE_CLAMP = (0.363, 0.090, 0.000, 0.000, 0.000)


@pytest.mark.parametrize(
    "alpha, value", list(zip(ALPHA_COLUMNS, FORMULA_AT_WIDE_CLAMP, strict=True))
)
def test_behavioral_entropy_at_the_default_clamp(alpha, value):
    from beexp.sim.perception.sensing import SensorModel

    p = float(probability(np.float64(SensorModel.log_odds_min)))
    h = float(behavioral_entropy(p, alpha))
    assert round(h, 3) == value
    assert close(h, mp_behavioral(p, alpha))


def test_design_table_clamp_alpha_2_printed_value_disagrees_with_formula():
    """H_B at the clamp for α = 2 is 4.75e-4: it rounds to 0.000, not to 0.001."""
    h = float(behavioral_entropy(float(probability(np.float64(-4.0))), 2.0))
    assert h == pytest.approx(4.750e-4, rel=1e-3)
    assert round(h, 3) != 0.001


def test_design_table_seen_twice_row_uses_two_free_updates():
    # "free seen twice, p = 0.155": the printed values are those of σ(2·logit 0.3) = 0.1552.
    p = float(probability(np.float64(2 * logit(0.3))))
    assert round(p, 3) == 0.155
    got = [round(float(behavioral_entropy(p, a)), 3) for a in ALPHA_COLUMNS]
    assert got == [0.673, 0.608, 0.432, 0.073, 0.001]


@FAST
@given(st.floats(1e-4, 1.0 - 1e-4))
def test_renyi_tends_to_shannon(p):
    h = shannon_closed(p)
    for gamma in (1.0 - 1e-6, 1.0 + 1e-6):
        assert float(renyi_entropy(p, gamma)) == pytest.approx(h, abs=1e-6)


@FAST
@given(st.floats(0.01, 0.99))
def test_renyi_closed_forms(p):
    # Plain closed forms, accurate where p² + q² and √p + √q are not near 1.
    assert float(renyi_entropy(p, 2.0)) == pytest.approx(
        -math.log(p * p + (1 - p) * (1 - p)), rel=1e-12, abs=1e-15
    )
    assert float(renyi_entropy(p, 0.5)) == pytest.approx(
        2.0 * math.log(math.sqrt(p) + math.sqrt(1 - p)), rel=1e-12, abs=1e-15
    )


def test_renyi_at_one_half_is_ln2():
    for gamma in (0.3, 0.5, 2.0, 3.0, 10.0):
        assert float(renyi_entropy(0.5, gamma)) == pytest.approx(LN2, rel=1e-12)


# ----------------------------------------------------------------------------- kernels


SCORER_SPECS = (
    "shannon",
    "behavioral:0.2",
    "behavioral:0.5",
    "behavioral:0.8",
    "behavioral:1",
    "behavioral:2",
    "behavioral:3",
    "behavioral:5",
    "renyi:0.5",
    "renyi:2",
    "renyi:3",
)


def test_cell_entropies_match_vectorised_scorers():
    rng = np.random.default_rng(42)
    log_odds = np.concatenate([rng.uniform(-6.0, 6.0, 4000), [-6.0, 6.0, 0.0, 1e-9, -1e-9]])
    scorers = [Scorer.parse(s) for s in SCORER_SPECS]
    kinds, params = entropy_codes(scorers)
    got = cell_entropies(log_odds, kinds, params)
    assert got.shape == (len(scorers), len(log_odds))
    p = probability(log_odds)
    for k, scorer in enumerate(scorers):
        np.testing.assert_allclose(
            got[k], scorer.entropy(p), rtol=1e-12, atol=0, err_msg=str(scorer)
        )


def test_entropy_codes():
    specs = ("shannon", "behavioral:0.2", "renyi:3")
    kinds, params = entropy_codes([Scorer.parse(s) for s in specs])
    np.testing.assert_array_equal(kinds, [0, 1, 2])
    np.testing.assert_array_equal(params, [1.0, 0.2, 3.0])
    assert kinds.dtype == np.int64 and params.dtype == np.float64
