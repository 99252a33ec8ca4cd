"""Our heuristic sweep beside thesis Table 5.1: the numbers of docs/calibration.md and
docs/results-heuristics.md, printed as Markdown from the result store.

    python scripts/thesis_report.py --store runs --env default office_furnished \
        --plot docs/figures/step_fit.png

For each env choice (the ``env`` column of the runs table) it prints the shape statistics the
simulator is calibrated on (metres per step against decisions per step, entropy removed per
episode, decisions per episode, the least-squares reward weights of Eq. 4.1), Table 5.1 with
our numbers beside the thesis' and their ratio, paired comparisons against alpha_0.2, and
whether each ordering the thesis reports holds here.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pandas as pd

from beexp.analysis.data import method_base
from beexp.analysis.output import to_markdown
from beexp.analysis.tables import paired_comparison, time_to_coverage_table
from beexp.analysis.thesis import T98_MEDIAN, entropy_budget, reward_fit, step_fit, table_5_1
from beexp.experiment.store import Store

COLUMNS = ("return", "steps", "n_decisions", "path_m", "ent_per_step", "return_per_decision")
# (claim, smaller-steps method, larger-steps method) for each ordering the thesis reports.
ORDERINGS = [
    ("alpha_0.2 < alpha_1.0 in steps", "alpha_0.2", "alpha_1.0"),
    ("alpha_1.0 < alpha_5.0 in steps", "alpha_1.0", "alpha_5.0"),
    ("alpha_5.0 < nearest_frontier in steps", "alpha_5.0", "nearest_frontier"),
    *[
        (f"{a} < random_frontier in steps", a, "random_frontier")
        for a in ("alpha_0.2", "alpha_0.5", "alpha_0.8", "alpha_1.0", "alpha_2.0", "alpha_3.0")
    ],
    ("alpha_5.0 < random_frontier in steps", "alpha_5.0", "random_frontier"),
]


def load(store_root: str, env: str, exclude=()) -> pd.DataFrame:
    store = Store(store_root)
    runs = store.load("runs")
    runs = runs[(runs["kind"] == "eval") & (runs["env"] == env) & ~runs["run_id"].isin(exclude)]
    episodes = store.load("episodes")
    episodes = episodes[episodes["run_id"].isin(runs["run_id"])].copy()
    # one policy per method config (model@<run> → model): the report compares with the thesis
    labels = episodes.groupby(episodes["method"].map(method_base))["method"].unique()
    several = {base: list(v) for base, v in labels.items() if len(v) > 1}
    if several:
        sys.exit(f"{env}: several policies of one method {several}: pass --exclude RUN_ID")
    episodes["method"] = episodes["method"].map(method_base)
    return episodes


def fmt(value: float, digits: int = 1) -> str:
    return "—" if not np.isfinite(value) else f"{value:,.{digits}f}"


def table(ours: pd.DataFrame, thesis: pd.DataFrame) -> str:
    lines = [
        "| method | n | success % | Return | Steps | DecSteps | Path m | Ent/Step | Return/Dec |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    present = set(ours["method"])
    order = [m for m in thesis.index if m in present] + sorted(present - set(thesis.index))
    for method in order:
        group = ours[ours["method"] == method]
        cells = []
        for column in COLUMNS:
            mean, sd = group[column].mean(), group[column].std()
            text = f"{fmt(mean, 2)} ± {fmt(sd, 2)}"
            if method in thesis.index:
                ref = thesis.loc[method, column]
                text += f" <br>thesis {fmt(ref, 2)} (×{mean / ref:.2f})"
            cells.append(text)
        success = 100 * (group["outcome"] == "success").mean()
        lines.append(f"| {method} | {len(group)} | {success:.1f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def shape(ours: pd.DataFrame) -> str:
    by = ours.groupby("method")
    means = by[["path_m", "steps", "n_decisions"]].mean()
    a, b = step_fit(means["path_m"], means["steps"], means["n_decisions"])
    ea, eb = step_fit(ours["path_m"], ours["steps"], ours["n_decisions"])
    budget = by.apply(lambda g: entropy_budget(g["ent_per_step"], g["steps"]).mean())
    be = [m for m in means.index if m.startswith("alpha_") or m in ("shannon", "renyi")]
    dec = means.loc[be, "n_decisions"]
    return "\n".join(
        [
            f"- step fit over method means: metres/step = {a:.3f} {b:+.3f} · decisions/step "
            f"(over episodes: {ea:.3f} {eb:+.3f}); thesis 0.582 − 0.296",
            f"- entropy removed per episode: {budget.min():,.0f}–{budget.max():,.0f} nats "
            f"(thesis 6,639–6,688)",
            f"- decisions per episode, BE/Shannon/Rényi methods: {dec.min():.2f}–{dec.max():.2f} "
            f"(thesis 25.05–33.69)",
        ]
    )


def coverage_gain(ours: pd.DataFrame, coverage_weight: float, step_penalty: float, failure: float):
    """Δcoverage per method, recovered from Eq. 4.1: (return + λ_L·steps + failure) / λ_C."""
    penalty = failure * (ours["outcome"] == "incomplete")
    gain = (ours["return"] + step_penalty * ours["steps"] + penalty) / coverage_weight
    return gain.groupby(ours["method"]).mean()


def orderings(ours: pd.DataFrame) -> str:
    mean = ours.groupby("method")["steps"].mean()
    lines = ["| thesis ordering | here | holds |", "| --- | --- | --- |"]
    for claim, low, high in ORDERINGS:
        if low in mean and high in mean:
            lines.append(
                f"| {claim} | {mean[low]:.1f} vs {mean[high]:.1f} | "
                f"{'yes' if mean[low] < mean[high] else '**no**'} |"
            )
    return "\n".join(lines)


def model_section(ours: pd.DataFrame) -> str:
    """The model against the best fixed α and random α; time to 98 % beside the thesis'."""
    mean = ours.groupby("method")["steps"].mean()
    alphas = [m for m in mean.index if m.startswith("alpha_")]
    best = min(alphas, key=lambda m: mean[m])
    rivals = [best, "random_alpha"]
    paired = paired_comparison(ours, ["model", *rivals], "model", ("steps", "path_m", "return"))
    order = dict.fromkeys(["model", *table_5_1().index])
    t98 = time_to_coverage_table(ours, [m for m in order if m in mean])
    medians = t98.data.set_index("method")["t98_median"]
    lines = [
        f"best fixed α by mean steps: {best} ({mean[best]:.1f}); model {mean['model']:.1f}",
        "",
        "Paired, rival − model on the same episodes (positive: the model is better in steps "
        "and path, worse in return):",
        "",
        to_markdown(paired),
        "",
        "| method | median steps to 98 % | thesis |",
        "| --- | ---: | ---: |",
    ]
    for method, value in medians.items():
        thesis = f"~{T98_MEDIAN[method]:.0f}" if method in T98_MEDIAN else "—"
        lines.append(f"| {method} | {value:.0f} | {thesis} |")
    return "\n".join(lines)


