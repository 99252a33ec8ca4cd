"""Tests of beexp.sim.maps.generators: the office and classroom generators are
deterministic in their seed and leave numpy's global random state alone, their maps are closed,
connected and free of diagonal leaks at every shape with furniture six free cells from
everything, bad layouts and shapes are one-line errors, and the fixed offices are cached,
read-only and pinned by hash.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from scipy import ndimage

from beexp.errors import MapError
from beexp.sim import maps

SEEDS = range(30)
EIGHT = np.ones((3, 3), dtype=bool)


# ----------------------------------------------------------------------------- helpers


def eroded_components(grid):
    """Labels and count of the 8-connected components of cells with a free 3x3 neighbourhood."""
    clear = ndimage.binary_erosion(~grid, EIGHT, border_value=0)
    return clear, *ndimage.label(clear, structure=EIGHT)


def diagonal_leaks(grid):
    """Number of 2x2 windows whose occupied cells are exactly one diagonal."""
    a, b, c, d = grid[:-1, :-1], grid[:-1, 1:], grid[1:, :-1], grid[1:, 1:]
    return int(((a & d & ~b & ~c) | (b & c & ~a & ~d)).sum())


# ----------------------------------------------------------------------------- generators


@pytest.mark.parametrize("layout", maps.LAYOUTS)
def test_generator_is_deterministic_and_seed_dependent(layout):
    first = maps.generate(layout, np.random.default_rng(3))
    again = maps.generate(layout, np.random.default_rng(3))
    np.testing.assert_array_equal(first, again)
    others = {maps.generate(layout, np.random.default_rng(s)).tobytes() for s in range(6)}
    assert len(others) == 6


@pytest.mark.parametrize("layout", maps.LAYOUTS)
def test_generator_leaves_global_numpy_random_alone(layout):
    state = np.random.get_state()
    maps.generate(layout, np.random.default_rng(0))
    after = np.random.get_state()
    assert state[0] == after[0]
    np.testing.assert_array_equal(state[1], after[1])


@pytest.mark.parametrize("layout", maps.LAYOUTS)
def test_generated_maps_are_closed_connected_and_leak_free(layout):
    for seed in SEEDS:
        grid = maps.generate(layout, np.random.default_rng(seed))
        assert grid.dtype == bool and grid.shape == (100, 100), seed
        border = np.concatenate([grid[0], grid[-1], grid[:, 0], grid[:, -1]])
        assert border.all(), f"seed {seed}: outer wall open"
        assert diagonal_leaks(grid) == 0, f"seed {seed}: diagonal wall contact"
        free = ~grid
        assert 0.55 <= free.mean() <= 0.85, f"seed {seed}: free fraction {free.mean()}"
        clear, labels, count = eroded_components(grid)
        assert count == 1, f"seed {seed}: {count} eroded free components"
        reach = ndimage.binary_dilation(clear, EIGHT) & free
        assert reach.sum() >= 0.9 * free.sum(), f"seed {seed}: main component too small"
        np.testing.assert_array_equal(maps.main_free_component(grid), clear)
        assert maps.layout_problems(grid) == []


@pytest.mark.parametrize("layout", maps.LAYOUTS)
def test_furniture_keeps_six_free_cells_to_everything(layout):
    for seed in range(10):
        grid = maps.generate(layout, np.random.default_rng(seed))
        labels, count = ndimage.label(grid, structure=EIGHT)
        wall = labels[0, 0]  # the outer wall and every wall joined to it
        islands = [k for k in range(1, count + 1) if k != wall]
        assert islands, f"seed {seed}: no furniture"
        for k in islands:
            near = ndimage.binary_dilation(labels == k, np.ones((13, 13), dtype=bool))
            others = grid & (labels != k)
            assert not (near & others).any(), f"seed {seed}: furniture {k} closer than 6 cells"


@pytest.mark.parametrize("layout", maps.LAYOUTS)
@pytest.mark.parametrize("shape", [(40, 40), (60, 130), (130, 50)])
def test_generators_take_other_shapes(layout, shape):
    for seed in range(5):
        grid = maps.generate(layout, np.random.default_rng(seed), shape)
        assert grid.shape == shape
        assert maps.layout_problems(grid) == []


def test_generate_dispatches_and_names_allowed_layouts():
    np.testing.assert_array_equal(
        maps.generate("classroom", np.random.default_rng(1)),
        maps.generate_classroom(np.random.default_rng(1)),
    )
    with pytest.raises(MapError, match="'hall'.*office, classroom"):
        maps.generate("hall", np.random.default_rng(1))


@pytest.mark.parametrize("shape", [(39, 100), (100, 12), (100,), "big", None])
def test_generator_rejects_bad_shapes(shape):
    with pytest.raises(MapError) as info:
        maps.generate_office(np.random.default_rng(0), shape)
    assert "\n" not in str(info.value) and repr(shape) in str(info.value)


@pytest.mark.parametrize(
    "name, digest", [("furnished", "29659ebc0cef4dba"), ("open", "5f8f6005c4adff75")]
)
def test_fixed_offices_are_fixed_cached_and_read_only(name, digest):
    office = maps.fixed_office(name)
    assert office is maps.fixed_office(name)
    assert office.shape == (100, 100) and not office.flags.writeable
    with pytest.raises(ValueError):
        office[50, 50] = True
    seed, style = maps.FIXED_OFFICES[name]
    expected = maps.generate_office(np.random.default_rng(seed), (100, 100), style)
    np.testing.assert_array_equal(office, expected)
    # The train/eval maps of Fig. 5.1: a change here changes every reproduced number
    # (``furnished`` is the default map of simulation version 1, unchanged since).
    assert hashlib.sha256(np.packbits(office).tobytes()).hexdigest()[:16] == digest


def test_open_office_has_thin_walls_and_no_blocks():
    """Every occupied cell of the open office touches free space (no solid interiors)."""
    office = maps.fixed_office("open")
    free_near = ndimage.binary_dilation(~office, np.ones((3, 3), bool))
    assert np.all(free_near[office])
    assert maps.fixed_office("open").mean() < maps.fixed_office("furnished").mean()


def test_unknown_fixed_map_is_one_line():
    with pytest.raises(MapError, match="fixed map 'nope': allowed furnished, open"):
        maps.fixed_office("nope")
