"""Tests of beexp.sim.perception.sensing: Bresenham rays, the ray trie, ray casting and the log-odds
update.

Every kernel is checked against its plain twin on seeded random grids and against
closed forms (empty grid, straight and diagonal walls, a small ground truth). All fixtures are
built here; nothing outside the repository is read.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.errors import BeexpError
from beexp.sim.perception.memo import new_memo
from beexp.sim.perception.rays import (
    SubtreeTrie,
    bresenham,
    build_ray_trie,
    padded_grid,
    trace_visible,
    trace_visible_plain,
    visible_union,
)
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


# ----------------------------------------------------------------------------- helpers


def kernel_visible(blocked, row, col, trie, include_blocker):
    """Run :func:`trace_visible` once with fresh scratch; returns the list of flat cells."""
    stamp = np.zeros(blocked.size, np.int64)
    out = np.empty(len(trie.d_row), np.int64)
    n = trace_visible(
        blocked, row, col, trie.d_row, trie.d_col, trie.parent, include_blocker, stamp, 1, out
    )
    return out[:n].tolist()


def random_grid(rng, max_side=24):
    rows, cols = (int(x) for x in rng.integers(1, max_side, 2))
    blocked = rng.random((rows, cols)) < rng.uniform(0.0, 0.6)
    return blocked


def trie_root_path(trie, node):
    """Offsets from the origin to ``node`` following ``parent`` (the node's root path)."""
    path = []
    while node >= 0:
        path.append((int(trie.d_row[node]), int(trie.d_col[node])))
        node = int(trie.parent[node])
    return path[::-1]


# ----------------------------------------------------------------------------- bresenham


@FAST
@given(st.integers(-40, 40), st.integers(-40, 40))
def test_bresenham_matches_the_line_definition(d_row, d_col):
    cells = bresenham(d_row, d_col)
    n = max(abs(d_row), abs(d_col))
    # Ends included, one cell per step along the major axis.
    assert cells[0] == (0, 0)
    assert cells[-1] == (d_row, d_col)
    assert len(cells) == n + 1
    assert len(set(cells)) == len(cells)
    for (r0, c0), (r1, c1) in zip(cells, cells[1:], strict=False):
        assert max(abs(r1 - r0), abs(c1 - c0)) == 1  # consecutive cells are 8-neighbours
        # Both coordinates move monotonically toward the end.
        assert (r1 - r0) * d_row >= 0 and (c1 - c0) * d_col >= 0
    # Every cell lies within half a cell of the ideal line along the minor axis.
    for r, c in cells:
        if abs(d_col) >= abs(d_row):
            assert abs(r - c * d_row / d_col if d_col else r) <= 0.5 + 1e-12
        else:
            assert abs(c - r * d_col / d_row) <= 0.5 + 1e-12


@FAST
@given(st.integers(-30, 30), st.integers(-30, 30))
def test_bresenham_count_is_symmetric(d_row, d_col):
    expected = max(abs(d_row), abs(d_col)) + 1
    for a, b in [
        (d_row, d_col),
        (-d_row, d_col),
        (d_row, -d_col),
        (-d_row, -d_col),
        (d_col, d_row),
    ]:
        assert len(bresenham(a, b)) == expected


def test_bresenham_small_cases():
    assert bresenham(0, 0) == [(0, 0)]
    assert bresenham(0, 3) == [(0, 0), (0, 1), (0, 2), (0, 3)]
    assert bresenham(-2, 0) == [(0, 0), (-1, 0), (-2, 0)]
    assert bresenham(3, 3) == [(0, 0), (1, 1), (2, 2), (3, 3)]
    assert bresenham(-2, 2) == [(0, 0), (-1, 1), (-2, 2)]


# ----------------------------------------------------------------------------- ray trie


@FAST
@given(st.integers(1, 400), st.floats(0.3, 25.0))
def test_ray_trie_properties(n_beams, range_cells):
    trie = build_ray_trie(n_beams, range_cells)
    n = len(trie.d_row)
    assert trie.parent[0] == -1 and trie.d_row[0] == 0 and trie.d_col[0] == 0
    assert np.all(trie.parent[1:] >= 0)
    assert np.all(trie.parent[1:] < np.arange(1, n))  # parents before children
    step = np.maximum(
        np.abs(trie.d_row[1:] - trie.d_row[trie.parent[1:]]),
        np.abs(trie.d_col[1:] - trie.d_col[trie.parent[1:]]),
    )
    assert np.all(step == 1)  # every edge is one 8-neighbour step

    beams = trie.beams
    assert len(beams) == n_beams
    # Index the trie by (parent, offset) and walk every beam from the root.
    child = {}
    for i in range(1, n):
        key = (int(trie.parent[i]), int(trie.d_row[i]), int(trie.d_col[i]))
        assert key not in child, "two children of one node share an offset"
        child[key] = i
    for beam in beams:
        node = 0
        for r, c in beam[1:]:
            node = child[(node, r, c)]
        assert trie_root_path(trie, node) == beam
    # Every node is a prefix of some beam: the node count is the number of distinct prefixes.
    prefixes = {tuple(beam[:k]) for beam in beams for k in range(1, len(beam) + 1)}
    assert n == len(prefixes)
    total = sum(len(b) for b in beams)
    if n_beams >= 2:
        assert n < total
    else:
        assert n == total


def test_ray_trie_rejects_bad_arguments():
    for n_beams in (0, -3):
        with pytest.raises(BeexpError) as err:
            build_ray_trie(n_beams, 5.0)
        assert "\n" not in str(err.value) and str(n_beams) in str(err.value)
    with pytest.raises(BeexpError):
        build_ray_trie(8, 0.0)
    with pytest.raises(BeexpError):
        Lidar(0, 5.0, SensorModel(), 100)


# ----------------------------------------------------------------------------- ray casting


def test_trace_visible_matches_reference_on_random_grids():
    rng = np.random.default_rng(20240601)
    for _ in range(150):
        trie = build_ray_trie(int(rng.integers(1, 90)), float(rng.uniform(0.3, 14.0)))
        blocked = random_grid(rng)
        rows, cols = blocked.shape
        row, col = int(rng.integers(-2, rows + 2)), int(rng.integers(-2, cols + 2))
        for include_blocker in (True, False):
            got = kernel_visible(blocked, row, col, trie, include_blocker)
            assert len(got) == len(set(got)), "kernel reported a cell twice"
            assert set(got) == trace_visible_plain(blocked, row, col, trie, include_blocker)


def test_trace_visible_stamp_token_semantics():
    rng = np.random.default_rng(7)
    blocked = rng.random((20, 30)) < 0.2
    trie = build_ray_trie(72, 9.0)
    stamp = np.zeros(blocked.size, np.int64)
    out = np.empty(len(trie.d_row), np.int64)
    args = (blocked, 10, 15, trie.d_row, trie.d_col, trie.parent, True, stamp)
    n1 = trace_visible(*args, 1, out)
    first = set(out[:n1].tolist())
    assert n1 > 0
    # Same token again: every cell is already stamped, nothing is reported.
    assert trace_visible(*args, 1, out) == 0
    # A new token sees the same set again.
    n3 = trace_visible(*args, 2, out)
    assert set(out[:n3].tolist()) == first


def test_empty_grid_sees_every_beam_cell_clipped_to_the_grid():
    rng = np.random.default_rng(3)
    for _ in range(40):
        rows, cols = (int(x) for x in rng.integers(1, 30, 2))
        trie = build_ray_trie(int(rng.integers(1, 120)), float(rng.uniform(0.5, 20.0)))
        row, col = int(rng.integers(rows)), int(rng.integers(cols))
        expected = {
            (row + r) * cols + (col + c)
            for beam in trie.beams
            for r, c in beam
            if 0 <= row + r < rows and 0 <= col + c < cols
        }
        blocked = np.zeros((rows, cols), bool)
        for include_blocker in (True, False):
            assert set(kernel_visible(blocked, row, col, trie, include_blocker)) == expected


@FAST
@given(st.integers(1, 200), st.floats(1.0, 20.0), st.integers(3, 20), st.integers(0, 2**32 - 1))
def test_nothing_behind_a_full_straight_wall_is_visible(n_beams, range_cells, wall, seed):
    rng = np.random.default_rng(seed)
    rows, cols = 25, 25
    blocked = rng.random((rows, cols)) < 0.05
    blocked[:, wall] = True
    row, col = int(rng.integers(rows)), int(rng.integers(wall))
    trie = build_ray_trie(n_beams, range_cells)
    for include_blocker in (True, False):
        cells = kernel_visible(blocked, row, col, trie, include_blocker)
        seen_cols = [j % cols for j in cells]
        assert all(c <= wall for c in seen_cols)
        if not include_blocker:
            assert all(c < wall for c in seen_cols)
    # Transposed: a full row wall, origin above it.
    blocked_t = np.ascontiguousarray(blocked.T)
    cells = kernel_visible(blocked_t, col, row, trie, True)
    assert all(j // cols <= wall for j in cells)


@FAST
@given(st.integers(1, 200), st.floats(1.0, 25.0), st.integers(6, 30), st.integers(0, 2**32 - 1))
def test_sealed_diagonal_wall_blocks_every_beam(n_beams, range_cells, s, seed):
    """Cells on r + c = s touch only at corners; no beam may slip between them."""
    rng = np.random.default_rng(seed)
    rows = cols = 20
    r, c = np.indices((rows, cols))
    blocked = r + c == s
    origins = np.argwhere(r + c < s)
    row, col = (int(x) for x in origins[rng.integers(len(origins))])
    trie = build_ray_trie(n_beams, range_cells)
    for include_blocker in (True, False):
        cells = kernel_visible(blocked, row, col, trie, include_blocker)
        sums = [j // cols + j % cols for j in cells]
        assert all(x <= s for x in sums)
        if not include_blocker:
            assert all(x < s for x in sums)


def test_sealed_corner_and_open_corner():
    trie = build_ray_trie(8, 4.0)  # beams at multiples of 45°, one along (+1, +1)
    assert [(1, 1), (2, 2), (3, 3)] == trie.beams[7][1:]
    blocked = np.zeros((10, 10), bool)
    blocked[5, 6] = blocked[6, 5] = True  # two cells touching at the (+1, +1) corner
    seen = set(kernel_visible(blocked, 5, 5, trie, True))
    assert 6 * 10 + 6 not in seen and 7 * 10 + 7 not in seen
    blocked[6, 5] = False  # one side open: the diagonal passes
    seen = set(kernel_visible(blocked, 5, 5, trie, True))
    assert {6 * 10 + 6, 7 * 10 + 7, 8 * 10 + 8} <= seen


def test_single_obstacle_hit_reported_only_with_include_blocker():
    trie = build_ray_trie(4, 6.0)  # beams right, up, left, down
    blocked = np.zeros((11, 11), bool)
    blocked[5, 8] = True
    with_hit = set(kernel_visible(blocked, 5, 5, trie, True))
    without = set(kernel_visible(blocked, 5, 5, trie, False))
    assert with_hit - without == {5 * 11 + 8}
    assert {5 * 11 + 6, 5 * 11 + 7} <= without
    assert not {5 * 11 + 9, 5 * 11 + 10} & with_hit


def test_the_subtree_order_keeps_every_ray_and_makes_subtrees_contiguous():
    trie = build_ray_trie(90, 7.0)
    t = SubtreeTrie.of(trie)

    def paths(d_row, d_col, parent):  # each node as its ray from the origin
        out = []
        for i in range(len(parent)):
            path, node = [], i
            while node >= 0:
                path.append((int(d_row[node]), int(d_col[node])))
                node = parent[node]
            out.append(tuple(path))
        return sorted(out)

    assert paths(t.d_row, t.d_col, t.parent) == paths(trie.d_row, trie.d_col, trie.parent)
    for i in range(len(t.parent)):
        inside = np.arange(i + 1, t.end[i])
        assert np.all(t.parent[inside] >= i) and t.parent[i] < i  # parents first
        below = {i}  # the nodes in [i, end) are exactly i's descendants
        for j in range(i + 1, len(t.parent)):
            if t.parent[j] in below:
                below.add(j)
        assert below == set(range(i, int(t.end[i])))


@FAST
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.4), st.integers(8, 120), st.floats(1.5, 9.0))
def test_visible_union_is_the_union_over_poses(seed, density, n_beams, range_cells):
    """With every cell wanted and none seen yet, the kernel marks every visible cell."""
    rng = np.random.default_rng(seed)
    occupied = rng.random((30, 30)) < density
    trie = build_ray_trie(n_beams, range_cells)
    t = SubtreeTrie.of(trie)
    poses = rng.integers(0, 30, (12, 2)).astype(np.int64)
    margin = t.reach + 1
    grid = padded_grid(occupied, margin)
    height, width = grid.shape
    origins = ((poses[:, 0] + margin) * width + poses[:, 1] + margin).astype(np.int64)
    unseen = np.zeros((height + 1, width + 1), np.int64)
    unseen[1:, 1:] = np.ones(grid.shape, np.int64).cumsum(axis=0).cumsum(axis=1)
    check = np.ones(len(t.end), np.bool_)
    seen = np.zeros(grid.size, np.bool_)
    visible_union(grid.reshape(-1), width, origins, *t.flat_offsets(width), t.end, t.boxes(),
                  check, unseen, seen)  # fmt: skip
    inside = seen.reshape(grid.shape)[margin:-margin, margin:-margin]
    expected = set()
    for r, c in poses:
        expected |= trace_visible_plain(
            occupied, int(r), int(c), build_ray_trie(n_beams, range_cells), True
        )
    assert set(np.flatnonzero(inside).tolist()) == expected


def test_a_subtree_box_holds_every_descendant():
    t = SubtreeTrie.of(build_ray_trie(90, 7.0))
    box = t.boxes()
    for i in range(len(t.parent)):
        rows, cols = t.d_row[i : t.end[i]], t.d_col[i : t.end[i]]
        assert tuple(box[i]) == (rows.min(), rows.max(), cols.min(), cols.max())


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
def test_integrate_scan_matches_reference_and_entropy_change(p_occ, p_free, l_min, l_max, seed):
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
