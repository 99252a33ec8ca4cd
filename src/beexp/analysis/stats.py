"""Statistics of the analysis stage (thesis §5): intervals, paired tests, a logistic trend.

Pure functions over arrays: they do no I/O and create no random generator (the bootstrap takes
a seeded :class:`numpy.random.Generator` from the caller).

| function | used for | computed by |
| --- | --- | --- |
| :func:`wilson_interval` | success rates (Table 5.1), per-bin α shares (Fig. 5.5) | closed form |
| :func:`bca_mean_ci` | mean paired step difference vs the reference (Table 5.1) | scipy (BCa) |
| :func:`wilcoxon_p` | paired signed-rank test against the reference (Table 5.1) | scipy |
| :func:`fit_logistic`, :func:`logistic_band` | Pr(α = 5 | step), trend of §5.3.1 | statsmodels |
| :func:`ecdf` | time-to-coverage CDFs with censored episodes (Fig. 5.4a) | numpy |
| :func:`moving_average` | smoothed training curves (Fig. 5.2, 5.3, 5.6) | numpy |

Standard deviations are sample sds (ddof = 1): :func:`beexp.formatting.sample_sd`.
"""

from __future__ import annotations

import math
import warnings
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
        interval bounds, clipped to [0, 1]. The interval contains p (as the Wilson interval
        does in exact arithmetic; float rounding would otherwise put lo a few ulp above p = 0),
        so p − lo and hi − p are never negative. Where n = 0 there is no information: p is NaN
        and the interval is the whole [0, 1].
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
    lo = np.where(empty, 0.0, np.minimum(np.clip(centre - half, 0.0, 1.0), p))
    hi = np.where(empty, 1.0, np.maximum(np.clip(centre + half, 0.0, 1.0), p))
    return p, lo, hi


def bca_mean_ci(
    differences,
    rng: np.random.Generator,
    n_resamples: int = 10_000,
    confidence: float = 0.95,
    batch: int = 1_000,
) -> tuple[float, float]:
    """BCa bootstrap interval of the mean of paired differences (Table 5.1 comparisons, §5.3).

    :func:`scipy.stats.bootstrap` with ``method="BCa"`` (bias-corrected and accelerated,
    Efron & Tibshirani 1993, §14.3): the pairs are resampled with replacement, so the
    differences method − reference of one episode stay together.

    Args:
        differences: (n,) finite float array, e.g. per-episode step differences.
        rng: the seeded generator the resampling indices come from.
        n_resamples: bootstrap resamples.
        confidence: two-sided level.
        batch: resamples drawn at once (bounds memory at batch × n values).

    Returns:
        (lo, hi); (NaN, NaN) for no differences, and (d, d) when every difference equals d:
        the bootstrap distribution is then the single point d (BCa's acceleration is 0 / 0
        there, so scipy is not called).
    """
    differences = np.asarray(differences, np.float64)
    if len(differences) == 0:
        return math.nan, math.nan
    if np.all(differences == differences[0]):
        return float(differences[0]), float(differences[0])
    interval = stats.bootstrap(
        (differences,),
        np.mean,
        n_resamples=n_resamples,
        batch=batch,
        confidence_level=confidence,
        method="BCa",
        rng=rng,
    ).confidence_interval
    return float(interval.low), float(interval.high)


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
        cov_cluster: (2, 2) cluster-robust (sandwich, CRV1) covariance when groups were given,
            with statsmodels' small-sample factor G / (G − 1) · (n − 1) / (n − 2); NaN with a
            single cluster; None without groups.
        n: observations; n_groups: clusters (0 without groups).
        converged: the maximum-likelihood estimate was found (False, e.g., under complete or
            quasi-complete separation, where it does not exist); the coefficients, the
            covariances and the log-likelihood are then NaN.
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


