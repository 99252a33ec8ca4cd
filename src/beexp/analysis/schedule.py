"""The risk schedule: α composition per step bin and its trend (thesis §5.3.1, Fig. 5.5).

A decision is placed at the motion step at which it was *taken*: a decision taken after s
motion steps (the previous decision's ``step``, 0 for the first) drives motion step s + 1
first, so it falls into the bin of step s + 1: bins 1–10, 11–20, … for ``bin_steps`` = 10.

Two shares per bin and α:

- **step-weighted** (the thesis' p_b(α)): all decisions of the bin pooled, k / n with a Wilson
  interval on the n decisions;
- **episode-weighted** (the variant the thesis proposes): the share within each episode that
  has decisions in the bin, averaged over those episodes, with a Wilson interval that takes
  the number of episodes as n (k = share × episodes; an effective-sample approximation).

The trend is a logistic regression of Pr(α = target | step), step = s + 1, fitted by maximum
likelihood (statsmodels ``Logit``, :func:`beexp.analysis.stats.fit_logistic`) with a band from
the inverse Fisher information (delta method); the coefficients also carry a cluster-robust
standard error by episode. A fit without a maximum-likelihood estimate (separation) has NaN
coefficients and prints as "—".
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from beexp.analysis.output import Table
from beexp.analysis.stats import LogisticFit, fit_logistic, wilson_interval

EPISODE_KEY = ["run_id", "episode"]


def multi_alpha_methods(decisions: pd.DataFrame, methods: list[str]) -> list[str]:
    """Methods whose decisions use more than one α (``model``, ``random_alpha``), in order."""
    counts = decisions.dropna(subset=["alpha"]).groupby("method")["alpha"].nunique()
    return [m for m in methods if counts.get(m, 0) > 1]


def taken_step(decisions: pd.DataFrame) -> pd.Series:
    """Motion steps done when each decision was taken: the previous decision's ``step``, or 0."""
    ordered = decisions.sort_values([*EPISODE_KEY, "decision"])
    previous = ordered.groupby(EPISODE_KEY, sort=False)["step"].shift(1, fill_value=0)
    return previous.reindex(decisions.index)


def bin_label(index: int, bin_steps: int) -> str:
    return f"{index * bin_steps + 1}–{(index + 1) * bin_steps}"


