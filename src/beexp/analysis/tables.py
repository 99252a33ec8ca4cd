"""Episode-level tables: the method comparison of thesis Table 5.1 and its paired tests.

| function | reproduces |
| --- | --- |
| :func:`comparison_table` | Table 5.1: mean ± sd per method, best per column marked |
| :func:`choose_reference` | the method the others are compared against (§5.3) |
| :func:`paired_comparison` | §5.3's "2.0 fewer steps than alpha_0.5": paired Δ, BCa CI, p |
| :func:`time_to_coverage_table` | the medians quoted with Fig. 5.4 (censored episodes counted) |

Standard deviations are sample standard deviations (ddof = 1,
:func:`beexp.formatting.sample_sd`), printed to the decimals of their mean
(:func:`beexp.formatting.mean_sd`).
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pandas as pd

from beexp.analysis.data import method_base, resolve_method
from beexp.analysis.output import DOWN, UP, Table
from beexp.analysis.stats import bca_mean_ci, ecdf_quantile, wilcoxon_p, wilson_interval
from beexp.errors import BeexpError
from beexp.formatting import mean_sd, sample_sd, significant
from beexp.sim.settings import COVERAGE_COLUMNS

# (column, title, best is max?) of Table 5.1, plus final coverage.
METRICS = (
    ("return", "Return", True),
    ("steps", "Steps", False),
    ("n_decisions", "DecSteps", False),
    ("path_m", "Path m", False),
    ("ent_per_step", "Ent/Step", True),
    ("return_per_decision", "Return/Dec", True),
    ("final_coverage", "Coverage %", True),
)


def comparison_summary(episodes: pd.DataFrame, methods: list[str], confidence: float = 0.95):
    """Per-method numbers of Table 5.1 (one row per method, in ``methods`` order).

    Columns: method, n, ``<metric>_mean`` and ``<metric>_sd`` for each of :data:`METRICS`
    (NaN values, e.g. Return/Dec of an episode without decisions, are skipped), and
    success_rate with its Wilson interval success_lo, success_hi (outcome == "success").
    """
    rows = []
    for method in methods:
        group = episodes[episodes["method"] == method]
        row = {"method": method, "n": len(group)}
        for column, _, _ in METRICS:
            values = group[column].astype(np.float64)
            row[f"{column}_mean"] = float(values.mean())
            row[f"{column}_sd"] = sample_sd(values)
        successes = int((group["outcome"] == "success").sum())
        p, lo, hi = wilson_interval(successes, len(group), confidence)
        row.update(success_rate=float(p), success_lo=float(lo), success_hi=float(hi))
        rows.append(row)
    return pd.DataFrame(rows)


def _shown(values: np.ndarray, digits: int | None) -> np.ndarray:
    if digits is None:
        return values
    return np.array([float(significant(v, digits)) if np.isfinite(v) else np.nan for v in values])


def best_mask(summary: pd.DataFrame, digits: int | None = 4) -> pd.DataFrame:
    """Which method is best in each column: max or min per :data:`METRICS`, success max.

    Means are compared as shown (``digits`` significant digits; None: exact), so methods that
    tie in the table are all marked.

    Returns:
        bool frame indexed by method, one column per metric plus ``success``.
    """
    mask = pd.DataFrame(index=summary["method"])
    for column, _, maximise in (*METRICS, ("success", "", True)):
        values = summary[f"{column}_mean" if column != "success" else "success_rate"].to_numpy()
        if column == "final_coverage":
            values = values * 100.0
        values = values.astype(np.float64)
        if column == "success":  # shown as a percentage with one decimal
            values = values if digits is None else np.round(100.0 * values, 1)
        else:
            values = _shown(values, digits)
        finite = np.isfinite(values)
        if not finite.any():
            mask[column] = False
            continue
        best = np.nanmax(values) if maximise else np.nanmin(values)
        mask[column] = finite & np.isclose(values, best, rtol=1e-12, atol=0.0)
    return mask


def comparison_table(episodes: pd.DataFrame, methods: list[str], confidence: float = 0.95) -> Table:
    """Thesis Table 5.1: mean ± sd per method, the best per column in bold with ↑ (max) / ↓ (min).

    Coverage is shown in percent; Success is the share of episodes with outcome "success"
    (the CSV holds its Wilson interval too).
    """
    summary = comparison_summary(episodes, methods, confidence)
    mask = best_mask(summary)
    text = pd.DataFrame(index=pd.Index(summary["method"], name="method"))
    text["n"] = summary["n"].astype(str).to_numpy()
    marks = {}
    bold = pd.DataFrame(False, index=text.index, columns=["n"])
    for column, title, maximise in METRICS:
        scale = 100.0 if column == "final_coverage" else 1.0
        means = summary[f"{column}_mean"].to_numpy() * scale
        sds = summary[f"{column}_sd"].to_numpy() * scale
        text[title] = [mean_sd(m, s) for m, s in zip(means, sds, strict=True)]
        bold[title] = mask[column].to_numpy()
        marks[title] = UP if maximise else DOWN
    text["Success %"] = [
        f"{100 * p:.1f}" if np.isfinite(p) else "—" for p in summary["success_rate"]
    ]
    bold["Success %"] = mask["success"].to_numpy()
    marks["Success %"] = UP
    return Table(
        name="comparison",
        caption=(
            "Method comparison (thesis Table 5.1): mean ± sd over episodes; bold ↑ = max, "
            "bold ↓ = min per column."
        ),
        data=summary,
        text=text,
        bold=bold,
        marks=marks,
    )


def choose_reference(episodes: pd.DataFrame, methods: list[str], reference: str | None):
    """The reference method of the paired comparisons and why it was chosen.

    Default: the first ``model@…`` policy when present, else the fixed-α method ``alpha_*``
    with the lowest mean steps, else the method with the lowest mean steps.

    Returns:
        (name, reason) or (None, reason) when fewer than two methods are analysed.

    Raises:
        BeexpError: an explicit ``reference`` that is not among the analysed methods.
    """
    if reference is not None:
        found = resolve_method(reference, methods)
        if found is None:
            raise BeexpError(
                f"reference={reference}: not among the analysed methods ({', '.join(methods)})"
            )
        return found, "given with reference="
    if len(methods) < 2:
        return None, "only one method in the store: no paired comparison"
    learned = [m for m in methods if method_base(m) == "model"]
    if learned:
        return learned[0], "the learned policy (default)"
    mean_steps = episodes.groupby("method")["steps"].mean()
    alphas = [m for m in methods if m.startswith("alpha_")]
    pool = alphas or methods
    best = min(pool, key=lambda m: (mean_steps[m], m))
    kind = "fixed-α method" if alphas else "method"
    return best, f"no `model` in the store: the {kind} with the lowest mean steps"


def paired_frame(episodes: pd.DataFrame, method: str, reference: str, metric: str) -> pd.DataFrame:
    """Episodes of ``method`` and ``reference`` joined on the episode index (same map/start).

    Columns: episode, value, value_ref, difference (method − reference), same_start (the two
    episodes have the same reset seed and start cell, i.e. the pairing is valid).
    """
    keys = ["episode", "seed", "start_row", "start_col"]
    keys = [k for k in keys if k in episodes]
    left = episodes.loc[episodes["method"] == method, keys + [metric]]
    right = episodes.loc[episodes["method"] == reference, keys + [metric]]
    joined = left.merge(right, on="episode", suffixes=("", "_ref")).sort_values("episode")
    same = np.ones(len(joined), bool)
    for key in keys[1:]:
        same &= joined[key].to_numpy() == joined[f"{key}_ref"].to_numpy()
    return pd.DataFrame(
        {
            "episode": joined["episode"].to_numpy(),
            "value": joined[metric].to_numpy(np.float64),
            "value_ref": joined[f"{metric}_ref"].to_numpy(np.float64),
            "difference": (joined[metric] - joined[f"{metric}_ref"]).to_numpy(np.float64),
            "same_start": same,
        }
    )


def paired_comparison(
    episodes: pd.DataFrame,
    methods: list[str],
    reference: str,
    metrics=("steps",),
    n_resamples: int = 10_000,
    confidence: float = 0.95,
    seed: int = 0,
) -> Table:
    """Each method against ``reference`` on the same episodes (§5.3, Table 5.1 discussion).

    For each method and metric: the number of pairs, the mean difference (method − reference)
    with a BCa bootstrap interval (:func:`beexp.analysis.stats.bca_mean_ci`: ``n_resamples``
    resamples of the pairs from a generator seeded by (seed, crc32(method), crc32(metric)), so
    adding a method leaves the others' intervals unchanged), the difference relative to the
    reference mean, and the two-sided Wilcoxon signed-rank p-value (:func:`scipy.stats.wilcoxon`).
    Pairs with a non-finite value are dropped; ``mismatched`` counts pairs whose reset seed or
    start cell differ (the pairing is then not on the same map and start).
    """
    rows = []
    for metric in metrics:
        for method in methods:
            if method == reference:
                continue
            pairs = paired_frame(episodes, method, reference, metric)
            pairs = pairs[np.isfinite(pairs["difference"])]
            d = pairs["difference"].to_numpy()
            rng = np.random.default_rng(
                [int(seed), zlib.crc32(method.encode()), zlib.crc32(metric.encode())]
            )
            lo, hi = bca_mean_ci(d, rng, n_resamples, confidence)
            mean_ref = float(pairs["value_ref"].mean()) if len(pairs) else math.nan
            mean_d = float(d.mean()) if len(d) else math.nan
            rows.append(
                {
                    "method": method,
                    "reference": reference,
                    "metric": metric,
                    "n_pairs": len(d),
                    "mean_difference": mean_d,
                    "ci_lo": lo,
                    "ci_hi": hi,
                    "relative_pct": 100 * mean_d / mean_ref if mean_ref else math.nan,
                    "wilcoxon_p": wilcoxon_p(d),
                    "mismatched": int((~pairs["same_start"]).sum()),
                }
            )
    data = pd.DataFrame(rows)
    level = round(100 * confidence)
    text = pd.DataFrame(index=pd.Index(data["method"] if len(data) else [], name="method"))
    if len(data):
        text["metric"] = data["metric"].to_numpy()
        text["pairs"] = data["n_pairs"].astype(str).to_numpy()
        text["mean Δ"] = [significant(v, 3) for v in data["mean_difference"]]
        text[f"{level} % CI"] = [
            f"[{significant(a, 3)}, {significant(b, 3)}]"
            for a, b in zip(data["ci_lo"], data["ci_hi"], strict=True)
        ]
        text["Δ %"] = [f"{v:+.2f}" if np.isfinite(v) else "—" for v in data["relative_pct"]]
        text["Wilcoxon p"] = [_p_value(p) for p in data["wilcoxon_p"]]
    return Table(
        name="paired",
        caption=(
            f"Paired differences against {reference} (method − reference, same episode index = "
            f"same map and start): mean, {level} % BCa bootstrap CI ({n_resamples} resamples), "
            "relative to the reference mean, Wilcoxon signed-rank p."
        ),
        data=data,
        text=text,
    )


def _p_value(p: float) -> str:
    if not np.isfinite(p):
        return "—"
    return f"{p:.3g}" if p >= 1e-4 else f"{p:.1e}"


def time_to_coverage_table(episodes: pd.DataFrame, methods: list[str]) -> Table:
    """Median time to each coverage threshold (Fig. 5.4) with the censored count per method.

    The median is that of the censored CDF (Fig. 5.4a): censored episodes count as later than
    any observed time, so the median is "—" when more than half the episodes never reach it.
    """
    rows = []
    for method in methods:
        group = episodes[episodes["method"] == method]
        row = {"method": method, "n": len(group)}
        for column in COVERAGE_COLUMNS:
            times = group[column].to_numpy(np.float64)
            row[f"{column}_median"] = ecdf_quantile(times, 0.5)
            row[f"{column}_censored"] = int(np.count_nonzero(~np.isfinite(times)))
            reached = times[np.isfinite(times)]
            row[f"{column}_mean_reached"] = float(reached.mean()) if len(reached) else math.nan
        rows.append(row)
    data = pd.DataFrame(rows)
    text = pd.DataFrame(index=pd.Index(data["method"], name="method"))
    text["n"] = data["n"].astype(str).to_numpy()
    for column in COVERAGE_COLUMNS:
        text[f"{column} median (censored)"] = [
            f"{m:.0f} ({c})" if np.isfinite(m) else f"— ({c})"
            for m, c in zip(data[f"{column}_median"], data[f"{column}_censored"], strict=True)
        ]
    return Table(
        name="time_to_coverage",
        caption=(
            "Motion steps to 50/90/95/98 % normalised coverage: median of the CDF of Fig. 5.4a "
            "(censored episodes count as never), number of censored episodes in brackets."
        ),
        data=data,
        text=text,
    )


BOUND_PREFIX = "clairvoyant["  # the head-room bound's labels (beexp.experiment.headroom)


def load_bounds(folder) -> pd.DataFrame:
    """The head-room bound's episodes in ``folder`` (``*.parquet`` of
    :class:`beexp.experiment.headroom.BoundEpisode` rows, e.g. ``results/headroom``), only the
    clairvoyant rows (the files also hold their reference methods' episodes).

    Raises:
        BeexpError: the folder holds no such file.
    """
    from pathlib import Path

    files = sorted(Path(folder).glob("*.parquet")) if Path(folder).is_dir() else []
    if not files:
        raise BeexpError(
            f"bounds={folder}: no head-room bound episodes (*.parquet of "
            "`python -m beexp.analysis.headroom`) in that folder"
        )
    rows = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    return rows[rows["label"].str.startswith(BOUND_PREFIX)].reset_index(drop=True)


def paired_bound_rows(bounds: pd.DataFrame, episodes: pd.DataFrame) -> pd.DataFrame:
    """``bounds`` as episode rows of the store's schema (``method`` the bound's label): each
    bound episode takes the episode index and start of the store's episode of the same env and
    reset seed (the bound resets episode i with ``beexp eval``'s seed of episode i), and those
    without one are left out."""
    index = episodes[["env", "seed", "episode", "start_row", "start_col"]]
    rows = bounds.rename(columns={"label": "method"})[["method", "env", "seed", "steps",
                                                       "t95", "outcome"]]  # fmt: skip
    return rows.merge(index.drop_duplicates(["env", "seed"]), on=["env", "seed"])


def bound_table(
    bounds: pd.DataFrame,
    episodes: pd.DataFrame,
    reference: str,
    n_resamples: int = 10_000,
    confidence: float = 0.95,
    seed: int = 0,
) -> Table:
    """The clairvoyant head-room bound beside the store's methods: for each bound label, its
    episodes that pair with the store's, their mean steps ± sd, mean t95 and success, and the
    paired steps difference against ``reference`` (as :func:`paired_comparison`). An upper
    bound with foresight of the true map, not a method (docs/headroom.md)."""
    rows = paired_bound_rows(bounds, episodes)
    labels = sorted(rows["method"].unique())
    paired = paired_comparison(
        pd.concat([episodes[episodes["method"] == reference], rows], ignore_index=True),
        labels,
        reference,
        ("steps",),
        n_resamples,
        confidence,
        seed,
    ).data
    data = (
        rows.assign(success=rows["outcome"] == "success")
        .groupby("method")  # sorted: the order of ``labels``
        .agg(
            n=("steps", "size"),
            steps_mean=("steps", "mean"),
            steps_sd=("steps", sample_sd),
            t95_mean=("t95", "mean"),
            success_rate=("success", "mean"),
        )
        .rename_axis("bound")
        .reset_index()
    )
    if len(data):
        data = data.merge(
            paired[["method", "mean_difference", "ci_lo", "ci_hi", "relative_pct"]].rename(
                columns={"method": "bound"}
            ),
            on="bound",
        )
    level = round(100 * confidence)
    text = pd.DataFrame(index=pd.Index(data["bound"] if len(data) else [], name="bound"))
    if len(data):
        text["n"] = data["n"].astype(str).to_numpy()
        text["Steps"] = [mean_sd(m, s) for m, s in zip(data["steps_mean"], data["steps_sd"],
                                                       strict=True)]  # fmt: skip
        text["t95"] = [significant(v, 4) for v in data["t95_mean"]]
        text["Success %"] = [f"{100 * p:.1f}" for p in data["success_rate"]]
        text[f"Δ steps vs {reference}"] = [significant(v, 3) for v in data["mean_difference"]]
        text[f"{level} % CI"] = [
            f"[{significant(a, 3)}, {significant(b, 3)}]"
            for a, b in zip(data["ci_lo"], data["ci_hi"], strict=True)
        ]
        text["Δ %"] = [f"{v:+.2f}" for v in data["relative_pct"]]
    return Table(
        name="bound",
        caption=(
            "Clairvoyant head-room bound (an upper bound with foresight of the true map, not a "
            f"method; docs/headroom.md): its episodes that pair with the store's, against "
            f"{reference} (BCa {level} % CI)."
        ),
        data=data,
        text=text,
    )
