"""beexp.sim.perception.belief: the change log and the belief view kept from it equal classifying
the whole grid, bit for bit, whether few or many cells changed."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.sim.perception.belief import BeliefView, ChangeLog, Thresholds
from beexp.sim.perception.sensing import probability

FAST = settings(max_examples=60, deadline=None, database=None)


@FAST
@given(st.integers(0, 2**32 - 1))
def test_belief_view_equals_classifying_the_whole_grid(seed):
    rng = np.random.default_rng(seed)
    shape = tuple(int(x) for x in rng.integers(1, 50, 2))
    thresholds = Thresholds()
    log_odds = np.zeros(shape)
    log = ChangeLog()
    view = BeliefView(log_odds, thresholds, log)
    for _ in range(8):
        share = rng.choice([0.005, 0.05, 0.5])  # few cells (cell by cell) or many (whole grid)
        for _ in range(int(rng.integers(1, 4))):  # scans between two refreshes
            cells = np.flatnonzero(rng.random(log_odds.size) < share)
            log_odds.reshape(-1)[cells] = rng.uniform(-4, 4, len(cells))
            log.append(cells)
        view.refresh()
        p = probability(log_odds)
        np.testing.assert_array_equal(view.probability, p)
        for kept, full in zip(
            (view.free, view.unknown, view.occupied), thresholds.classify(p), strict=True
        ):
            np.testing.assert_array_equal(kept, full)


def test_change_log_readers_keep_their_own_place():
    log = ChangeLog()
    log.append(np.array([3, 1]))
    log.append(np.array([], np.int64))  # an empty scan is not recorded
    first, place = log.since(0)
    assert first.tolist() == [3, 1] and place == len(log) == 1
    log.append(np.array([2]))
    log.append(np.array([3]))
    later, place = log.since(place)
    assert later.tolist() == [2, 3] and place == 3
    assert log.since(0)[0].tolist() == [3, 1, 2, 3] and log.since(3)[0].size == 0
