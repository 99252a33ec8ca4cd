"""The frontier of an episode kept up to date from the cells that changed (docs/simulation.md).

:func:`beexp.sim.candidates.frontiers.frontier_candidates` finds the loose frontier (free cells with
an unknown 8-neighbour, §4.3.1) by a pass over the whole grid at every decision. A cell's loose
status depends on its own class and its 8 neighbours' only, and classes change only where
the log odds changed, so :class:`FrontierTracker` keeps the loose frontier as a mask and a
row-major cell list and re-tests only the 3 × 3 neighbourhood of the changed cells whose free
or unknown class changed (most cells a scan changes were free and stay free); the strict
rules, the labels and the candidates then visit frontier cells only, as the full pipeline
does (:func:`beexp.sim.candidates.frontiers.finish_frontier`). The results equal the full pipeline's
exactly (tests/test_frontier_tracking.py, tests/test_incremental.py), in time that grows with the
changes and the frontier, not the map.
"""

from __future__ import annotations

import numba
import numpy as np

from beexp.sim.candidates.frontiers import (
    FrontierConfig,
    candidates_of,
    finish_frontier,
    loose_frontier,
    strict_rules,
)


class FrontierTracker:
    """The frontier candidates of one episode's belief (the env keeps one per episode).

    Call it with the belief's classes and the flat cells whose log odds changed since the
    last call (None at the first call: every cell).
    """

    def __init__(self, shape: tuple[int, int], config: FrontierConfig):
        self.shape = shape
        self.config = config
        cells = shape[0] * shape[1]
        self._loose = np.zeros(shape, np.bool_)  # the loose frontier
        self._list = np.empty(cells, np.int64)  # its cells, row-major, [: self._count]
        self._spare = np.empty(cells, np.int64)  # the next list / the strict rules' scratch
        self._count = 0
        self._mask = np.zeros(shape, np.bool_)  # working grids of the strict rules, kept clean
        self._labels = np.full(shape, -1, np.int64)
        self._stamp = np.zeros(cells, np.int64)
        self._token = 0
        self._free = np.zeros(cells, np.bool_)  # the classes the loose frontier was found on
        self._unknown = np.zeros(cells, np.bool_)
        self._started = False

    def __call__(self, free, unknown, occupied, changed: np.ndarray | None) -> np.ndarray:
        """Candidates ((m, 2) int64) of the current belief, as
        :func:`beexp.sim.candidates.frontiers.frontier_candidates` gives them."""
        # Many changes for the map (a 100 x 100 map: about half its cells a decision): one
        # pass over the grid costs less than re-testing their neighbourhoods.
        if changed is None or not self._started or 2 * len(changed) > self._stamp.size:
            self._loose[:] = False
            self._count = loose_frontier(free, unknown, self._loose, self._list)
            self._free[:], self._unknown[:] = free.reshape(-1), unknown.reshape(-1)
            self._started = True
        elif len(changed):
            self._token += 1
            self._count = _update_loose(
                free,
                unknown,
                np.asarray(changed, np.int64),
                self._free,
                self._unknown,
                self._loose,
                self._list,
                self._count,
                self._spare,
                self._stamp,
                self._token,
            )
            self._list, self._spare = self._spare, self._list
        cells, labels = _finish_in_place(
            self._list,
            self._count,
            self._spare,
            self._mask,
            self._labels,
            occupied,
            *strict_rules(self.config),
        )
        return candidates_of(cells, labels, self.config, self.shape)


@numba.njit(cache=True, nogil=True)
def _is_loose(free, unknown, r, c) -> bool:
    if not free[r, c]:
        return False
    rows, cols = free.shape
    for rr in range(max(r - 1, 0), min(r + 2, rows)):
        for cc in range(max(c - 1, 0), min(c + 2, cols)):
            if (rr != r or cc != c) and unknown[rr, cc]:
                return True
    return False


@numba.njit(cache=True, nogil=True)
def _update_loose(
    free, unknown, changed, was_free, was_unknown, loose, cells, count, out, stamp, token
) -> int:
    """Re-test the loose status of every cell within one cell of a cell of ``changed`` whose
    free or unknown class differs from ``was_free`` / ``was_unknown`` (brought up to date
    here); write the new row-major list of loose cells into ``out`` (the old one is
    ``cells[:count]``) and return its length."""
    rows, cols = free.shape
    flat_free, flat_unknown = free.reshape(-1), unknown.reshape(-1)
    added = np.empty(9 * changed.shape[0], np.int64)
    n_added = 0
    for j in changed:
        if flat_free[j] == was_free[j] and flat_unknown[j] == was_unknown[j]:
            continue  # no class a loose frontier reads changed here (or already handled)
        was_free[j], was_unknown[j] = flat_free[j], flat_unknown[j]
        r0, c0 = j // cols, j % cols
        for r in range(max(r0 - 1, 0), min(r0 + 2, rows)):
            for c in range(max(c0 - 1, 0), min(c0 + 2, cols)):
                k = r * cols + c
                if stamp[k] == token:
                    continue
                stamp[k] = token
                now = _is_loose(free, unknown, r, c)
                if now != loose[r, c]:
                    loose[r, c] = now
                    if now:
                        added[n_added] = k
                        n_added += 1
    added = np.sort(added[:n_added])
    # Merge the old cells still loose with the new ones, both in row-major order.
    flat = loose.reshape(-1)
    n, i, a = 0, 0, 0
    while i < count or a < n_added:
        if a >= n_added or (i < count and cells[i] < added[a]):
            if flat[cells[i]]:
                out[n] = cells[i]
                n += 1
            i += 1
        else:
            out[n] = added[a]
            n += 1
            a += 1
    return n


@numba.njit(cache=True, nogil=True)
def _finish_in_place(
    loose, count, scratch, mask, labels, occupied, strict, clearance, min_cells, border
):
    """:func:`finish_frontier` of the loose list on the kept working grids, which are left
    clean again (all False / −1) for the next call."""
    flat_mask = mask.reshape(-1)
    for i in range(count):
        scratch[i] = loose[i]
        flat_mask[loose[i]] = True
    cells, cell_labels = finish_frontier(
        scratch, count, mask, labels, occupied, strict, clearance, min_cells, border
    )
    for i in range(cells.shape[0]):
        mask[cells[i, 0], cells[i, 1]] = False
        labels[cells[i, 0], cells[i, 1]] = -1
    return cells, cell_labels
