"""LiDAR sensing and the log-odds belief grid (thesis §3.2, Eq. 3.1–3.7).

The LiDAR is simulated by ray casting on the ground truth: every beam of a scan is traced on
the ray trie of :mod:`beexp.sim.perception.rays`, and each cell it passes or hits updates its log
odds (the inverse sensor model, Eq. 3.1–3.3).

Arrays are indexed ``(row, col)``; flat indices are ``row * cols + col``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from beexp.errors import BeexpError
from beexp.sim.perception.memo import memo_slot, new_memo
from beexp.sim.perception.noise import BeamTable, noisy_scan_cells
from beexp.sim.perception.rays import build_ray_trie, trace_visible


@dataclass(frozen=True)
class SensorModel:
    """Inverse sensor model and log-odds clamp (Eq. 3.2–3.3), prior p0 = 0.5 (l0 = 0).

    Attributes:
        p_occ: single-scan occupancy likelihood of a hit cell, in (0.5, 1).
        p_free: likelihood of a cell the beam passes, in (0, 0.5).
        log_odds_min, log_odds_max: clamp of the accumulated log odds.
    """

    p_occ: float = 0.85
    p_free: float = 0.30
    log_odds_min: float = -20.0
    log_odds_max: float = 20.0

    def __post_init__(self):
        if not 0.5 < self.p_occ < 1.0:
            raise BeexpError(f"p_occ={self.p_occ}: must lie in (0.5, 1)")
        if not 0.0 < self.p_free < 0.5:
            raise BeexpError(f"p_free={self.p_free}: must lie in (0, 0.5)")
        if not self.log_odds_min < 0.0 < self.log_odds_max:
            raise BeexpError(
                f"log-odds clamp [{self.log_odds_min}, {self.log_odds_max}]: need min < 0 < max"
            )

    @property
    def log_odds_occ(self) -> float:
        return logit(self.p_occ)

    @property
    def log_odds_free(self) -> float:
        return logit(self.p_free)


def logit(p: float) -> float:
    """Log odds ``ln(p / (1 - p))`` (Eq. 3.3)."""
    return math.log(p / (1.0 - p))


@numba.njit(cache=True, nogil=True)
def occupancy(log_odds: float) -> float:
    """Occupancy probability of one cell from its log odds, ``σ(l) = 1 / (1 + e^-l)``
    (Eq. 3.4): the one definition every kernel and :func:`probability` evaluate, so a cell
    gets the same bits wherever it is computed (numba calls the C library's ``exp``; numpy's
    own SIMD ``exp`` may differ from it in the last bit on some CPUs)."""
    return 1.0 / (1.0 + math.exp(-log_odds))


def probability(log_odds) -> np.ndarray:
    """Occupancy probability from log odds, element-wise (:func:`occupancy`, Eq. 3.4): an
    array of the input's shape (a numpy scalar for a scalar)."""
    values = np.asarray(log_odds, np.float64)
    out = np.empty(values.shape)
    _occupancies(values.reshape(-1), out.reshape(-1))
    return out if out.ndim else out[()]


@numba.njit(cache=True, nogil=True)
def _occupancies(log_odds, out):
    for i in range(log_odds.shape[0]):
        out[i] = occupancy(log_odds[i])


@numba.njit(cache=True, nogil=True, fastmath=False)
def _shannon_from_log_odds(lo):
    # H(p) = -p ln p - (1-p) ln(1-p), with ln p = -log1p(e^-lo), ln(1-p) = -log1p(e^lo).
    p = occupancy(lo)
    return p * math.log1p(math.exp(-lo)) + (1.0 - p) * math.log1p(math.exp(lo))


@numba.njit(cache=True, nogil=True, inline="always")
def _updated(log_odds, update, l_min, l_max):
    """A cell's log odds after one update (Eq. 3.3, l0 = 0), clamped to [l_min, l_max]."""
    new = log_odds + update
    if new < l_min:
        return l_min
    if new > l_max:
        return l_max
    return new


