"""Frontier information gain (thesis §4.3.2–4.3.3).

The information gain of a candidate ``f`` is ``I(f) = Σ_{c ∈ V(f)} H(p_c)`` over its
occlusion-aware visible set (Eq. 4.3), with H a per-cell entropy of
:mod:`beexp.sim.scoring.entropy`, and its utility is ``I(f) / |η(x, f)|`` (Eq. 4.6).
:class:`InformationGain` evaluates many entropies (e.g. seven α) in one pass over the visible cells,
with a memo by log-odds value (:mod:`beexp.sim.perception.memo`) so they are evaluated once per
value, each cell's row in it kept while the cell's belief stays, and each candidate's gains kept
from one call to the next while no cell within its view changed.
"""

from __future__ import annotations

import numba
import numpy as np

from beexp.errors import BeexpError
from beexp.sim.perception.memo import MEMO_SLOTS, memo_slot, new_memo
from beexp.sim.perception.rays import build_ray_trie, trace_visible_plain
from beexp.sim.perception.sensing import probability
from beexp.sim.scoring.entropy import BEHAVIORAL, cell_entropy, entropy_codes
from beexp.sim.scoring.scorers import Scorer

LANES = 8  # entropies summed in registers at once; the memo rows are padded to a multiple
REUSE_TILE = 8  # side (cells) of the blocks changes are stamped on for keeping gains


@numba.njit(cache=True, nogil=True)
def _trace(code, origin, offset, corner_a, corner_b, parent, passes, stamp, token, out):
    """The cells visible from ``origin`` on a padded grid (``code``: 0 passes, 1 blocks,
    2 outside), each once, into ``out``; returns their number.

    The visibility trace of :func:`beexp.sim.perception.rays.trace_visible` with flat offsets into
    the padded grid, so it needs no bounds checks; the occluding cell is not visible (§4.3.2).
    """
    count = 0
    for i in range(offset.shape[0]):
        p = parent[i]
        if p >= 0 and not passes[p]:
            passes[i] = False
            continue
        j = origin + offset[i]
        if code[j] != 0 or (
            corner_a[i] != 0 and code[origin + corner_a[i]] == 1 and code[origin + corner_b[i]] == 1
        ):
            passes[i] = False  # blocked, outside, or a sealed diagonal corner
            continue
        passes[i] = True
        if stamp[j] != token:
            stamp[j] = token
            out[count] = j
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _claim_slots(cells, count, log_odds, cell_log_odds, cell_slot, memo_keys, used, fresh_out):
    """Give each of ``cells[:count]`` the memo row of its log odds, claiming rows for new
    values (listed in ``fresh_out``, to be filled); returns how many are new, or -1 if a log
    odds was not finite. No entropy is evaluated here: in this loop LLVM would evaluate
    them for every cell, whether its value is new or not."""
    n_fresh = 0
    for q in range(count):
        j = cells[q]
        lo = log_odds[j]
        if cell_log_odds[j] == lo:  # NaN marks a cell without a row
            continue
        slot, fresh = memo_slot(memo_keys, lo)
        if slot < 0:
            return -1
        if fresh:
            fresh_out[n_fresh] = slot
            n_fresh += 1
        cell_log_odds[j] = lo
        cell_slot[j] = slot
    used[0] += n_fresh
    return n_fresh


