"""The candidate features of a decision (beexp.sim.candidates.features) against independent
computations: traced path lengths, straight lines, the plain information gain, frontier
groups from scipy's labelling, brute-force distances and the env's own choices."""

import math

import numpy as np
import pytest
from scipy import ndimage

from beexp.sim.candidates.features import CONTEXT_FEATURES, candidate_feature_names
from beexp.sim.candidates.frontiers import frontier_mask_plain
from beexp.sim.env import ExplorationEnv
from beexp.sim.navigation.planning import path_length_cells
from beexp.sim.scoring.information import information_gain_plain


@pytest.mark.parametrize(
    "settings, seed",
    [
        ({}, 1),
        ({"layout": "office", "map_rows": 60, "map_cols": 80}, 4),
        ({"resolution_m": 0.05, "layout": "classroom", "map_rows": 120, "map_cols": 120}, 2),
    ],
)
def test_candidate_features_match_independent_computations(settings, seed):
    env = ExplorationEnv(scorers=["nearest", "behavioral:0.2"], **settings)
    env.reset(seed=seed)
    res = env.config.resolution_m
    alphas = env.config.analysis_alphas
    names = candidate_feature_names(alphas)
    col = {name: k for k, name in enumerate(names)}
    checked = 0
    for action in (0, 1, 0, 1, 1):
        decision = env._decision
        cells = decision.candidates
        table, context = env.decision_features()
        assert table.shape == (len(cells), len(names)) and context.shape == (len(CONTEXT_FEATURES),)
        free, unknown, occupied = env._classes()
        for i, cell in enumerate(cells):
            traced = path_length_cells(decision.path_to(i)) * res
            assert table[i, col["path_m"]] == pytest.approx(traced, rel=1e-6)
            straight = math.dist(env._state.robot, tuple(cell)) * res
            assert table[i, col["euclid_m"]] == pytest.approx(straight, rel=1e-6)
            others = [math.dist(tuple(cell), tuple(o)) * res for j, o in enumerate(cells) if j != i]
            if others:
                assert table[i, col["nearest_other_m"]] == pytest.approx(min(others), rel=1e-5)
                assert table[i, col["mean_other_m"]] == pytest.approx(np.mean(others), rel=1e-5)
        scorers = [s for s in env._entropy_scorers if s.kind == "behavioral" and s.param in alphas]
        scorers = sorted(scorers, key=lambda s: alphas.index(s.param))
        gain = information_gain_plain(env._log_odds, occupied, cells, scorers, env._gain.trie)
        for k, a in enumerate(alphas):
            np.testing.assert_allclose(table[:, col[f"gain_m2@{a:g}"]], gain[k] * res**2, rtol=1e-5)
            picked = np.flatnonzero(table[:, col[f"is_alpha@{a:g}"]])
            assert [tuple(cells[j]) for j in picked] == [decision.alpha_choices[a]]
        assert np.flatnonzero(table[:, col["is_nearest"]]).tolist() == [np.argmin(decision.path_m)]
        # frontier groups: scipy's 8-connected labels of the frontier, grouped by grid block
        mask = frontier_mask_plain(free, unknown, occupied, env.config.frontier)
        labels, _ = ndimage.label(mask, np.ones((3, 3), bool))
        spacing = env.config.frontier.block_cells(mask.shape)
        frontier = np.argwhere(mask)
        for i, (r, c) in enumerate(cells):
            same = (labels[frontier[:, 0], frontier[:, 1]] == labels[r, c]) & np.all(
                frontier // spacing == np.array([r, c]) // spacing, axis=1
            )
            assert table[i, col["frontier_m"]] == pytest.approx(same.sum() * res)
        state = env._state
        assert context.tolist() == pytest.approx(
            [state.coverage, state.steps / state.budget, len(cells), mask.sum() * res]
        )
        checked += len(cells)
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert checked > 10
