"""A memo of per-cell entropies keyed by the cell's log odds.

A cell's entropies (Eq. 3.10–3.13) depend on its log odds alone, and the log odds of a belief
take few distinct values: every update adds one of two constants and clamps (Eq. 3.3), so a
whole episode on the default map visits about 40 of them. The kernels of
:mod:`beexp.sim.perception.sensing` (map-entropy change of a scan) and
:mod:`beexp.sim.scoring.information` (information gain) look entropies up here instead of evaluating
logarithms and powers for every changed cell: the values are those of the same function of the same
float, so results are bit-identical to evaluating it each time.

The table is open addressing over ``keys`` (NaN marks a free slot) with the values in the
rows of a companion array owned by the caller; when the table is full, callers evaluate
directly.
"""

from __future__ import annotations

import numba
import numpy as np

MEMO_SLOTS = 1024  # a power of two; far more than the distinct log odds of an episode


def new_memo(values_per_key: int, slots: int = MEMO_SLOTS) -> tuple[np.ndarray, np.ndarray]:
    """Empty (keys (slots,) float64 NaN, values (slots, values_per_key) float64); ``slots``
    is rounded up to a power of two."""
    slots = 1 << max(int(slots) - 1, 0).bit_length()
    return np.full(slots, np.nan), np.zeros((slots, values_per_key))


@numba.njit(cache=True, nogil=True, inline="always")
def memo_slot(keys, key):
    """(slot, fresh) of ``key`` in ``keys``: its slot, claimed for it if it was not there
    (``fresh``: the caller must fill the slot's values); (-1, False) when ``key`` is not
    finite or the table is full."""
    size = keys.shape[0]
    if not (-1e9 < key < 1e9):
        return -1, False
    i = int((key + 1e3) * 2654.435761) & (size - 1)  # any hash is exact; this one spreads
    for _ in range(size):
        k = keys[i]
        if k == key:
            return i, False
        if k != k:  # NaN: a free slot
            keys[i] = key
            return i, True
        i = (i + 1) & (size - 1)
    return -1, False
