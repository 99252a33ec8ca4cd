"""Resampling a ground truth to another cell size."""

from __future__ import annotations

import math

import numpy as np

from beexp.sim.maps.checks import checked_number


def resample(occupied, from_resolution_m: float, to_resolution_m: float) -> np.ndarray:
    """Resample a ground truth to another cell size, keeping thin walls.

    Coarsening (``to > from``): a target cell is occupied if ANY source cell it overlaps is, so
    a 1-pixel wall survives. Refining: the source cell under the target cell's centre (nearest).
    Each axis gets ``ceil(n * from / to)`` cells, aligned at the top-left corner. A ratio of 1
    returns an equal copy.

    Args:
        occupied: bool array (rows, cols), True = occupied.
        from_resolution_m, to_resolution_m: metres per source / target cell, > 0.

    Returns:
        bool array (ceil(rows * from / to), ceil(cols * from / to)).
    """
    grid = np.array(occupied, dtype=bool)
    from_m = checked_number(from_resolution_m, "from_resolution_m")
    ratio = checked_number(to_resolution_m, "to_resolution_m") / from_m
    if math.isclose(ratio, 1.0, rel_tol=1e-9):
        return grid
    for axis in (0, 1):
        n = grid.shape[axis]
        m = max(1, math.ceil(n / ratio - 1e-9))
        if ratio > 1:  # cumulative counts give "any occupied" over overlapping source ranges
            edges = np.arange(m + 1) * ratio
            start = np.floor(edges[:-1] + 1e-9).astype(int)
            stop = np.minimum(np.ceil(edges[1:] - 1e-9).astype(int), n)
            counts = np.cumsum(np.insert(grid, 0, False, axis=axis), axis=axis, dtype=np.int64)
            grid = np.take(counts, stop, axis=axis) > np.take(counts, start, axis=axis)
        else:
            index = np.minimum(np.floor((np.arange(m) + 0.5) * ratio).astype(int), n - 1)
            grid = np.take(grid, index, axis=axis)
    return grid


def scaled_to(layout, shape) -> np.ndarray:
    """A layout drawn in cells of one size, on a grid of ``shape`` (rows, cols) cells covering
    the same extent: each cell takes the layout's cell under it, row ``i`` the layout's row
    ``⌊i · layout rows / rows⌋`` (and so for columns). At a whole ratio every layout cell
    becomes a block of ratio × ratio cells; otherwise the blocks differ by one cell. The
    layout itself where its shape is ``shape``."""
    grid = np.asarray(layout, dtype=bool)
    rows, cols = (int(side) for side in shape)
    if grid.shape == (rows, cols):
        return grid
    r = np.arange(rows) * grid.shape[0] // rows
    c = np.arange(cols) * grid.shape[1] // cols
    return grid[np.ix_(r, c)]
