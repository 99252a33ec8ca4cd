"""A noisy LiDAR (docs/noise.md): range noise, beam dropout, spurious returns and lost returns,
per beam, fused with the thesis' inverse sensor model (Eq. 3.1–3.3) so that the belief can be
wrong.

Without noise a scan updates every cell some beam reaches, up to and including the first
occupied one (the hit), each cell once (:func:`beexp.sim.perception.rays.trace_visible`). The
noisy scan marches each beam of the ray trie's definition (its Bresenham cells) on the ground
truth and replaces what the beam reports:

* **dropout** (probability ``dropout``): the beam returns nothing and updates no cell;
* **lost return** (``max_range``, a beam that hits something): the sensor reads its maximum
  range, so every cell of the beam inside the map is seen free, past the obstacle too;
* **spurious return** (``spurious``): a hit at a range drawn uniformly below the true one
  (the max range when nothing is hit): the cells before it free, it occupied;
* **range noise** (``sigma_cells`` + ``sigma_per_cell`` × range, a normal error on a true
  hit's range): the hit moves to the beam cell at the measured range, the cells before it
  are seen free — behind the obstacle when the error is positive; a measured range at or
  past the sensor range reads as no hit.

A cell several beams reach is updated once: occupied when any beam reports a hit on it. The
robot's own cell is always seen free. With every probability and σ at 0 the scan updates
exactly the cells and classes of the noise-free scan (tests/test_noise.py). The draws of a
scan (four uniforms and one normal per beam) come from the episode's noise generator
(``ExplorationEnv``), never from the env's other streams.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

from beexp.sim.perception.rays import RayTrie

# The env settings of the noise (beexp.sim.settings.EnvConfig); all 0: the thesis' sensor.
NOISE_SETTINGS = ("range_noise_m", "range_noise_per_m", "beam_dropout", "spurious_returns",
                  "lost_returns")  # fmt: skip


@dataclass(frozen=True)
class SensorNoise:
    """The noise of one beam, in cells (``EnvConfig.sensor_noise`` converts the settings).

    Attributes:
        sigma_cells: range noise σ, cells.
        sigma_per_cell: σ growth per cell of range (σ = sigma_cells + sigma_per_cell · r).
        dropout, spurious, max_range: probabilities per beam (module docstring).
    """

    sigma_cells: float = 0.0
    sigma_per_cell: float = 0.0
    dropout: float = 0.0
    spurious: float = 0.0
    max_range: float = 0.0

    @classmethod
    def of(cls, config) -> SensorNoise:
        """The noise of an :class:`~beexp.sim.settings.EnvConfig`: σ from metres to cells."""
        return cls(config.range_noise_m / config.resolution_m, config.range_noise_per_m,
                   config.beam_dropout, config.spurious_returns, config.lost_returns)  # fmt: skip

    @property
    def enabled(self) -> bool:
        return any(v > 0 for v in (self.sigma_cells, self.sigma_per_cell, self.dropout,
                                   self.spurious, self.max_range))  # fmt: skip

    @cached_property
    def parameters(self) -> np.ndarray:
        """(5,) float64 for the kernel: σ, σ per cell, dropout, spurious, max-range."""
        return np.array([self.sigma_cells, self.sigma_per_cell, self.dropout, self.spurious,
                         self.max_range], np.float64)  # fmt: skip


@dataclass(frozen=True)
class BeamTable:
    """Every beam of a ray trie as rows: ``d_row``/``d_col`` (n_beams, L) int64 cell offsets
    (cell 0 the origin), ``length`` (n_beams,) cells per beam, ``dist`` (n_beams, L) float64
    the distance of each cell from the origin, cells."""

    d_row: np.ndarray
    d_col: np.ndarray
    length: np.ndarray
    dist: np.ndarray

    @classmethod
    def of(cls, trie: RayTrie) -> BeamTable:
        beams = trie.beams
        width = max(len(b) for b in beams)
        d_row = np.zeros((len(beams), width), np.int64)
        d_col = np.zeros((len(beams), width), np.int64)
        for b, cells in enumerate(beams):
            d_row[b, : len(cells)] = [r for r, _ in cells]
            d_col[b, : len(cells)] = [c for _, c in cells]
        length = np.array([len(b) for b in beams], np.int64)
        return cls(d_row, d_col, length, np.hypot(d_row, d_col))


def draws(rng: np.random.Generator, n_beams: int) -> tuple[np.ndarray, np.ndarray]:
    """One scan's draws: (n_beams, 4) uniforms (dropout, lost return, spurious, its range)
    and (n_beams,) standard normals (range noise), in this order from ``rng``."""
    return rng.random((n_beams, 4)), rng.standard_normal(n_beams)


@numba.njit(cache=True, nogil=True)
def _beam_extent(occupied, row, col, d_row, d_col, n):
    """(first occupied index or -1, last index the noise-free beam passes, last index inside
    the map) of one beam of ``n`` cells from ``(row, col)``; the trie's rules: the beam stops
    at the border, at its first occupied cell (the hit) and at a sealed diagonal corner."""
    rows, cols = occupied.shape
    inside = n - 1
    for k in range(1, n):
        r, c = row + d_row[k], col + d_col[k]
        if r < 0 or r >= rows or c < 0 or c >= cols:
            inside = k - 1
            break
    for k in range(1, inside + 1):
        r, c = row + d_row[k], col + d_col[k]
        pr, pc = row + d_row[k - 1], col + d_col[k - 1]
        if pr != r and pc != c and occupied[pr, c] and occupied[r, pc]:
            return -1, k - 1, inside
        if occupied[r, c]:
            return k, k, inside
    return -1, inside, inside


@numba.njit(cache=True, nogil=True)
def _report(flat, hit, stamp, token, where, out, hits, count):
    """Add cell ``flat`` to the scan's cells (once; a hit wins); returns the new count."""
    if stamp[flat] != token:
        stamp[flat] = token
        where[flat] = count
        out[count] = flat
        hits[count] = hit
        return count + 1
    if hit:
        hits[where[flat]] = True
    return count


