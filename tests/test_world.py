"""The ground truth's derived sets (:class:`World`), the train/eval start split and the
coverage count, against direct computations."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from beexp.errors import BeexpError
from beexp.sim.maps import fixed_office
from beexp.sim.maps.world import World, start_split, update_known
from beexp.sim.navigation.distance import obstacle_distance
from beexp.sim.perception.sensing import Lidar
from beexp.sim.settings import EnvConfig


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.05, 0.1, 0.2]))
def test_train_and_eval_starts_are_disjoint_and_1_m_apart(seed, resolution_m):
    rng = np.random.default_rng(seed)
    starts = rng.integers(0, 120, (300, 2)).astype(np.int64)
    split = start_split(starts, resolution_m)
    train, held_out = split["train"], split["eval"]
    assert split["all"] is starts
    assert not {tuple(c) for c in train} & {tuple(c) for c in held_out}
    if len(train) and len(held_out):
        gaps = np.hypot(*(train[:, None, :] - held_out[None, :, :]).transpose(2, 0, 1))
        assert gaps.min() * resolution_m >= 1.0 - 1e-9


@settings(deadline=None)  # the first call compiles the kernel
@given(st.integers(0, 2**32 - 1))
def test_the_known_count_follows_a_recount(seed):
    rng = np.random.default_rng(seed)
    log_odds = rng.choice([-2.0, 0.0, 2.0], 400)
    counted = rng.random(400) < 0.6
    lo, hi = -0.5, 0.5
    known = (log_odds < lo) | (log_odds > hi)
    total = int(np.count_nonzero(known & counted))
    for _ in range(5):
        cells = rng.choice(400, 30, replace=False).astype(np.int64)
        log_odds[cells] = rng.choice([-2.0, 0.0, 2.0], 30)
        total += update_known(log_odds, cells, known, counted, lo, hi)
        want = (log_odds < lo) | (log_odds > hi)
        np.testing.assert_array_equal(known, want)
        assert total == np.count_nonzero(want & counted)


@pytest.fixture(scope="module")
def office():
    config = EnvConfig()
    lidar = Lidar(config.beams(config.n_beams), config.sensor_range_m / config.resolution_m,
                  config.sensor, 100 * 100)  # fmt: skip
    grid = np.asarray(fixed_office(config.fixed_map, (100, 100)), bool)
    return config, lidar, grid, World.build(grid, config, lidar, "fixed:open")


def test_the_reachable_cells_are_the_largest_standable_component(office):
    config, _, grid, world = office
    standable = ~grid & (obstacle_distance(grid) > config.robot_radius_m / config.resolution_m)
    labels, _ = ndimage.label(standable)
    assert world.reachable.sum() == np.bincount(labels[labels > 0]).max()
    assert np.all(standable[world.reachable]) and not np.any(grid[world.reachable])
    observable = world.observable
    assert not np.any(grid.reshape(-1)[observable]) and np.all(np.diff(observable) > 0)
    assert world.observable_mask.sum() == len(observable)
    assert all(world.reachable[r, c] for r, c in world.starts)


def test_the_digest_names_the_cells(office):
    config, lidar, grid, world = office
    assert World.build(grid.copy(), config, lidar).digest == world.digest
    other = grid.copy()
    other[50, 50] = not other[50, 50]
    assert World.build(other, config, lidar).digest != world.digest


def test_a_map_without_room_for_the_robot_is_refused(office):
    config, lidar, _, _ = office
    with pytest.raises(BeexpError, match="map has no cell farther than robot_radius_m"):
        World.build(np.ones((100, 100), bool), config, lidar)


def test_map_accuracy_against_a_direct_count(office):
    config, _, grid, world = office
    rng = np.random.default_rng(1)
    log_odds = rng.choice([-3.0, -0.1, 0.0, 0.1, 3.0], grid.shape)
    lo, hi = -0.2, 0.2
    known = (log_odds < lo) | (log_odds > hi)
    unsafe = np.sum(known & (log_odds < 0) & grid) / known.sum()
    false = np.sum(known & (log_odds > 0) & ~grid) / known.sum()
    correct = np.sum((log_odds.reshape(-1) < lo)[world.observable]) / len(world.observable)
    got = world.map_accuracy(log_odds, lo, hi)
    assert got == pytest.approx(
        {
            "unsafe_free": unsafe,
            "false_occupied": false,
            "misclassified": unsafe + false,
            "correct_coverage": correct,
        }
    )


def test_an_exact_sensor_never_misclassifies_and_covers_correctly():
    """The thesis' LiDAR hits only occupied cells and passes only free ones, so no known cell
    is on the wrong side and the correct coverage is the coverage, exactly."""
    from beexp.sim.env import ExplorationEnv

    env = ExplorationEnv(scorers=["behavioral:0.2"], layout="office", map_rows=60, map_cols=60)
    for seed in range(3):
        _, info = env.reset(seed=seed)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(0)
            done = terminated or truncated
        accuracy = env.map_accuracy()
        assert accuracy["misclassified"] == 0.0
        assert accuracy["correct_coverage"] == info["coverage"]
