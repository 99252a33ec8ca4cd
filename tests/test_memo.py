"""Tests of beexp.sim.perception.memo (the entropy memo by log-odds value) and of the kernels using
it: a memo of any size, full or roomy, changes no bit of their results."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.errors import BeexpError
from beexp.sim.perception.memo import MEMO_SLOTS, memo_slot, new_memo
from beexp.sim.perception.rays import build_ray_trie
from beexp.sim.perception.sensing import probability
from beexp.sim.scoring.information import InformationGain, information_gain_plain
from beexp.sim.scoring.scorers import Scorer

FAST = settings(max_examples=60, deadline=None, database=None)


@FAST
@given(st.lists(st.floats(-10, 10, allow_nan=False), max_size=40), st.sampled_from([1, 4, 64]))
def test_memo_slot_gives_each_key_one_slot_until_full(keys_in, size):
    keys = np.full(size, np.nan)
    seen = {}
    for key in keys_in:
        slot, fresh = memo_slot(keys, key)
        if key in seen:
            assert (slot, fresh) == (seen[key], False)
        elif len(seen) == size:  # full: no slot, nothing stored
            assert (slot, fresh) == (-1, False)
        else:
            assert fresh and slot not in seen.values() and keys[slot] == key
            seen[key] = slot
    assert np.count_nonzero(~np.isnan(keys)) == len(seen)


def test_memo_slot_refuses_non_finite_keys_and_sizes_the_table():
    keys, values = new_memo(3)
    assert keys.shape == (MEMO_SLOTS,) and values.shape == (MEMO_SLOTS, 3)
    for key in (np.inf, -np.inf, np.nan, 1e12):
        assert memo_slot(keys, key) == (-1, False)
    assert np.isnan(keys).all()
    # ±0 share a slot: every kernel uses the log odds inside exp(±l) only, where they agree.
    assert memo_slot(keys, 0.0)[0] == memo_slot(keys, -0.0)[0]


@FAST
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_information_gain_is_bit_identical_when_its_memo_empties(seed, continuous):
    """A memo with room for one candidate's cells only empties between candidates (with
    beliefs of continuous values, at almost every one): no bit of the gains changes."""
    rng = np.random.default_rng(seed)
    scorers = [Scorer.parse(s) for s in ("behavioral:0.2", "shannon", "renyi:2", "behavioral:5")]
    trie = build_ray_trie(40, 6.0)
    shape = (20, 24)
    roomy = InformationGain(scorers, trie, shape)
    tight = InformationGain(scorers, trie, shape)
    tight._memo = new_memo(tight._memo[1].shape[1], len(trie.d_row))
    log_odds = np.zeros(shape)
    for _ in range(4):  # beliefs on a few values, as in an episode, and some off them
        changed = rng.random(shape) < 0.3
        values = [-4.0, -0.85, 0.85, 1.7, rng.uniform(-4, 4)]
        log_odds[changed] = (
            rng.uniform(-4, 4, changed.sum()) if continuous else rng.choice(values, changed.sum())
        )
        blocked = probability(log_odds) >= 0.7
        n = int(rng.integers(0, 12))
        candidates = np.stack(
            [rng.integers(0, shape[0], n), rng.integers(0, shape[1], n)], axis=1
        ).astype(np.int64)
        got = roomy(log_odds, blocked, candidates)
        np.testing.assert_array_equal(got, tight(log_odds, blocked, candidates))
        expected = information_gain_plain(log_odds, blocked, candidates, scorers, trie)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_information_gain_refuses_a_belief_that_is_not_finite(bad):
    gain = InformationGain([Scorer.parse("shannon")], build_ray_trie(16, 3.0), (9, 9))
    log_odds = np.zeros((9, 9))
    log_odds[4, 5] = bad
    with pytest.raises(BeexpError, match="not finite"):
        gain(log_odds, np.zeros((9, 9), bool), np.array([[4, 4]], np.int64))
