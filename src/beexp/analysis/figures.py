"""The figures of thesis §5 (and Fig. 2.1, 4.2) as matplotlib Figures, drawn from prepared data.

Each function returns a :class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot, no
global state); :func:`beexp.analysis.output.save_figure` writes it. matplotlib is imported
inside the functions.

| function | thesis |
| --- | --- |
| :func:`time_to_coverage_cdf` | Fig. 5.4a |
| :func:`time_to_coverage_violin` | Fig. 5.4b |
| :func:`alpha_composition_figure` | Fig. 5.5 |
| :func:`training_figure` | Fig. 5.2 (steps), Fig. 5.3 (return), Fig. 5.6 (ablation) |
| :func:`agreement_heatmap` | Fig. 4.2 |
| :func:`snapshot_figure` | Fig. 2.1 |
| :func:`performance_profile_figure` | (Agarwal et al. 2021's performance profiles) |
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from beexp.analysis.output import new_figure
from beexp.analysis.stats import ecdf, logistic_band
from beexp.sim.settings import COVERAGE_COLUMNS

ALPHA_COLOURS = {0.2: "#1f77b4", 5.0: "#ff7f0e"}  # the thesis' blue (careful) / orange (bold)


def method_colours(methods: list[str]) -> dict[str, tuple]:
    """A fixed colour per method (its position in the display order), shared by all figures."""
    from matplotlib import colormaps

    cmap = colormaps["tab20"]
    order = list(range(0, 20, 2)) + list(range(1, 20, 2))
    return {m: cmap(order[i % 20]) for i, m in enumerate(methods)}


def _threshold_title(column: str) -> str:
    return f"{column[1:]} % coverage"


def time_to_coverage_cdf(episodes: pd.DataFrame, methods: list[str]):
    """Fig. 5.4a: CDF of motion steps to 50/90/95/98 % coverage, one panel per threshold.

    The CDF counts every episode, so a method with censored episodes (never reaching the
    threshold) plateaus below 1; the legend gives each method's censored count and the panel
    title the total.
    """
    colours = method_colours(methods)
    figure = new_figure(11, 8)
    axes = figure.subplots(2, 2, sharey=True).ravel()
    for ax, column in zip(axes, COVERAGE_COLUMNS, strict=True):
        values = episodes[column].to_numpy(np.float64)
        reached_all = values[np.isfinite(values)]
        left = 0.9 * reached_all.min() if len(reached_all) else 0.0
        right = 1.03 * reached_all.max() if len(reached_all) else 1.0
        total_censored, total = 0, 0
        for method in methods:
            times = episodes.loc[episodes["method"] == method, column].to_numpy(np.float64)
            x, y, censored = ecdf(times)
            total_censored += censored
            total += len(times)
            label = method if censored == 0 else f"{method} ({censored} censored)"
            xs = np.concatenate([[left], x, [right]])
            ys = np.concatenate([[0.0], y, [y[-1] if len(y) else 0.0]])
            ax.step(xs, ys, where="post", color=colours[method], lw=1.4, label=label)
        ax.set_title(
            f"{_threshold_title(column)}: {total_censored} of {total} episodes censored",
            fontsize=10,
        )
        ax.set_xlim(left, right)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("motion steps")
        ax.grid(alpha=0.3)
        # A CDF leaves its upper-left corner empty: the legend goes there.
        ax.legend(fontsize=6.5, loc="upper left")
    for ax in axes[::2]:
        ax.set_ylabel("share of episodes reached")
    figure.suptitle("Time to normalised coverage (lower is better; censored = never reached)")
    return figure


def time_to_coverage_violin(episodes: pd.DataFrame, methods: list[str]):
    """Fig. 5.4b: violins of motion steps to each threshold per method.

    Censored episodes cannot be drawn and are excluded; each method's tick label gives their
    number in brackets, and a method with no episode reaching the threshold is marked.
    """
    colours = method_colours(methods)
    figure = new_figure(max(8, 0.75 * len(methods) * 2), 8.5)
    axes = figure.subplots(2, 2).ravel()
    for ax, column in zip(axes, COVERAGE_COLUMNS, strict=True):
        labels, excluded = [], 0
        for position, method in enumerate(methods):
            times = episodes.loc[episodes["method"] == method, column].to_numpy(np.float64)
            reached = times[np.isfinite(times)]
            censored = len(times) - len(reached)
            excluded += censored
            labels.append(f"{method} ({censored})")
            if len(reached) == 0:
                ax.text(
                    position,
                    0.5,
                    "all censored",
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    rotation=90,
                    fontsize=7,
                )
                continue
            if len(np.unique(reached)) == 1:
                ax.plot([position - 0.3, position + 0.3], [reached[0]] * 2, color=colours[method])
                continue
            parts = ax.violinplot(
                reached, positions=[position], widths=0.8, showmedians=True, showextrema=False
            )
            for body in parts["bodies"]:
                body.set_facecolor(colours[method])
                body.set_alpha(0.7)
            parts["cmedians"].set_color("black")
        ax.set_xticks(range(len(methods)), labels, rotation=45, ha="right", fontsize=7)
        ax.set_title(f"{_threshold_title(column)}: {excluded} censored excluded", fontsize=10)
        ax.set_ylabel("motion steps")
        ax.grid(axis="y", alpha=0.3)
    figure.suptitle("Time to coverage thresholds; censored episodes per method in brackets")
    return figure


def error_bars(point, lo, hi) -> np.ndarray:
    """Matplotlib ``yerr`` of intervals [lo, hi] around ``point``: (2, n), non-negative.

    (point − lo, hi − point), each clipped at 0: a point outside its interval (float rounding,
    or a share whose interval was computed from a rounded count) gets a one-sided bar instead
    of matplotlib's "yerr must not contain negative values". NaN entries stay NaN (no bar).
    """
    point, lo, hi = (np.asarray(v, np.float64) for v in (point, lo, hi))
    return np.clip(np.stack([point - lo, hi - point]), 0.0, None)


def alpha_composition_figure(
    method: str, composition: pd.DataFrame, target: float, fit=None, confidence: float = 0.95
):
    """Fig. 5.5: α share per motion-step bin, step-weighted (top) and episode-weighted (bottom).

    Stacked bars sum to 1, the target α at the bottom with its Wilson interval (error bars from
    :func:`error_bars`, so they are drawn around the bar they belong to and never negative);
    each bar is annotated with its sample size (decisions on top, episodes below). The top
    panel overlays the logistic fit of Pr(α = target | step) with its confidence band, unless
    the fit did not converge. A NaN share is drawn as an empty bar.
    """
    from matplotlib import colormaps

    alphas = sorted(composition["alpha"].unique(), key=lambda a: (not np.isclose(a, target), a))
    others = colormaps["tab10"]
    colours = {a: ALPHA_COLOURS.get(round(a, 6), others(i % 10)) for i, a in enumerate(alphas)}
    figure = new_figure(min(16, max(8, 0.4 * composition["bin"].nunique() + 4)), 7.5)
    axes = figure.subplots(2, 1, sharex=True)
    bins = np.sort(composition["bin"].unique())
    first = composition[composition["alpha"] == alphas[0]].set_index("bin").loc[bins]
    centres = (first["bin_lo"] + first["bin_hi"]).to_numpy() / 2.0
    width = 0.85 * (first["bin_hi"] - first["bin_lo"] + 1).to_numpy()
    for ax, kind, n_column in (
        (axes[0], "step", "n_decisions"),
        (axes[1], "episode", "n_episodes"),
    ):
        bottom = np.zeros(len(bins))
        for a in alphas:
            rows = composition[composition["alpha"] == a].set_index("bin").loc[bins]
            share = rows[f"share_{kind}"].to_numpy(np.float64)
            height = np.nan_to_num(share)
            ax.bar(centres, height, width, bottom=bottom, color=colours[a], label=f"α = {a:g}")
            if np.isclose(a, target):
                lo, hi = rows[f"lo_{kind}"].to_numpy(), rows[f"hi_{kind}"].to_numpy()
                ax.errorbar(
                    centres,
                    bottom + share,
                    yerr=error_bars(share, lo, hi),
                    fmt="none",
                    ecolor="black",
                    elinewidth=0.9,
                    capsize=2,
                )
            bottom += height
        for x, n in zip(centres, first[n_column].to_numpy(), strict=True):
            ax.text(x, 1.01, str(n), ha="center", va="bottom", fontsize=6, rotation=90)
        ax.set_ylim(0, 1.12)
        weighting = (
            "step-weighted (decisions pooled; Wilson CI, n = decisions)"
            if kind == "step"
            else "episode-weighted (mean of per-episode shares; Wilson CI, n = episodes)"
        )
        ax.set_title(f"{method}: {weighting}", fontsize=9)
        ax.set_ylabel("share")
    if fit is not None and fit.converged:
        x = np.linspace(first["bin_lo"].min(), first["bin_hi"].max(), 200)
        p, lo, hi = logistic_band(fit, x, confidence)
        axes[0].fill_between(x, lo, hi, color="black", alpha=0.15, lw=0)
        axes[0].plot(
            x,
            p,
            color="black",
            lw=1.5,
            label=f"logistic Pr(α = {target:g} | step), {round(100 * confidence)} % band",
        )
    axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[1].set_xlabel("motion step at which the decision is taken (bins; n on top)")
    return figure


def training_figure(
    curves: pd.DataFrame, ylabel: str, title: str, raw: bool = True, validation=None
):
    """Fig. 5.2/5.3/5.6: a training metric per episode, one smoothed curve per group.

    Args:
        curves: output of :func:`beexp.analysis.training.training_curves`.
        ylabel, title: axis label and title.
        raw: also draw the unsmoothed values, faintly.
        validation: output of :func:`beexp.analysis.training.validation_points`, drawn as
            dots joined by a thin line (the greedy policy on fixed episodes).
    """
    figure = new_figure(8, 4.5)
    ax = figure.subplots()
    groups = list(dict.fromkeys(curves["group"]))
    colours = method_colours(groups)
    for group in groups:
        rows = curves[curves["group"] == group]
        if raw:
            ax.plot(rows["episode"], rows["value"], color=colours[group], alpha=0.2, lw=0.6)
        ax.plot(rows["episode"], rows["smoothed"], color=colours[group], lw=1.8, label=group)
        if validation is not None and len(validation):
            points = validation[validation["group"] == group]
            if len(points):
                ax.plot(points["episode"], points["value"], "o-", color=colours[group], ms=3,
                        lw=0.8, mfc="white", label=f"{group}, greedy validation")  # fmt: skip
    ax.set_xlabel("training episode")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return figure


def performance_profile_figure(profiles: dict, reference: str, env: str):
    """Performance profiles over training seeds and episodes: for each method the share of
    its (run, episode) scores above τ, the score being the reference's steps over the
    method's on the same episode (a speed-up: above 1 is fewer steps), with a 95 % band.

    Args:
        profiles: name → (taus, profile, lo, hi), from
            :func:`beexp.analysis.aggregate.performance_profile` and
            :func:`~beexp.analysis.aggregate.performance_profile_interval`.
        reference: the method the scores are relative to.
        env: the env the episodes were played in (the title).
    """
    figure = new_figure(7, 4.5)
    ax = figure.subplots()
    colours = method_colours(list(profiles))
    for name, (taus, profile, lo, hi) in profiles.items():
        ax.fill_between(taus, lo, hi, color=colours[name], alpha=0.2, lw=0)
        ax.plot(taus, profile, color=colours[name], lw=1.6, label=name)
    ax.axvline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_xlabel(f"τ: speed-up over {reference} (its steps / the method's, same episode)")
    ax.set_ylabel("share of runs × episodes with speed-up > τ")
    ax.set_ylim(0, 1.02)
    ax.set_title(f"{env}: performance profiles (higher is better; bands: 95 % bootstrap)",
                 fontsize=10)  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return figure


def agreement_heatmap(matrix: pd.DataFrame, n_frames: int, scope: str):
    """Fig. 4.2: share of decision frames on which two α choose the same candidate, annotated."""
    figure = new_figure(6.2, 5.2)
    ax = figure.subplots()
    values = matrix.to_numpy(np.float64)
    image = ax.imshow(values, cmap="viridis", vmin=0.0, vmax=1.0)
    labels = [f"{a:g}" for a in matrix.columns]
    ax.set_xticks(range(len(labels)), labels)
    ax.set_yticks(range(len(labels)), labels)
    ax.set_xlabel("α")
    ax.set_ylabel("α")
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            if np.isfinite(values[i, j]):
                ax.text(
                    j,
                    i,
                    f"{values[i, j]:.2f}",
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="black" if values[i, j] > 0.6 else "white",
                )
    figure.colorbar(image, ax=ax, label="agreement")
    ax.set_title(f"Frontier choice agreement, {n_frames} decision frames\n({scope})", fontsize=10)
    return figure


def snapshot_figure(images: list, titles: list[str]):
    """Fig. 2.1: renders (ground truth | belief with frontiers | occupancy), one row per moment."""
    height, width = images[0].shape[:2]
    figure = new_figure(12, 12 * height / width * len(images) + 0.6 * len(images))
    axes = np.atleast_1d(figure.subplots(len(images), 1))
    for ax, image, title in zip(axes, images, titles, strict=True):
        ax.imshow(image, interpolation="nearest")
        ax.set_xticks(
            [width / 6, width / 2, 5 * width / 6],
            [
                "ground truth + robot",
                "belief + frontiers (cyan), path, goal",
                "occupancy probability",
            ],
            fontsize=8,
        )
        ax.set_yticks([])
        ax.set_title(title, fontsize=10)
    return figure
