"""Tests of beexp.sim.maps' ground-truth validation and resampling:
bool and 0/1 grids are accepted and malformed ones refused in one line; resampling is the
identity at ratio one, coarsens with any, refines with nearest and keeps a thin wall.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from beexp.errors import MapError
from beexp.sim import maps

# ----------------------------------------------------------------------------- validation


def test_validate_ground_truth_accepts_bool_and_0_1_numbers():
    grid = maps.validate_ground_truth([[1, 1, 1], [1, 0, 1], [1, 1, 1]])
    assert grid.dtype == bool and grid.sum() == 8
    source = np.zeros((3, 4), dtype=bool)
    assert maps.validate_ground_truth(source) is not source


@pytest.mark.parametrize(
    ("grid", "named"),
    [
        (np.zeros(9, dtype=bool), "(9,)"),
        (np.zeros((2, 5), dtype=bool), "(2, 5)"),
        (np.ones((4, 4), dtype=bool), "no free cell"),
        (np.full((3, 3), 2), "2"),
        (np.full((3, 3), 0.5), "0.5"),
        (np.full((3, 3), "a"), "<U1"),
        ([[0, 0, 0], [0, 0]], "rectangular"),
    ],
)
def test_validate_ground_truth_rejects(grid, named):
    with pytest.raises(MapError) as info:
        maps.validate_ground_truth(grid)
    assert named in str(info.value) and "\n" not in str(info.value)


# ----------------------------------------------------------------------------- resampling


grids = hnp.arrays(bool, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=12))


@settings(max_examples=60, deadline=None)
@given(grid=grids, resolution=st.floats(0.01, 1.0))
def test_resample_at_ratio_one_is_identity(grid, resolution):
    out = maps.resample(grid, resolution, resolution)
    np.testing.assert_array_equal(out, grid)
    assert out.dtype == bool and out is not grid


@settings(max_examples=60, deadline=None)
@given(grid=grids, factor=st.integers(2, 4))
def test_resample_coarsens_with_any_and_refines_with_nearest(grid, factor):
    rows, cols = grid.shape
    coarse = maps.resample(grid, 0.05, 0.05 * factor)
    padded_grid = np.zeros((-(-rows // factor) * factor, -(-cols // factor) * factor), bool)
    padded_grid[:rows, :cols] = grid
    blocks = padded_grid.reshape(coarse.shape[0], factor, coarse.shape[1], factor)
    np.testing.assert_array_equal(coarse, blocks.any(axis=(1, 3)))
    fine = maps.resample(grid, 0.05 * factor, 0.05)
    np.testing.assert_array_equal(fine, np.kron(grid, np.ones((factor, factor), dtype=bool)))
    np.testing.assert_array_equal(maps.resample(fine, 0.05, 0.05 * factor), grid)


def test_resample_non_integer_ratio_keeps_a_thin_wall():
    grid = np.zeros((10, 10), dtype=bool)
    grid[:, 7] = True
    out = maps.resample(grid, 0.05, 0.12)
    assert out.shape == (5, 5)  # ceil(10 * 0.05 / 0.12)
    assert out[:, 2].all() and out[:, 3].all() and not out[:, :2].any()


@pytest.mark.parametrize("bad", [0, -0.1, float("nan"), "0.1", True])
def test_resample_rejects_bad_resolutions(bad):
    with pytest.raises(MapError, match="from_resolution_m"):
        maps.resample(np.zeros((3, 3), bool), bad, 0.1)


@settings(max_examples=50, deadline=None, database=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 30), st.integers(3, 30), st.integers(3, 90),
       st.integers(3, 90))  # fmt: skip
def test_scaled_to_gives_each_cell_the_layout_cell_under_it(seed, rows, cols, to_rows, to_cols):
    from beexp.sim.maps.resample import scaled_to

    layout = np.random.default_rng(seed).random((rows, cols)) < 0.4
    out = scaled_to(layout, (to_rows, to_cols))
    assert out.shape == (to_rows, to_cols)
    for i in range(to_rows):  # the layout cell whose extent holds the cell's top-left corner
        for j in range(to_cols):
            assert out[i, j] == layout[i * rows // to_rows, j * cols // to_cols]
    assert np.array_equal(scaled_to(layout, (3 * rows, 2 * cols)),
                          np.kron(layout, np.ones((3, 2), bool)).astype(bool))  # fmt: skip
