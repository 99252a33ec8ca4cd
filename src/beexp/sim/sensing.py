"""LiDAR sensing and the log-odds belief grid (thesis §3.2, Eq. 3.1–3.7).

The LiDAR is simulated by ray casting on the ground truth. All beams of one scan start at
the robot cell, so their Bresenham cell sequences share prefixes; :func:`build_ray_trie`
merges them into one tree (a *ray trie*) whose nodes are stored parents-first. Tracing a
scan is then one linear pass over the nodes (:func:`trace_visible`), about a third of the
work of marching every beam separately. The same trie, traced on the *belief* grid, gives the
occlusion-aware visible set of a frontier candidate (§4.3.2, used by :mod:`beexp.sim.information`).

Arrays are indexed ``(row, col)``; flat indices are ``row * cols + col``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from beexp.errors import BeexpError
from beexp.sim.memo import memo_slot, new_memo


def bresenham(d_row: int, d_col: int) -> list[tuple[int, int]]:
    """Cells of the Bresenham line from ``(0, 0)`` to ``(d_row, d_col)``, both ends included."""
    cells = []
    r, c = 0, 0
    dr, dc = abs(d_row), abs(d_col)
    sr, sc = (1 if d_row >= 0 else -1), (1 if d_col >= 0 else -1)
    err = dc - dr
    while True:
        cells.append((r, c))
        if r == d_row and c == d_col:
            return cells
        e2 = 2 * err
        if e2 > -dr:
            err -= dr
            c += sc
        if e2 < dc:
            err += dc
            r += sr


def beam_endpoints(n_beams: int, range_cells: float) -> list[tuple[int, int]]:
    """Endpoint offsets ``(d_row, d_col)`` of ``n_beams`` beams spread uniformly over 360°."""
    angles = 2.0 * math.pi * np.arange(n_beams) / n_beams
    return [
        (int(round(-range_cells * math.sin(a))), int(round(range_cells * math.cos(a))))
        for a in angles
    ]


@dataclass(frozen=True)
class RayTrie:
    """All beams of a scan as one tree of cell offsets, parents stored before children.

    Attributes:
        d_row: (n,) int64, row offset of each node from the origin; node 0 is the origin.
        d_col: (n,) int64, column offset of each node.
        parent: (n,) int64, index of the parent node (``-1`` for the origin).
        n_beams: number of beams merged into the trie.
        range_cells: beam length in cells.
    """

    d_row: np.ndarray
    d_col: np.ndarray
    parent: np.ndarray
    n_beams: int
    range_cells: float

    @property
    def beams(self) -> list[list[tuple[int, int]]]:
        """The Bresenham cell sequence of every beam (the definition the trie merges)."""
        return [bresenham(r, c) for r, c in beam_endpoints(self.n_beams, self.range_cells)]


def build_ray_trie(n_beams: int, range_cells: float) -> RayTrie:
    """Merge the Bresenham rays of ``n_beams`` beams of length ``range_cells`` into a trie."""
    if n_beams < 1:
        raise BeexpError(f"n_beams={n_beams}: a scan needs at least 1 beam")
    if not range_cells > 0:
        raise BeexpError(f"sensor range {range_cells} cells: must be > 0")
    d_row, d_col, parent = [0], [0], [-1]
    children: dict[tuple[int, int, int], int] = {}
    for end_row, end_col in beam_endpoints(n_beams, range_cells):
        node = 0
        for cell in bresenham(end_row, end_col)[1:]:
            key = (node, cell[0], cell[1])
            child = children.get(key)
            if child is None:
                child = len(d_row)
                children[key] = child
                d_row.append(cell[0])
                d_col.append(cell[1])
                parent.append(node)
            node = child
    return RayTrie(
        np.array(d_row, np.int64),
        np.array(d_col, np.int64),
        np.array(parent, np.int64),
        n_beams,
        float(range_cells),
    )


@numba.njit(cache=True, nogil=True)
def trace_visible(blocked, row, col, d_row, d_col, parent, include_blocker, stamp, token, out):
    """Occlusion-aware visible set from ``(row, col)`` (Eq. 3.2 ray casting, §4.3.2 visibility).

    A beam passes a cell that is not ``blocked``; it stops at the first blocked cell, at the
    grid border, or at a diagonal step between two blocked cells touching at a corner. Each
    cell is reported once (``stamp`` marks reported cells with ``token``).

    Args:
        blocked: (rows, cols) bool, cells that stop a beam.
        row, col: origin cell.
        d_row, d_col, parent: the :class:`RayTrie` arrays.
        include_blocker: report the blocking cell itself (a LiDAR hit) or not (§4.3.2).
        stamp: (rows * cols,) int64 scratch, cells already reported carry ``token``.
        token: a value not yet present in ``stamp``.
        out: (>= n_nodes,) int64, receives flat indices of the visible cells.

    Returns:
        Number of visible cells written to ``out``.
    """
    rows, cols = blocked.shape
    n = d_row.shape[0]
    passes = np.empty(n, np.bool_)
    count = 0
    for i in range(n):
        p = parent[i]
        if p >= 0 and not passes[p]:
            passes[i] = False
            continue
        r = row + d_row[i]
        c = col + d_col[i]
        if r < 0 or r >= rows or c < 0 or c >= cols:
            passes[i] = False
            continue
        if p >= 0 and d_row[i] != d_row[p] and d_col[i] != d_col[p]:
            # A diagonal step between two blocked cells that touch at a corner is sealed.
            if blocked[row + d_row[p], c] and blocked[r, col + d_col[p]]:
                passes[i] = False
                continue
        is_blocked = blocked[r, c]
        passes[i] = not is_blocked
        if is_blocked and not include_blocker:
            continue
        flat = r * cols + c
        if stamp[flat] != token:
            stamp[flat] = token
            out[count] = flat
            count += 1
    return count


def trace_visible_plain(blocked, row, col, trie: RayTrie, include_blocker: bool) -> set[int]:
    """Plain per-beam twin of :func:`trace_visible`: march every beam cell by cell."""
    rows, cols = blocked.shape
    visible = set()
    for beam in trie.beams:
        previous = None
        for d_r, d_c in beam:
            r, c = row + d_r, col + d_c
            if not (0 <= r < rows and 0 <= c < cols):
                break
            if previous is not None and previous[0] != r and previous[1] != c:
                if blocked[previous[0], c] and blocked[r, previous[1]]:
                    break  # sealed diagonal corner
            previous = (r, c)
            if blocked[r, c]:
                if include_blocker:
                    visible.add(r * cols + c)
                break
            visible.add(r * cols + c)
    return visible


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
            (:func:`beexp.sim.memo.new_memo` with 3 values per key: the entropy of the key,
            of the key after a pass and after a hit), filled as the keys appear; it must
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


@numba.njit(cache=True, nogil=True)
def visible_union(occupied, poses, d_row, d_col, parent, stamp, token, out):
    """Union of the LiDAR-visible cells (hits included) over many poses; returns its size.

    Args:
        occupied: (rows, cols) bool ground truth.
        poses: (m, 2) int64 robot cells.
        stamp: (rows * cols,) int64 scratch without ``token``; out: (rows * cols,) int64.
    """
    count = 0
    for k in range(poses.shape[0]):
        # Cells already stamped with ``token`` are skipped, so each call adds only new cells.
        count += trace_visible(
            occupied,
            poses[k, 0],
            poses[k, 1],
            d_row,
            d_col,
            parent,
            True,
            stamp,
            token,
            out[count:],
        )
    return count
