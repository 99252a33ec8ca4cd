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

from beexp.agents.config import learner_identity
from beexp.analysis.aggregate import bootstrap_interval, iqm, probability_of_improvement
from beexp.analysis.tables import load_bounds, paired_bound_rows
from beexp.experiment.model_source import ablation_of
from beexp.experiment.store import Store
from beexp.sim.identity import identity_settings


def seed_runs(episodes: pd.DataFrame, learned: str) -> list[str]:
    """The labels of ``learned``'s trained policies (``<learned>@...``) in ``episodes``."""
    labels = episodes["method"].drop_duplicates()
    return sorted(label for label in labels if label.startswith(f"{learned}@"))


def paired_steps(episodes: pd.DataFrame, labels, env: str) -> pd.DataFrame:
    """(labels, episodes) motion steps on the episodes of ``env`` that every label played."""
    rows = episodes[episodes["env"] == env]
    steps = rows.pivot_table(index="method", columns="episode", values="steps", aggfunc="first")
    return steps.loc[list(dict.fromkeys(labels))].dropna(axis=1)


def group_label(base: str, runs: int) -> str:
    """The label of ``runs`` training seeds of one configuration of ``base``: ``model[5 seeds]``."""
    return f"{base}[{runs} seed{'s' if runs > 1 else ''}]"


def verdict(
    episodes: pd.DataFrame,
    learned: str,
    baselines: list[str],
    envs: list[str] | None = None,
    reps: int = 2000,
    per_seed: bool = False,
) -> pd.DataFrame:
    """One row per env and method (the group of ``learned``'s seeds, then each baseline)."""
    runs = seed_runs(episodes, learned)
    if not runs:
        raise ValueError(f"no evaluation of a trained {learned!r} ({learned}@...) in the store")
    return group_verdict(
        episodes, {group_label(learned, len(runs)): runs}, baselines, envs, reps, per_seed
    )


def group_verdict(
    episodes: pd.DataFrame,
    groups: dict[str, list[str]],
    baselines: list[str],
    envs: list[str] | None = None,
    reps: int = 2000,
    per_seed: bool = False,
    seed: int = 0,
    confidence: float = 0.95,
) -> pd.DataFrame:
    """One row per env and method: each group of seed labels (name → labels; with
    ``per_seed`` each of its labels after it, as a group of one), then each baseline. Scores
    are steps relative to ``baselines[0]`` on the episodes every method played."""
    reference = baselines[0]
    out = []
    played = episodes.groupby("env")["method"].agg(set)
    rows_of = {}
    for name, labels in groups.items():
        rows_of[name] = labels
        if per_seed and len(labels) > 1:
            rows_of.update({label: [label] for label in labels})
    rows_of.update({b: [b] for b in baselines})
    needed = {label for labels in rows_of.values() for label in labels}
    if envs is None:  # every env where all of them played
        envs = sorted(env for env, methods in played.items() if needed <= methods)
    for env in envs:
        missing = sorted(needed - played.get(env, set()))
        if missing:
            raise ValueError(f"env {env!r}: no episodes of {', '.join(missing)}")
        steps = paired_steps(episodes, sorted(needed), env)
        scores = {
            name: (steps.loc[labels] / steps.loc[reference]).to_numpy(np.float64)
            for name, labels in rows_of.items()
        }
        tasks = steps.shape[1]
        for name, labels in rows_of.items():
            matrix = scores[name]
            means = steps.loc[labels].mean(axis=1).tolist()
            lo, hi = bootstrap_interval(matrix, iqm, np.random.default_rng(seed), reps, confidence)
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


def seed_groups(labels, runs: pd.DataFrame | None = None) -> dict[str, list[str]]:
    """The training-seed groups among the method ``labels`` of a store: the labels
    ``<base>@<training run>`` of one base with two or more runs (``@shipped`` excluded: a
    shipped network is not one of a store's seeds); the runs' other files
    (``<base>@<run>:latest``, the final network beside the best) are a group of their own,
    ``<base>:latest[…]``. The runs of one base are split by the ablation their run id names
    (``<ablation>-<hash>``, :func:`beexp.experiment.model_source.ablation_of`): where a base
    has runs of several ablations, each group is ``<base>/<ablation>[…]``. Where ``runs`` (the
    store's runs table) holds the evaluations' training runs and their configs, the runs are
    also split by their training config without its seed, so that two configurations are never
    pooled; an ablation with several such configurations gets ``…#1[…]``, ``…#2[…]``."""
    by_base: dict[str, dict[str | None, list[str]]] = {}  # base -> ablation -> labels
    for label in sorted(set(labels)):
        base, at, policy = label.partition("@")
        run, colon, stem = policy.partition(":")
        if at and run != "shipped":  # <run>:<stem>, another file of the run (latest.pt)
            by_ablation = by_base.setdefault(f"{base}:{stem}" if colon else base, {})
            by_ablation.setdefault(ablation_of(f"train-{run}"), []).append(label)
    configs = _training_configs(runs)
    groups = {}
    for base, by_ablation in by_base.items():
        for ablation, part in by_ablation.items():
            name = base if len(by_ablation) == 1 else f"{base}/{ablation}"
            split: dict[str, list[str]] = {}
            for label in part:
                split.setdefault(configs.get(label, ""), []).append(label)
            pooled = [m for m in split.values() if len(m) > 1]
            for j, same in enumerate(pooled, start=1):
                groups[group_label(name if len(pooled) == 1 else f"{name}#{j}", len(same))] = same
    return groups


def _training_configs(runs: pd.DataFrame | None) -> dict[str, str]:
    """Method label → what makes its training run's numbers but the seed, from the run's
    config (YAML text): the actions, the ablation, the env's identity settings and the
    learner's (as the run id counts them), for the labels whose training run is in ``runs``.
    A setting added to beexp since a run (absent from its config) at its neutral value, or a
    runtime setting (progress, threads, TensorBoard), splits no group."""
    import yaml

    if runs is None or not {"method", "train_run", "run_id", "config"} <= set(runs.columns):
        return {}
    configs = dict(zip(runs["run_id"], runs["config"], strict=True))
    out = {}
    for label, train_run in zip(runs["method"], runs["train_run"], strict=True):
        text = configs.get(train_run) if isinstance(train_run, str) else None
        if not isinstance(text, str):
            continue
        try:
            config = yaml.safe_load(text) or {}
        except yaml.YAMLError:
            continue
        if isinstance(config, dict):
            identity = {
                "scorers": (config.get("method") or {}).get("scorers"),
                "ablation": config.get("ablation"),
                "env": identity_settings(dict(config.get("env") or {})),
                "train": learner_identity(dict(config.get("train") or {})),
            }
            out[label] = yaml.safe_dump(identity, sort_keys=True)
    return out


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
