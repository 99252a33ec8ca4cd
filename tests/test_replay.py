"""The replay of thesis §4.4: the sum tree of prioritized replay and the compact frame ring."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from beexp.agents.replay import SumTree, quantize, quantized_observation
from beexp.errors import BeexpError
from support.agents import (
    Feeder,
    check_sampleable_slots,
    new_buffer,
    record_episodes,
)


# -------------------------------------------------------------------- sum tree
def internal_sums_ok(tree: SumTree) -> None:
    t, leaves = tree.tree, tree.leaves
    for i in range(1, leaves):
        assert math.isclose(t[i], t[2 * i] + t[2 * i + 1], rel_tol=1e-9, abs_tol=1e-9), i
    assert np.all(t[leaves + tree.capacity :] == 0)


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(
    capacity=st.integers(1, 40),
    sets=st.lists(
        st.tuples(
            st.integers(0, 39),
            st.one_of(st.just(0.0), st.floats(1e-3, 1e3, allow_nan=False, allow_infinity=False)),
        ),
        max_size=120,
    ),
)
def test_sum_tree_sums_after_random_sets(capacity, sets):
    tree, reference = SumTree(capacity), np.zeros(capacity)
    for index, value in sets:
        index %= capacity
        tree.set(index, value)
        reference[index] = value
    # leaves are updated by deltas too (old + (new - old)): equal up to rounding
    np.testing.assert_allclose(tree.get(np.arange(capacity)), reference, rtol=1e-9, atol=1e-9)
    assert math.isclose(tree.total, reference.sum(), rel_tol=1e-9, abs_tol=1e-9)
    internal_sums_ok(tree)


def test_sum_tree_find_is_the_prefix_search():
    rng = np.random.default_rng(0)
    for capacity in (1, 2, 3, 5, 8, 13, 64, 100):
        for _ in range(5):
            # Integer priorities: sums are exact, so masses on the boundaries are exact too.
            p = rng.integers(0, 6, capacity).astype(float)
            p[rng.random(capacity) < 0.3] = 0.0
            if p.sum() == 0:
                p[rng.integers(capacity)] = 2.0
            tree = SumTree(capacity)
            for i in rng.permutation(capacity):
                tree.set(i, 7.0)  # overwritten below: the tree must follow changes
            for i, v in enumerate(p):
                tree.set(i, v)
            cum = np.cumsum(p)
            boundaries = cum[cum < cum[-1]]
            masses = np.concatenate([[0.0], rng.random(200) * cum[-1], boundaries])
            masses = np.concatenate([masses, [np.nextafter(cum[-1], 0)]])
            for m in masses:
                found = tree.find(m)
                assert found == np.searchsorted(cum, m, side="right"), (p, m)
                assert p[found] > 0, "a zero-priority leaf was returned"


def test_sum_tree_find_with_float_priorities_away_from_boundaries():
    rng = np.random.default_rng(1)
    capacity = 37
    p = rng.random(capacity) ** 2
    p[rng.random(capacity) < 0.25] = 0.0
    tree = SumTree(capacity)
    for _ in range(3):  # several rounds of updates in random order
        for i in rng.permutation(capacity):
            tree.set(i, rng.random())
    for i, v in enumerate(p):
        tree.set(i, v)
    cum = np.cumsum(p)
    masses = rng.random(2000) * cum[-1]
    near = np.min(np.abs(masses[:, None] - cum[None, :]), axis=1) < 1e-9
    for m in masses[~near]:
        assert tree.find(m) == np.searchsorted(cum, m, side="right")


def test_sum_tree_never_returns_zero_leaf_after_cancellation():
    tree = SumTree(4)
    for index, value in [(0, 0.1), (1, 0.2), (2, 1.0), (0, 0.0), (1, 0.0)]:
        tree.set(index, value)
    # leaves (0, 0, 1, 0): every mass in [0, total) belongs to leaf 2
    assert tree.find(0.0) == 2


def test_sum_tree_sampling_frequencies_chi_square():
    rng = np.random.default_rng(2)
    capacity = 12
    p = np.array([5.0, 0.0, 1.0, 0.2, 3.0, 0.0, 0.7, 8.0, 0.05, 2.0, 0.0, 0.4])
    tree = SumTree(capacity)
    for i, v in enumerate(p):
        tree.set(i, v)
    n = 20_000
    drawn = np.array([tree.find(m) for m in rng.random(n) * tree.total])
    counts = np.bincount(drawn, minlength=capacity)
    assert counts[p == 0].sum() == 0
    positive = p > 0
    expected = n * p[positive] / p.sum()
    assert stats.chisquare(counts[positive], expected).pvalue > 1e-3
    # the test has power: a uniform expectation on these skewed priorities is rejected
    uniform = np.full(positive.sum(), n / positive.sum())
    assert stats.chisquare(counts[positive], uniform).pvalue < 1e-6


# ---------------------------------------------------------------------- replay
def test_quantize_rounds_to_uint8_levels():
    p = np.array([0.0, 1.0, 0.5, 1 / 255, 0.499 / 255, 0.501 / 255])
    np.testing.assert_array_equal(quantize(p), [0, 255, 128, 1, 0, 1])
    obs = np.random.default_rng(0).random((6, 4, 4)).astype(np.float32)
    obs[1::2] = obs[1::2] > 0.5  # robot masks: 0/1, which the uint8 grid holds exactly
    q = quantized_observation(obs)
    assert q.dtype == np.float32
    np.testing.assert_array_equal(q[1::2], obs[1::2])
    np.testing.assert_allclose(q, obs, atol=0.5 / 255 + 1e-7)
    np.testing.assert_array_equal(np.rint(q * 255) / 255, q.astype(np.float64))


def test_replay_stacks_equal_env_observations(recorded):
    env, episodes = recorded
    feeder = Feeder(new_buffer(env, 1000, prioritized=False))
    for episode in episodes[:3]:
        feeder.feed(episode)
    b = feeder.buffer
    assert b.size == feeder.written == sum(len(e) for e in episodes[:3])
    for g, h in enumerate(feeder.history):
        np.testing.assert_array_equal(b.stack(g), quantized_observation(h["obs"]))
    # the first states repeat the first frame (the stack is clipped at the episode start)
    first = feeder.history[len(episodes[0])]  # first frame of the second episode
    assert first["offset"] == 0
    np.testing.assert_array_equal(first["obs"][0:2], first["obs"][4:6])
    # transitions: every frame but each episode's last
    assert len(b) == sum(len(e) - 1 for e in episodes[:3])
    check_sampleable_slots(feeder)


@pytest.mark.parametrize("capacity", [23, 31])
def test_replay_ring_wraps_without_stale_stacks(recorded, capacity):
    env, episodes = recorded
    feeder = Feeder(new_buffer(env, capacity, prioritized=False))
    for episode in episodes:
        feeder.feed(episode, after_write=check_sampleable_slots)
    assert feeder.written > 2 * capacity  # the ring wrapped at least twice
    b = feeder.buffer
    checked = 0
    for g in feeder.live():
        if feeder.reconstructible(g):
            np.testing.assert_array_equal(
                b.stack(g % capacity), quantized_observation(feeder.history[g]["obs"])
            )
            checked += 1
    assert checked >= capacity - 2


def test_replay_ring_wrap_with_frame_stack_4():
    env, episodes = record_episodes(4, frame_stack=4, seed=5)
    feeder = Feeder(new_buffer(env, 20, prioritized=False))
    for episode in episodes:
        feeder.feed(episode, after_write=check_sampleable_slots)


def test_replay_sample_returns_valid_transitions(recorded):
    env, episodes = recorded
    capacity = 29
    feeder = Feeder(new_buffer(env, capacity, prioritized=False))
    for episode in episodes:
        feeder.feed(episode)
    b = feeder.buffer
    live = {g % capacity: g for g in feeder.live()}
    rng = np.random.default_rng(4)
    seen = set()
    for _ in range(30):
        batch = b.sample(16, beta=0.4, rng=rng)
        np.testing.assert_array_equal(batch["weight"], np.ones(16, np.float32))
        assert batch["obs"].shape == (16, 6, 40, 40) == batch["next_obs"].shape
        for j, slot in enumerate(batch["index"]):
            g = live[int(slot)]
            h = feeder.history[g]
            assert h["has_next"], "an episode's final frame was sampled as a transition"
            assert g - 2 >= feeder.written - capacity, "a slot with overwritten history"
            np.testing.assert_array_equal(batch["obs"][j], quantized_observation(h["obs"]))
            nxt = quantized_observation(feeder.history[g + 1]["obs"])
            np.testing.assert_array_equal(batch["next_obs"][j], nxt)
            np.testing.assert_array_equal(batch["next_obs"][j], b.stack((slot + 1) % capacity))
            assert batch["action"][j] == h["action"]
            assert batch["reward"][j] == np.float32(h["reward"])
            assert batch["terminal"][j] == float(h["terminal"])
            seen.add(int(slot))
    assert len(seen) == len(b)  # uniform sampling reaches every valid transition


def test_replay_add_before_start_and_tiny_capacity_are_refused(recorded):
    env, _ = recorded
    with pytest.raises(BeexpError, match="capacity"):
        new_buffer(env, 4, prioritized=False)
    b = new_buffer(env, 10, prioritized=False)
    with pytest.raises(BeexpError, match="start_episode"):
        b.add(0, 0.0, False, np.zeros(b.frame_shape))
    with pytest.raises(BeexpError, match="no complete transition"):
        b.sample(4, 0.4, np.random.default_rng(0))


def test_prioritized_new_transition_gets_max_priority(recorded):
    env, episodes = recorded
    b = new_buffer(env, 200, prioritized=True, alpha=0.6, eps=1e-3)
    feeder = Feeder(b)
    feeder.feed(episodes[0])
    valid = np.flatnonzero(b.tree.get(np.arange(200)) > 0)
    np.testing.assert_array_equal(b.tree.get(valid), 1.0)  # initial max priority
    td = np.linspace(0.0, 20.0, len(valid))
    b.update_priorities(valid, td)
    np.testing.assert_allclose(b.tree.get(valid), (np.abs(td) + 1e-3) ** 0.6, rtol=1e-12)
    assert b.max_priority == pytest.approx((20.0 + 1e-3) ** 0.6)
    before = feeder.written
    feeder.feed(episodes[1])
    new = np.arange(before, feeder.written - 1)  # the new episode's transitions
    np.testing.assert_allclose(b.tree.get(new), b.max_priority)
    # a slot that is not sampleable (an episode's final frame) is not revived by an update
    final = before - 1
    b.update_priorities(np.array([final]), np.array([5.0]))
    assert b.tree.get(final) == 0


def test_prioritized_importance_weights_by_hand(recorded):
    env, episodes = recorded
    capacity = 40
    b = new_buffer(env, capacity, prioritized=True, alpha=0.7, eps=1e-2)
    feeder = Feeder(b)
    for episode in episodes:
        feeder.feed(episode)
    rng = np.random.default_rng(5)
    valid = np.flatnonzero(b.tree.get(np.arange(capacity)) > 0)
    td = rng.exponential(2.0, len(valid))
    b.update_priorities(valid, td)
    leaves = b.tree.get(np.arange(capacity))
    n, total = np.count_nonzero(leaves), leaves.sum()
    for beta in (0.4, 1.0):
        batch = b.sample(24, beta=beta, rng=rng)
        prob = leaves[batch["index"]] / total
        w = (n * prob) ** (-beta)
        np.testing.assert_allclose(batch["weight"], w / w.max(), rtol=1e-5)
        assert batch["weight"].max() == pytest.approx(1.0)
    # a different β gives different weights (the check above can fail)
    assert not np.allclose((n * prob) ** -0.4 / ((n * prob) ** -0.4).max(), batch["weight"])


def test_prioritized_sampling_frequencies_chi_square(recorded):
    env, episodes = recorded
    capacity = 64
    b = new_buffer(env, capacity, prioritized=True, alpha=1.0, eps=0.0)
    feeder = Feeder(b)
    for episode in episodes[:2]:
        feeder.feed(episode)
    valid = np.flatnonzero(b.tree.get(np.arange(capacity)) > 0)
    td = np.geomspace(0.05, 5.0, len(valid))
    b.update_priorities(valid, td)
    rng = np.random.default_rng(6)
    counts = np.zeros(capacity)
    for _ in range(250):
        index = b.sample(64, beta=0.4, rng=rng)["index"]
        np.add.at(counts, index, 1)
    n = counts.sum()
    assert counts[np.setdiff1d(np.arange(capacity), valid)].sum() == 0
    expected = n * td / td.sum()
    assert stats.chisquare(counts[valid], expected).pvalue > 1e-3
    assert stats.chisquare(counts[valid], np.full(len(valid), n / len(valid))).pvalue < 1e-6


def test_uniform_buffer_ignores_priority_updates(recorded):
    env, episodes = recorded
    b = new_buffer(env, 100, prioritized=False)
    Feeder(b).feed(episodes[0])
    valid = np.flatnonzero(b.tree.get(np.arange(100)) > 0)
    b.update_priorities(valid, np.full(len(valid), 9.0))
    np.testing.assert_array_equal(b.tree.get(valid), 1.0)


def test_replay_state_arrays_round_trip(recorded):
    env, episodes = recorded
    b = new_buffer(env, 33, prioritized=True)
    for episode in episodes:
        Feeder(b).feed(episode)
    valid = np.flatnonzero(b.tree.get(np.arange(33)) > 0)
    b.update_priorities(valid, np.arange(len(valid), dtype=float))
    restored = new_buffer(env, 33, prioritized=True)
    restored.load_state_arrays(b.state_arrays())
    np.testing.assert_array_equal(restored.tree.get(np.arange(33)), b.tree.get(np.arange(33)))
    assert (restored.position, restored.size, restored.max_priority) == (
        b.position, b.size, b.max_priority,
    )  # fmt: skip
    one, two = (
        b.sample(8, 0.5, np.random.default_rng(7)),
        restored.sample(8, 0.5, np.random.default_rng(7)),
    )
    for key in one:
        np.testing.assert_array_equal(one[key], two[key])
    with pytest.raises(BeexpError, match="does not fit"):
        new_buffer(env, 20, prioritized=True).load_state_arrays(b.state_arrays())
