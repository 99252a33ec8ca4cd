"""The small result files committed under ``results/`` (episode rows, decisions, validations):
a re-run's rows merged into an earlier file, so a study whose store is gone is extended
rather than re-played whole."""

from __future__ import annotations

import pandas as pd


def extended(kept: pd.DataFrame, played: pd.DataFrame, keys, columns=None) -> pd.DataFrame:
    """The rows of an earlier file (``kept``) whose ``keys`` values ``played`` has none of,
    and every row of ``played``: a re-played cell (e.g. a (method, env) pair) replaces the
    earlier one whole, a new one is added. ``columns``: the columns kept (default: ``played``'s,
    in its order)."""
    keys = list(keys)
    columns = list(played.columns if columns is None else columns)

    def cells(frame):
        return pd.MultiIndex.from_frame(frame[keys])

    old = kept[~cells(kept).isin(cells(played))]
    return pd.concat([old[columns], played[columns]], ignore_index=True)
