"""Pairwise agreement of frontier choices under different α (thesis Fig. 4.2).

Every decision records the candidate BE(a) would have chosen for each a of the analysis set
(columns ``best_row_alpha_<a>``, ``best_col_alpha_<a>``). The agreement of a and b is the share
of decision frames on which both choose the same cell. A frame counts when every α of the set
has a choice (a decision with no candidate has none), so every cell of the matrix has the same
n.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from beexp.analysis.output import Table

_ROW = re.compile(r"^best_row_alpha_(.+)$")


def analysis_alphas(decisions: pd.DataFrame) -> list[tuple[float, str]]:
    """(α, column suffix) of every analysis α recorded in ``decisions``, sorted by α."""
    found = []
    for column in decisions.columns:
        match = _ROW.match(column)
        if match and f"best_col_alpha_{match.group(1)}" in decisions:
            try:
                found.append((float(match.group(1)), match.group(1)))
            except ValueError:
                continue
    return sorted(found)


def alpha_agreement(decisions: pd.DataFrame) -> tuple[pd.DataFrame, int]:
    """Agreement matrix of the analysis α (Fig. 4.2).

    Args:
        decisions: decision rows (pooled over methods or of one method).

    Returns:
        (matrix, n_frames): a square float frame indexed and labelled by α (share 0–1 of frames
        where both α choose the same candidate; 1 on the diagonal) and the number of frames.
    """
    alphas = analysis_alphas(decisions)
    if not alphas:
        return pd.DataFrame(), 0
    rows = np.column_stack(
        [decisions[f"best_row_alpha_{s}"].to_numpy(np.float64) for _, s in alphas]
    )
    cols = np.column_stack(
        [decisions[f"best_col_alpha_{s}"].to_numpy(np.float64) for _, s in alphas]
    )
    valid = np.all(np.isfinite(rows) & (rows >= 0) & np.isfinite(cols) & (cols >= 0), axis=1)
    rows, cols = rows[valid], cols[valid]
    k = len(alphas)
    matrix = np.full((k, k), np.nan)
    if len(rows):
        for i in range(k):
            for j in range(i, k):
                same = (rows[:, i] == rows[:, j]) & (cols[:, i] == cols[:, j])
                matrix[i, j] = matrix[j, i] = same.mean()
    labels = [a for a, _ in alphas]
    return pd.DataFrame(matrix, index=labels, columns=labels), int(valid.sum())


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
