"""Tests of beexp.sim.perception.sensing: the sensor model, log
odds and probability, the log-odds update and the Lidar scan.

Every kernel is checked against its plain twin on seeded random grids and against closed
forms (a small ground truth). All fixtures are built here; nothing outside the repository is
read.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.errors import BeexpError
from beexp.sim.perception.memo import new_memo
from beexp.sim.perception.rays import trace_visible_plain
from beexp.sim.perception.sensing import (
    Lidar,
    SensorModel,
    _shannon_from_log_odds,
    integrate_scan,
    integrate_scan_plain,
    logit,
    probability,
    shannon_map_entropy,
)

FAST = settings(max_examples=60, deadline=None, database=None)


# ----------------------------------------------------------------------------- sensor model


@pytest.mark.parametrize(
    "kwargs, value",
    [
        (dict(p_occ=0.5), "0.5"),
        (dict(p_occ=0.3), "0.3"),
        (dict(p_occ=1.0), "1.0"),
        (dict(p_free=0.5), "0.5"),
        (dict(p_free=0.7), "0.7"),
        (dict(p_free=0.0), "0.0"),
        (dict(log_odds_min=0.0), "0.0"),
        (dict(log_odds_max=0.0), "0.0"),
        (dict(log_odds_min=1.0, log_odds_max=4.0), "1.0"),
        (dict(log_odds_min=-4.0, log_odds_max=-5.0), "-5.0"),
    ],
)
def test_sensor_model_validation(kwargs, value):
    with pytest.raises(BeexpError) as err:
        SensorModel(**kwargs)
    message = str(err.value)
    assert "\n" not in message
    assert value in message


def test_sensor_model_log_odds():
    m = SensorModel(p_occ=0.85, p_free=0.3)
    assert m.log_odds_occ == pytest.approx(math.log(0.85 / 0.15), rel=1e-14)
    assert m.log_odds_free == pytest.approx(math.log(0.3 / 0.7), rel=1e-14)


@FAST
@given(st.floats(1e-9, 1 - 1e-9))
def test_probability_inverts_logit(p):
    assert float(probability(np.float64(logit(p)))) == pytest.approx(p, rel=1e-9, abs=1e-15)


@FAST
@given(st.floats(-15.0, 15.0))
def test_logit_inverts_probability(log_odds):
    p = float(probability(np.float64(log_odds)))
    assert logit(p) == pytest.approx(log_odds, abs=1e-6)
    assert float(probability(np.float64(-log_odds))) == pytest.approx(1.0 - p, abs=1e-15)


def test_probability_closed_values():
    assert float(probability(np.float64(0.0))) == 0.5
    assert logit(0.5) == 0.0
    assert float(probability(np.float64(math.log(3.0)))) == pytest.approx(0.75, rel=1e-15)


# ----------------------------------------------------------------------------- log-odds update


def shannon_plain(log_odds):
    p = 1.0 / (1.0 + np.exp(-np.asarray(log_odds, np.float64)))
    return float(np.sum(-(p * np.log(p) + (1 - p) * np.log(1 - p))))


def test_shannon_map_entropy_closed_forms():
    assert shannon_map_entropy(np.zeros((7, 9))) == pytest.approx(63 * math.log(2), rel=1e-14)
    rng = np.random.default_rng(5)
    log_odds = rng.uniform(-6, 6, (13, 17))
    assert shannon_map_entropy(log_odds) == pytest.approx(shannon_plain(log_odds), rel=1e-12)


@FAST
@given(
    st.floats(0.51, 0.99),
    st.floats(0.01, 0.49),
    st.floats(-8.0, -0.5),
    st.floats(0.5, 8.0),
    st.integers(0, 2**32 - 1),
)
def test_integrate_scan_matches_the_plain_twin_and_entropy(p_occ, p_free, l_min, l_max, seed):
    rng = np.random.default_rng(seed)
    model = SensorModel(p_occ, p_free, l_min, l_max)
    rows, cols = (int(x) for x in rng.integers(1, 30, 2))
    log_odds = rng.uniform(l_min, l_max, (rows, cols))
    at_clamp = rng.random((rows, cols)) < 0.1
    log_odds[at_clamp] = rng.choice([l_min, l_max, 0.0], at_clamp.sum())
    occupied = rng.random((rows, cols)) < 0.3
    count = int(rng.integers(0, rows * cols + 1))
    cells = rng.permutation(rows * cols)[:count].astype(np.int64)  # unique, as trace_visible
    before = log_odds.copy()
    expected = integrate_scan_plain(before, cells, occupied, model)
    changed = np.empty(count, np.int64)
    delta, n_changed = integrate_scan(
        log_odds.reshape(-1),
        cells,
        count,
        occupied.reshape(-1),
        model.log_odds_occ,
        model.log_odds_free,
        model.log_odds_min,
        model.log_odds_max,
        *new_memo(3),
        np.empty((3, 2 * count)),
        changed,
    )
    np.testing.assert_array_equal(log_odds, expected)
    moved = cells[log_odds.reshape(-1)[cells] != before.reshape(-1)[cells]]
    np.testing.assert_array_equal(changed[:n_changed], moved)  # in scan order
    untouched = np.ones(rows * cols, bool)
    untouched[cells] = False
    np.testing.assert_array_equal(log_odds.reshape(-1)[untouched], before.reshape(-1)[untouched])
    assert np.all(log_odds >= l_min) and np.all(log_odds <= l_max)
    assert delta == pytest.approx(
        shannon_map_entropy(log_odds) - shannon_map_entropy(before), rel=1e-9, abs=1e-11
    )


@FAST
@given(st.integers(0, 2**32 - 1), st.sampled_from([1, 2, 8, 1024]))
def test_integrate_scan_is_bit_identical_through_any_memo(seed, slots):
    """The memo (full after 1–8 keys, or roomy) changes no bit of the entropy change: the
    sum, in scan order, of H(new) − H(old) evaluated directly; each key holds its entropy
    and those after a pass and after a hit."""
    rng = np.random.default_rng(seed)
    model = SensorModel()
    l_occ, l_free = model.log_odds_occ, model.log_odds_free
    # Beliefs on the update lattice (few distinct values, as in an episode) and off it.
    lattice = np.clip(
        rng.integers(-6, 4, 400) * l_occ / 3 + rng.integers(0, 5, 400) * l_free, -4, 4
    )
    log_odds = np.where(rng.random(400) < 0.8, lattice, rng.uniform(-4, 4, 400))
    hits = rng.random(400) < 0.3
    cells = rng.permutation(400)[: int(rng.integers(0, 401))].astype(np.int64)
    before = log_odds.copy()
    keys, values = np.full(slots, np.nan), np.zeros((slots, 3))
    delta, _ = integrate_scan(
        log_odds,
        cells,
        len(cells),
        hits,
        l_occ,
        l_free,
        -4.0,
        4.0,
        keys,
        values,
        np.empty((3, 2 * len(cells))),
        np.empty(len(cells), np.int64),
    )
    expected = 0.0
    for j in cells:
        if log_odds[j] != before[j]:
            expected += _shannon_from_log_odds(log_odds[j]) - _shannon_from_log_odds(before[j])
    assert delta == expected
    filled = ~np.isnan(keys)
    for column, update in enumerate((0.0, l_free, l_occ)):  # the key, after a pass, a hit
        np.testing.assert_array_equal(
            values[filled, column],
            [_shannon_from_log_odds(np.clip(k + update, -4.0, 4.0)) for k in keys[filled]],
        )


def test_integrate_scan_honours_count():
    model = SensorModel()
    log_odds = np.zeros(10)
    cells = np.arange(10, dtype=np.int64)
    integrate_scan(
        log_odds,
        cells,
        4,
        np.zeros(10, bool),
        model.log_odds_occ,
        model.log_odds_free,
        model.log_odds_min,
        model.log_odds_max,
        *new_memo(3),
        np.empty((3, 20)),
        np.empty(10, np.int64),
    )
    np.testing.assert_array_equal(log_odds[:4], model.log_odds_free)
    np.testing.assert_array_equal(log_odds[4:], 0.0)


# ----------------------------------------------------------------------------- Lidar


def small_world():
    """A 21×21 room: walls on the border, a 2×2 pillar east of the robot, free elsewhere."""
    occupied = np.zeros((21, 21), bool)
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    occupied[9:11, 13:15] = True
    return occupied


def test_lidar_scan_on_a_small_ground_truth():
    occupied = small_world()
    model = SensorModel(p_occ=0.85, p_free=0.3, log_odds_min=-4.0, log_odds_max=4.0)
    lidar = Lidar(360, 12.0, model, occupied.size)
    log_odds = np.zeros(occupied.shape)
    row, col = 10, 7
    seen = np.zeros(occupied.size, bool)
    seen[list(trace_visible_plain(occupied, row, col, lidar.trie, True))] = True
    seen = seen.reshape(occupied.shape)
    hit, passed = seen & occupied, seen & ~occupied
    assert hit.sum() > 20 and passed.sum() > 100
    assert (~seen & ~occupied).any(), "the pillar should shadow some free cells"
    assert not seen[10, 16], "a cell straight behind the pillar is hidden"

    for k in (1, 2):  # two scans from one pose: exactly k increments per seen cell
        before = log_odds.copy()
        delta = lidar.scan(occupied, log_odds, row, col)
        np.testing.assert_allclose(log_odds[hit], k * model.log_odds_occ, rtol=1e-14)
        np.testing.assert_allclose(log_odds[passed], k * model.log_odds_free, rtol=1e-14)
        np.testing.assert_array_equal(log_odds[~seen], 0.0)
        assert np.all(probability(log_odds[hit]) > 0.5)
        assert np.all(probability(log_odds[passed]) < 0.5)
        assert delta == pytest.approx(
            shannon_map_entropy(log_odds) - shannon_map_entropy(before), rel=1e-9
        )
    # The robot cell itself is seen (free) and every free cell next to it too.
    assert seen[row - 1 : row + 2, col - 1 : col + 2].all()


def test_lidar_visible_cells_are_unique_and_match_the_plain_twin():
    rng = np.random.default_rng(17)
    occupied = rng.random((40, 35)) < 0.12
    lidar = Lidar(360, 20.0, SensorModel(), occupied.size)
    for _ in range(10):
        r, c = int(rng.integers(40)), int(rng.integers(35))
        for include_blocker in (True, False):
            cells = lidar.visible(occupied, r, c, include_blocker).tolist()
            assert len(cells) == len(set(cells))
            assert set(cells) == trace_visible_plain(occupied, r, c, lidar.trie, include_blocker)


def test_lidar_scan_clamps_after_many_scans():
    occupied = small_world()
    model = SensorModel(log_odds_min=-2.0, log_odds_max=3.0)
    lidar = Lidar(180, 15.0, model, occupied.size)
    log_odds = np.zeros(occupied.shape)
    for _ in range(10):
        lidar.scan(occupied, log_odds, 5, 5)
    assert log_odds.min() == -2.0 and log_odds.max() == 3.0
    # Once saturated, another scan changes nothing and reports no entropy change.
    before = log_odds.copy()
    assert lidar.scan(occupied, log_odds, 5, 5) == 0.0
    np.testing.assert_array_equal(log_odds, before)


def test_lidar_scan_refuses_a_belief_it_cannot_update_in_place():
    occupied = small_world()
    lidar = Lidar(16, 5.0, SensorModel(), occupied.size)
    f_belief = np.asfortranarray(np.zeros(occupied.shape))
    with pytest.raises(BeexpError, match="C-contiguous"):
        lidar.scan(occupied, f_belief, 10, 7)
    np.testing.assert_array_equal(f_belief, 0.0)
