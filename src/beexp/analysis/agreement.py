"""Pairwise agreement of frontier choices under different α (thesis Fig. 4.2).

Every decision records, in the ``alpha_choices`` table (one row per decision and α of the
env's ``analysis_alphas``), the candidate BE(α) would have chosen. The agreement of a and b is
the share of decision frames on which both choose the same cell. A frame counts when every α
of the set has a choice (a decision with no candidate has none; a run with fewer analysis α
has no frame of the full set), so every cell of the matrix has the same n.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from beexp.analysis.output import Table

FRAME = ["run_id", "episode", "decision"]


def alpha_agreement(choices: pd.DataFrame | None) -> tuple[pd.DataFrame, int]:
    """Agreement matrix of the analysis α (Fig. 4.2).

    Args:
        choices: ``alpha_choices`` rows (pooled over methods or of one method), or None.

    Returns:
        (matrix, n_frames): a square float frame indexed and labelled by α (share 0–1 of frames
        where both α choose the same candidate; 1 on the diagonal) and the number of frames.
    """
    if choices is None or choices.empty:
        return pd.DataFrame(), 0
    wide = choices.set_index([*FRAME, "alpha"])[["row", "col"]].unstack("alpha").dropna()
    alphas = sorted(wide["row"].columns)
    rows = wide["row"][alphas].to_numpy(np.float64)
    cols = wide["col"][alphas].to_numpy(np.float64)
    k = len(alphas)
    matrix = np.full((k, k), np.nan)
    if len(rows):
        for i in range(k):
            for j in range(i, k):
                same = (rows[:, i] == rows[:, j]) & (cols[:, i] == cols[:, j])
                matrix[i, j] = matrix[j, i] = same.mean()
    labels = [float(a) for a in alphas]
    return pd.DataFrame(matrix, index=labels, columns=labels), len(rows)


def agreement_table(matrix: pd.DataFrame, n_frames: int, scope: str) -> Table:
    """The agreement matrix as a table (rows and columns α)."""
    data = matrix.copy()
    data.index.name = "alpha"
    data = data.reset_index()
    data.columns = ["alpha", *[f"{a:g}" for a in matrix.columns]]
    text = pd.DataFrame(
        [[f"{v:.3f}" for v in row] for row in matrix.to_numpy()],
        index=pd.Index([f"{a:g}" for a in matrix.index], name="α"),
        columns=[f"{a:g}" for a in matrix.columns],
    )
    return Table(
        name="alpha_agreement",
        caption=(
            f"Share of decision frames on which two α choose the same frontier candidate "
            f"(thesis Fig. 4.2); {n_frames} frames, {scope}."
        ),
        data=data,
        text=text,
    )
