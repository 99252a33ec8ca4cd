"""The α agreement matrix (beexp.analysis.agreement) on crafted choices."""

from __future__ import annotations

import numpy as np
import pandas as pd

from beexp.analysis import agreement
from beexp.sim.settings import ANALYSIS_ALPHAS
from support.stores import choice_rows, decision_rows


def test_agreement_matrix_on_crafted_choices():
    choices = []
    for i in range(4):  # α ≤ 1 always pick (1, 1); α ≥ 2 pick (2, 2) except in frame 0
        choices.append({a: (1, 1) if a <= 1.0 or i == 0 else (2, 2) for a in ANALYSIS_ALPHAS})
    rows = choice_rows(decision_rows("m", 0, [0.2] * 5, [1, 2, 3, 4, 5]), [*choices, None])
    rows = [r for r in rows if not (r["decision"] == 4 and r["alpha"] == 0.2)]  # one α missing
    rows += choice_rows(decision_rows("n", 0, [0.2], [1]), [choices[1]])  # another run
    matrix, n = agreement.alpha_agreement(pd.DataFrame(rows))
    assert n == 5 and list(matrix.index) == list(ANALYSIS_ALPHAS)
    assert matrix.loc[0.2, 0.5] == 1.0 and matrix.loc[2.0, 5.0] == 1.0
    assert matrix.loc[0.2, 5.0] == 0.2 and np.allclose(np.diag(matrix), 1.0)
