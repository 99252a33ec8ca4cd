"""Print the result tables of docs/generalisation.md from ``make generalisation``'s reports.

    python scripts/generalisation_tables.py [analysis-generalisation]

For every env folder of the reports (``<env>/tables/{comparison,paired,time_to_coverage}.csv``,
written by ``beexp figures``): one row per method with steps (mean ± sample sd), path, mean
steps to 95 % coverage, success and the paired differences against the reference
(``alpha_0.2``) with their BCa 95 % intervals; then every learned policy against the thesis
model where both ran (paired over the same episodes, from the store ``--store``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from beexp.analysis.stats import bca_mean_ci

ENVS = (
    "default",
    "office_random",
    "classroom",
    "ros_sample",
    "ros_floor",
    "ros_tb3",
    "ros_hall",
)


def _ci(row) -> str:
    return f"{row.mean_difference:+.1f} [{row.ci_lo:+.1f}, {row.ci_hi:+.1f}]"


def env_table(folder: Path) -> str:
    tables = folder / "tables"
    comparison = pd.read_csv(tables / "comparison.csv").set_index("method")
    paired = pd.read_csv(tables / "paired.csv")
    reached = pd.read_csv(tables / "time_to_coverage.csv").set_index("method")
    lines = [
        "| method | n | steps | path m | t95 (steps to 95 %) | success % "
        "| Δ steps vs α = 0.2 [95 % CI] | Δ t95 vs α = 0.2 [95 % CI] |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for method, row in comparison.iterrows():
        cells = {}
        for metric in ("steps", "t95"):
            match = paired[(paired.method == method) & (paired.metric == metric)]
            cells[metric] = _ci(match.iloc[0]) if len(match) else "(reference)"
        t95 = reached.loc[method, "t95_mean_reached"] if method in reached.index else float("nan")
        lines.append(
            f"| {method} | {int(row.n)} | {row.steps_mean:.1f} ± {row.steps_sd:.1f} "
            f"| {row.path_m_mean:.1f} | {t95:.1f} | {100 * row.success_rate:.0f} "
            f"| {cells['steps']} | {cells['t95']} |"
        )
    return "\n".join(lines)


def against(store: Path, reference: str, metrics=("steps", "path_m", "t95")) -> str:
    """Every learned policy (``model…``) minus ``reference``, paired by (env, episode)."""
    episodes = pd.read_parquet(store / "episodes", columns=["env", "method", "episode", *metrics])
    lines = [
        f"| map | policy | metric | pairs | policy − {reference} (mean Δ) | 95 % CI (BCa) |",
        "| --- | --- | --- | ---: | ---: | ---: |",
    ]
    for env in ENVS:
        here = episodes[episodes.env == env]
        if reference not in set(here.method):
            continue
        base = here[here.method == reference].set_index("episode")
        for method in sorted(
            m for m in set(here.method) if m.startswith("model") and m != reference
        ):
            other = here[here.method == method].set_index("episode")
            common = base.index.intersection(other.index)
            for metric in metrics:
                d = (other.loc[common, metric] - base.loc[common, metric]).dropna().to_numpy()
                lo, hi = bca_mean_ci(d, np.random.default_rng(0))
                lines.append(
                    f"| {env} | {method} | {metric} | {len(d)} | {d.mean():+.2f} "
                    f"| [{lo:+.2f}, {hi:+.2f}] |"
                )
    return "\n".join(lines)


def resolution_table(store: Path) -> str:
    """One map at several resolutions (``env.resolution_m`` × ``env.cells_at_resolution_m``
    sweeps): per env label and method the coverage, success, path and steps."""
    episodes = pd.read_parquet(store / "episodes")
    lines = [
        "| env (overrides) | method | episodes | final coverage | success % | path m | steps |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for (env, method), g in episodes.groupby(["env", "method"], sort=True):
        lines.append(
            f"| {env} | {method} | {len(g)} | {g.final_coverage.mean():.3f} "
            f"| {100 * (g.outcome == 'success').mean():.0f} | {g.path_m.mean():.1f} "
            f"| {g.steps.mean():.1f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="?", default="analysis-generalisation", type=Path)
    parser.add_argument("--store", default="runs-generalisation", type=Path)
    parser.add_argument(
        "--reference", default="model@shipped:model_allstarts", help="policy to pair against"
    )
    parser.add_argument("--resolution", type=Path, help="also: the store of a resolution sweep")
    args = parser.parse_args(argv)
    for env in ENVS:
        folder = args.reports / env
        if not (folder / "tables" / "comparison.csv").is_file():
            print(f"({env}: no report)", file=sys.stderr)
            continue
        print(f"### {env}\n\n{env_table(folder)}\n")
    print(f"### against {args.reference}\n\n{against(args.store, args.reference)}")
    if args.resolution:
        print(f"\n### resolutions\n\n{resolution_table(args.resolution)}")


if __name__ == "__main__":
    main()
