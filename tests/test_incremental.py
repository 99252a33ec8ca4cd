"""The incremental structures of the env equal their full recomputation exactly, at every
decision of episodes on random generated maps: the probabilities and classes (kept
from the cells scans changed), the costmap (kept up to date from new obstacles), the coverage
count (kept from the cells each scan changed), the frontier candidates (one fused kernel vs the
reference chain) and the information gain for every α (memo rows by log-odds value vs each
visible cell's entropies summed in trace order)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from beexp.sim.candidates.frontiers import frontier_mask_plain, representative_candidates_plain
from beexp.sim.env import ExplorationEnv
from beexp.sim.navigation.costmap import costmap
from beexp.sim.perception.rays import trace_visible
from beexp.sim.perception.sensing import probability
from beexp.sim.scoring.entropy import cell_entropies

EPISODES = settings(max_examples=6, deadline=None, database=None)


def exact_gain(env, blocked, candidates) -> np.ndarray:
    """Each candidate's visible cells in trace order, their entropies summed one by one."""
    gain = env._gain
    trie = gain.trie
    stamp = np.zeros(blocked.size, np.int64)
    out = np.empty(len(trie.d_row), np.int64)
    flat = env._log_odds.reshape(-1)
    result = np.zeros((len(gain.scorers), len(candidates)))
    for f, (row, col) in enumerate(candidates):
        n = trace_visible(
            blocked,
            int(row),
            int(col),
            trie.d_row,
            trie.d_col,
            trie.parent,
            False,
            stamp,
            f + 1,
            out,
        )
        entropies = cell_entropies(flat[out[:n]], gain.kinds, gain.params)
        for k in range(len(gain.scorers)):
            total = 0.0
            for value in entropies[k]:
                total += value
            result[k, f] = total
    return result


def check_decision(env):
    c = env.config
    p = probability(env._log_odds)
    free, unknown, occupied = c.thresholds.classify(p)
    np.testing.assert_array_equal(env._belief.refresh().probability, p)
    for kept, full in zip(env._classes(), (free, unknown, occupied), strict=True):
        np.testing.assert_array_equal(kept, full)
    np.testing.assert_array_equal(
        env._pipeline.cost(occupied, free, unknown),
        costmap(occupied, free, unknown, c.resolution_m, c.planner),
    )
    known = env._log_odds.reshape(-1)[env._world.observable]
    _, lo, hi = env._log_odds_thresholds
    assert env._state.known_observable == np.count_nonzero((known < lo) | (known > hi))
    mask = frontier_mask_plain(free, unknown, occupied, c.frontier)
    labels, _ = ndimage.label(mask, np.ones((3, 3), bool))
    reference = representative_candidates_plain(
        np.argwhere(mask).astype(np.int64),
        labels[mask].astype(np.int64) - 1,
        c.frontier.block_cells(mask.shape),
    )
    candidates = env._pipeline.candidates(free, unknown, occupied)
    np.testing.assert_array_equal(candidates.reshape(-1, 2), reference.reshape(-1, 2))
    np.testing.assert_array_equal(
        env._pipeline.information(env._log_odds, occupied, candidates),
        exact_gain(env, occupied, candidates),
    )


@EPISODES
@given(
    st.integers(0, 2**31 - 1),
    st.sampled_from(["office", "classroom"]),
    st.sampled_from(["behavioral:0.2", "behavioral:5.0", "shannon", "renyi:2"]),
)
def test_incremental_structures_equal_their_recomputation_in_episodes(seed, layout, scorer):
    env = ExplorationEnv(scorers=[scorer], layout=layout, max_steps=120)
    env.reset(seed=seed)
    check_decision(env)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(0)
        done = terminated or truncated
        check_decision(env)
