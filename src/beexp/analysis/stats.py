"""Statistics of the analysis stage (thesis §5): intervals, paired tests, a logistic trend.

Pure functions over arrays: they do no I/O and create no random generator (the bootstrap takes
a seeded :class:`numpy.random.Generator` from the caller).

| function | used for |
| --- | --- |
| :func:`wilson_interval` | success rates (Table 5.1) and per-bin α shares (Fig. 5.5) |
| :func:`bootstrap_mean_ci` | mean paired step difference against the reference (Table 5.1) |
| :func:`wilcoxon_p` | paired signed-rank test against the reference (Table 5.1) |
| :func:`fit_logistic`, :func:`logistic_band` | Pr(α = 5 | step), the trend test of §5.3.1 |
| :func:`ecdf` | time-to-coverage CDFs with censored episodes (Fig. 5.4a) |
| :func:`moving_average` | smoothed training curves (Fig. 5.2, 5.3, 5.6) |
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special, stats


def _z(confidence: float) -> float:
    return float(stats.norm.ppf(0.5 + confidence / 2.0))


def wilson_interval(k, n, confidence: float = 0.95):
    """Wilson score interval of a binomial proportion k / n (the §5.3.1 suggestion for p_b(α)).

    Vectorised over ``k`` and ``n``. ``k`` may be fractional (an episode-weighted share times
    the number of episodes), the usual effective-sample approximation.

    Args:
        k: successes, array-like of float, 0 <= k <= n.
        n: trials, array-like of float (broadcast against ``k``).
        confidence: two-sided level, e.g. 0.95.

    Returns:
        (p, lo, hi): float64 arrays (0-d for scalar input) of the point estimate k / n and the
        interval bounds, clipped to [0, 1]. Where n = 0 there is no information: p is NaN and
        the interval is the whole [0, 1].
    """
    k = np.asarray(k, np.float64)
    n = np.asarray(n, np.float64)
    k, n = np.broadcast_arrays(k, n)
    z2 = _z(confidence) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denominator = n + z2
        centre = (k + z2 / 2.0) / denominator
        half = math.sqrt(z2) / denominator * np.sqrt(np.maximum(k * (n - k) / n, 0.0) + z2 / 4.0)
    empty = n <= 0
    p = np.where(empty, np.nan, p)
    lo = np.where(empty, 0.0, np.clip(centre - half, 0.0, 1.0))
    hi = np.where(empty, 1.0, np.clip(centre + half, 0.0, 1.0))
    return p, lo, hi


def bootstrap_mean_ci(
    values,
    rng: np.random.Generator,
    n_resamples: int = 10_000,
    confidence: float = 0.95,
    chunk: int = 1_000,
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean (paired differences of Table 5.1).

    Args:
        values: (n,) float array, e.g. per-episode step differences method − reference.
        rng: the seeded generator the resampling indices come from.
        n_resamples: bootstrap resamples.
        confidence: two-sided level.
        chunk: resamples drawn at once (bounds memory at chunk × n indices).

    Returns:
        (lo, hi); (NaN, NaN) for no values.
    """
    values = np.asarray(values, np.float64)
    n = len(values)
    if n == 0:
        return math.nan, math.nan
    means = np.empty(n_resamples, np.float64)
    for start in range(0, n_resamples, chunk):
        size = min(chunk, n_resamples - start)
        means[start : start + size] = values[rng.integers(0, n, size=(size, n))].mean(axis=1)
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def wilcoxon_p(differences) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired differences (Table 5.1 comparisons).

    Calls :func:`scipy.stats.wilcoxon` with its defaults (zero differences are dropped,
    ``zero_method="wilcox"``). When every difference is zero the two methods are identical on
    these episodes and the p-value is 1; with no pairs it is NaN.
    """
    differences = np.asarray(differences, np.float64)
    differences = differences[np.isfinite(differences)]
    if len(differences) == 0:
        return math.nan
    if not np.any(differences != 0):
        return 1.0
    return float(stats.wilcoxon(differences).pvalue)


@dataclass(frozen=True)
class LogisticFit:
    """Maximum-likelihood fit of logit Pr(y = 1 | x) = intercept + slope · x.

    Attributes:
        intercept, slope: the coefficients (slope per unit of x).
        cov: (2, 2) covariance of (intercept, slope), the inverse Fisher information.
        cov_cluster: (2, 2) cluster-robust (sandwich) covariance when groups were given, with
            the G / (G − 1) small-sample factor; None otherwise.
        n: observations; n_groups: clusters (0 without groups).
        converged: Newton's method met its tolerance with finite coefficients (False, e.g.,
            under complete separation).
        log_likelihood: at the estimate.
    """

    intercept: float
    slope: float
    cov: np.ndarray
    cov_cluster: np.ndarray | None
    n: int
    n_groups: int
    converged: bool
    log_likelihood: float

    @property
    def se(self) -> tuple[float, float]:
        return tuple(float(v) for v in np.sqrt(np.diag(self.cov)))

    @property
    def se_cluster(self) -> tuple[float, float]:
        if self.cov_cluster is None:
            return (math.nan, math.nan)
        return tuple(float(v) for v in np.sqrt(np.diag(self.cov_cluster)))


def fit_logistic(x, y, groups=None, max_iter: int = 100, tol: float = 1e-10) -> LogisticFit:
    """Logistic regression of a binary outcome on one predictor: Pr(α = 5 | step) of §5.3.1.

    Newton-Raphson (IRLS) on the standardised predictor, transformed back, so the fit is well
    conditioned for steps in the hundreds. The covariance is the inverse Fisher information
    (XᵀWX)⁻¹; with ``groups`` (e.g. the episode of each decision) a cluster-robust sandwich
    covariance is computed as well, since decisions of one episode are not independent.

    Args:
        x: (n,) float predictor (motion step).
        y: (n,) outcome, 0/1 or bool.
        groups: optional (n,) cluster labels.
        max_iter, tol: Newton iterations and the tolerance on the coefficient change.

    Raises:
        ValueError: fewer than two distinct x or y values (nothing to fit).
    """
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    if len(x) != len(y):
        raise ValueError(f"x has {len(x)} values, y {len(y)}")
    if len(np.unique(y)) < 2 or len(np.unique(x)) < 2:
        raise ValueError("logistic fit needs both outcomes and at least two distinct x values")
    mean, scale = float(x.mean()), float(x.std())
    design = np.column_stack([np.ones_like(x), (x - mean) / scale])
    rate = float(np.clip(y.mean(), 1e-6, 1 - 1e-6))
    beta = np.array([math.log(rate / (1 - rate)), 0.0])
    converged = False
    for _ in range(max_iter):
        p = special.expit(design @ beta)
        weight = p * (1 - p)
        information = design.T @ (design * weight[:, None])
        try:
            change = np.linalg.solve(information, design.T @ (y - p))
        except np.linalg.LinAlgError:
            break
        beta = beta + change
        if not np.all(np.isfinite(beta)) or np.max(np.abs(beta)) > 50:
            break
        if np.max(np.abs(change)) < tol:
            converged = True
            break
    p = special.expit(design @ beta)
    weight = p * (1 - p)
    information = design.T @ (design * weight[:, None])
    # Standardised → original scale: beta_orig = T beta_std.
    transform = np.array([[1.0, -mean / scale], [0.0, 1.0 / scale]])
    try:
        cov_std = np.linalg.inv(information)
    except np.linalg.LinAlgError:
        cov_std = np.full((2, 2), np.nan)
        converged = False
    cov = transform @ cov_std @ transform.T
    cov_cluster, n_groups = None, 0
    if groups is not None:
        labels, codes = np.unique(np.asarray(groups), return_inverse=True)
        n_groups = len(labels)
        scores = design * (y - p)[:, None]
        per_group = np.zeros((n_groups, 2))
        np.add.at(per_group, codes, scores)
        meat = per_group.T @ per_group
        factor = n_groups / (n_groups - 1) if n_groups > 1 else math.nan
        cov_cluster = transform @ (factor * cov_std @ meat @ cov_std) @ transform.T
    beta_orig = transform @ beta
    with np.errstate(divide="ignore"):
        log_likelihood = float(np.sum(y * np.log(p) + (1 - y) * np.log1p(-p)))
    return LogisticFit(
        intercept=float(beta_orig[0]),
        slope=float(beta_orig[1]),
        cov=cov,
        cov_cluster=cov_cluster,
        n=len(x),
        n_groups=n_groups,
        converged=converged,
        log_likelihood=log_likelihood,
    )


def logistic_band(fit: LogisticFit, x, confidence: float = 0.95, robust: bool = False):
    """Fitted Pr(y = 1 | x) with a pointwise confidence band (delta method on the logit).

    The band is expit(η ± z·se(η)), se(η)² = [1, x] Σ [1, x]ᵀ, so it stays inside (0, 1).

    Args:
        fit: a :class:`LogisticFit`.
        x: (m,) float points.
        confidence: two-sided level.
        robust: use the cluster-robust covariance instead of the inverse Fisher information.

    Returns:
        (p, lo, hi): (m,) float64 arrays.
    """
    x = np.asarray(x, np.float64)
    cov = fit.cov_cluster if robust and fit.cov_cluster is not None else fit.cov
    eta = fit.intercept + fit.slope * x
    var = cov[0, 0] + 2 * x * cov[0, 1] + x * x * cov[1, 1]
    se = np.sqrt(np.maximum(var, 0.0))
    z = _z(confidence)
    return special.expit(eta), special.expit(eta - z * se), special.expit(eta + z * se)


def ecdf(times) -> tuple[np.ndarray, np.ndarray, int]:
    """Empirical CDF of times with censoring (NaN = never reached), as in Fig. 5.4a.

    The denominator counts every episode, censored ones included, so the curve ends at
    (reached / total) < 1 when some episodes never reach the threshold.

    Args:
        times: (n,) float motion steps, NaN where censored.

    Returns:
        (x, y, n_censored): the sorted reached times and the CDF value at each, (k,) float64.
    """
    times = np.asarray(times, np.float64)
    reached = np.sort(times[np.isfinite(times)])
    n = len(times)
    y = np.arange(1, len(reached) + 1, dtype=np.float64) / max(n, 1)
    return reached, y, int(n - len(reached))


def ecdf_quantile(times, q: float) -> float:
    """The q-quantile of the censored ECDF: first time where it reaches q; NaN if it never does.

    A median that counts censored episodes as "later than anything observed", which is what
    the CDF panel of Fig. 5.4a shows.
    """
    x, y, _ = ecdf(times)
    index = np.searchsorted(y, q - 1e-12)
    return float(x[index]) if index < len(x) else math.nan


def moving_average(values, window: int) -> np.ndarray:
    """Trailing moving average over ``window`` points (fewer at the start), Fig. 5.2/5.3/5.6.

    Args:
        values: (n,) float array; NaN values are skipped.
        window: points per average, >= 1.

    Returns:
        (n,) float64 array; element i averages the finite values among values[i-window+1 : i+1].
    """
    values = np.asarray(values, np.float64)
    finite = np.isfinite(values)
    sums = np.concatenate([[0.0], np.cumsum(np.where(finite, values, 0.0))])
    counts = np.concatenate([[0], np.cumsum(finite)])
    end = np.arange(1, len(values) + 1)
    start = np.maximum(end - window, 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (sums[end] - sums[start]) / (counts[end] - counts[start])
