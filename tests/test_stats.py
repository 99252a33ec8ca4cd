"""Library statistics against definitions and independent computations.

The BCa bootstrap against scipy and a hand BCa on the same resamples, and against the
t-interval on a large normal sample; the statsmodels logistic fit against a direct likelihood
maximisation, the Fisher information and a hand sandwich; the Wilson interval against
statsmodels; the Fig. 5.5 error bars; the number formatting of :mod:`beexp.formatting`;
known values of the Wilson interval, the Wilcoxon test, a logistic slope and the ECDF.
"""

from __future__ import annotations

import math
import statistics
import subprocess
import sys
import warnings
import zlib

import numpy as np
import pandas as pd
import pytest
from scipy import optimize, special, stats
from statsmodels.stats.proportion import proportion_confint

from beexp.analysis import schedule, tables
from beexp.analysis.figures import alpha_composition_figure, error_bars
from beexp.analysis.stats import (
    bca_mean_ci,
    ecdf,
    ecdf_quantile,
    fit_logistic,
    logistic_band,
    moving_average,
    wilcoxon_p,
    wilson_interval,
)
from beexp.formatting import mean_sd, sample_sd, significant

D = np.array([3.0, -1.0, 4.0, 1.0, 5.0, -2.0, 6.0, 2.0, 0.0, 7.0])


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


# ----------------------------------------------------------------------------- bootstrap
def hand_bca(values, rng, n_resamples, confidence, batch=1_000):
    """BCa interval of the mean from its definition (Efron & Tibshirani 1993, §14.3), resampled
    as scipy does: rows of rng.integers(0, n, (batch, n))."""
    n = len(values)
    means = np.concatenate(
        [
            values[rng.integers(0, n, (min(batch, n_resamples - k), n))].mean(axis=1)
            for k in range(0, n_resamples, batch)
        ]
    )
    theta = values.mean()
    z0 = stats.norm.ppf((np.sum(means < theta) + np.sum(means <= theta)) / (2 * n_resamples))
    jackknife = (values.sum() - values) / (n - 1)
    u = jackknife.mean() - jackknife
    a = np.sum(u**3) / (6 * np.sum(u**2) ** 1.5)
    z = stats.norm.ppf([(1 - confidence) / 2, (1 + confidence) / 2])
    levels = stats.norm.cdf(z0 + (z0 + z) / (1 - a * (z0 + z)))
    return tuple(np.quantile(means, levels))


@pytest.mark.parametrize("values", [D, np.random.default_rng(3).normal(5.0, 2.0, 64)])
def test_bca_interval_is_scipys_and_the_textbook_one_on_the_same_resamples(values, no_warnings):
    ours = bca_mean_ci(values, np.random.default_rng(5), 4000, 0.9)
    theirs = stats.bootstrap(
        (values,),
        np.mean,
        n_resamples=4000,
        confidence_level=0.9,
        method="BCa",
        rng=np.random.default_rng(5),
    ).confidence_interval
    assert ours == (theirs.low, theirs.high)
    assert ours == pytest.approx(hand_bca(values, np.random.default_rng(5), 4000, 0.9), rel=1e-12)
    assert ours[0] < values.mean() < ours[1]
    assert bca_mean_ci(values, np.random.default_rng(5), 4000, 0.9) == ours  # seeded


def test_bca_interval_of_a_large_normal_sample_is_the_t_interval():
    values = np.random.default_rng(11).normal(3.0, 2.0, 2000)
    lo, hi = bca_mean_ci(values, np.random.default_rng(12), 10_000, 0.95)
    t_lo, t_hi = stats.t.interval(0.95, len(values) - 1, loc=values.mean(), scale=stats.sem(values))
    width = t_hi - t_lo
    assert lo == pytest.approx(t_lo, abs=0.03 * width)
    assert hi == pytest.approx(t_hi, abs=0.03 * width)


def test_bca_interval_without_data_or_spread(no_warnings):
    assert all(math.isnan(v) for v in bca_mean_ci([], np.random.default_rng(0)))
    assert bca_mean_ci([2.5, 2.5, 2.5], np.random.default_rng(0), 500) == (2.5, 2.5)
    assert bca_mean_ci([-4.0], np.random.default_rng(0), 500) == (-4.0, -4.0)
    lo, hi = bca_mean_ci([0.0, 0.0, 0.0, 1.0, 0.0, 0.0], np.random.default_rng(0), 2000)
    assert 0.0 <= lo < 1 / 6 < hi <= 1.0  # mostly ties: still a proper interval