def alpha_composition(
    decisions: pd.DataFrame, bin_steps: int = 10, confidence: float = 0.95
) -> pd.DataFrame:
    """Share of each α per step bin, step- and episode-weighted, with Wilson intervals (Fig. 5.5).

    Args:
        decisions: the decisions of one method (columns run_id, episode, decision, step, alpha).
        bin_steps: motion steps per bin.
        confidence: level of the Wilson intervals.

    Returns:
        One row per (bin, α): bin (0-based), bin_lo, bin_hi (motion steps, inclusive), label,
        alpha, n_decisions and n_episodes of the bin, count (decisions with this α),
        share_step, lo_step, hi_step, share_episode, lo_episode, hi_episode. Every bin lists
        every α of the method (share 0 where unused).
    """
    frame = decisions.dropna(subset=["alpha"]).copy()
    frame["bin"] = (taken_step(frame).to_numpy() // bin_steps).astype(np.int64)
    alphas = np.sort(frame["alpha"].unique())
    counts = (
        frame.groupby(["bin", "alpha"])
        .size()
        .unstack("alpha", fill_value=0)
        .reindex(columns=alphas, fill_value=0)
    )
    n_decisions = counts.sum(axis=1)
    per_episode = (
        frame.groupby([*EPISODE_KEY, "bin", "alpha"])
        .size()
        .unstack("alpha", fill_value=0)
        .reindex(columns=alphas, fill_value=0)
    )
    shares = per_episode.div(per_episode.sum(axis=1), axis=0)
    episode_share = shares.groupby(level="bin").mean()
    n_episodes = shares.groupby(level="bin").size()
    rows = []
    for b in counts.index:
        for a in alphas:
            k, n = int(counts.at[b, a]), int(n_decisions[b])
            p_s, lo_s, hi_s = wilson_interval(k, n, confidence)
            share_e, n_e = float(episode_share.at[b, a]), int(n_episodes[b])
            _, lo_e, hi_e = wilson_interval(share_e * n_e, n_e, confidence)
            rows.append(
                {
                    "bin": int(b),
                    "bin_lo": int(b) * bin_steps + 1,
                    "bin_hi": (int(b) + 1) * bin_steps,
                    "label": bin_label(int(b), bin_steps),
                    "alpha": float(a),
                    "n_decisions": n,
                    "n_episodes": n_e,
                    "count": k,
                    "share_step": float(p_s),
                    "lo_step": float(lo_s),
                    "hi_step": float(hi_s),
                    "share_episode": share_e,
                    "lo_episode": float(lo_e),
                    "hi_episode": float(hi_e),
                }
            )
    return pd.DataFrame(rows)


def target_alpha(decisions: pd.DataFrame, target: float | None) -> float:
    """The α whose probability is modelled: ``target`` if given, else the method's largest α."""
    alphas = decisions["alpha"].dropna().unique()
    if target is None:
        return float(np.max(alphas))
    return float(target)


def alpha_trend(decisions: pd.DataFrame, target: float) -> LogisticFit:
    """Logistic regression of Pr(α = target | step), step = s + 1 for a decision taken after s.

    Raises:
        ValueError: the method never or always uses ``target`` (nothing to fit).
    """
    frame = decisions.dropna(subset=["alpha"])
    x = taken_step(frame).to_numpy(np.float64) + 1.0
    y = np.isclose(frame["alpha"].to_numpy(np.float64), target)
    groups = frame["run_id"].astype(str) + "/" + frame["episode"].astype(str)
    return fit_logistic(x, y, groups=groups.to_numpy())


def trend_row(method: str, target: float, fit: LogisticFit, confidence: float = 0.95) -> dict:
    """One CSV row of the fitted coefficients: estimates, Fisher and cluster-robust SEs, CI, p."""
    from scipy import stats

    z = float(stats.norm.ppf(0.5 + confidence / 2))
    se_b0, se_b1 = fit.se
    rse_b0, rse_b1 = fit.se_cluster
    wald = fit.slope / se_b1 if se_b1 > 0 else math.nan
    wald_cluster = fit.slope / rse_b1 if rse_b1 > 0 else math.nan

    def p_of(statistic: float) -> float:
        return float(2 * stats.norm.sf(abs(statistic))) if np.isfinite(statistic) else math.nan

    return {
        "method": method,
        "target_alpha": target,
        "n_decisions": fit.n,
        "n_episodes": fit.n_groups,
        "intercept": fit.intercept,
        "intercept_se": se_b0,
        "slope_per_step": fit.slope,
        "slope_se": se_b1,
        "slope_lo": fit.slope - z * se_b1,
        "slope_hi": fit.slope + z * se_b1,
        "slope_p": p_of(wald),
        "intercept_se_cluster": rse_b0,
        "slope_se_cluster": rse_b1,
        "slope_lo_cluster": fit.slope - z * rse_b1,
        "slope_hi_cluster": fit.slope + z * rse_b1,
        "slope_p_cluster": p_of(wald_cluster),
        "converged": fit.converged,
        "log_likelihood": fit.log_likelihood,
    }


def composition_table(method: str, composition: pd.DataFrame, target: float) -> Table:
    """Fig. 5.5 as numbers: per bin the share of α = target, both weightings, with intervals."""
    rows = composition[np.isclose(composition["alpha"], target)].sort_values("bin")
    text = pd.DataFrame(index=pd.Index(rows["label"].to_numpy(), name="steps"))
    text["decisions"] = rows["n_decisions"].astype(str).to_numpy()
    text["episodes"] = rows["n_episodes"].astype(str).to_numpy()
    text[f"α={target:g} step-weighted [CI]"] = [
        f"{p:.2f} [{lo:.2f}, {hi:.2f}]"
        for p, lo, hi in zip(rows["share_step"], rows["lo_step"], rows["hi_step"], strict=True)
    ]
    text[f"α={target:g} episode-weighted [CI]"] = [
        f"{p:.2f} [{lo:.2f}, {hi:.2f}]"
        for p, lo, hi in zip(
            rows["share_episode"], rows["lo_episode"], rows["hi_episode"], strict=True
        )
    ]
    data = composition.copy()
    data.insert(0, "method", method)
    return Table(
        name=f"alpha_composition_{method}",
        caption=(
            f"{method}: share of α = {target:g} per motion-step bin (thesis Fig. 5.5), pooled over "
            "decisions (step-weighted) and averaged over episodes (episode-weighted); Wilson 95 % "
            "intervals with n = decisions and n = episodes."
        ),
        data=data,
        text=text,
    )


def _fixed(value: float) -> str:
    return f"{value:.3f}" if np.isfinite(value) else "—"


def trend_table(rows: list[dict]) -> Table:
    """The fitted logistic coefficients of every multi-α method ("—" where the fit failed)."""
    data = pd.DataFrame(rows)
    text = pd.DataFrame(index=pd.Index(data["method"], name="method"))
    text["α"] = [f"{a:g}" for a in data["target_alpha"]]
    text["decisions"] = data["n_decisions"].astype(str).to_numpy()
    text["intercept"] = [_fixed(v) for v in data["intercept"]]
    text["slope per 100 steps [95 % CI]"] = [
        f"{_fixed(100 * b)} [{_fixed(100 * lo)}, {_fixed(100 * hi)}]"
        for b, lo, hi in zip(
            data["slope_per_step"], data["slope_lo_cluster"], data["slope_hi_cluster"], strict=True
        )
    ]
    text["p"] = [f"{p:.3g}" if np.isfinite(p) else "—" for p in data["slope_p_cluster"]]
    text["cluster SE ×100"] = [_fixed(100 * v) for v in data["slope_se_cluster"]]
    text["Fisher SE ×100"] = [_fixed(100 * v) for v in data["slope_se"]]
    text["p (decisions independent)"] = [
        f"{p:.3g}" if np.isfinite(p) else "—" for p in data["slope_p"]
    ]
    return Table(
        name="alpha_trend",
        caption=(
            "Logistic regression logit Pr(α = target | step) = intercept + slope · step (§5.3.1); "
            "Wald CI and p from the cluster-robust covariance by episode (an episode's "
            "decisions are not independent); the Fisher SE and its p, which treat every "
            "decision as independent, beside them."
        ),
        data=data,
        text=text,
    )
