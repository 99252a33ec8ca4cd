"""The incremental costmap (beexp.sim.navigation.costmap.Costmap) equals the full recomputation
(costmap()) exactly after any sequence of beliefs, growing or not."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.sim.env import ExplorationEnv
from beexp.sim.navigation.costmap import Costmap, PlannerConfig, costmap
from beexp.sim.perception.belief import Thresholds

FAST = settings(max_examples=60, deadline=None, database=None)


def classes(rng, shape, occupied):
    free = ~occupied & (rng.random(shape) < 0.6)
    unknown = ~occupied & ~free & (rng.random(shape) < 0.8)
    return free, unknown


@FAST
@given(
    st.integers(0, 2**32 - 1),
    st.sampled_from([(0.15, 0.5), (0.15, 0.15), (0.0, 0.3), (0.25, 0.6), (0.12, 0.47)]),
    st.booleans(),
    st.booleans(),
)
def test_incremental_costmap_equals_the_full_one(seed, radii, through_unknown, shrink):
    """From scratch each call, and told the changed cells: both equal costmap(). Changes are
    a few cells at a time (the cell-by-cell update) or many (the full pass)."""
    rng = np.random.default_rng(seed)
    shape = tuple(int(x) for x in rng.integers(1, 60, 2))
    config = PlannerConfig(*radii, plan_through_unknown=through_unknown)
    resolution = float(rng.choice([0.05, 0.1]))
    incremental = Costmap(shape, resolution, config)
    told = Costmap(shape, resolution, config)  # updated from the cells that changed
    occupied = np.zeros(shape, bool)
    free, unknown = classes(rng, shape, occupied)
    for _ in range(10):
        before = (occupied, free, unknown)
        share = rng.choice([0.01, 0.05, 0.5])  # of the cells that get a new class
        redraw = rng.random(shape) < share
        new_free, new_unknown = classes(rng, shape, occupied)
        free = np.where(redraw, new_free, free)
        unknown = np.where(redraw, new_unknown, unknown)
        occupied = occupied | (redraw & (rng.random(shape) < 0.2))  # grows, as in episodes
        if shrink and rng.random() < 0.3:  # and, off the simulator's rules, sometimes shrinks
            occupied = occupied & ~(redraw & (rng.random(shape) < 0.5))
        free, unknown = free & ~occupied, unknown & ~occupied & ~free
        changed = np.flatnonzero(
            (occupied != before[0]) | (free != before[1]) | (unknown != before[2])
        )
        expected = costmap(occupied, free, unknown, resolution, config)
        np.testing.assert_array_equal(incremental(occupied, free, unknown), expected)
        np.testing.assert_array_equal(told(occupied, free, unknown, changed), expected)


def test_incremental_costmap_follows_an_episode():
    """Bit-identical to costmap() at every decision of an episode on the default map."""
    env = ExplorationEnv(scorers=["behavioral:0.2"])
    env.reset(seed=3)
    c, done, decisions = env.config, False, 0
    thresholds: Thresholds = c.thresholds
    while not done:
        _, _, terminated, truncated, _ = env.step(0)
        done = terminated or truncated
        free, unknown, occupied = thresholds.classify(env._belief.probability)
        expected = costmap(occupied, free, unknown, c.resolution_m, c.planner)
        np.testing.assert_array_equal(env._pipeline.cost(occupied, free, unknown), expected)
        decisions += 1
    assert decisions > 10


def test_costmap_weights_reach_the_kernel():
    occupied = np.zeros((9, 9), bool)
    occupied[4, 4] = True
    free = ~occupied
    unknown = np.zeros_like(free)
    config = PlannerConfig(robot_radius_m=0.1, inflation_radius_m=0.3, w_inflation=2.0)
    cost = Costmap((9, 9), 0.1, config)(occupied, free, unknown)
    assert np.isinf(cost[4, 5]) and np.isinf(cost[4, 4])  # within the robot radius
    assert cost[4, 6] == pytest.approx(1.0 + 2.0 * (3 - 2) / (3 - 1))  # inflated
    assert cost[4, 8] == 1.0  # beyond the inflation radius
