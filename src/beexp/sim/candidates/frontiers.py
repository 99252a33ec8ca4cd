"""Frontier detection, clustering and candidate generation (thesis §3.3, §4.3.1).

Pipeline: the belief's classes free / unknown / occupied (:mod:`beexp.sim.perception.belief`) →
frontier mask ``free ∧ (conv(unknown, k3) ≥ 1)`` → optional strict filtering → clustering → one
representative candidate per cluster and grid block, snapped onto a frontier cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from beexp.errors import BeexpError

NEIGHBOURS_3X3 = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], np.int32)  # k3 of §4.3.1
CLUSTERINGS = ("label", "dbscan")
CANDIDATE_MODES = ("block", "cluster")


@dataclass(frozen=True)
class FrontierConfig:
    """Frontier mask and candidate settings (§4.3.1).

    Attributes:
        strict: apply the strict filters (clearance, thinning, small components, border).
        min_clearance_cells: strict: drop frontier cells within this Chebyshev distance of an
            occupied cell.
        min_component_cells: strict: drop 8-connected frontier components smaller than this.
        border_cells: strict: drop this margin at the grid border.
        clustering: ``label`` (8-connected labelling; identical to DBSCAN with
            eps ∈ [√2, 2) cells and min_samples = 1) or ``dbscan`` (scikit-learn).
        dbscan_eps_cells, dbscan_min_samples: DBSCAN parameters (noise points are dropped).
        candidates: ``block``: each cluster yields one candidate per square grid block of
            ``candidate_spacing_cells``, the block's frontier cell nearest to the block's
            centroid; ``cluster``: one candidate per cluster, its frontier cell nearest to the
            cluster's centroid (§4.3.1 "centroid/grid selected points").
        candidate_spacing_cells: block edge of ``candidates=block``.
    """

    strict: bool = True
    min_clearance_cells: int = 1
    min_component_cells: int = 3
    border_cells: int = 1
    clustering: str = "label"
    dbscan_eps_cells: float = 1.5
    dbscan_min_samples: int = 1
    candidates: str = "block"
    candidate_spacing_cells: int = 10

    def __post_init__(self):
        if self.clustering not in CLUSTERINGS:
            raise BeexpError(f"clustering {self.clustering!r}: allowed {', '.join(CLUSTERINGS)}")
        if self.candidates not in CANDIDATE_MODES:
            raise BeexpError(
                f"candidates {self.candidates!r}: allowed {', '.join(CANDIDATE_MODES)}"
            )
        for name in ("min_clearance_cells", "min_component_cells", "border_cells"):
            if getattr(self, name) < 0:
                raise BeexpError(f"{name}={getattr(self, name)}: must be >= 0")
        if self.candidate_spacing_cells < 1:
            raise BeexpError(
                f"candidate_spacing_cells={self.candidate_spacing_cells}: must be >= 1"
            )
        if not self.dbscan_eps_cells > 0 or self.dbscan_min_samples < 1:
            raise BeexpError(
                f"dbscan eps={self.dbscan_eps_cells}, min_samples={self.dbscan_min_samples}: "
                "need eps > 0 and min_samples >= 1"
            )

    def block_cells(self, shape) -> int:
        """Block edge for :func:`representative_candidates` on a grid of ``shape``; one
        block spanning the grid gives one candidate per cluster."""
        return self.candidate_spacing_cells if self.candidates == "block" else max(shape)


def frontier_mask(free, unknown, occupied, config: FrontierConfig = FrontierConfig()):
    """Frontier cells: free with ≥ 1 unknown 8-neighbour, then strict filters (§4.3.1).

    Args:
        free, unknown, occupied: (rows, cols) bool belief classes.
        config: strict-mode switches.

    Returns:
        (rows, cols) bool frontier mask.
    """
    return frontier_labels(free, unknown, occupied, config)[0]


def frontier_labels(free, unknown, occupied, config: FrontierConfig = FrontierConfig()):
    """Frontier mask and its 8-connected component labels (``-1`` off the frontier).

    Labels number the components in row-major order of their first cell, as
    ``scipy.ndimage.label`` does (minus one).
    """
    return _frontier_kernel(free, unknown, occupied, *strict_rules(config))[:2]


def strict_rules(config: FrontierConfig) -> tuple:
    return (
        config.strict,
        config.min_clearance_cells,
        config.min_component_cells,
        config.border_cells,
    )


@numba.njit(cache=True, nogil=True)
def _label(cells, count, mask, labels, stack):
    """8-connected labelling of the cells of ``mask`` among ``cells[:count]`` (flat indices in
    row-major order, ``labels`` −1 on them); returns the number of components, numbered in
    row-major order of their first cell."""
    rows, cols = mask.shape
    n = 0
    for i in range(count):
        start = cells[i]
        r0, c0 = start // cols, start % cols
        if not mask[r0, c0] or labels[r0, c0] >= 0:
            continue
        labels[r0, c0] = n
        stack[0] = start
        top = 1
        while top > 0:
            top -= 1
            r, c = stack[top] // cols, stack[top] % cols
            for rr in range(max(r - 1, 0), min(r + 2, rows)):
                for cc in range(max(c - 1, 0), min(c + 2, cols)):
                    if mask[rr, cc] and labels[rr, cc] < 0:
                        labels[rr, cc] = n
                        stack[top] = rr * cols + cc
                        top += 1
        n += 1
    return n


@numba.njit(cache=True, nogil=True)
def _keep(cells, count, mask):
    """Compact ``cells[:count]`` to those still in ``mask``; returns the new count."""
    cols = mask.shape[1]
    kept = 0
    for i in range(count):
        if mask[cells[i] // cols, cells[i] % cols]:
            cells[kept] = cells[i]
            kept += 1
    return kept


@numba.njit(cache=True, nogil=True)
def _frontier_kernel(free, unknown, occupied, strict, clearance, min_cells, border):
    """(mask, labels, cells (n, 2) in row-major order, their labels) of the frontier.

    One pass over the grid finds the loose frontier; the strict rules then visit its cells
    only (:func:`finish_frontier`).
    """
    rows, cols = free.shape
    mask = np.zeros((rows, cols), np.bool_)
    labels = np.full((rows, cols), -1, np.int64)
    cells = np.empty(rows * cols, np.int64)
    count = loose_frontier(free, unknown, mask, cells)
    out, out_labels = finish_frontier(
        cells, count, mask, labels, occupied, strict, clearance, min_cells, border
    )
    return mask, labels, out, out_labels


@numba.njit(cache=True, nogil=True)
def loose_frontier(free, unknown, mask, cells) -> int:
    """The loose frontier (free cells with an unknown 8-neighbour) by one pass over the grid:
    marked in ``mask`` (all False before) and listed in row-major order in ``cells`` (flat
    indices); returns their number."""
    rows, cols = free.shape
    # Unknown cells among each cell's 8 neighbours: a separable 3×3 count minus the cell.
    across = np.zeros((rows, cols), np.int8)
    for r in range(rows):
        for c in range(cols):
            across[r, c] = (
                unknown[r, c] + (c > 0 and unknown[r, c - 1]) + (c + 1 < cols and unknown[r, c + 1])
            )
    count = 0
    for r in range(rows):
        for c in range(cols):
            if not free[r, c]:
                continue
            n = across[r, c] - unknown[r, c]
            if r > 0:
                n += across[r - 1, c]
            if r + 1 < rows:
                n += across[r + 1, c]
            if n > 0:
                mask[r, c] = True
                cells[count] = r * cols + c
                count += 1
    return count


@numba.njit(cache=True, nogil=True)
def finish_frontier(cells, count, mask, labels, occupied, strict, clearance, min_cells, border):
    """The strict rules (§4.3.1) and the 8-connected labels of the loose frontier
    ``cells[:count]`` (row-major flat indices, exactly the cells of ``mask``; ``labels`` −1
    everywhere). Visits frontier cells only; ``cells`` is reused as scratch.

    Returns (cells (n, 2), their labels) of the frontier; ``mask`` and ``labels`` then hold
    the frontier and its labels (−1 elsewhere).
    """
    rows, cols = mask.shape
    flat_mask, flat_labels = mask.reshape(-1), labels.reshape(-1)
    stack = np.empty(max(count, 1), np.int64)
    if strict:
        if clearance > 0:  # 1. hard-obstacle adjacency removal
            for i in range(count):
                r, c = cells[i] // cols, cells[i] % cols
                for rr in range(max(r - clearance, 0), min(r + clearance + 1, rows)):
                    for cc in range(max(c - clearance, 0), min(c + clearance + 1, cols)):
                        if occupied[rr, cc]:
                            mask[r, c] = False
            count = _keep(cells, count, mask)
        # 2. one erosion: drop cells whose 8 neighbours are all frontier. With disjoint classes
        # this never removes a cell (a frontier cell has an unknown, so non-frontier,
        # neighbour); kept because the thesis lists it, for overlapping inputs.
        interior = np.zeros(count, np.bool_)
        for i in range(count):
            r, c = cells[i] // cols, cells[i] % cols
            if 0 < r < rows - 1 and 0 < c < cols - 1:
                interior[i] = True
                for rr in range(r - 1, r + 2):
                    for cc in range(c - 1, c + 2):
                        if not mask[rr, cc]:
                            interior[i] = False
        for i in range(count):
            if interior[i]:
                mask[cells[i] // cols, cells[i] % cols] = False
        count = _keep(cells, count, mask)
        if min_cells > 1:  # 3. small-component removal
            n = _label(cells, count, mask, labels, stack)
            sizes = np.zeros(n, np.int64)
            for i in range(count):
                sizes[flat_labels[cells[i]]] += 1
            for i in range(count):
                if sizes[flat_labels[cells[i]]] < min_cells:
                    flat_mask[cells[i]] = False
                flat_labels[cells[i]] = -1
            count = _keep(cells, count, mask)
        for i in range(count):  # 4. border margin removal
            r, c = cells[i] // cols, cells[i] % cols
            if r < border or c < border or r >= rows - border or c >= cols - border:
                mask[r, c] = False
        count = _keep(cells, count, mask)
    _label(cells, count, mask, labels, stack)
    out = np.empty((count, 2), np.int64)
    out_labels = np.empty(count, np.int64)
    for i in range(count):
        out[i, 0], out[i, 1] = cells[i] // cols, cells[i] % cols
        out_labels[i] = flat_labels[cells[i]]
    return out, out_labels


def frontier_mask_plain(free, unknown, occupied, config: FrontierConfig = FrontierConfig()):
    """Plain twin of :func:`frontier_mask`: every rule written as a loop over cells."""
    rows, cols = free.shape

    def neighbours(r, c, radius=1):
        for rr in range(max(r - radius, 0), min(r + radius + 1, rows)):
            for cc in range(max(c - radius, 0), min(c + radius + 1, cols)):
                if (rr, cc) != (r, c):
                    yield rr, cc

    mask = np.zeros_like(free)
    for r in range(rows):
        for c in range(cols):
            mask[r, c] = free[r, c] and any(unknown[n] for n in neighbours(r, c))
    if not config.strict:
        return mask
    k = config.min_clearance_cells
    for r in range(rows):
        for c in range(cols):
            if k > 0 and mask[r, c] and any(occupied[n] for n in neighbours(r, c, k)):
                mask[r, c] = False
    thinned = mask.copy()
    for r in range(rows):
        for c in range(cols):
            inside = 0 < r < rows - 1 and 0 < c < cols - 1
            if mask[r, c] and inside and all(mask[n] for n in neighbours(r, c)):
                thinned[r, c] = False
    mask = thinned
    seen = np.zeros_like(mask)
    for r in range(rows):
        for c in range(cols):
            if mask[r, c] and not seen[r, c]:
                component, stack = [], [(r, c)]
                seen[r, c] = True
                while stack:
                    cell = stack.pop()
                    component.append(cell)
                    for n in neighbours(*cell):
                        if mask[n] and not seen[n]:
                            seen[n] = True
                            stack.append(n)
                if len(component) < config.min_component_cells:
                    for cell in component:
                        mask[cell] = False
    b = config.border_cells
    for r in range(rows):
        for c in range(cols):
            if r < b or c < b or r >= rows - b or c >= cols - b:
                mask[r, c] = False
    return mask


def cluster_frontiers(mask, labels, config: FrontierConfig = FrontierConfig()):
    """Group frontier cells into frontier regions (§4.3.1, clustering).

    Args:
        mask: (rows, cols) bool frontier mask; labels: its components (:func:`frontier_labels`).

    Returns:
        cells: (n, 2) int64 frontier cells (row, col) in row-major order.
        labels: (n,) int64 cluster id ≥ 0 of each cell (DBSCAN noise cells are dropped).
    """
    cells = np.argwhere(mask).astype(np.int64)
    return _cluster(cells, np.asarray(labels)[mask].astype(np.int64), config)


def _cluster(cells, cell_labels, config: FrontierConfig):
    """:func:`cluster_frontiers` of frontier cells in row-major order and their components."""
    if config.clustering == "label":
        return cells, cell_labels
    if len(cells) == 0:
        return cells, np.zeros(0, np.int64)
    from sklearn.cluster import DBSCAN  # heavy import, only when asked for

    labels = DBSCAN(eps=config.dbscan_eps_cells, min_samples=config.dbscan_min_samples).fit_predict(
        cells
    )
    keep = labels >= 0
    return cells[keep], labels[keep].astype(np.int64)


def representative_candidates(cells, labels, spacing_cells: int) -> np.ndarray:
    """One candidate per (cluster, grid block): the cell nearest the group's centroid.

    Args:
        cells: (n, 2) int64 frontier cells, row-major order.
        labels: (n,) int64 cluster ids.
        spacing_cells: grid block edge in cells.

    Returns:
        (m, 2) int64 candidate cells, ordered by (cluster, block row, block column); ties in
        distance go to the first cell in row-major order.
    """
    if len(cells) == 0:
        return np.zeros((0, 2), np.int64)
    return _representatives(
        np.ascontiguousarray(cells, np.int64),
        np.ascontiguousarray(labels, np.int64),
        spacing_cells,
    )


@numba.njit(cache=True, nogil=True)
def _representatives(cells, labels, spacing):
    n = cells.shape[0]
    block_cols = cells[:, 1].max() // spacing + 1
    blocks = (cells[:, 0].max() // spacing + 1) * block_cols
    keys = labels * blocks + (cells[:, 0] // spacing) * block_cols + cells[:, 1] // spacing
    size = np.zeros(keys.max() + 1, np.int64)
    sum_r = np.zeros(keys.max() + 1)
    sum_c = np.zeros(keys.max() + 1)
    for i in range(n):
        size[keys[i]] += 1
        sum_r[keys[i]] += cells[i, 0]
        sum_c[keys[i]] += cells[i, 1]
    best = np.full(keys.max() + 1, -1, np.int64)
    best_d2 = np.full(keys.max() + 1, np.inf)
    for i in range(n):
        k = keys[i]
        d2 = (cells[i, 0] - sum_r[k] / size[k]) ** 2 + (cells[i, 1] - sum_c[k] / size[k]) ** 2
        if d2 < best_d2[k]:
            best_d2[k] = d2
            best[k] = i
    return cells[best[best >= 0]]


def representative_candidates_plain(cells, labels, spacing_cells: int) -> np.ndarray:
    """Vectorised-numpy twin of :func:`representative_candidates`."""
    if len(cells) == 0:
        return np.zeros((0, 2), np.int64)
    blocks_per_row = int(cells[:, 1].max()) // spacing_cells + 1
    block = (cells[:, 0] // spacing_cells) * blocks_per_row + cells[:, 1] // spacing_cells
    keys = labels * (int(block.max()) + 1) + block
    _, group = np.unique(keys, return_inverse=True)
    size = np.bincount(group)
    centre_r = np.bincount(group, cells[:, 0]) / size
    centre_c = np.bincount(group, cells[:, 1]) / size
    dist2 = (cells[:, 0] - centre_r[group]) ** 2 + (cells[:, 1] - centre_c[group]) ** 2
    order = np.lexsort((dist2, group))
    first = np.ones(len(order), bool)
    first[1:] = group[order][1:] != group[order][:-1]
    return cells[order[first]]


def frontier_candidates(free, unknown, occupied, config: FrontierConfig = FrontierConfig()):
    """The whole §4.3.1 chain: mask → clusters → representative candidates ((m, 2) int64)."""
    _, _, cells, cell_labels = _frontier_kernel(free, unknown, occupied, *strict_rules(config))
    return candidates_of(cells, cell_labels, config, free.shape)


def candidates_of(cells, cell_labels, config: FrontierConfig, shape) -> np.ndarray:
    """Clusters and representative candidates of frontier ``cells`` ((n, 2), row-major) with
    their component labels, on a grid of ``shape``."""
    cells, labels = _cluster(cells, cell_labels, config)
    return representative_candidates(cells, labels, config.block_cells(shape))


@numba.njit(cache=True, nogil=True)
def is_frontier_cell(log_odds, row, col, free_log_odds, unknown_lo_log_odds, unknown_hi_log_odds):
    """Loose frontier test of one cell: free and ≥ 1 unknown 8-neighbour (§3.3).

    Thresholds are given as log odds (``logit(free_tol / 100)`` etc.), equivalent to the
    percent thresholds because σ is monotone.
    """
    rows, cols = log_odds.shape
    if log_odds[row, col] > free_log_odds:
        return False
    for r in range(max(row - 1, 0), min(row + 2, rows)):
        for c in range(max(col - 1, 0), min(col + 2, cols)):
            lo = log_odds[r, c]
            if (r != row or c != col) and unknown_lo_log_odds <= lo <= unknown_hi_log_odds:
                return True
    return False