@numba.njit(cache=True, nogil=True)
def integrate_scan(
    log_odds,
    cells,
    count,
    hit_mask,
    l_occ,
    l_free,
    l_min,
    l_max,
    memo_keys,
    memo_values,
    scratch,
    changed_cells,
):
    """Log-odds update of the cells seen by one scan (Eq. 3.3), each cell at most once.

    Args:
        log_odds: (rows * cols,) float64 belief, updated in place.
        cells: (>= count,) int64 flat indices of the scanned cells (from :func:`trace_visible`).
        count: number of valid entries of ``cells``.
        hit_mask: (rows * cols,) bool ground truth; a scanned occupied cell is a hit.
        l_occ, l_free: log odds of the inverse sensor model (Eq. 3.2), l0 = 0.
        l_min, l_max: clamp.
        memo_keys, memo_values: a memo of cell entropies keyed by the old log odds
            (:func:`beexp.sim.perception.memo.new_memo` with 3 values per key: the entropy of the
            key, of the key after a pass and after a hit), filled as the keys appear; it must
            belong to one (l_occ, l_free, l_min, l_max).
        scratch: (3, >= 2 * count) float64 work space.
        changed_cells: (>= count,) int64, receives the flat indices of the changed cells.

    Returns:
        (entropy change, changed): the change of the Shannon map entropy (Eq. 3.7) caused by
        the update, in nats — the sum over the changed cells, in scan order, of
        H(new) − H(old) — and how many cells changed.
    """
    # The memo is keyed by a cell's old log odds and holds (H(old), H(after a pass), H(after
    # a hit)), so one look-up gives both entropies of a change. Entropies are evaluated in a
    # loop of their own, for the keys the memo lacks: in the update loop, LLVM would
    # evaluate them on every pass whether the memo has them or not.
    value, slot, pending = scratch[0], scratch[1], scratch[2]  # per change c: 2c old, 2c + 1 new
    changed = missing = 0
    for k in range(count):
        j = cells[k]
        old = log_odds[j]
        new = _updated(old, l_occ if hit_mask[j] else l_free, l_min, l_max)
        if new != old:
            log_odds[j] = new
            changed_cells[changed] = j
            s, fresh = memo_slot(memo_keys, old)
            value[2 * changed], value[2 * changed + 1] = old, new
            slot[2 * changed], slot[2 * changed + 1] = s, 2.0 if hit_mask[j] else 1.0
            if fresh or s < 0:
                pending[missing] = changed
                missing += 1
            changed += 1
    for q in range(missing):
        c = int(pending[q])
        old, s = value[2 * c], int(slot[2 * c])
        if s >= 0:
            memo_values[s, 0] = _shannon_from_log_odds(old)
            memo_values[s, 1] = _shannon_from_log_odds(_updated(old, l_free, l_min, l_max))
            memo_values[s, 2] = _shannon_from_log_odds(_updated(old, l_occ, l_min, l_max))
        else:  # the memo is full: keep the entropies with the change
            value[2 * c] = _shannon_from_log_odds(old)
            value[2 * c + 1] = _shannon_from_log_odds(value[2 * c + 1])
            slot[2 * c] = -2.0
    delta = 0.0
    for c in range(changed):
        s = int(slot[2 * c])
        if s == -2:
            h_old, h_new = value[2 * c], value[2 * c + 1]
        else:
            h_old, h_new = memo_values[s, 0], memo_values[s, int(slot[2 * c + 1])]
        delta += h_new - h_old
    return delta, changed


@numba.njit(cache=True, nogil=True)
def scan_into(occupied, row, col, state, log_odds, changed):
    """One LiDAR scan at ``(row, col)`` fused into the belief: :func:`trace_visible` (hits
    included) under a fresh stamp token, then :func:`integrate_scan`.

    Args:
        occupied: (rows, cols) bool ground truth.
        state: a :class:`Lidar`'s :attr:`Lidar.kernel_state` (its token is advanced).
        log_odds: (rows * cols,) float64 belief, updated in place.
        changed: (>= trie nodes,) int64, receives the changed cells.

    Returns:
        (entropy change, number of changed cells), as :func:`integrate_scan`.
    """
    d_row, d_col, parent, stamp, token, cells = state[:6]
    l_occ, l_free, l_min, l_max, keys, values, scratch = state[6:]
    token[0] += 1
    n = trace_visible(occupied, row, col, d_row, d_col, parent, True, stamp, token[0], cells)
    return integrate_scan(
        log_odds,
        cells,
        n,
        occupied.reshape(-1),
        l_occ,
        l_free,
        l_min,
        l_max,
        keys,
        values,
        scratch,
        changed,
    )


def integrate_scan_plain(log_odds, cells, occupied, model: SensorModel) -> np.ndarray:
    """Plain twin of :func:`integrate_scan`: Eq. 3.3 written out on a copy of the belief."""
    out = log_odds.copy()
    for j in set(int(c) for c in cells):
        inverse = model.p_occ if occupied.flat[j] else model.p_free
        out.flat[j] = np.clip(
            out.flat[j] + logit(inverse) - logit(0.5), model.log_odds_min, model.log_odds_max
        )
    return out


def shannon_map_entropy(log_odds: np.ndarray) -> float:
    """Map entropy ``H_map = Σ_i H(m_i)`` in nats (Eq. 3.6–3.7)."""
    p = probability(np.asarray(log_odds, np.float64))
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -(p * np.log(p) + (1 - p) * np.log1p(-p))
    return float(np.nansum(h))


