"""Scorers (beexp.sim.scoring.scorers): parsing, and every kind's utilities against a direct
computation of what it ranks by; the choice is their arg max (Eq. 4.7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from beexp.errors import BeexpError
from beexp.sim.scoring.scorers import Scorer


@pytest.mark.parametrize(
    "spec, kind, param",
    [
        ("behavioral:0.2", "behavioral", 0.2),
        ("behavioral:5", "behavioral", 5.0),
        ("renyi:2", "renyi", 2.0),
        ("renyi:0.5", "renyi", 0.5),
        ("shannon", "shannon", None),
        ("nearest", "nearest", None),
        ("random", "random", None),
    ],
)
def test_scorer_parse_round_trip(spec, kind, param):
    scorer = Scorer.parse(spec)
    assert scorer.kind == kind and scorer.param == param
    assert str(scorer) == (spec if param is None else f"{kind}:{param!r}")  # canonical form
    assert Scorer.parse(str(scorer)) == scorer
    assert Scorer.parse(scorer) is scorer
    assert scorer.uses_information == (kind in ("shannon", "behavioral", "renyi"))


def test_scorer_alpha():
    assert Scorer.parse("behavioral:0.2").alpha == 0.2
    assert Scorer.parse("shannon").alpha == 1.0
    assert math.isnan(Scorer.parse("renyi:2").alpha)
    assert math.isnan(Scorer.parse("nearest").alpha)


@pytest.mark.parametrize(
    "spec, named",
    [
        ("behavioral:0", "0.0"),
        ("behavioral:-1", "-1.0"),
        ("behavioral", "alpha"),
        ("renyi:1", "1.0"),
        ("renyi:0", "0.0"),
        ("renyi", "gamma"),
        ("foo", "foo"),
        ("behavioral:abc", "abc"),
        ("shannon:2", "2.0"),
        ("nearest:1", "1.0"),
    ],
)
def test_scorer_parse_rejects_bad_specs(spec, named):
    with pytest.raises(BeexpError) as err:
        Scorer.parse(spec)
    message = str(err.value)
    assert "\n" not in message
    assert named in message


def test_scorer_entropy_of_a_non_entropy_scorer_raises():
    with pytest.raises(BeexpError):
        Scorer.parse("nearest").entropy(np.array([0.5]))


def test_scorer_str_round_trips_any_parameter():
    scorer = Scorer("behavioral", 0.1234567)
    assert Scorer.parse(str(scorer)) == scorer


lengths = st.integers(1, 12).flatmap(
    lambda n: arrays(np.float64, n, elements=st.floats(0.1, 50, allow_nan=False))
)


@given(lengths, st.integers(0, 2**32 - 1))
def test_every_kind_chooses_what_it_ranks_by(path_m, seed):
    n = len(path_m)
    rng = np.random.default_rng(seed)
    gain = rng.random(n) * 10
    euclid = rng.random(n) * 5

    def pick(spec, generator=None):
        row = Scorer.parse(spec).utilities(gain, path_m, lambda: euclid, generator or rng)
        return int(np.argmax(row)), row

    assert pick("nearest")[0] == int(np.argmin(path_m))  # first of the shortest paths
    assert pick("nearest_euclidean")[0] == int(np.argmin(euclid))
    choice, row = pick("behavioral:0.2")
    assert choice == int(np.argmax(gain)) and row is gain
    # random: the one integer the env's generator draws, whatever the other rows say
    drawn = int(np.random.default_rng(seed).integers(n))
    assert pick("random", np.random.default_rng(seed))[0] == drawn


def test_only_a_random_choice_reports_no_utility():
    assert not Scorer.parse("random").reports_utility
    assert all(Scorer.parse(s).reports_utility for s in ("nearest", "shannon", "renyi:2"))
    with pytest.raises(BeexpError, match="does not use an entropy"):
        Scorer.parse("nearest").entropy(np.array([0.5]))


@pytest.mark.parametrize(
    "spec, base, power",
    [
        ("behavioral:0.5/m^1.5", "behavioral:0.5", 1.5),
        ("shannon/m^0", "shannon", 0.0),
        ("renyi:2/m^2", "renyi:2.0", 2.0),
        ("behavioral:0.2/m^1", "behavioral:0.2", 1.0),
    ],
)
def test_a_length_power_parses_prints_and_keeps_the_entropy_row(spec, base, power):
    scorer = Scorer.parse(spec)
    assert scorer.length_power == power
    assert Scorer.parse(str(scorer)) == scorer
    assert str(scorer.information_scorer) == base
    assert scorer.information_scorer.length_power == 1.0
    if power == 1.0:  # the thesis' utility: the same scorer, the same text as before
        assert scorer == Scorer.parse(base) and str(scorer) == base


@pytest.mark.parametrize(
    "spec, named",
    [
        ("nearest/m^2", "nearest"),
        ("random/m^0", "random"),
        ("behavioral:0.5/m^x", "'x'"),
        ("behavioral:0.5/m^-1", "-1.0"),
        ("behavioral:0.5/m^11", "11.0"),
        ("behavioral:0.5/m^nan", "finite"),
    ],
)
def test_a_bad_length_power_is_refused_in_one_line(spec, named):
    with pytest.raises(BeexpError) as err:
        Scorer.parse(spec)
    assert "\n" not in str(err.value) and named in str(err.value)


@given(lengths, st.sampled_from([0.0, 0.5, 1.5, 2.0, 3.0]), st.integers(0, 2**32 - 1))
def test_a_length_power_divides_the_gain_by_the_length_to_that_power(path_m, power, seed):
    rng = np.random.default_rng(seed)
    gain = rng.random(len(path_m)) * 10
    cell = 0.1
    scorer = Scorer("behavioral", 0.2, power)
    row = scorer.utilities(gain / np.maximum(path_m, cell), path_m, None, rng, gain, cell)
    expected = [g / max(p, cell) ** power for g, p in zip(gain, path_m, strict=True)]
    np.testing.assert_allclose(row, expected, rtol=1e-12)
    if power == 0.0:
        assert int(np.argmax(row)) == int(np.argmax(gain))
