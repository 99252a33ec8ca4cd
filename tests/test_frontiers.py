"""Tests of beexp.sim.candidates.frontiers: belief classes, frontier masks, labels, clustering,
candidates.

The numba kernels are checked against their loop / numpy twins and against scipy
(convolution, connected-component labelling) on seeded random class grids, plus direct checks
of each strict rule and of the documented label ≡ DBSCAN(eps = 1.5, min_samples = 1) identity.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from beexp.errors import BeexpError
from beexp.sim.candidates.frontiers import (
    NEIGHBOURS_3X3,
    FrontierConfig,
    cluster_frontiers,
    frontier_candidates,
    frontier_labels,
    frontier_mask,
    frontier_mask_plain,
    is_frontier_cell,
    representative_candidates,
    representative_candidates_plain,
)
from beexp.sim.perception.belief import Thresholds, percent_to_log_odds
from beexp.sim.perception.sensing import probability

FAST = settings(max_examples=40, deadline=None, database=None)
EIGHT = np.ones((3, 3), bool)


def random_classes(rng, max_side=28):
    """Disjoint (free, unknown, occupied) masks; a fourth class is none of the three."""
    rows, cols = (int(x) for x in rng.integers(1, max_side, 2))
    cls = rng.choice(4, size=(rows, cols), p=rng.dirichlet(np.ones(4)))
    return cls == 0, cls == 1, cls == 2


def random_config(rng, **overrides):
    kwargs = dict(
        strict=bool(rng.integers(2)),
        min_clearance_cells=int(rng.integers(0, 3)),
        min_component_cells=int(rng.integers(0, 6)),
        border_cells=int(rng.integers(0, 3)),
    )
    kwargs.update(overrides)
    return FrontierConfig(**kwargs)


def loose_definition(free, unknown):
    """free ∧ conv(unknown, k3) ≥ 1 (§4.3.1), with cells outside the grid not unknown."""
    counts = ndimage.convolve(unknown.astype(np.int32), NEIGHBOURS_3X3, mode="constant", cval=0)
    return free & (counts >= 1)


def partition(cells, labels):
    """A label-free view of a clustering: the set of frozensets of cells."""
    groups = {}
    for cell, label in zip(map(tuple, cells.tolist()), labels.tolist(), strict=True):
        groups.setdefault(label, set()).add(cell)
    return {frozenset(g) for g in groups.values()}


# ----------------------------------------------------------------------------- thresholds


@pytest.mark.parametrize(
    "bands",
    [
        (45, 45, 55, 70),  # free_tol == unknown_lo
        (50, 45, 55, 70),  # free_tol > unknown_lo
        (35, 51, 55, 70),  # unknown_lo > 50
        (35, 45, 49, 70),  # unknown_hi < 50
        (35, 45, 70, 70),  # unknown_hi == obs_tol
        (35, 45, 55, 101),  # obs_tol > 100
        (-1, 45, 55, 70),  # free_tol < 0
    ],
)
def test_thresholds_validation(bands):
    with pytest.raises(BeexpError) as err:
        Thresholds(*bands)
    message = str(err.value)
    assert "\n" not in message
    assert str(bands) in message


def test_thresholds_extreme_but_valid():
    Thresholds(0, 50, 50, 100)
    Thresholds(49.9, 50, 50, 50.1)


def test_thresholds_classify_bands():
    t = Thresholds()  # free <= 35, unknown in [45, 55], occupied >= 70
    p = np.array([0.0, 0.2, 0.35, 0.36, 0.44, 0.45, 0.5, 0.54, 0.56, 0.69, 0.7, 0.9, 1.0])
    free, unknown, occupied = t.classify(p)
    assert free.tolist() == [1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    assert unknown.tolist() == [0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0]
    assert occupied.tolist() == [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1]


@FAST
@given(
    st.floats(0, 44),
    st.floats(0.5, 5),
    st.floats(50, 60),
    st.floats(0.5, 30),
    st.integers(0, 2**32 - 1),
)
def test_thresholds_classes_are_disjoint_and_monotone(free_tol, gap, unknown_hi, gap2, seed):
    t = Thresholds(free_tol, min(free_tol + gap, 50.0), unknown_hi, min(unknown_hi + gap2, 100.0))
    p = np.sort(np.concatenate([np.random.default_rng(seed).random(500), [0.0, 0.5, 1.0]]))
    free, unknown, occupied = t.classify(p)
    assert not (free & unknown).any() and not (free & occupied).any()
    assert not (unknown & occupied).any()
    assert unknown[p == 0.5].all() and free[p == 0.0].all() and occupied[p == 1.0].all()
    # Sorted p: free is a prefix, occupied a suffix, unknown one contiguous run.
    assert np.all(np.diff(free.astype(int)) <= 0)
    assert np.all(np.diff(occupied.astype(int)) >= 0)
    assert np.count_nonzero(np.diff(unknown.astype(int))) <= 2
    # Away from the band edges the classes are those of the percent definition.
    margin = 1e-9
    assert free[p * 100 < free_tol - margin].all() and not free[p * 100 > free_tol + margin].any()
    assert occupied[p * 100 > t.obs_tol + margin].all()
    assert not occupied[p * 100 < t.obs_tol - margin].any()
    inside = (p * 100 > t.unknown_lo + margin) & (p * 100 < t.unknown_hi - margin)
    outside = (p * 100 < t.unknown_lo - margin) | (p * 100 > t.unknown_hi + margin)
    assert unknown[inside].all() and not unknown[outside].any()


def test_frontier_config_validation():
    bad = [
        dict(clustering="kmeans"),
        dict(min_clearance_cells=-1),
        dict(min_component_cells=-2),
        dict(border_cells=-1),
        dict(candidate_spacing_cells=0),
        dict(dbscan_eps_cells=0.0),
        dict(dbscan_min_samples=0),
    ]
    for kwargs in bad:
        with pytest.raises(BeexpError) as err:
            FrontierConfig(**kwargs)
        assert "\n" not in str(err.value)
        assert str(next(iter(kwargs.values()))) in str(err.value)


# ----------------------------------------------------------------------------- masks


def test_frontier_mask_matches_the_plain_twin_on_random_grids():
    rng = np.random.default_rng(31415)
    for _ in range(200):
        free, unknown, occupied = random_classes(rng)
        config = random_config(rng)
        got = frontier_mask(free, unknown, occupied, config)
        assert got.dtype == np.bool_ and got.shape == free.shape
        np.testing.assert_array_equal(
            got, frontier_mask_plain(free, unknown, occupied, config), err_msg=str(config)
        )


@pytest.mark.parametrize("clearance", [0, 1, 2])
@pytest.mark.parametrize("min_cells", [0, 1, 3, 8])
@pytest.mark.parametrize("border", [0, 1, 3])
def test_strict_mask_matches_the_plain_twin_for_each_setting(clearance, min_cells, border):
    rng = np.random.default_rng(100 * clearance + 10 * min_cells + border)
    config = FrontierConfig(
        strict=True,
        min_clearance_cells=clearance,
        min_component_cells=min_cells,
        border_cells=border,
    )
    for _ in range(6):
        free, unknown, occupied = random_classes(rng, max_side=35)
        np.testing.assert_array_equal(
            frontier_mask(free, unknown, occupied, config),
            frontier_mask_plain(free, unknown, occupied, config),
        )


def test_loose_mask_equals_convolution_definition():
    rng = np.random.default_rng(8)
    for _ in range(100):
        free, unknown, occupied = random_classes(rng)
        config = random_config(rng, strict=False)
        expected = loose_definition(free, unknown)
        np.testing.assert_array_equal(frontier_mask(free, unknown, occupied, config), expected)
        np.testing.assert_array_equal(
            frontier_mask_plain(free, unknown, occupied, config), expected
        )


def test_strict_mask_obeys_each_rule():
    rng = np.random.default_rng(9)
    for _ in range(80):
        free, unknown, occupied = random_classes(rng, max_side=40)
        config = random_config(rng, strict=True)
        mask = frontier_mask(free, unknown, occupied, config)
        assert not (mask & ~loose_definition(free, unknown)).any()
        k = config.min_clearance_cells
        if k > 0:
            near = ndimage.binary_dilation(occupied, np.ones((2 * k + 1, 2 * k + 1), bool))
            assert not (mask & near).any()
        b = config.border_cells
        if b > 0:
            assert not mask[:b].any() and not mask[-b:].any()
            assert not mask[:, :b].any() and not mask[:, -b:].any()
        # The border margin is dropped last (§4.3.1 order), after the small-component rule,
        # so the size bound holds for the mask before the margin is cut.
        whole = frontier_mask(free, unknown, occupied, dataclasses.replace(config, border_cells=0))
        labels, n = ndimage.label(whole, EIGHT)
        if n:
            sizes = np.bincount(labels.ravel())[1:]
            assert sizes.min() >= config.min_component_cells
        cut = whole.copy()
        if b > 0:
            cut[:b] = cut[-b:] = False
            cut[:, :b] = cut[:, -b:] = False
        np.testing.assert_array_equal(mask, cut)


def test_strict_band_closed_case():
    # A 3-row free band between two unknown rows: rows 3 and 5 are frontier, row 4 is not.
    free = np.zeros((9, 9), bool)
    unknown = np.zeros((9, 9), bool)
    occupied = np.zeros((9, 9), bool)
    free[3:6, 1:8] = True
    unknown[2, :] = unknown[6, :] = True
    expected = np.zeros((9, 9), bool)
    expected[3, 1:8] = expected[5, 1:8] = True
    loose = frontier_mask(free, unknown, occupied, FrontierConfig(strict=False))
    np.testing.assert_array_equal(loose, expected)
    bare = FrontierConfig(strict=True, min_clearance_cells=0, min_component_cells=0, border_cells=0)
    np.testing.assert_array_equal(frontier_mask(free, unknown, occupied, bare), expected)
    # An obstacle at (4, 4) removes the frontier cells within Chebyshev distance 1 of it.
    occupied[4, 4] = True
    free[4, 4] = False
    clear = FrontierConfig(
        strict=True, min_clearance_cells=1, min_component_cells=0, border_cells=0
    )
    expected[3, 3:6] = expected[5, 3:6] = False
    np.testing.assert_array_equal(frontier_mask(free, unknown, occupied, clear), expected)
    # Components are now 2 cells each; min_component_cells=3 removes them all.
    small = FrontierConfig(
        strict=True, min_clearance_cells=1, min_component_cells=3, border_cells=0
    )
    assert not frontier_mask(free, unknown, occupied, small).any()


def test_thinning_is_a_no_op_for_disjoint_classes():
    """A frontier cell always has an unknown (hence non-frontier) neighbour, so no frontier
    cell can have 8 frontier neighbours: with disjoint classes the erosion removes nothing."""
    rng = np.random.default_rng(21)
    bare = FrontierConfig(strict=True, min_clearance_cells=0, min_component_cells=0, border_cells=0)
    for _ in range(60):
        free, unknown, occupied = random_classes(rng, max_side=40)
        np.testing.assert_array_equal(
            frontier_mask(free, unknown, occupied, bare), loose_definition(free, unknown)
        )


def test_thinning_rule_on_overlapping_masks():
    # Only overlapping masks (a cell both free and unknown) give a solid frontier blob; they
    # exercise the erosion rule: kernel and reference drop exactly the interior cells.
    free = np.ones((6, 7), bool)
    unknown = np.ones((6, 7), bool)
    occupied = np.zeros((6, 7), bool)
    bare = FrontierConfig(strict=True, min_clearance_cells=0, min_component_cells=0, border_cells=0)
    ring = np.ones((6, 7), bool)
    ring[1:-1, 1:-1] = False
    np.testing.assert_array_equal(frontier_mask(free, unknown, occupied, bare), ring)
    np.testing.assert_array_equal(frontier_mask_plain(free, unknown, occupied, bare), ring)
    rng = np.random.default_rng(22)
    for _ in range(60):
        shape = tuple(int(x) for x in rng.integers(1, 25, 2))
        free = rng.random(shape) < 0.8
        unknown = rng.random(shape) < 0.6
        occupied = rng.random(shape) < 0.05
        config = FrontierConfig(
            strict=True,
            min_clearance_cells=0,
            min_component_cells=int(rng.integers(0, 5)),
            border_cells=int(rng.integers(0, 3)),
        )
        np.testing.assert_array_equal(
            frontier_mask(free, unknown, occupied, config),
            frontier_mask_plain(free, unknown, occupied, config),
        )


# ----------------------------------------------------------------------------- labels, clusters


def test_frontier_labels_match_scipy_label():
    rng = np.random.default_rng(27)
    for _ in range(120):
        free, unknown, occupied = random_classes(rng, max_side=40)
        config = random_config(rng)
        mask, labels = frontier_labels(free, unknown, occupied, config)
        expected, n = ndimage.label(mask, EIGHT)
        np.testing.assert_array_equal(labels, expected.astype(np.int64) - 1)
        assert labels.max(initial=-1) == n - 1


def test_label_clustering_equals_dbscan_partition():
    pytest.importorskip("sklearn")
    rng = np.random.default_rng(4)
    for i in range(30):
        free, unknown, occupied = random_classes(rng, max_side=40)
        config = random_config(rng)
        mask, grid_labels = frontier_labels(free, unknown, occupied, config)
        cells_l, labels_l = cluster_frontiers(mask, grid_labels, config)
        eps = 1.5 if i % 2 else 1.99
        dbscan = FrontierConfig(clustering="dbscan", dbscan_eps_cells=eps, dbscan_min_samples=1)
        cells_d, labels_d = cluster_frontiers(mask, grid_labels, dbscan)
        np.testing.assert_array_equal(cells_l, np.argwhere(mask))
        np.testing.assert_array_equal(cells_d, cells_l)
        assert labels_d.dtype == np.int64 and labels_l.min(initial=0) >= 0
        assert partition(cells_l, labels_l) == partition(cells_d, labels_d)


def test_dbscan_drops_noise_cells():
    pytest.importorskip("sklearn")
    mask = np.zeros((10, 10), bool)
    mask[2, 2:6] = True  # a 4-cell run: core points with min_samples=3
    mask[7, 7] = True  # an isolated cell: noise
    config = FrontierConfig(clustering="dbscan", dbscan_eps_cells=1.5, dbscan_min_samples=3)
    cells, labels = cluster_frontiers(mask, np.full((10, 10), -1), config)
    assert cells.tolist() == [[2, 2], [2, 3], [2, 4], [2, 5]]
    assert labels.tolist() == [0, 0, 0, 0]


def test_dbscan_on_an_empty_mask():
    pytest.importorskip("sklearn")
    mask = np.zeros((5, 5), bool)
    config = FrontierConfig(clustering="dbscan")
    cells, labels = cluster_frontiers(mask, np.full((5, 5), -1), config)
    assert cells.shape == (0, 2) and labels.shape == (0,)


# ----------------------------------------------------------------------------- candidates


def brute_force_candidates(cells, labels, spacing):
    """Per (cluster, block row, block col) group: the cell nearest its centroid, first on ties."""
    groups = {}
    for i, ((r, c), label) in enumerate(zip(cells.tolist(), labels.tolist(), strict=True)):
        groups.setdefault((label, r // spacing, c // spacing), []).append(i)
    out = []
    for key in sorted(groups):
        members = groups[key]
        centre = cells[members].mean(axis=0)
        d2 = ((cells[members] - centre) ** 2).sum(axis=1)
        out.append(cells[members[int(np.argmin(d2))]])
    return np.array(out, np.int64).reshape(-1, 2)


def test_representative_candidates_match_the_plain_twin_and_definition():
    rng = np.random.default_rng(55)
    for i in range(120):
        free, unknown, occupied = random_classes(rng, max_side=45)
        mask, grid_labels = frontier_labels(free, unknown, occupied, random_config(rng))
        cells, labels = cluster_frontiers(mask, grid_labels)
        if i % 3 == 0:  # gaps in cluster ids, as DBSCAN noise removal leaves them
            labels = labels * 3 + 2
        spacing = int(rng.integers(1, 15))
        got = representative_candidates(cells, labels, spacing)
        assert got.dtype == np.int64 and got.shape[1] == 2
        np.testing.assert_array_equal(got, representative_candidates_plain(cells, labels, spacing))
        np.testing.assert_array_equal(got, brute_force_candidates(cells, labels, spacing))
        # Every candidate is a frontier cell; one per (cluster, block) group.
        assert len(got) > 0 or len(cells) == 0
        assert mask[got[:, 0], got[:, 1]].all()
        lookup = dict(zip(map(tuple, cells.tolist()), labels.tolist(), strict=True))
        keys = [(lookup[tuple(c)], c[0] // spacing, c[1] // spacing) for c in got.tolist()]
        assert (
            len(set(keys))
            == len(keys)
            == len({(lab, r // spacing, c // spacing) for (r, c), lab in lookup.items()})
        )
        assert keys == sorted(keys)


def test_representative_candidates_closed_case():
    # One straight cluster of 7 cells: the centroid is the middle cell.
    cells = np.array([[2, c] for c in range(3, 10)], np.int64)
    labels = np.zeros(7, np.int64)
    np.testing.assert_array_equal(representative_candidates(cells, labels, 100), [[2, 6]])
    # Spacing 5 splits it at column 5: blocks {3, 4} and {5..9}; ties go to row-major first.
    np.testing.assert_array_equal(representative_candidates(cells, labels, 5), [[2, 3], [2, 7]])
    assert representative_candidates(
        np.zeros((0, 2), np.int64), np.zeros(0, np.int64), 3
    ).shape == (0, 2)


def test_frontier_candidates_are_frontier_cells():
    rng = np.random.default_rng(12)
    for _ in range(20):
        free, unknown, occupied = random_classes(rng, max_side=50)
        config = random_config(rng, candidate_spacing_cells=int(rng.integers(1, 12)))
        mask = frontier_mask(free, unknown, occupied, config)
        candidates = frontier_candidates(free, unknown, occupied, config)
        if len(candidates):
            assert mask[candidates[:, 0], candidates[:, 1]].all()
        labels, n = ndimage.label(mask, EIGHT)
        assert len(set(labels[candidates[:, 0], candidates[:, 1]].tolist())) == n


def test_frontier_candidates_equal_the_plain_chain():
    """The fused kernel's candidates are the reference mask, scipy's labels and the numpy
    representatives, exactly (random grids, overlapping classes included)."""
    rng = np.random.default_rng(77)
    for _ in range(150):
        free, unknown, occupied = random_classes(rng, max_side=40)
        config = random_config(rng, candidate_spacing_cells=int(rng.integers(1, 12)))
        mask = frontier_mask_plain(free, unknown, occupied, config)
        labels, _ = ndimage.label(mask, EIGHT)
        expected = representative_candidates_plain(
            np.argwhere(mask).astype(np.int64),
            labels[mask].astype(np.int64) - 1,
            config.block_cells(mask.shape),
        )
        got = frontier_candidates(free, unknown, occupied, config)
        np.testing.assert_array_equal(got.reshape(-1, 2), expected.reshape(-1, 2))


# ----------------------------------------------------------------------------- single-cell test


def test_percent_to_log_odds():
    assert percent_to_log_odds(50) == 0.0
    assert percent_to_log_odds(0) == -np.inf and percent_to_log_odds(100) == np.inf
    assert float(probability(np.float64(percent_to_log_odds(35.0)))) == pytest.approx(0.35)


@pytest.mark.parametrize(
    "bands", [(35.0, 45.0, 55.0, 70.0), (20.0, 40.0, 60.0, 80.0), (10.0, 50.0, 50.0, 90.0)]
)
def test_is_frontier_cell_agrees_with_the_loose_mask(bands):
    t = Thresholds(*bands)
    lo = [percent_to_log_odds(x) for x in (t.free_tol, t.unknown_lo, t.unknown_hi)]
    rng = np.random.default_rng(int(sum(bands)))
    for _ in range(25):
        rows, cols = (int(x) for x in rng.integers(1, 25, 2))
        log_odds = rng.uniform(-4.0, 4.0, (rows, cols))
        log_odds[rng.random((rows, cols)) < 0.3] = 0.0
        free, unknown, occupied = t.classify(probability(log_odds))
        expected = loose_definition(free, unknown)
        got = np.array(
            [[is_frontier_cell(log_odds, r, c, *lo) for c in range(cols)] for r in range(rows)]
        ).reshape(rows, cols)
        np.testing.assert_array_equal(got, expected)
