"""The clairvoyant head-room bound as a command: episodes of the bound of each candidate set
and of the reference heuristics on the same seeds, per env config, and the paired table
(docs/headroom.md; the bound itself: :mod:`beexp.experiment.headroom`).

    python -m beexp.analysis.headroom --envs default,office_random --episodes 50

Each env's episodes go to ``<out>/<env>.parquet`` when that env is done, so a re-run skips
the envs already measured (delete a file to measure it again); ``<out>/report.md`` is the
tables of every env file in ``<out>``: paired with the completing heuristic, then with each
reference. Episode *i* is reset with ``episode_seed(seed, i)``,
the seed of ``beexp eval`` episode *i*, so the bound pairs with the store's episodes.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from beexp.analysis.stats import bca_mean_ci
from beexp.errors import BeexpError, report
from beexp.experiment.headroom import CANDIDATE_SETS, run_bounds
from beexp.experiment.jobs import compose_job
from beexp.experiment.seeds import episode_seed
from beexp.files import write_atomic, write_text_atomic


def env_settings(env: str) -> dict:
    """The env settings ``beexp eval env=<env>`` gives a heuristic's episodes."""
    job = compose_job("eval", f"env={env}", "method=nearest_frontier")
    return {k: v for k, v in job.episode_env_kwargs.items() if k != "scorers"}


def paired_table(episodes: pd.DataFrame, reference: str, seed: int = 0) -> pd.DataFrame:
    """Per env and label: episodes, mean steps, mean time to 95 %, success, and the paired
    difference in steps to ``reference`` on the same seeds (mean, % of the reference's mean,
    95 % BCa interval)."""
    rows = []
    for env, frame in episodes.groupby("env", sort=False):
        ref = frame[frame.label == reference].set_index("seed")
        for label, part in frame.groupby("label", sort=False):
            part = part.set_index("seed")
            seeds = part.index.intersection(ref.index)
            diff = (part.steps[seeds] - ref.steps[seeds]).to_numpy(np.float64)
            lo, hi = (
                bca_mean_ci(diff, np.random.default_rng(seed)) if label != reference else (0, 0)
            )
            rows.append(
                dict(
                    env=env,
                    label=label,
                    n=len(part),
                    steps=part.steps.mean(),
                    t95=part.t95.mean(),
                    success=(part.outcome == "success").mean(),
                    diff_steps=diff.mean() if len(diff) else math.nan,
                    diff_pct=100 * diff.mean() / ref.steps[seeds].mean() if len(diff) else math.nan,
                    lo=lo,
                    hi=hi,
                    wall_s=part.wall_s.mean(),
                )
            )
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, reference: str) -> str:
    lines = [
        f"| env | policy | episodes | steps | vs {reference} (steps, 95 % BCa) | "
        "vs it, % | time to 95 % | success | s / episode |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in table.itertuples():
        versus = "—" if r.label == reference else f"{r.diff_steps:+.1f} [{r.lo:+.1f}, {r.hi:+.1f}]"
        pct = "—" if r.label == reference else f"{r.diff_pct:+.1f} %"
        lines.append(
            f"| {r.env} | {r.label} | {r.n} | {r.steps:.1f} | {versus} | {pct} | "
            f"{r.t95:.1f} | {r.success:.2f} | {r.wall_s:.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", default="default", help="env configs, comma-separated")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0, help="master seed (beexp eval seed=)")
    parser.add_argument("--candidates", default="thesis,mixed,all", help=", ".join(CANDIDATE_SETS))
    parser.add_argument("--completion", default="nearest_frontier")
    parser.add_argument("--references", default="nearest_frontier,alpha_0.2")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="runs-headroom")
    args = parser.parse_args(argv)
    try:
        sets = args.candidates.split(",")
        for name in sets:
            if name not in CANDIDATE_SETS:
                raise BeexpError(f"--candidates {name!r}: allowed {', '.join(CANDIDATE_SETS)}")
        if args.episodes < 1:
            raise BeexpError(f"--episodes={args.episodes}: must be >= 1")
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        references = args.references.split(",")
        seeds = [episode_seed(args.seed, i) for i in range(args.episodes)]
        for env in args.envs.split(","):
            path = out / f"{env}.parquet"
            if path.exists():
                print(f"{env}: measured already ({path})", flush=True)
                continue
            start = time.perf_counter()
            rows = run_bounds(
                {env: env_settings(env)}, seeds, sets, args.completion, references, args.workers
            )
            write_atomic(path, pd.DataFrame(rows))
            print(f"{env}: {len(rows)} episodes in {time.perf_counter() - start:.0f} s", flush=True)
        episodes = pd.concat([pd.read_parquet(p) for p in sorted(out.glob("*.parquet"))])
        tables = [
            markdown(paired_table(episodes, ref), ref)
            for ref in dict.fromkeys([args.completion, *references])
            if ref in set(episodes.label)
        ]
        text = "\n\n".join(tables)
        write_text_atomic(out / "report.md", text + "\n")
        print(text)
    except BeexpError as exc:
        return report(exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