def test_paired_table_uses_the_seeded_bca_interval():
    rows = []
    for method, steps in (
        ("alpha_0.2", [100, 110, 120, 130, 90]),
        ("alpha_5.0", [98, 125, 150, 140, 99]),
    ):
        for i, s in enumerate(steps):
            rows.append({"method": method, "episode": i, "seed": i, "start_row": 0,
                         "start_col": 0, "steps": s})  # fmt: skip
    table = tables.paired_comparison(
        pd.DataFrame(rows), ["alpha_0.2", "alpha_5.0"], "alpha_0.2", n_resamples=3000, seed=4
    )
    row = table.data.iloc[0]
    d = np.array([98, 125, 150, 140, 99.0]) - np.array([100, 110, 120, 130, 90.0])
    rng = np.random.default_rng([4, zlib.crc32(b"alpha_5.0"), zlib.crc32(b"steps")])
    expected = stats.bootstrap((d,), np.mean, n_resamples=3000, method="BCa", rng=rng)
    assert (row["ci_lo"], row["ci_hi"]) == tuple(expected.confidence_interval)
    assert "BCa" in table.caption


# ----------------------------------------------------------------------------- logistic
def logistic_data(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(1, 300, n)
    y = rng.random(n) < special.expit(-1.0 + 0.01 * x)
    groups = np.repeat([f"run/{i}" for i in range(n // 40 + 1)], 40)[:n]
    rng.shuffle(groups)  # clusters of unequal composition, string labels
    return x, y.astype(np.float64), groups


def test_logistic_fit_is_the_maximum_likelihood_estimate(no_warnings):
    x, y, groups = logistic_data()
    fit = fit_logistic(x, y, groups)
    assert fit.converged and fit.n == len(x) and fit.n_groups == len(np.unique(groups))

    def negative_log_likelihood(beta):
        eta = beta[0] + beta[1] * x
        return np.sum(np.logaddexp(0.0, eta) - y * eta)

    def gradient(beta):
        r = special.expit(beta[0] + beta[1] * x) - y
        return np.array([r.sum(), (r * x).sum()])

    direct = optimize.minimize(
        negative_log_likelihood, [0.0, 0.0], jac=gradient, method="BFGS", options={"gtol": 1e-9}
    )
    assert (fit.intercept, fit.slope) == pytest.approx(tuple(direct.x), rel=1e-5)
    assert fit.log_likelihood == pytest.approx(-direct.fun, rel=1e-10)


def test_logistic_covariances_are_the_fisher_inverse_and_the_cluster_sandwich():
    x, y, groups = logistic_data(seed=1)
    fit = fit_logistic(x, y, groups)
    design = np.column_stack([np.ones_like(x), x])
    p = special.expit(design @ [fit.intercept, fit.slope])
    bread = np.linalg.inv(design.T @ (design * (p * (1 - p))[:, None]))
    np.testing.assert_allclose(fit.cov, bread, rtol=1e-6)
    labels = np.unique(groups)
    scores = np.array([design[groups == g].T @ (y - p)[groups == g] for g in labels])
    n, g, k = len(x), len(labels), 2
    factor = g / (g - 1) * (n - 1) / (n - k)  # statsmodels' (Stata's) CRV1 correction
    np.testing.assert_allclose(
        fit.cov_cluster, factor * bread @ scores.T @ scores @ bread, rtol=1e-6
    )
    assert fit.se == pytest.approx(tuple(np.sqrt(np.diag(bread))), rel=1e-6)
    # No groups: no robust covariance; one group: no cluster variance to estimate.
    assert fit_logistic(x, y).cov_cluster is None and fit_logistic(x, y).n_groups == 0
    single = fit_logistic(x, y, np.zeros(len(x)))
    assert single.converged and np.isnan(single.cov_cluster).all()
    assert all(math.isnan(v) for v in single.se_cluster)


def test_logistic_band_is_the_delta_method_on_the_logit():
    x, y, groups = logistic_data(seed=2)
    fit = fit_logistic(x, y, groups)
    points = np.array([1.0, 150.0, 300.0])
    for robust, cov in ((False, fit.cov), (True, fit.cov_cluster)):
        p, lo, hi = logistic_band(fit, points, 0.9, robust=robust)
        design = np.column_stack([np.ones(3), points])
        se = np.sqrt(np.einsum("ij,jk,ik->i", design, cov, design))
        eta = design @ [fit.intercept, fit.slope]
        z = stats.norm.ppf(0.95)
        np.testing.assert_allclose(p, special.expit(eta))
        np.testing.assert_allclose(lo, special.expit(eta - z * se))
        np.testing.assert_allclose(hi, special.expit(eta + z * se))
    truth = special.expit(-1.0 + 0.01 * points)
    p, lo, hi = logistic_band(fit, points)
    assert np.all((lo < truth) & (truth < hi))


@pytest.mark.parametrize("overlap", [False, True], ids=["complete", "quasi-complete"])
def test_separation_is_a_failed_fit_not_an_error(overlap, no_warnings):
    x = np.arange(40.0)
    y = (x >= 20).astype(float)
    if overlap:  # both outcomes at x = 20 only: the MLE still does not exist
        x[19] = 20.0
    fit = fit_logistic(x, y, groups=x // 4)
    assert not fit.converged and math.isnan(fit.slope) and math.isnan(fit.intercept)
    assert np.isnan(fit.cov).all() and np.isnan(fit.cov_cluster).all()
    assert np.isnan(logistic_band(fit, [1.0, 30.0])[0]).all()
    table = schedule.trend_table([schedule.trend_row("m", 5.0, fit)])
    assert table.text.loc["m", "slope per 100 steps [95 % CI]"] == "— [—, —]"
    assert table.text.loc["m", "p"] == "—"
    with pytest.raises(ValueError):
        fit_logistic(x, np.ones(len(x)))


# ----------------------------------------------------------------------------- Wilson
@pytest.mark.parametrize("confidence", [0.95, 0.8])
def test_wilson_interval_is_statsmodels_on_integer_counts(confidence):
    n = np.repeat(np.arange(1, 61), np.arange(2, 62))
    k = np.concatenate([np.arange(m + 1) for m in range(1, 61)])
    p, lo, hi = wilson_interval(k, n, confidence)
    ref_lo, ref_hi = proportion_confint(k, n, alpha=1 - confidence, method="wilson")
    np.testing.assert_allclose(lo, ref_lo, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hi, ref_hi, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(p, k / n)


def test_wilson_interval_contains_its_estimate_exactly():
    n = np.arange(1, 2001, dtype=np.float64)
    _, lo, _ = wilson_interval(0, n)  # float rounding put lo at +5.6e-17 for n = 3
    _, _, hi = wilson_interval(n, n)
    assert np.all(lo == 0.0) and np.all(hi == 1.0)
    rng = np.random.default_rng(0)
    n = rng.integers(1, 100, 20_000).astype(np.float64)
    k = rng.random(len(n)) * n  # fractional counts too
    p, lo, hi = wilson_interval(k, n)
    assert np.all((lo <= p) & (p <= hi))


# ----------------------------------------------------------------------------- Fig. 5.5
def test_error_bars_are_non_negative_around_their_point():
    bars = error_bars(
        [0.0, 0.5, 0.3, 1.0, np.nan], [5e-17, 0.4, 0.35, 0.9, 0.0], [0.2, 0.7, 0.6, 1 - 1e-16, 1.0]
    )
    np.testing.assert_allclose(
        bars[:, :4], [[0.0, 0.1, 0.0, 0.1], [0.2, 0.2, 0.3, 0.0]], atol=1e-15
    )
    assert np.all(bars[:, :4] >= 0) and np.isnan(bars[:, 4]).all()


def decision_frame(alphas, steps):
    """One episode's decisions: alphas[i] used, steps[i] motion steps after decision i."""
    return pd.DataFrame(
        {"run_id": "eval-model-x", "method": "model", "episode": 0,
         "decision": np.arange(len(alphas)), "step": steps, "alpha": alphas}
    )  # fmt: skip


def test_composition_figure_with_an_unused_target_in_a_bin():
    """A former crash: 3 decisions in a bin, none at α = 5, gave a Wilson lower bound
    of 5.6e-17 above the share 0 and matplotlib's "yerr must not contain negative values"."""
    # Taken after 0, 3, 6 steps: bin 1–10, all α = 0.2; after 10–19: bin 11–20, half α = 5.
    decisions = decision_frame([0.2, 0.2, 0.2, 0.2, 5.0, 5.0, 0.2], [3, 6, 10, 13, 16, 19, 25])
    composition = schedule.alpha_composition(decisions, bin_steps=10)
    first = composition[(composition["bin"] == 0) & (composition["alpha"] == 5.0)].iloc[0]
    assert first["n_decisions"] == 3 and first["share_step"] == 0.0 and first["lo_step"] == 0.0
    figure = alpha_composition_figure(
        "model", composition, 5.0, schedule.alpha_trend(decisions, 5.0)
    )
    top = figure.axes[0]
    (bars,) = [c for c in top.containers if hasattr(c, "has_yerr")]
    segments = bars.lines[2][0].get_segments()
    target = composition[composition["alpha"] == 5.0].sort_values("bin")
    for segment, (_, row) in zip(segments, target.iterrows(), strict=True):
        assert segment[:, 1] == pytest.approx([row["lo_step"], row["hi_step"]])


def test_composition_figure_tolerates_shares_outside_their_interval():
    composition = pd.DataFrame(
        {
            "bin": [0, 0, 1, 1],
            "bin_lo": [1, 1, 11, 11],
            "bin_hi": [10, 10, 20, 20],
            "alpha": [0.2, 5.0, 0.2, 5.0],
            "n_decisions": [4, 4, 5, 5],
            "n_episodes": [2, 2, 2, 2],
            "share_step": [0.5, 0.5, 0.6, 0.4],
            "lo_step": [0.2, 0.2, 0.3, 0.1],
            "hi_step": [0.8, 0.8, 0.9, 0.7],
            "share_episode": [0.5, 0.5, np.nan, np.nan],  # below its interval; NaN
            "lo_episode": [0.6, 0.6, 0.0, 0.0],
            "hi_episode": [0.9, 0.9, 1.0, 1.0],
        }
    )
    figure = alpha_composition_figure("model", composition, 5.0)
    (bars,) = [c for c in figure.axes[1].containers if hasattr(c, "has_yerr")]
    segment = bars.lines[2][0].get_segments()[0]
    assert segment[:, 1] == pytest.approx([0.5, 0.9])  # one-sided: from the share up to hi


# ----------------------------------------------------------------------------- formatting
@pytest.mark.parametrize(
    "value, digits, text",
    [(518.8, 4, "518.8"), (28.0, 4, "28.00"), (3.7941, 4, "3.794"), (0.0, 4, "0.000"),
     (-2.5, 3, "-2.50"), (99.996, 4, "100.00"), (123456.0, 4, "123456"), (np.nan, 4, "—"),
     (None, 4, "—"), (np.inf, 4, "—")],
)  # fmt: skip
def test_significant_digits(value, digits, text):
    assert significant(value, digits) == text


@pytest.mark.parametrize(
    "mean, sd, text",
    [
        (318.49, 13.42, "318.5 ± 13.4"),  # sd to the mean's one decimal
        (99.996, 0.006823, "100.00 ± 0.01"),  # the 100.00 ± 0.006823
        (28.0, 3.794, "28.00 ± 3.79"),
        (133.75, 13.768926, "133.8 ± 13.8"),
        (1234.4, 12.6, "1234 ± 13"),  # no decimals
        (99.996, 0.004, "100.00 ± 0.00"),  # rounds to zero at the mean's precision
        (12.5, 1e-7, "12.50 ± 0.00"),  # not 1e-07
        (0.5, 12.345, "0.5000 ± 12.3450"),
        (100.0, np.nan, "100.0 ± —"),  # one value: no sd
        (np.nan, 2.5, "— ± 2.500"),
        (np.nan, np.nan, "— ± —"),
    ],
)
def test_mean_sd_prints_the_sd_to_the_decimals_of_the_mean(mean, sd, text):
    assert mean_sd(mean, sd) == text


def test_sample_sd_is_the_ddof_1_sd_of_the_finite_values():
    values = [3.0, 1.0, np.nan, 4.0, 1.0, 5.0, np.inf]
    assert sample_sd(values) == pytest.approx(
        statistics.stdev([3.0, 1.0, 4.0, 1.0, 5.0]), rel=1e-15
    )
    assert sample_sd(pd.Series([2.0, 4.0])) == pytest.approx(math.sqrt(2.0))
    assert math.isnan(sample_sd([])) and math.isnan(sample_sd([7.0, np.nan]))
    assert sample_sd([7.0, 7.0]) == 0.0


def test_formatting_imports_no_analysis_module():
    code = (
        "import sys, beexp.formatting; "
        "bad = [m for m in sys.modules if m.startswith(('beexp.analysis', 'pandas', 'scipy'))]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    assert tables.mean_sd is mean_sd and tables.significant is significant  # one copy


def test_the_trend_table_reports_the_episode_clustered_interval_and_p():
    """Decisions of one episode share its map and start: the trend's CI and p in the table
    come from the cluster-robust covariance by episode; the Fisher ones stand beside them."""
    from scipy import stats as scipy_stats

    rng = np.random.default_rng(4)
    episode = np.repeat(np.arange(30), 12)
    step = np.tile(np.arange(12) * 10.0, 30)
    bold = rng.random(30)[episode] < 0.5  # a per-episode tendency: strongly clustered
    y = (rng.random(len(step)) < np.where(bold, 0.7, 0.3) - 0.002 * step).astype(float)
    fit = fit_logistic(step + 1.0, y, groups=episode)
    row = schedule.trend_row("m", 5.0, fit)
    z = float(scipy_stats.norm.ppf(0.975))
    se = float(np.sqrt(fit.cov_cluster[1, 1]))
    assert row["slope_se_cluster"] == pytest.approx(se)
    assert (row["slope_lo_cluster"], row["slope_hi_cluster"]) == pytest.approx(
        (fit.slope - z * se, fit.slope + z * se)
    )
    p = 2 * scipy_stats.norm.sf(abs(fit.slope / se))
    assert row["slope_p_cluster"] == pytest.approx(p)
    table = schedule.trend_table([row])
    assert table.text.loc["m", "p"] == f"{p:.3g}"
    assert table.text.loc["m", "p (decisions independent)"] == f"{row['slope_p']:.3g}"
    assert row["slope_se_cluster"] != pytest.approx(row["slope_se"], rel=0.01)


# ----------------------------------------------------------------------------- known values
def test_wilson_interval_known_values():
    p, lo, hi = wilson_interval(5, 10)
    assert (
        p == 0.5 and lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    )
    p, lo, hi = wilson_interval(0, 10)
    assert p == 0 and lo == 0 and hi == pytest.approx(0.2775, abs=1e-4)
    p, lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(1 - 0.2775, abs=1e-4) and hi == 1
    p, lo, hi = wilson_interval(0, 0)  # documented: no information → NaN and [0, 1]
    assert math.isnan(p) and (lo, hi) == (0.0, 1.0)
    p, lo, hi = wilson_interval([0, 5, 3], [0, 10, 10])  # vectorised, n = 0 inside
    assert np.isnan(p[0]) and lo[1] == pytest.approx(0.2366, abs=1e-4) and hi.shape == (3,)


def test_wilcoxon_against_scipy():
    """The signed-rank p equals scipy's (zero differences: p = 1; none: NaN)."""
    d = np.array([3.0, -1.0, 4.0, 1.0, 5.0, -2.0, 6.0, 2.0, 0.0, 7.0])
    assert wilcoxon_p(d) == stats.wilcoxon(d).pvalue
    assert wilcoxon_p(np.zeros(5)) == 1.0 and math.isnan(wilcoxon_p([]))


def test_logistic_regression_recovers_a_known_slope():
    rng = np.random.default_rng(0)
    x = rng.uniform(1, 200, 20_000)
    y = rng.random(len(x)) < 1 / (1 + np.exp(-(-1.0 + 0.015 * x)))
    fit = fit_logistic(x, y, groups=np.arange(len(x)) // 20)
    assert fit.converged
    se0, se1 = fit.se
    assert abs(fit.slope - 0.015) < 4 * se1 and abs(fit.intercept + 1.0) < 4 * se0
    from sklearn.linear_model import LogisticRegression

    sk = LogisticRegression(C=np.inf, tol=1e-10, max_iter=1000).fit(x[:, None], y)
    assert fit.slope == pytest.approx(sk.coef_[0, 0], rel=1e-3)
    assert fit.intercept == pytest.approx(sk.intercept_[0], rel=1e-3)
    # Fisher SE equals the closed form from the Hessian; the cluster SE is of the same size.
    assert fit.se_cluster[1] == pytest.approx(se1, rel=0.3)
    p, lo, hi = logistic_band(fit, np.array([10.0, 100.0, 190.0]))
    truth = 1 / (1 + np.exp(-(-1.0 + 0.015 * np.array([10.0, 100.0, 190.0]))))
    assert np.all(lo < p) and np.all(p < hi) and np.all((lo < truth) & (truth < hi))
    with pytest.raises(ValueError):
        fit_logistic(x, np.zeros(len(x)))


def test_ecdf_keeps_censored_episodes_and_moving_average():
    x, y, censored = ecdf([3.0, np.nan, 1.0, 2.0])
    assert list(x) == [1, 2, 3] and list(y) == [0.25, 0.5, 0.75] and censored == 1
    assert ecdf_quantile([3.0, np.nan, 1.0, 2.0], 0.5) == 2.0
    assert math.isnan(ecdf_quantile([np.nan, np.nan, 1.0], 0.5))
    assert np.allclose(moving_average([1, 2, 3, 4, np.nan, 6], 2), [1, 1.5, 2.5, 3.5, 4, 6])