@numba.njit(cache=True, nogil=True)
def noisy_scan_cells(occupied, row, col, at_row, at_col, shift, d_row, d_col, length,
                     dist, range_cells, noise, uniform, normal, stamp, token, where, out,
                     hits):  # fmt: skip
    """The cells one noisy scan from ``(row, col)`` updates and whether each reads a hit.

    Each beam's reading (the range it reports and whether it reads a hit) is measured from the
    true cell ``(row, col)`` and integrated from the believed cell ``(at_row, at_col)`` along
    the beam ``shift`` beams further round (a heading error, docs/noise.md "Pose
    uncertainty"): the believed beam's cells nearer than the reading are seen free, the first
    at or past it is the reading's end (occupied for a hit). Beam cells are strictly farther
    from the origin one after another, so at the true pose (``at_* == row, col``, ``shift``
    0) the cells are exactly the true beam's.

    Args:
        occupied: (rows, cols) bool ground truth.
        at_row, at_col, shift: the believed cell and the beam shift of the heading error.
        d_row, d_col, length, dist: the :class:`BeamTable`.
        range_cells: the sensor range, cells.
        noise: :attr:`SensorNoise.parameters`.
        uniform, normal: :func:`draws` of this scan.
        stamp, token, where: (rows * cols,) scratch (cells stamped ``token`` are reported;
            ``where`` their position in ``out``).
        out, hits: receive the flat cells and their hit flags.

    Returns:
        The number of cells written.
    """
    rows, cols = occupied.shape
    n_beams = d_row.shape[0]
    sigma, sigma_per_cell, p_drop, p_spurious, p_lost = noise
    count = _report(at_row * cols + at_col, False, stamp, token, where, out, hits, 0)
    for b in range(n_beams):
        n = length[b]
        hit, passed, inside = _beam_extent(occupied, row, col, d_row[b], d_col[b], n)
        u = uniform[b]
        if u[0] < p_drop:
            continue
        measured, last = hit, passed  # the hit cell (or -1) and the last cell seen
        if hit >= 0 and u[1] < p_lost:
            measured, last = -1, inside  # a max-range reading: free through the obstacle
        elif u[2] < p_spurious:
            true_range = dist[b, hit] if hit >= 0 else range_cells
            spurious = u[3] * true_range
            measured = 1
            while measured < passed and dist[b, measured] < spurious:
                measured += 1
            last = measured
            if passed < 1:  # no cell past the robot's: nothing to hit
                measured, last = -1, 0
        elif hit >= 0 and (sigma > 0 or sigma_per_cell > 0):
            reading = dist[b, hit] + normal[b] * (sigma + sigma_per_cell * dist[b, hit])
            if reading >= range_cells:
                measured, last = -1, inside
            else:
                measured = 1
                while measured < inside and dist[b, measured] < reading:
                    measured += 1
                last = measured
        reading, is_hit = dist[b, last], measured >= 0
        a = (b + shift) % n_beams  # the believed beam
        for k in range(1, length[a]):
            r, c = at_row + d_row[a, k], at_col + d_col[a, k]
            if r < 0 or r >= rows or c < 0 or c >= cols or dist[a, k - 1] >= reading:
                break
            end = dist[a, k] >= reading
            count = _report(r * cols + c, is_hit and end, stamp, token, where, out, hits, count)
    return count