def fit_logistic(x, y, groups=None) -> LogisticFit:
    """Logistic regression of a binary outcome on one predictor: Pr(α = 5 | step) of §5.3.1.

    ``statsmodels`` ``Logit(y, X).fit()`` (Newton's method) on the standardised predictor, so
    the fit is well conditioned for steps in the hundreds; the coefficients and covariances
    are transformed back to the original scale (exact: the estimate is equivariant under a
    linear change of the predictor). The covariance is the inverse Fisher information of the
    plain fit; with ``groups`` (e.g. the episode of each decision) a second fit with
    ``cov_type="cluster"`` gives the cluster-robust sandwich covariance, since decisions of
    one episode are not independent.

    When statsmodels reports no convergence or perfect separation (the MLE does not exist),
    its warnings are swallowed and the fit is returned with ``converged=False`` and NaN
    numbers; the warnings of a converged fit reach the caller.

    Args:
        x: (n,) float predictor (motion step).
        y: (n,) outcome, 0/1 or bool.
        groups: optional (n,) cluster labels (any hashable values).

    Raises:
        ValueError: fewer than two distinct x or y values (nothing to fit).
    """
    import statsmodels.api as sm  # here: importing statsmodels costs about a second
    from statsmodels.tools.sm_exceptions import PerfectSeparationError, PerfectSeparationWarning

    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    if len(x) != len(y):
        raise ValueError(f"x has {len(x)} values, y {len(y)}")
    if len(np.unique(y)) < 2 or len(np.unique(x)) < 2:
        raise ValueError("logistic fit needs both outcomes and at least two distinct x values")
    codes, n_groups = None, 0
    if groups is not None:
        labels, codes = np.unique(np.asarray(groups), return_inverse=True)
        n_groups = len(labels)
    mean, scale = float(x.mean()), float(x.std())
    model = sm.Logit(y, np.column_stack([np.ones_like(x), (x - mean) / scale]))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            plain = model.fit(disp=0)
            robust = None
            if n_groups > 1:
                robust = model.fit(
                    start_params=plain.params,
                    disp=0,
                    cov_type="cluster",
                    cov_kwds={"groups": codes},
                )
        except (PerfectSeparationError, np.linalg.LinAlgError):
            plain = None
    converged = (
        plain is not None
        and bool(plain.mle_retvals["converged"])
        and not any(issubclass(w.category, PerfectSeparationWarning) for w in caught)
        and np.all(np.isfinite(plain.params))
        and np.all(np.isfinite(plain.cov_params()))
    )
    nan2 = np.full((2, 2), np.nan)
    if not converged:
        return LogisticFit(
            intercept=math.nan,
            slope=math.nan,
            cov=nan2,
            cov_cluster=None if groups is None else nan2,
            n=len(x),
            n_groups=n_groups,
            converged=False,
            log_likelihood=math.nan,
        )
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    # Standardised → original scale: beta_orig = T beta_std, cov_orig = T cov_std Tᵀ.
    transform = np.array([[1.0, -mean / scale], [0.0, 1.0 / scale]])
    beta = transform @ np.asarray(plain.params)
    cov_cluster = None
    if groups is not None:
        cov_cluster = (
            nan2 if robust is None else transform @ np.asarray(robust.cov_params()) @ transform.T
        )
    return LogisticFit(
        intercept=float(beta[0]),
        slope=float(beta[1]),
        cov=transform @ np.asarray(plain.cov_params()) @ transform.T,
        cov_cluster=cov_cluster,
        n=len(x),
        n_groups=n_groups,
        converged=True,
        log_likelihood=float(plain.llf),
    )


def logistic_band(fit: LogisticFit, x, confidence: float = 0.95, robust: bool = False):
    """Fitted Pr(y = 1 | x) with a pointwise confidence band (delta method on the logit).

    The band is expit(η ± z·se(η)), se(η)² = [1, x] Σ [1, x]ᵀ, so it stays inside (0, 1);
    all NaN for a fit that did not converge.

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
