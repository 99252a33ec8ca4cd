"""Numbers as the summaries and tables print them: significant digits, ``mean ± sd``.

Shared by ``beexp figures`` (Table 5.1 of thesis §5) and the run summaries of ``beexp eval``
and ``beexp train``, so it imports nothing but numpy (the summaries do not load
:mod:`beexp.analysis`).

One convention everywhere: an sd is the sample standard deviation (ddof = 1,
:func:`sample_sd`), printed to the decimals of its mean (:func:`mean_sd`).
"""

from __future__ import annotations

import math

import numpy as np

MISSING = "—"


def significant(value: float | None, digits: int = 4) -> str:
    """``value`` with ``digits`` significant digits, trailing zeros kept (518.8, 28.00, 3.794).

    The number of decimals is fixed by the magnitude before rounding, so 99.996 prints as
    100.00. None and non-finite values print as "—".
    """
    if value is None or not np.isfinite(value):
        return MISSING
    if value == 0:
        return f"{0:.{digits - 1}f}"
    decimals = max(0, digits - 1 - int(math.floor(math.log10(abs(value)))))
    return f"{value:.{decimals}f}"


def mean_sd(mean: float, sd: float, digits: int = 4) -> str:
    """``mean ± sd`` as in Table 5.1: the mean to ``digits`` significant digits
    (:func:`significant`), the sd to the same number of decimals as the mean.

    Examples: 318.5 ± 13.4, 28.00 ± 3.79, 100.00 ± 0.01; an sd below half a unit of the
    last decimal prints as zero at that precision (100.00 ± 0.00). A non-finite sd (fewer than
    two values) prints as "—"; without a finite mean there is no precision, and the sd keeps
    ``digits`` significant digits.
    """
    text = significant(mean, digits)
    if sd is None or not np.isfinite(sd):
        return f"{text} ± {MISSING}"
    if text == MISSING:
        return f"{text} ± {significant(sd, digits)}"
    decimals = len(text.split(".")[1]) if "." in text else 0
    return f"{text} ± {sd:.{decimals}f}"


def sample_sd(values) -> float:
    """Sample standard deviation (ddof = 1) of the finite entries of ``values``.

    Args:
        values: array-like of float; NaN and ±inf entries are skipped.

    Returns:
        the sd as a float; NaN with fewer than two finite values.
    """
    values = np.asarray(values, np.float64).ravel()
    values = values[np.isfinite(values)]
    if len(values) < 2:
        return math.nan
    return float(np.std(values, ddof=1))


EVAL_SUMMARY = (("steps", "steps"), ("path_m", "path m"), ("return", "return"),
                ("final_coverage", "coverage"))  # fmt: skip


def episode_summary(episodes, columns=EVAL_SUMMARY) -> str:
    """Per method (the ``method`` column of an episodes frame, in order of appearance): the
    episode count, mean ± sample sd of each (column, title) of ``columns`` and the success
    rate, as an aligned text table — ``beexp eval``'s run summary and ``beexp demo``'s."""
    width = max([18, *(len(m) + 2 for m in episodes["method"].unique())])
    header = f"{'method':<{width}}{'n':>5}" + "".join(f"{title:>20}" for _, title in columns)
    lines = [header + f"{'success':>9}"]
    for method, group in episodes.groupby("method", sort=False):
        cells = "".join(f"{mean_sd(group[c].mean(), sample_sd(group[c])):>20}" for c, _ in columns)
        success = (group["outcome"] == "success").mean()
        lines.append(f"{method:<{width}}{len(group):>5}{cells}{success:>9.2f}")
    return "\n".join(lines)
