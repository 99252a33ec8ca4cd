"""What a policy that chooses frontiers sees of a decision: one row of metric, size-free
features per reachable candidate, and the decision's context (docs/headroom.md, "What it
says": choosing among every candidate is where the head-room is).

Every feature is in metres, m², nats·m² or a share, never in cells, so the same place at
another resolution, or on a map of another size, reads alike. Gains are the information gain
of Eq. 4.3 times the cell area (nats·m²: the gain of a cell grows with the cells it stands
for), at every analysis α (``EnvConfig.analysis_alphas``).

| feature | meaning |
| --- | --- |
| ``path_m`` | planned path length to the candidate (Eq. 3.14 costmap, A*) |
| ``euclid_m`` | straight-line distance from the robot |
| ``detour`` | ``path_m / euclid_m`` (1: a straight path) |
| ``gain_m2@α`` | behavioral-entropy gain × cell area, per analysis α |
| ``gain_per_m@α`` | that gain per metre of path (Eq. 4.6 × cell area) |
| ``frontier_m`` | frontier cells of the candidate's group (cluster ∩ block, §4.3.1) × cell side |
| ``nearest_other_m`` | distance to the nearest other candidate (0: none) |
| ``mean_other_m`` | mean distance to the other candidates (0: none) |
| ``is_nearest``, ``is_euclidean`` | the nearest frontier's (path) / straight-line pick |
| ``is_alpha@α`` | BE(α)'s pick (Eq. 4.7) |

Context: ``coverage``, ``budget_used`` (steps / budget), ``candidates`` (their count) and
``frontier_m`` (every frontier cell × cell side).

**The table a policy reads** (``observation=candidates``, :func:`candidate_table`): one row
per candidate, the nearest by path first, at most ``candidate_rows`` of them (the farthest are
left out where there are more); each row is the candidate's features, the decision's context
and ``valid`` (1; 0 on the rows after the last candidate, whose other columns are 0). Row i of
the table is action i.
"""

from __future__ import annotations

import numpy as np

from beexp.sim.candidates.frontiers import FrontierConfig, _cluster, _frontier_kernel, strict_rules

CONTEXT_FEATURES = ("coverage", "budget_used", "candidates", "frontier_m")
VALID = "valid"  # the last column of a candidate table: 1 on a candidate's row


def candidate_feature_names(alphas) -> tuple[str, ...]:
    """The columns of :func:`candidate_features` for the analysis α ``alphas``."""
    return (
        "path_m",
        "euclid_m",
        "detour",
        *(f"gain_m2@{a:g}" for a in alphas),
        *(f"gain_per_m@{a:g}" for a in alphas),
        "frontier_m",
        "nearest_other_m",
        "mean_other_m",
        "is_nearest",
        "is_euclidean",
        *(f"is_alpha@{a:g}" for a in alphas),
    )


