"""Euclidean distances on the grid: the exact distance transform to the nearest occupied cell
(Felzenszwalb–Huttenlocher) and the cell offsets within a radius. The costmap's inflation and
robot-radius rule (Eq. 3.14), the reachable cells of a ground truth and the robot mask use them.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _squared_distance_1d(f, out, v, z):
    """1-D squared distance transform (Felzenszwalb & Huttenlocher, 2012) of ``f`` into ``out``."""
    n = f.shape[0]
    k = -1
    for q in range(n):
        if f[q] == np.inf:
            continue
        while True:
            if k < 0:
                k = 0
                v[0] = q
                z[0] = -np.inf
                break
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
            if s <= z[k]:
                k -= 1
                continue
            k += 1
            v[k] = q
            z[k] = s
            break
    if k < 0:
        out[:] = np.inf
        return
    z[k + 1] = np.inf
    j = 0
    for q in range(n):
        while z[j + 1] < q:
            j += 1
        out[q] = (q - v[j]) ** 2 + f[v[j]]


@numba.njit(cache=True, nogil=True)
def squared_obstacle_distance(occupied):
    """Exact squared Euclidean distance (cells²) from every cell to the nearest occupied cell.

    Two separable passes of the 1-D squared distance transform, exact in float64 (integer
    values); ``inf`` everywhere when nothing is occupied.

    Args:
        occupied: (rows, cols) bool.

    Returns:
        (rows, cols) float64 squared distances, 0 on occupied cells.
    """
    rows, cols = occupied.shape
    size = max(rows, cols)
    f = np.empty(size)
    out = np.empty(size)
    v = np.empty(size, np.int64)
    z = np.empty(size + 1)
    d2 = np.empty((rows, cols))
    for c in range(cols):
        for r in range(rows):
            f[r] = 0.0 if occupied[r, c] else np.inf
        _squared_distance_1d(f[:rows], out[:rows], v, z)
        d2[:, c] = out[:rows]
    for r in range(rows):
        f[:cols] = d2[r]
        _squared_distance_1d(f[:cols], out[:cols], v, z)
        d2[r] = out[:cols]
    return d2


def obstacle_distance(occupied) -> np.ndarray:
    """Exact Euclidean distance (cells) from every cell to the nearest occupied cell,
    (rows, cols) float64, 0 on occupied cells, ``inf`` everywhere when nothing is occupied."""
    return np.sqrt(squared_obstacle_distance(occupied))


def disk_offsets(radius_cells: float) -> np.ndarray:
    """(n, 3) float64 rows (d_row, d_col, distance) of all offsets within ``radius_cells``."""
    k = int(math.floor(radius_cells))
    d = np.arange(-k, k + 1)
    dr, dc = np.meshgrid(d, d, indexing="ij")
    dist = np.sqrt(dr**2 + dc**2)
    keep = dist <= radius_cells
    return np.stack([dr[keep], dc[keep], dist[keep]], axis=1).astype(np.float64)