class Lidar:
    """A 360° LiDAR on a ground-truth grid, fused into a log-odds belief (§3.2).

    Holds the ray trie and scratch buffers; the belief itself is owned by the caller.
    """

    def __init__(self, n_beams: int, range_cells: float, model: SensorModel, cells: int):
        self.trie = build_ray_trie(n_beams, range_cells)
        self.model = model
        self._stamp = np.zeros(cells, np.int64)
        self._token = np.zeros(1, np.int64)  # the last stamp token used, advanced by kernels
        self._cells = np.empty(len(self.trie.d_row), np.int64)
        self._changed = np.empty(len(self.trie.d_row), np.int64)
        self._n_changed = 0
        self._noisy = None  # the noisy scan's beam table and scratch, made on its first call
        t = self.trie
        self.kernel_state = (
            t.d_row,
            t.d_col,
            t.parent,
            self._stamp,
            self._token,
            self._cells,
            model.log_odds_occ,
            model.log_odds_free,
            model.log_odds_min,
            model.log_odds_max,
            *new_memo(3),
            np.empty((3, 2 * len(t.d_row))),
        )
        """What :func:`scan_into` needs: the trie, the stamp and its token, scratch, the
        sensor model's log odds and clamp, and the entropy memo of :func:`integrate_scan`."""

    @property
    def changed(self) -> np.ndarray:
        """Flat indices of the cells the last :meth:`scan` changed (a view into a buffer)."""
        return self._changed[: self._n_changed]

    def visible(self, blocked: np.ndarray, row: int, col: int, include_blocker: bool):
        """Flat indices of the cells visible from ``(row, col)``; a view into a scratch buffer."""
        self._token[0] += 1
        t = self.trie
        n = trace_visible(
            blocked,
            row,
            col,
            t.d_row,
            t.d_col,
            t.parent,
            include_blocker,
            self._stamp,
            self._token[0],
            self._cells,
        )
        return self._cells[:n]

    def scan_noisy(self, occupied, log_odds, row: int, col: int, noise, uniform, normal,
                   at: tuple[int, int] | None = None, shift: int = 0) -> float:  # fmt: skip
        """:meth:`scan` with the beams of a noisy LiDAR (:mod:`beexp.sim.perception.noise`):
        ``noise`` a :class:`~beexp.sim.perception.noise.SensorNoise`, ``uniform`` and
        ``normal`` this scan's draws (:func:`~beexp.sim.perception.noise.draws`); measured at
        the true cell ``(row, col)`` and fused at the believed cell ``at`` (None: the true one)
        with the beams turned by ``shift`` (:func:`beexp.sim.perception.noise.noisy_scan_cells`).
        """
        check_belief(log_odds)
        if self._noisy is None:
            cells = len(self._stamp)
            where, hit_grid = np.zeros(cells, np.int64), np.zeros(cells, np.bool_)
            hits = np.zeros(len(self._cells), np.bool_)
            self._noisy = (BeamTable.of(self.trie), where, hits, hit_grid)
        beams, where, hits, hit_grid = self._noisy
        self._token[0] += 1
        at_row, at_col = (row, col) if at is None else at
        n = noisy_scan_cells(
            occupied, row, col, at_row, at_col, shift, beams.d_row, beams.d_col, beams.length,
            beams.dist,
            self.trie.range_cells, noise.parameters, uniform, normal,
            self._stamp, self._token[0], where, self._cells, hits,
        )  # fmt: skip
        cells = self._cells[:n]
        hit_grid[cells] = hits[:n]
        l_occ_free_clamp, memo = self.kernel_state[6:10], self.kernel_state[10:]
        delta, self._n_changed = integrate_scan(
            log_odds.reshape(-1), cells, n, hit_grid, *l_occ_free_clamp, *memo, self._changed
        )
        hit_grid[cells] = False
        return delta

    def scan(self, occupied: np.ndarray, log_odds: np.ndarray, row: int, col: int) -> float:
        """Cast one scan at ``(row, col)`` and fuse it; returns the map-entropy change (nats).

        ``log_odds`` is updated in place and must be a C-contiguous float64 array.
        """
        check_belief(log_odds)
        delta, self._n_changed = scan_into(
            occupied, row, col, self.kernel_state, log_odds.reshape(-1), self._changed
        )
        return delta


def check_belief(log_odds: np.ndarray) -> None:
    """Refuse a belief the kernels cannot update in place (not C-contiguous float64)."""
    if not (log_odds.flags.c_contiguous and log_odds.dtype == np.float64):
        raise BeexpError(
            f"log_odds of dtype {log_odds.dtype}, C-contiguous={log_odds.flags.c_contiguous}: "
            "the belief must be a C-contiguous float64 array to be updated in place"
        )
