"""The thesis' published numbers (Table 5.1, §5.2–5.3) and the shape statistics derived from them.

Table 5.1 reports, per method over 500 episodes, mean ± sd of the return (Eq. 4.1), motion
steps, decision steps and path length, and the means of Ent/Step (Shannon map-entropy removed
per motion step, nats) and Return/Dec. The *shape* statistics that every row shares whatever
the method — metres per step against decisions per step, decisions per episode, the entropy
removed per episode, return against steps — are what the simulator is calibrated on
(docs/calibration.md); the orderings are results and are only compared, never tuned to.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

# method: (return mean, sd, steps mean, sd, decisions mean, sd, path m mean, sd, ent/step, ret/dec)
_TABLE_5_1 = {
    "model": (518.8, 177.4, 144.3, 19.92, 28.00, 3.794, 75.68, 11.44, 46.18, 18.53),
    "alpha_0.2": (534.9, 199.0, 145.9, 22.11, 33.69, 4.363, 75.15, 12.77, 45.54, 15.88),
    "alpha_0.5": (515.6, 200.7, 146.3, 22.00, 31.39, 3.640, 75.96, 12.83, 45.38, 16.43),
    "alpha_0.8": (503.3, 163.6, 146.7, 17.94, 29.14, 4.059, 76.66, 10.22, 45.59, 17.27),
    "alpha_1.0": (439.6, 175.7, 151.5, 18.65, 26.78, 3.740, 80.17, 10.62, 44.14, 16.42),
    "alpha_2.0": (387.3, 191.4, 157.0, 20.01, 25.57, 3.095, 83.81, 11.31, 42.43, 15.15),
    "alpha_3.0": (388.5, 188.1, 156.8, 19.05, 25.05, 2.723, 83.99, 10.83, 42.37, 15.51),
    "alpha_5.0": (376.1, 193.3, 158.1, 20.68, 25.30, 2.988, 84.66, 11.74, 42.07, 14.87),
    "nearest_frontier": (191.0, 267.6, 177.9, 27.04, 25.97, 2.675, 95.99, 15.60, 37.39, 7.35),
    "random_alpha": (459.4, 193.4, 150.1, 20.81, 28.00, 3.180, 79.10, 11.86, 44.23, 16.41),
    "random_frontier": (206.2, 302.8, 177.0, 30.86, 26.14, 2.617, 95.43, 17.95, 37.56, 7.89),
}
METHODS = tuple(_TABLE_5_1)  # Table 5.1's rows, in its order
COLUMNS = (
    "return",
    "return_sd",
    "steps",
    "steps_sd",
    "n_decisions",
    "n_decisions_sd",
    "path_m",
    "path_m_sd",
    "ent_per_step",
    "return_per_decision",
)
# Fig. 5.3a: median motion steps to 98 % coverage.
T98_MEDIAN = {
    "model": 116.0,
    "alpha_1.0": 119.0,
    "nearest_frontier": 145.0,
    "random_frontier": 145.0,
}


def table_5_1() -> pd.DataFrame:
    """Table 5.1 as a DataFrame indexed by method, columns :data:`COLUMNS`."""
    return pd.DataFrame.from_dict(_TABLE_5_1, orient="index", columns=list(COLUMNS))


def step_fit(path_m, steps, n_decisions) -> tuple[float, float]:
    """Least-squares ``metres/step = a + b · decisions/step`` over rows (methods or episodes).

    With a full motion step of ``s`` metres and a last step per decision of ``l`` on average,
    ``metres/step = s − (s − l) · decisions/step``: ``a`` is the full step and ``a + b`` the
    mean last step. On Table 5.1: a = 0.582, b = −0.296.
    """
    path_m, steps, n_decisions = (np.asarray(v, np.float64) for v in (path_m, steps, n_decisions))
    x, y = n_decisions / steps, path_m / steps
    b, a = np.polyfit(x, y, 1)
    return float(a), float(b)


def entropy_budget(ent_per_step, steps) -> np.ndarray:
    """Shannon map entropy removed per episode, nats: Ent/Step × Steps."""
    return np.asarray(ent_per_step, np.float64) * np.asarray(steps, np.float64)


def reward_fit(returns, coverage_gain, steps) -> tuple[float, float, float]:
    """Least squares ``return = λ_C · Δcoverage − λ_L · steps`` (Eq. 4.1 summed over an episode).

    Returns:
        (λ_C, λ_L, rms residual).
    """
    y = np.asarray(returns, np.float64)
    x = np.column_stack([np.asarray(coverage_gain, np.float64), -np.asarray(steps, np.float64)])
    (lam_c, lam_l), *_ = np.linalg.lstsq(x, y, rcond=None)
    rms = float(np.sqrt(np.mean((x @ [lam_c, lam_l] - y) ** 2)))
    return float(lam_c), float(lam_l), rms