@numba.njit(cache=True, nogil=True)
def _information_gain(
    code,
    log_odds,
    cand_flat,
    offset,
    corner_a,
    corner_b,
    parent,
    kinds,
    params,
    cell_log_odds,
    cell_slot,
    memo_keys,
    memo_values,
    used,
    stamp,
    token0,
    reuse,
    previous_gain,
    gain,
):
    """IG of candidates on a padded grid: each candidate's visible cells (:func:`_trace`),
    then the sum of their entropies, cell by cell in trace order, for every entropy; a
    candidate with ``reuse[f] >= 0`` copies column ``reuse[f]`` of ``previous_gain`` instead
    (:func:`_reusable`: the same sums, as nothing it can see changed).

    A cell's entropies are the memo row (``memo_*``, :mod:`beexp.sim.perception.memo`,
    ``LANES``-wide rows) of its log-odds value, remembered per cell (``cell_*``) while its log odds
    stay. The memo has room for at least one candidate's cells: it is emptied between candidates
    when it might not hold the next one's. Eight sums at a time run in registers.

    Returns:
        False if a log odds was not finite (``gain`` is then incomplete).
    """
    n_kinds = kinds.shape[0]
    n_nodes = offset.shape[0]
    passes = np.empty(n_nodes, np.bool_)
    cells = np.empty(n_nodes, np.int64)
    fresh = np.empty(n_nodes, np.int64)
    for f in range(cand_flat.shape[0]):
        if reuse[f] >= 0:
            for k in range(n_kinds):
                gain[k, f] = previous_gain[k, reuse[f]]
            continue
        if used[0] + n_nodes > memo_keys.shape[0]:
            memo_keys[:] = np.nan
            cell_log_odds[:] = np.nan
            used[0] = 0
        count = _trace(
            code, cand_flat[f], offset, corner_a, corner_b, parent, passes, stamp, token0 + f, cells
        )
        n_fresh = _claim_slots(
            cells, count, log_odds, cell_log_odds, cell_slot, memo_keys, used, fresh
        )
        if n_fresh < 0:
            return False
        for q in range(n_fresh):
            slot = fresh[q]
            for k in range(n_kinds):
                memo_values[slot, k] = cell_entropy(memo_keys[slot], kinds[k], params[k])
        for lane in range(0, n_kinds, LANES):
            a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
            for q in range(count):
                row = cell_slot[cells[q]]
                a0 += memo_values[row, lane]
                a1 += memo_values[row, lane + 1]
                a2 += memo_values[row, lane + 2]
                a3 += memo_values[row, lane + 3]
                a4 += memo_values[row, lane + 4]
                a5 += memo_values[row, lane + 5]
                a6 += memo_values[row, lane + 6]
                a7 += memo_values[row, lane + 7]
            sums = (a0, a1, a2, a3, a4, a5, a6, a7)
            for k in range(min(LANES, n_kinds - lane)):
                gain[lane + k, f] = sums[k]
    return True


@numba.njit(cache=True, nogil=True)
def _mark_tiles(tiles, tile_of, cells, token):
    """Stamp ``token`` on the blocks (``tiles``, flat) that hold ``cells``; ``tile_of``: each
    cell's block (a table: integer division per cell would cost more than the rest)."""
    for j in cells:
        tiles[tile_of[j]] = token