def noisy_scan_cells_plain(occupied, row, col, trie: RayTrie, range_cells: float,
                           noise: SensorNoise, uniform, normal, at=None,
                           shift: int = 0) -> dict[int, bool]:  # fmt: skip
    """Plain twin of :func:`noisy_scan_cells`: ``{flat cell: reads a hit}``, beam by beam;
    ``at`` the believed cell (None: the true one) and ``shift`` the heading error in beams."""
    rows, cols = occupied.shape
    at_row, at_col = (row, col) if at is None else at
    seen = {at_row * cols + at_col: False}
    for b, beam in enumerate(trie.beams):
        cells = [(row + r, col + c) for r, c in beam]
        ranges = [float(np.hypot(r, c)) for r, c in beam]
        inside = next((k - 1 for k, (r, c) in enumerate(cells)
                       if not (0 <= r < rows and 0 <= c < cols)), len(cells) - 1)  # fmt: skip
        hit, passed = -1, inside
        for k in range(1, inside + 1):
            (pr, pc), (r, c) = cells[k - 1], cells[k]
            if pr != r and pc != c and occupied[pr, c] and occupied[r, pc]:
                passed = k - 1
                break
            if occupied[r, c]:
                hit = passed = k
                break
        u = uniform[b]
        if u[0] < noise.dropout:
            continue
        if hit >= 0 and u[1] < noise.max_range:
            report = {k: False for k in range(1, inside + 1)}
        elif u[2] < noise.spurious:
            target = u[3] * (ranges[hit] if hit >= 0 else range_cells)
            at = next((k for k in range(1, passed + 1) if ranges[k] >= target), passed)
            report = {k: k == at for k in range(1, at + 1)}
        elif hit >= 0 and (noise.sigma_cells > 0 or noise.sigma_per_cell > 0):
            sd = noise.sigma_cells + noise.sigma_per_cell * ranges[hit]
            reading = ranges[hit] + normal[b] * sd
            if reading >= range_cells:
                report = {k: False for k in range(1, inside + 1)}
            else:
                at = next((k for k in range(1, inside + 1) if ranges[k] >= reading), inside)
                report = {k: k == at for k in range(1, at + 1)}
        else:
            report = {k: k == hit for k in range(1, passed + 1)}
        if not report:
            continue
        reading, is_hit = ranges[max(report)], any(report.values())
        believed = trie.beams[(b + shift) % len(trie.beams)]
        for r, c in believed[1:]:
            r, c = at_row + r, at_col + c
            if not (0 <= r < rows and 0 <= c < cols):
                break
            end = np.hypot(r - at_row, c - at_col) >= reading
            seen[r * cols + c] = seen.get(r * cols + c, False) or (is_hit and end)
            if end:
                break
    return seen
