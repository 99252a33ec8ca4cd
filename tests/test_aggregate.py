"""Aggregate statistics over runs and episodes (beexp.analysis.aggregate) against direct
computations of their definitions (Agarwal et al. 2021; rliable) on fixed data."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.analysis.aggregate import (
    bootstrap_interval,
    iqm,
    performance_profile,
    probability_of_improvement,
    two_group_interval,
)


def test_iqm_is_the_mean_of_the_middle_half():
    scores = np.array([[10.0, 1.0, 7.0, 3.0], [5.0, 100.0, 2.0, 8.0]])  # 8 scores
    middle = sorted(scores.ravel())[2:6]  # cut 2 from each end
    assert iqm(scores) == pytest.approx(np.mean(middle))
    assert iqm(np.arange(10.0)) == pytest.approx(np.mean(np.arange(2.0, 8.0)))  # cuts 2 and 2


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 4), st.integers(1, 4), st.integers(1, 5), st.integers(0, 2**31))
def test_probability_of_improvement_counts_pairs_of_runs_per_task(rx, ry, tasks, seed):
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 4, size=(rx, tasks)).astype(float)  # small integers: many ties
    y = rng.integers(0, 4, size=(ry, tasks)).astype(float)
    per_task = []
    for t in range(tasks):
        pairs = list(itertools.product(x[:, t], y[:, t]))
        per_task.append(
            sum(1.0 if a > b else 0.5 if a == b else 0.0 for a, b in pairs) / len(pairs)
        )
    assert probability_of_improvement(x, y) == pytest.approx(np.mean(per_task))
    assert probability_of_improvement(x, y) + probability_of_improvement(y, x) == pytest.approx(1.0)


def test_performance_profile_is_the_share_of_scores_above_tau():
    scores = np.array([[0.1, 0.5, 0.9], [0.3, 0.7, 1.1]])
    taus = [0.0, 0.5, 1.0, 2.0]
    assert performance_profile(scores, taus).tolist() == pytest.approx([1.0, 3 / 6, 1 / 6, 0.0])


def test_bootstrap_intervals():
    rng = np.random.default_rng(0)
    scores = rng.normal(10.0, 2.0, size=(5, 200))
    se = 2.0 / np.sqrt(scores.size)  # of the mean of 1000 independent scores
    lo, hi = bootstrap_interval(scores, np.mean, np.random.default_rng(1), scheme="stratified")
    assert lo < scores.mean() < hi and hi - lo == pytest.approx(2 * 1.96 * se, rel=0.2)
    # whole runs and tasks drawn: on independent scores about √2 times as wide (both one-way
    # variances add up)
    lo2, hi2 = bootstrap_interval(scores, np.mean, np.random.default_rng(1))
    assert lo2 < scores.mean() < hi2 and hi2 - lo2 == pytest.approx(2 * 1.96 * se * 2**0.5, rel=0.2)
    assert (lo2, hi2) == bootstrap_interval(scores, np.mean, np.random.default_rng(1))
    # a run effect shared by every task (one network plays every episode): runs_and_tasks
    # keeps it, the stratified scheme averages it away over the tasks
    shared = scores + np.array([[-3.0], [-1.5], [0.0], [1.5], [3.0]])
    wide = np.subtract(*reversed(bootstrap_interval(shared, np.mean)))
    narrow = np.subtract(*reversed(bootstrap_interval(shared, np.mean, scheme="stratified")))
    assert wide > 5 * narrow
    # one run: the stratified scheme has nothing to draw; runs_and_tasks draws the episodes
    one = scores[:1]
    assert bootstrap_interval(one, iqm, reps=200, scheme="stratified") == (iqm(one), iqm(one))
    lo1, hi1 = bootstrap_interval(one, iqm, reps=500)
    assert lo1 < iqm(one) < hi1
    with pytest.raises(ValueError, match="runs, tasks"):
        bootstrap_interval(np.zeros(3))


def test_two_group_interval_redraws_each_group_s_runs_and_the_shared_tasks():
    """Against a direct loop of the same draws: the tasks once, each method's runs on their
    own; two one-run methods a constant apart differ by it in every draw (shared tasks)."""
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=(3, 7)), rng.normal(1.0, size=(2, 7))

    def difference(a, b):
        return iqm(a) - iqm(b)

    draws, expected = np.random.default_rng(5), []
    for _ in range(200):
        columns = draws.integers(7, size=7)
        rows_x, rows_y = draws.integers(3, size=3), draws.integers(2, size=2)
        expected.append(difference(x[np.ix_(rows_x, columns)], y[np.ix_(rows_y, columns)]))
    lo, hi = two_group_interval(x, y, difference, np.random.default_rng(5), reps=200)
    assert (lo, hi) == pytest.approx(tuple(np.quantile(expected, [0.025, 0.975])))
    assert lo < iqm(x) - iqm(y) < hi
    one = x[:1]
    assert two_group_interval(one + 2.0, one, difference, reps=50) == pytest.approx((2.0, 2.0))
    with pytest.raises(ValueError, match="same tasks"):
        two_group_interval(x, y[:, :3], difference)