def plot(frames: dict[str, pd.DataFrame], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    thesis = table_5_1()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    x = np.linspace(0.08, 0.26, 2)
    ax.scatter(thesis.n_decisions / thesis.steps, thesis.path_m / thesis.steps, label="thesis")
    ax.plot(x, 0.582 - 0.296 * x, "C0--", lw=1)
    for k, (env, ours) in enumerate(frames.items(), start=1):
        m = ours.groupby("method")[["path_m", "steps", "n_decisions"]].mean()
        a, b = step_fit(m.path_m, m.steps, m.n_decisions)
        ax.scatter(m.n_decisions / m.steps, m.path_m / m.steps, marker="s", label=env)
        ax.plot(x, a + b * x, f"C{k}--", lw=1)
    ax.set_xlabel("decisions per motion step")
    ax.set_ylabel("metres per motion step")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", default="runs")
    parser.add_argument("--env", nargs="+", default=["default"])
    parser.add_argument("--coverage-weight", type=float, default=2150.0)
    parser.add_argument("--step-penalty", type=float, default=10.0)
    parser.add_argument("--failure-penalty", type=float, default=50.0)
    parser.add_argument("--plot")
    parser.add_argument("--exclude", nargs="*", default=[], help="eval run ids to leave out")
    args = parser.parse_args()
    thesis = table_5_1()
    frames = {env: load(args.store, env, args.exclude) for env in args.env}
    for env, ours in frames.items():
        print(f"\n## env={env}\n\n### Shape\n\n{shape(ours)}")
        gain = coverage_gain(ours, args.coverage_weight, args.step_penalty, args.failure_penalty)
        rows = [m for m in thesis.index if m in gain.index]
        lam_c, lam_l, rms = reward_fit(
            thesis.loc[rows, "return"], gain[rows], thesis.loc[rows, "steps"]
        )
        print(
            f"- reward fit, thesis Return ~ λ_C·Δcoverage(ours) − λ_L·Steps(thesis), "
            f"{len(rows)} rows: λ_C = {lam_c:.0f}, λ_L = {lam_l:.2f}, rms {rms:.1f}; "
            f"Δcoverage {gain.min():.4f}–{gain.max():.4f}"
        )
        print(f"\n### Table 5.1\n\n{table(ours, thesis)}")
        methods = [m for m in thesis.index if m in set(ours["method"])]
        methods += sorted(set(ours["method"]) - set(methods))
        paired = paired_comparison(ours, methods, "alpha_0.2", metrics=("steps", "path_m"))
        print("\n### Paired against alpha_0.2\n")
        print(to_markdown(paired))
        print(f"\n### Orderings\n\n{orderings(ours)}")
        if "model" in set(ours["method"]):
            print(f"\n### The learned policy\n\n{model_section(ours)}")
    if args.plot:
        plot(frames, args.plot)


if __name__ == "__main__":
    main()
