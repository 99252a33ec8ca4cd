"""Checks of a ground truth: validity, the main free component, layout problems."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from beexp.errors import MapError

_EIGHT = np.ones((3, 3), dtype=bool)


def validate_ground_truth(occupied) -> np.ndarray:
    """Check a ground truth and return it as a fresh bool array (rows, cols), True = occupied.

    Args:
        occupied: array-like (rows, cols), both >= 3: bool, or numbers that are all 0 or 1.

    Raises:
        MapError: not 2-D, smaller than 3x3, a value other than 0/1, or no free cell.
    """
    try:
        arr = np.asarray(occupied)
    except ValueError as exc:
        raise MapError(f"ground truth is not a rectangular grid: {one_line(exc)}") from exc
    if arr.ndim != 2 or min(arr.shape) < 3:
        raise MapError(f"ground truth of shape {arr.shape}: need a 2-D grid of at least 3x3")
    if arr.dtype != bool:
        if arr.dtype.kind not in "iuf":
            raise MapError(f"ground truth of dtype {arr.dtype}: allowed bool, or numbers 0/1")
        bad = ~np.isin(arr, (0, 1))
        if bad.any():
            raise MapError(
                f"ground truth value {arr[bad][0].item()!r}: allowed 0/1 or bool (1 = occupied)"
            )
    grid = np.array(arr, dtype=bool)
    if grid.all():
        raise MapError(f"ground truth of shape {grid.shape} has no free cell: need at least one")
    return grid


def main_free_component(occupied) -> np.ndarray:
    """The largest 8-connected set of cells whose whole 3x3 neighbourhood is free.

    These are the cells a robot can stand on with one cell of clearance (e.g. start cells).

    Args:
        occupied: bool array (rows, cols), True = occupied.

    Returns:
        bool array (rows, cols); all False if no cell has a free 3x3 neighbourhood.
    """
    clear = ndimage.binary_erosion(~np.asarray(occupied, dtype=bool), _EIGHT, border_value=0)
    labels, count = ndimage.label(clear, structure=_EIGHT)
    if count == 0:
        return clear
    return labels == 1 + int(np.argmax(np.bincount(labels.ravel())[1:]))


def layout_problems(occupied, max_free_fraction: float = 0.85) -> list[str]:
    """The generator's hard requirements that ``occupied`` (bool, rows x cols) breaks.

    Checked: no 2x2 window whose occupied cells are exactly one diagonal; the eroded free space
    (cells with a free 3x3 neighbourhood) is one 8-connected component; that component dilated
    by 3x3 covers >= 90 % of the free cells (the component itself cannot: the outer wall alone
    erodes ~4 % away); free fraction in [0.55, ``max_free_fraction``].

    Returns:
        one-line descriptions, empty if the map is fine.
    """
    occ = np.asarray(occupied, dtype=bool)
    a, b, c, d = occ[:-1, :-1], occ[:-1, 1:], occ[1:, :-1], occ[1:, 1:]
    problems = []
    if ((a & d & ~b & ~c) | (b & c & ~a & ~d)).any():
        problems.append("diagonal-only contact between occupied cells")
    free = ~occ
    clear = ndimage.binary_erosion(free, _EIGHT, border_value=0)
    count = ndimage.label(clear, structure=_EIGHT)[1]
    if count != 1:
        problems.append(f"{count} eroded free components, need 1")
    covered = (ndimage.binary_dilation(clear, _EIGHT) & free).sum() / max(free.sum(), 1)
    if covered < 0.9:
        problems.append(f"main component covers {covered:.2f} of the free cells, need 0.9")
    if not 0.55 <= free.mean() <= max_free_fraction:
        problems.append(f"free fraction {free.mean():.3f} outside [0.55, {max_free_fraction}]")
    return problems


def checked_number(value, name: str, where: str = "", unit: bool = False) -> float:
    """``value`` as a float: finite and > 0, or in [0, 1] with ``unit``; else MapError."""
    ok = not isinstance(value, bool) and isinstance(value, int | float | np.integer | np.floating)
    number = float(value) if ok else math.nan
    if unit and not 0 <= number <= 1:
        raise MapError(f"{name} {value!r}{where}: need a number in [0, 1]")
    if not unit and not (number > 0 and math.isfinite(number)):
        raise MapError(f"{name} {value!r}{where}: need a finite number > 0")
    return number


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