@numba.njit(cache=True, nogil=True)
def _reusable(candidates, previous, tiles, token, tile, extent, rows, cols):
    """For each candidate (row, col), its column among the previous call's gains when it was
    a candidate then and no block stamped ``token`` (a changed cell) meets the square of
    half-side ``extent`` around it, which holds every cell its visibility trace reads;
    otherwise -1 (computed afresh)."""
    out = np.full(candidates.shape[0], -1, np.int64)
    for f in range(candidates.shape[0]):
        row, col = candidates[f, 0], candidates[f, 1]
        i = previous[row * cols + col]
        if i < 0:
            continue
        clean = True
        for tr in range(max(row - extent, 0) // tile, min(row + extent, rows - 1) // tile + 1):
            for tc in range(max(col - extent, 0) // tile, min(col + extent, cols - 1) // tile + 1):
                if tiles[tr, tc] == token:
                    clean = False
        if clean:
            out[f] = i
    return out


@numba.njit(cache=True, nogil=True)
def _copy_cells(code, padded_log_odds, blocked, log_odds, cells, cols, pad):
    """Copy the belief at ``cells`` (flat indices of the grid) into the padded grids."""
    width = cols + 2 * pad
    for j in cells:
        k = (j // cols + pad) * width + j % cols + pad
        code[k] = blocked[j]
        padded_log_odds[k] = log_odds[j]


def entropy_scorers(config) -> tuple[Scorer, ...]:
    """The entropies an env's gains are computed under (``config`` an ``EnvConfig``): its
    actions' entropy scorers, then the analysis α not already among them."""
    out = [s.information_scorer for s in config.scorers if s.uses_information]
    out += [Scorer(BEHAVIORAL, a) for a in config.analysis_alphas]
    return tuple(dict.fromkeys(out))


def analysis_rows(scorers, alphas) -> tuple[tuple[float, ...], list[int]]:
    """The analysis α and their rows among ``scorers`` (the rows of the gain and
    gain-per-metre matrices)."""
    rows = {s.param: k for k, s in enumerate(scorers) if s.kind == BEHAVIORAL}
    return tuple(alphas), [rows[a] for a in alphas]


class InformationGain:
    """Information gain I(f) (Eq. 4.3) of candidates under several entropies at once.

    Keeps, across calls, a memo of the entropies by log-odds value and each cell's row in it
    (valid for one scorer set and any finite belief: a cell's row is looked up again
    whenever its log odds differ from those it was looked up for), and the previous call's
    gains: a candidate of that call whose visibility square (the trie's extent around it) holds
    no cell of ``changed`` keeps its gains — the same sums, bit for bit, since its visible
    cells and their log odds are those it was summed over.

    Args:
        scorers: entropy scorers (``shannon``, ``behavioral``, ``renyi``), K of them.
        trie: visibility beams (:class:`beexp.sim.perception.rays.RayTrie`), B beams up to range R.
        shape: (rows, cols) of the belief grid.
    """

    @classmethod
    def of(cls, config, lidar_trie, shape) -> InformationGain:
        """The gains of an env with ``config`` (:func:`entropy_scorers`) on maps of
        ``shape``: on the LiDAR's trie, or on beams of their own when ``visibility_beams``
        or ``visibility_range_m`` differ from the LiDAR's (§4.3.2)."""
        c = config
        trie = (
            lidar_trie
            if (c.visibility_beams, c.visibility_range_m) == (c.n_beams, c.sensor_range_m)
            else build_ray_trie(c.beams(c.visibility_beams), c.visibility_range_m / c.resolution_m)
        )
        return cls(entropy_scorers(c), trie, shape)

    def __init__(self, scorers, trie, shape):
        self.scorers = tuple(scorers)
        self.kinds, self.params = entropy_codes(self.scorers)
        self.trie = trie
        self.shape = tuple(shape)
        self.pad = int(max(np.abs(trie.d_row).max(), np.abs(trie.d_col).max())) + 1
        rows, cols = self.shape[0] + 2 * self.pad, self.shape[1] + 2 * self.pad
        self._width = cols
        self._offset = trie.d_row * cols + trie.d_col
        parent_row = np.where(trie.parent >= 0, trie.d_row[trie.parent], trie.d_row)
        parent_col = np.where(trie.parent >= 0, trie.d_col[trie.parent], trie.d_col)
        diagonal = (parent_row != trie.d_row) & (parent_col != trie.d_col)
        self._corner_a = np.where(diagonal, parent_row * cols + trie.d_col, 0)
        self._corner_b = np.where(diagonal, trie.d_row * cols + parent_col, 0)
        self._cell_log_odds = np.full(rows * cols, np.nan)
        self._cell_slot = np.zeros(rows * cols, np.int64)
        lanes = -(-len(self.scorers) // LANES) * LANES
        self._memo = new_memo(lanes, max(MEMO_SLOTS, 2 * len(trie.d_row)))
        self._memo_used = np.zeros(1, np.int64)
        self._stamp = np.zeros(rows * cols, np.int64)
        self._token = 0
        self._code = np.full((rows, cols), 2, np.int8)
        self._log_odds = np.zeros((rows, cols))
        # The previous call's gains, by candidate cell, and the blocks changes were stamped on.
        self._previous = np.full(self.shape[0] * self.shape[1], -1, np.int64)  # cell → column
        self._previous_cells = np.zeros(0, np.int64)
        self._previous_gain = np.zeros((len(self.scorers), 0))
        self._tiles = np.zeros(
            (-(-self.shape[0] // REUSE_TILE), -(-self.shape[1] // REUSE_TILE)), np.int64
        )
        block_row, block_col = np.indices(self.shape) // REUSE_TILE
        self._tile_of = (block_row * self._tiles.shape[1] + block_col).reshape(-1)
        self._tile_token = 0

    def __call__(self, log_odds, blocked, candidates, changed=None) -> np.ndarray:
        """IG of every candidate, (K, n) float64 nats.

        Args:
            log_odds: (rows, cols) float64 belief.
            blocked: (rows, cols) bool, cells with p ≥ obs_tol that stop a visibility beam.
            candidates: (n, 2) int64 candidate cells (row, col).
            changed: flat indices of every cell whose log odds or blocking changed since the
                previous call (None: any may have; the whole belief is copied and no gain
                of the previous call is kept).
        """
        pad = self.pad
        rows, cols = self.shape
        self._tile_token += 1
        if changed is not None:
            _mark_tiles(
                self._tiles.reshape(-1),
                self._tile_of,
                np.asarray(changed, np.int64),
                self._tile_token,
            )
        if changed is None or len(changed) * 4 > log_odds.size:  # many: a copy is faster
            inner = (slice(pad, pad + self.shape[0]), slice(pad, pad + self.shape[1]))
            self._code[inner] = blocked
            self._log_odds[inner] = log_odds
        else:
            _copy_cells(
                self._code.reshape(-1),
                self._log_odds.reshape(-1),
                blocked.reshape(-1),
                log_odds.reshape(-1),
                np.asarray(changed, np.int64),
                self.shape[1],
                pad,
            )
        n = len(candidates)
        gain = np.zeros((len(self.scorers), n))
        candidates = np.asarray(candidates, np.int64).reshape(-1, 2)
        if changed is None or n == 0:
            reuse = np.full(n, -1, np.int64)
        else:
            reuse = _reusable(
                candidates,
                self._previous,
                self._tiles,
                self._tile_token,
                REUSE_TILE,
                self.pad - 1,
                rows,
                cols,
            )
        self._previous[self._previous_cells] = -1
        self._previous_cells = candidates[:, 0] * cols + candidates[:, 1]
        self._previous[self._previous_cells] = np.arange(n)
        if n == 0 or len(self.scorers) == 0:
            self._previous_gain = gain
            return gain
        cand_flat = (candidates[:, 0] + pad) * self._width + candidates[:, 1] + pad
        finite = _information_gain(
            self._code.reshape(-1),
            self._log_odds.reshape(-1),
            cand_flat.astype(np.int64),
            self._offset,
            self._corner_a,
            self._corner_b,
            self.trie.parent,
            self.kinds,
            self.params,
            self._cell_log_odds,
            self._cell_slot,
            *self._memo,
            self._memo_used,
            self._stamp,
            self._token + 1,
            reuse,
            self._previous_gain,
            gain,
        )
        self._token += n
        if not finite:
            self._previous[self._previous_cells] = -1  # gain is incomplete: keep none of it
            raise BeexpError("log_odds holds a value that is not finite: a belief must be finite")
        self._previous_gain = gain.copy()  # the caller may change what it is given
        return gain


def information_gain_plain(log_odds, blocked, candidates, scorers, trie) -> np.ndarray:
    """Plain twin of :class:`InformationGain`: per-beam visibility, closed-form entropies."""
    p = probability(log_odds)
    gain = np.zeros((len(scorers), len(candidates)))
    for f, (row, col) in enumerate(candidates):
        cells = sorted(trace_visible_plain(blocked, int(row), int(col), trie, False))
        for k, scorer in enumerate(scorers):
            gain[k, f] = float(np.sum(scorer.entropy(p.flat[cells])))
    return gain
