"""Tests of beexp.sim.scoring.information: information gain over the occlusion-aware visible
cells of each candidate, the numba kernel against its plain twin, and the information-gain cache
across changing beliefs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.sim.perception.rays import build_ray_trie
from beexp.sim.perception.sensing import probability
from beexp.sim.scoring.entropy import shannon_entropy
from beexp.sim.scoring.information import InformationGain, information_gain_plain
from beexp.sim.scoring.scorers import Scorer

LN2 = math.log(2.0)


# ----------------------------------------------------------------------------- information gain


def random_belief(rng, shape):
    log_odds = rng.uniform(-4.0, 4.0, shape)
    log_odds[rng.random(shape) < 0.3] = 0.0  # unknown cells
    return log_odds


def test_information_gain_matches_the_plain_twin_across_changing_beliefs():
    rng = np.random.default_rng(2024)
    scorers = [Scorer.parse(s) for s in ("behavioral:0.2", "shannon", "behavioral:5", "renyi:2")]
    trie = build_ray_trie(60, 8.0)
    shape = (31, 43)
    gain = InformationGain(scorers, trie, shape)
    log_odds = random_belief(rng, shape)
    for step in range(25):
        # Mutate part of the belief between calls; sometimes revert cells to an earlier value.
        changed = rng.random(shape) < rng.uniform(0.0, 0.3)
        log_odds[changed] = rng.choice([-4.0, -0.85, 0.0, 1.7, rng.uniform(-4, 4)], changed.sum())
        blocked = probability(log_odds) >= 0.7
        n = int(rng.integers(0, 20))
        candidates = np.stack(
            [rng.integers(0, shape[0], n), rng.integers(0, shape[1], n)], axis=1
        ).astype(np.int64)
        got = gain(log_odds, blocked, candidates)
        expected = information_gain_plain(log_odds, blocked, candidates, scorers, trie)
        assert got.shape == (len(scorers), n)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12, err_msg=f"step {step}")


def test_information_gain_cache_follows_a_single_cell_change():
    scorers = [Scorer.parse("behavioral:2"), Scorer.parse("shannon")]
    trie = build_ray_trie(36, 5.0)
    shape = (15, 15)
    gain = InformationGain(scorers, trie, shape)
    log_odds = np.zeros(shape)
    blocked = np.zeros(shape, bool)
    candidates = np.array([[7, 7], [7, 9]], np.int64)
    first = gain(log_odds, blocked, candidates)
    log_odds[7, 8] = -4.0  # a cell seen from both candidates
    second = gain(log_odds, blocked, candidates)
    p = float(probability(np.float64(-4.0)))
    change = np.array([float(s.entropy(p)) - LN2 for s in scorers])
    np.testing.assert_allclose(second - first, np.repeat(change[:, None], 2, axis=1), rtol=1e-12)
    log_odds[7, 8] = 0.0  # back to the first belief
    np.testing.assert_allclose(gain(log_odds, blocked, candidates), first, rtol=1e-14)


def test_information_gain_on_an_unknown_empty_grid_is_ln2_per_visible_cell():
    trie = build_ray_trie(90, 6.0)
    rows, cols = 20, 25
    scorers = [Scorer.parse(s) for s in ("behavioral:0.2", "behavioral:5", "shannon", "renyi:3")]
    gain = InformationGain(scorers, trie, (rows, cols))
    candidates = np.array([[0, 0], [10, 12], [19, 24], [3, 20]], np.int64)
    got = gain(np.zeros((rows, cols)), np.zeros((rows, cols), bool), candidates)
    for f, (row, col) in enumerate(candidates):
        cells = {
            (row + r, col + c)
            for beam in trie.beams
            for r, c in beam
            if 0 <= row + r < rows and 0 <= col + c < cols
        }
        np.testing.assert_allclose(got[:, f], len(cells) * LN2, rtol=1e-12)


def test_information_gain_excludes_the_occluding_cell():
    trie = build_ray_trie(4, 5.0)  # right, up, left, down
    scorers = [Scorer.parse("shannon")]
    shape = (11, 11)
    blocked = np.zeros(shape, bool)
    blocked[5, 7] = True
    log_odds = np.full(shape, -4.0)
    log_odds[5, 6] = 0.0  # the only unknown cell right of the candidate
    log_odds[5, 7] = 0.0  # the blocker: unknown too, but not part of V(f)
    got = InformationGain(scorers, trie, shape)(log_odds, blocked, np.array([[5, 5]], np.int64))
    h_free = float(shannon_entropy(float(probability(np.float64(-4.0)))))
    # Seen: (5, 6) unknown; the candidate and 5 cells each up, left, down, all at -4.
    assert got[0, 0] == pytest.approx(LN2 + 16 * h_free, rel=1e-12)


def test_information_gain_empty_inputs():
    trie = build_ray_trie(8, 3.0)
    gain = InformationGain([Scorer.parse("shannon")], trie, (5, 5))
    out = gain(np.zeros((5, 5)), np.zeros((5, 5), bool), np.zeros((0, 2), np.int64))
    assert out.shape == (1, 0)
    none = InformationGain([], trie, (5, 5))
    assert none(np.zeros((5, 5)), np.zeros((5, 5), bool), np.array([[2, 2]])).shape == (0, 1)


@settings(max_examples=60, deadline=None, database=None)
@given(seed=st.integers(0, 2**32 - 1), beams=st.sampled_from([8, 36, 90]))
def test_kept_gains_equal_a_fresh_computation_after_any_changes(seed, beams):
    """The gains kept from the previous call (candidates whose visibility square saw
    no change) equal computing every candidate afresh, bit for bit, after any sequence of
    changes: patches near the candidates, scattered cells, none at all."""
    rng = np.random.default_rng(seed)
    shape = tuple(int(x) for x in rng.integers(4, 45, 2))
    scorers = [Scorer.parse(s) for s in ("behavioral:0.2", "shannon", "renyi:2")]
    trie = build_ray_trie(beams, float(rng.uniform(1.5, 7.0)))
    kept = InformationGain(scorers, trie, shape)
    log_odds = np.zeros(shape)  # all unknown, as an episode starts
    pool = np.stack([rng.integers(0, n, 12) for n in shape], axis=1).astype(np.int64)
    changed = None  # the first call copies the whole belief
    for _ in range(10):
        blocked = probability(log_odds) >= 0.7
        # Candidates mostly from a fixed pool, so many persist from call to call.
        candidates = pool[rng.random(len(pool)) < 0.8]
        got = kept(log_odds, blocked, candidates, changed)
        fresh = InformationGain(scorers, trie, shape)(log_odds, blocked, candidates)
        np.testing.assert_array_equal(got, fresh)
        # A scan-like patch, a few scattered cells (with repeats), or nothing.
        r, c = (int(rng.integers(0, n)) for n in shape)
        size = int(rng.integers(0, 6))
        rr, cc = np.mgrid[r : min(r + size, shape[0]), c : min(c + size, shape[1])]
        scattered = rng.integers(0, log_odds.size, int(rng.integers(0, 3)))
        changed = np.concatenate([(rr * shape[1] + cc).ravel(), scattered]).astype(np.int64)
        log_odds.reshape(-1)[changed] = rng.choice([-4.0, -0.85, 0.0, 1.7, 4.0], len(changed))


def test_a_kept_gain_is_recomputed_when_a_change_lies_in_its_view():
    # A candidate far from a change keeps its gain; one that sees the change gets a new one.
    scorers = [Scorer.parse("shannon")]
    trie = build_ray_trie(36, 3.0)
    shape = (10, 40)
    gain = InformationGain(scorers, trie, shape)
    log_odds = np.zeros(shape)
    blocked = np.zeros(shape, bool)
    candidates = np.array([[5, 3], [5, 35]], np.int64)
    first = gain(log_odds, blocked, candidates)
    log_odds[5, 5] = -4.0  # seen from (5, 3) only
    second = gain(log_odds, blocked, candidates, np.array([5 * 40 + 5], np.int64))
    assert second[0, 0] < first[0, 0]
    assert second[0, 1] == first[0, 1]
    fresh = InformationGain(scorers, trie, shape)(log_odds, blocked, candidates)
    np.testing.assert_array_equal(second, fresh)
