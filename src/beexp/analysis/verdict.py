"""A learned method's verdict over its training seeds: per seed and pooled, against baselines,
with the aggregate statistics of :mod:`beexp.analysis.aggregate` (docs/frontier-policy.md).

The evaluations of one learned configuration trained with several seeds are stored under one
label each (``<method>@<training run>``); here they are one group, ``<method>[N seeds]``. Per
env (the store's ``env`` column) and per episode (the same map and start for every method), a
run's score is its steps relative to the first baseline's on that episode (``steps /
baseline steps``: 1 is a tie, below 1 fewer steps), so that maps of different sizes pool.

For each env and each method (the group and every baseline):

* ``steps``: the mean motion steps (the group: the mean of the seeds' means, and their range),
  on the episodes every method played;
* ``IQM rel.``: the interquartile mean of the relative steps over runs × episodes, with the 95 %
  bootstrap interval that redraws runs and episodes (``runs_and_tasks``) — so it includes the
  variance of training, not only of the episodes;
* ``P(better than b)``: the probability of improvement (fewer steps) over each baseline b.

``python -m beexp.analysis.verdict --store ROOT --learned model_frontier`` prints the tables
(``--episodes FILE``: from an episodes table, e.g. ``results/frontier-policy/episodes.parquet``);
``--bounds results/headroom`` adds one on the episodes the clairvoyant bound played
(docs/headroom.md), with the bound as a method.
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from beexp.analysis.aggregate import bootstrap_interval, iqm, probability_of_improvement
from beexp.analysis.tables import load_bounds, paired_bound_rows
from beexp.experiment.store import Store


def seed_runs(episodes: pd.DataFrame, learned: str) -> list[str]:
    """The labels of ``learned``'s trained policies (``<learned>@...``) in ``episodes``."""
    labels = episodes["method"].drop_duplicates()
    return sorted(label for label in labels if label.startswith(f"{learned}@"))


def paired_steps(episodes: pd.DataFrame, labels, env: str) -> pd.DataFrame:
    """(labels, episodes) motion steps on the episodes of ``env`` that every label played."""
    rows = episodes[episodes["env"] == env]
    steps = rows.pivot_table(index="method", columns="episode", values="steps", aggfunc="first")
    return steps.loc[list(dict.fromkeys(labels))].dropna(axis=1)


def verdict(
    episodes: pd.DataFrame,
    learned: str,
    baselines: list[str],
    envs: list[str] | None = None,
    reps: int = 2000,
) -> pd.DataFrame:
    """One row per env and method (the group of ``learned``'s seeds, then each baseline)."""
    runs = seed_runs(episodes, learned)
    if not runs:
        raise ValueError(f"no evaluation of a trained {learned!r} ({learned}@...) in the store")
    reference = baselines[0]
    out = []
    played = episodes.groupby("env")["method"].agg(set)
    seeds = f"{len(runs)} seed{'s' if len(runs) > 1 else ''}"
    groups = {f"{learned}[{seeds}]": runs, **{b: [b] for b in baselines}}
    needed = {label for labels in groups.values() for label in labels}
    if envs is None:  # every env where all of them played
        envs = sorted(env for env, methods in played.items() if needed <= methods)
    for env in envs:
        missing = sorted(needed - played.get(env, set()))
        if missing:
            raise ValueError(f"env {env!r}: no episodes of {', '.join(missing)}")
        steps = paired_steps(episodes, sorted(needed), env)
        scores = {
            name: (steps.loc[labels] / steps.loc[reference]).to_numpy(np.float64)
            for name, labels in groups.items()
        }
        tasks = steps.shape[1]
        for name, labels in groups.items():
            matrix = scores[name]
            means = steps.loc[labels].mean(axis=1).tolist()
            lo, hi = bootstrap_interval(matrix, iqm, np.random.default_rng(0), reps)
            row = {
                "env": env,
                "method": name,
                "runs": len(labels),
                "episodes": tasks,
                "steps": float(np.mean(means)),
                "seed range": (min(means), max(means)) if len(labels) > 1 else None,
                "IQM rel.": iqm(matrix),
                "IQM 95 %": (lo, hi),
            }
            for b in baselines:
                if b != name:
                    row[f"P(better than {b})"] = probability_of_improvement(-matrix, -scores[b])
            out.append(row)
    return pd.DataFrame(out)


def markdown(table: pd.DataFrame) -> str:
    """The verdict as a Markdown table (numbers rounded for reading)."""

    def cell(column: str, value) -> str:
        if value is None or (isinstance(value, float) and np.isnan(value)):
            return "—"
        if column == "seed range":
            return f"{value[0]:.1f}–{value[1]:.1f}"
        if column == "IQM 95 %":
            return f"[{value[0]:.3f}, {value[1]:.3f}]"
        if column == "steps":
            return f"{value:.1f}"
        if isinstance(value, float):
            return f"{value:.3f}"
        return str(value)

    columns = list(table.columns)
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    for _, row in table.iterrows():
        lines.append("| " + " | ".join(cell(c, row[c]) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def with_bounds(episodes: pd.DataFrame, bounds: pd.DataFrame, labels) -> pd.DataFrame:
    """``episodes`` with the head-room bound's episodes of ``labels`` (:func:`load_bounds`) as
    methods of their own, each at the index of the store's episode of the same env and seed
    (:func:`beexp.analysis.tables.paired_bound_rows`)."""
    rows = paired_bound_rows(bounds[bounds["label"].isin(list(labels))], episodes)
    return pd.concat([episodes, rows], ignore_index=True)


def main() -> None:
    parser = argparse.ArgumentParser(description="A learned method's verdict over its seeds.")
    parser.add_argument("--store", default="runs")
    parser.add_argument(
        "--episodes", default=None, help="an episodes table (Parquet) instead of a store's"
    )
    parser.add_argument("--learned", default="model_frontier")
    parser.add_argument("--baselines", default="nearest_frontier,alpha_0.2")
    parser.add_argument("--envs", default=None, help="comma-separated (default: every env)")
    parser.add_argument(
        "--bounds",
        default=None,
        help="a folder of head-room bound episodes (results/headroom): a second table on "
        "the episodes the bound played, with clairvoyant[all/nearest_frontier] among them",
    )
    args = parser.parse_args()
    episodes = (
        pd.read_parquet(args.episodes) if args.episodes else Store(args.store).load("episodes")
    )
    envs = args.envs.split(",") if args.envs else None
    baselines = args.baselines.split(",")
    print(markdown(verdict(episodes, args.learned, baselines, envs)))
    if args.bounds:
        bound = "clairvoyant[all/nearest_frontier]"
        combined = with_bounds(episodes, load_bounds(args.bounds), [bound])
        print(f"\nOn the episodes the bound played ({bound}):\n")
        print(markdown(verdict(combined, args.learned, [*baselines, bound], envs)))


if __name__ == "__main__":
    main()