def frontier_groups(free, unknown, occupied, config: FrontierConfig, candidates) -> tuple:
    """(frontier cells of each candidate's group — its cluster within its grid block, the
    group it represents, :func:`beexp.sim.candidates.frontiers.representative_candidates` —, the
    number of frontier cells) of a belief with these classes."""
    _, _, cells, labels = _frontier_kernel(free, unknown, occupied, *strict_rules(config))
    cells, labels = _cluster(cells, labels, config)
    if len(candidates) == 0:
        return np.zeros(0, np.int64), len(cells)
    spacing = config.block_cells(free.shape)
    cols = free.shape[1]
    key = (labels * (free.shape[0] // spacing + 1) + cells[:, 0] // spacing) * (
        cols // spacing + 1
    ) + cells[:, 1] // spacing
    _, group, counts = np.unique(key, return_inverse=True, return_counts=True)
    flat = cells[:, 0] * cols + cells[:, 1]  # row-major: sorted
    at = np.searchsorted(flat, candidates[:, 0] * cols + candidates[:, 1])
    return counts[group[at]], len(cells)


def candidate_features(
    robot, candidates, path_m, gain, alphas, resolution_m: float, group_cells
) -> np.ndarray:
    """(n, F) float32 features of the ``candidates`` ((n, 2) cells), F =
    ``len(candidate_feature_names(alphas))``.

    Args:
        robot: (row, col) of the robot.
        path_m: (n,) planned path lengths, metres.
        gain: (len(alphas), n) information gain (nats) of each candidate at each α.
        group_cells: (n,) frontier cells of each candidate's group (:func:`frontier_groups`).
    """
    n = len(candidates)
    area = resolution_m**2
    offsets = (np.asarray(candidates, np.float64) - np.asarray(robot, np.float64)) * resolution_m
    euclid = np.hypot(offsets[:, 0], offsets[:, 1])
    gain_m2 = np.asarray(gain, np.float64).reshape(len(alphas), n) * area
    between = np.hypot(*(offsets[:, None, :] - offsets[None, :, :]).transpose(2, 0, 1))
    others = ~np.eye(n, dtype=bool)
    nearest_other = np.where(others, between, np.inf).min(axis=1) if n > 1 else np.zeros(n)
    mean_other = between.sum(axis=1) / (n - 1) if n > 1 else np.zeros(n)
    picks = np.zeros((2 + len(alphas), n))
    if n:
        picks[0, np.argmin(path_m)] = 1.0
        picks[1, np.argmin(euclid)] = 1.0
        utility = np.asarray(gain, np.float64).reshape(len(alphas), n) / np.maximum(
            path_m, resolution_m
        )  # Eq. 4.6 as the env computes it, so the picks are its α choices
        picks[2 + np.arange(len(alphas)), np.argmax(utility, axis=1)] = 1.0
    columns = [
        path_m,
        euclid,
        path_m / np.maximum(euclid, resolution_m),
        *gain_m2,
        *(gain_m2 / np.maximum(path_m, resolution_m)),
        np.asarray(group_cells, np.float64) * resolution_m,
        nearest_other,
        mean_other,
        *picks,
    ]
    return np.stack([np.asarray(c, np.float64) for c in columns], axis=1).astype(np.float32)


def context_features(coverage, steps, budget, n_candidates, frontier_cells, resolution_m):
    """(4,) float32 context of a decision (:data:`CONTEXT_FEATURES`)."""
    values = (coverage, steps / budget, n_candidates, frontier_cells * resolution_m)
    return np.asarray(values, np.float32)


def decision_features(decision, classes, robot, coverage, steps, budget, config,
                      analysis) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(candidate table, context) of a prepared decision (``beexp.sim.decision.
    PreparedDecision``) on a belief of ``classes`` (free, unknown, occupied), the robot on
    ``robot`` after ``steps`` of ``budget`` motion steps at ``coverage``; ``config`` the
    ``EnvConfig``, ``analysis`` (analysis α, their rows in ``decision.gain``)."""
    alphas, rows = analysis
    groups, frontier_cells = frontier_groups(*classes, config.frontier, decision.candidates)
    table = candidate_features(robot, decision.candidates, decision.path_m, decision.gain[rows],
                               alphas, config.resolution_m, groups)  # fmt: skip
    context = context_features(coverage, steps, budget, len(decision.candidates),
                               frontier_cells, config.resolution_m)  # fmt: skip
    return table, context


def candidate_table_columns(alphas) -> tuple[str, ...]:
    """The columns of :func:`candidate_table`: candidate features, context, ``valid``."""
    return (*candidate_feature_names(alphas), *CONTEXT_FEATURES, VALID)


def candidate_table(features, context, path_m, rows: int) -> tuple[np.ndarray, np.ndarray]:
    """(table, order): the (rows, F + 5) float32 table of a decision (module docstring) from its
    (n, F) ``features`` and (4,) ``context``, and the candidate index of each valid row
    (``order[i]`` is the candidate row i stands for; the nearest by ``path_m`` first, ties
    in candidate order)."""
    order = np.argsort(np.asarray(path_m), kind="stable")[:rows]
    width = features.shape[1] + len(CONTEXT_FEATURES) + 1
    table = np.zeros((rows, width), np.float32)
    n = len(order)
    table[:n, : features.shape[1]] = features[order]
    table[:n, features.shape[1] : -1] = context
    table[:n, -1] = 1.0
    return table, order
