"""The observable cells of a map, coverage's denominator (docs/simulation.md, "Coverage"):
the free cells the LiDAR sees from some reachable cell (:func:`compute_observable`), kept
per map so that it is paid once.

The cells are a function of the ground truth, the reachable cells and the ray trie, and the
cache key is a digest of exactly those (with :data:`KERNEL_VERSION`), so a kept answer is the
answer. They are kept in the process (the last :data:`MEMORY_MAPS` maps: an env's episodes, its
clones, the methods of one process on the same map) and, for maps of :data:`DISK_MIN_CELLS`
cells or more, on disk, so that a second process on the same map pays nothing either: in
``$BEEXP_CACHE_DIR/observable`` (``off``: no disk cache), by default
``$XDG_CACHE_HOME/beexp/observable`` (``~/.cache/beexp/observable``) beside the numba cache's
folder (:mod:`beexp._numba_cache`). A file is one bit per cell; one that cannot be read is
recomputed, and a folder that cannot be written is only not used.
"""

from __future__ import annotations

import hashlib
import os
from collections import OrderedDict
from pathlib import Path

import numpy as np
from scipy import ndimage

from beexp.atomic import write_with
from beexp.sim.perception.arrivals import (
    SEEN_FROM_NONE,
    UNKNOWN,
    ArrivalTrie,
    ray_steps,
    seen_from_reachable,
)
from beexp.sim.perception.rays import RayTrie, SubtreeTrie, padded_grid, visible_union

KERNEL_VERSION = 1  # raise when what counts as observable changes: older files are then never read
DISK_MIN_CELLS = 40_000  # 200 × 200 cells: smaller maps take milliseconds
MEMORY_MAPS = 16
LATTICES = (64, 32, 16, 8)  # compute_observable's forward passes: every 64th row and column, ...
CHECKED_SUBTREE = 16  # a subtree's box is tested where it has at least this many nodes

_kept: OrderedDict[str, np.ndarray] = OrderedDict()
_subtrees: dict[tuple[int, float], tuple[SubtreeTrie, np.ndarray, np.ndarray]] = {}
_arrivals: dict[tuple[int, float], tuple[ArrivalTrie, np.ndarray]] = {}


def cache_folder(environ=os.environ) -> Path | None:
    """The folder of the disk cache (module docstring), or None where it is turned off."""
    chosen = environ.get("BEEXP_CACHE_DIR")
    if chosen == "off":
        return None
    if chosen:
        return Path(chosen) / "observable"
    base = environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "beexp" / "observable"


def map_key(occupied: np.ndarray, reachable: np.ndarray, trie: RayTrie) -> str:
    """40 hex digits of SHA-1 over everything the observable cells depend on."""
    h = hashlib.sha1(f"observable-{KERNEL_VERSION}".encode())
    h.update(np.asarray(occupied.shape, np.int64).tobytes())
    h.update(np.packbits(occupied).tobytes())
    h.update(np.packbits(reachable).tobytes())
    for nodes in (trie.d_row, trie.d_col, trie.parent):
        h.update(np.ascontiguousarray(nodes, np.int64).tobytes())
    return h.hexdigest()


def compute_observable(occupied: np.ndarray, reachable: np.ndarray, trie: RayTrie) -> np.ndarray:
    """(k,) int64 sorted flat indices of the free cells visible from some reachable cell.

    Only the *wanted* cells are asked about: the free cells 8-connected through free cells to
    a reachable one (a ray passes free cells only, each step to one of the 8 neighbours, so no
    other free cell is ever seen). Forward first: the reachable cells on a coarse lattice
    trace their rays, then those on ever finer ones (:data:`LATTICES`), each pass skipping
    the subtrees whose box holds no wanted cell still unseen (:func:`visible_union`); these
    see most wanted cells in a few thousand traces. Then backward: each wanted cell still
    unseen walks the rays that could reach it back towards their robot cells
    (:func:`seen_from_reachable`), which settles it without tracing every origin nearby, as
    a forward trace would need to prove a hidden cell hidden. They are settled nearest the
    robots first, each trying its settled neighbours' robot cells before it walks, and a
    cell found hidden cuts the rays through it from the walks of the cells behind it."""
    key = (trie.n_beams, trie.range_cells)
    if key not in _subtrees:  # the trie is a function of its beams and range
        t = SubtreeTrie.of(trie)
        check = (t.end - np.arange(len(t.end))) >= CHECKED_SUBTREE
        _subtrees[key] = (t, t.boxes(), check)
    t, box, check = _subtrees[key]
    margin = t.reach + 1
    grid = padded_grid(occupied, margin)
    height, width = grid.shape
    labels, _ = ndimage.label(~occupied, structure=np.ones((3, 3), bool))
    linked = np.unique(labels[reachable])
    wanted = np.zeros(grid.shape, np.bool_)
    wanted[margin:-margin, margin:-margin] = np.isin(labels, linked[linked > 0])
    rows, cols = np.nonzero(reachable)
    origins = ((rows + margin) * width + cols + margin).astype(np.int64)
    seen = np.zeros(grid.size, np.bool_)
    seen[origins] = True  # a robot cell sees itself
    unseen = np.zeros((height + 1, width + 1), np.int32)
    offsets = t.flat_offsets(width)
    traced = np.zeros(len(origins), np.bool_)
    for step in LATTICES:
        chosen = (rows % step == 0) & (cols % step == 0) & ~traced
        traced |= chosen
        left = wanted & ~seen.reshape(grid.shape)
        if not left.any():
            break
        unseen[1:, 1:] = left.cumsum(axis=0, dtype=np.int32).cumsum(axis=1, dtype=np.int32)
        visible_union(grid.reshape(-1), width, origins[chosen], *offsets, t.end, box, check,
                      unseen, seen)  # fmt: skip
    targets = np.flatnonzero(wanted.reshape(-1) & ~seen)
    if len(targets):
        if key not in _arrivals:
            a = ArrivalTrie.of(trie)
            _arrivals[key] = (a, (a.end - np.arange(len(a.end))) >= CHECKED_SUBTREE)
        a, checked = _arrivals[key]
        steps = ray_steps(grid.reshape(-1), width, origins, margin)
        robots = np.zeros((height + 1, width + 1), np.int32)
        robots[1:, 1:] = steps.reshape(grid.shape) == 0
        robots = robots.cumsum(axis=0, dtype=np.int32).cumsum(axis=1, dtype=np.int32)
        witness = np.full(grid.size, UNKNOWN, np.int64)
        witness[origins] = origins
        witness[(grid.reshape(-1) == 0) & ~wanted.reshape(-1)] = SEEN_FROM_NONE
        targets = targets[np.argsort(steps[targets], kind="stable")]  # nearest the robots first
        seen_from_reachable(grid.reshape(-1), width, targets, *a.flat_offsets(width), a.parent,
                            a.end, a.origin, a.slack, a.origin_box, checked, a.reach,
                            a.origin_start, a.origin_nodes, steps, robots,
                            witness)  # fmt: skip
        seen[targets[witness[targets] >= 0]] = True
    inside = seen.reshape(grid.shape)[margin:-margin, margin:-margin]
    return np.flatnonzero(inside & ~occupied).astype(np.int64)


def observable_cells(
    occupied: np.ndarray, reachable: np.ndarray, trie: RayTrie, folder: Path | None = None
) -> np.ndarray:
    """:func:`compute_observable`, kept in the process and on disk (module docstring);
    ``folder``: the disk cache's (default :func:`cache_folder`). The array is read-only."""
    key = map_key(occupied, reachable, trie)
    if key in _kept:
        _kept.move_to_end(key)
        return _kept[key]
    folder = cache_folder() if folder is None else folder
    path = folder / f"{key}.npy" if folder is not None and occupied.size >= DISK_MIN_CELLS else None
    observable = _read(path, occupied) if path is not None else None
    if observable is None:
        observable = compute_observable(occupied, reachable, trie)
        if path is not None:
            mask = np.zeros(occupied.size, np.bool_)
            mask[observable] = True
            try:
                write_with(path, lambda temporary: _save(temporary, np.packbits(mask)))
            except OSError:  # a read-only or full cache folder: computed each time
                pass
    observable.flags.writeable = False
    _kept[key] = observable
    while len(_kept) > MEMORY_MAPS:
        _kept.popitem(last=False)
    return observable


def _save(path: Path, bits: np.ndarray) -> None:
    with open(path, "wb") as handle:
        np.save(handle, bits)


def _read(path: Path, occupied: np.ndarray) -> np.ndarray | None:
    """The kept cells at ``path``, or None where the file is absent or not one of ours."""
    try:
        bits = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    if bits.dtype != np.uint8 or bits.shape != ((occupied.size + 7) // 8,):
        return None
    mask = np.unpackbits(bits, count=occupied.size).astype(np.bool_)
    return np.flatnonzero(mask & ~occupied.reshape(-1)).astype(np.int64)
