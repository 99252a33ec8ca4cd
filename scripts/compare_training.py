"""Learner settings at an equal wall-clock budget (docs/train.md): which train_frequency, bf16
or fp32, per-decision or per-step discounting gives the best greedy policy for the same CPU
time.

    python scripts/compare_training.py --store runs-compare --budget-min 6 \
        --config f1-bf16 f2-bf16 f4-bf16 f4-fp32 f4-bf16-step

Each config trains with ``beexp train`` for the number of episodes its measured cost per
episode fits into the budget (``--seconds-per-episode`` overrides the estimate), then its
``best.pt`` (chosen by the greedy validation) plays the same ``--eval-episodes`` evaluation
episodes with ``beexp eval method=model``. Prints a Markdown table: episodes, updates, wall
time, greedy steps (mean ± sd), success, and the paired difference against the first config.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from beexp.experiment.policy_source import newest_best_checkpoint
from beexp.experiment.store import Store

# seconds per episode on the 2-core development machine (26 decisions per episode, the default
# map): simulation + greedy forwards 0.16 s, plus (26 / train_frequency) updates at batch 32.
UPDATE_S = {"bf16": 0.063, "fp32": 0.105}
EPISODE_S = 0.16
DECISIONS = 26


def parse(config: str) -> dict:
    parts = config.split("-")
    return {
        "train_frequency": int(parts[0].lstrip("f")),
        "bf16": parts[1] == "bf16",
        "discount": parts[2] if len(parts) > 2 else "decision",
    }


def estimated_seconds(settings: dict) -> float:
    update = UPDATE_S["bf16" if settings["bf16"] else "fp32"]
    return EPISODE_S + DECISIONS / settings["train_frequency"] * update


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", default="runs-compare")
    parser.add_argument("--budget-min", type=float, default=6.0)
    parser.add_argument("--config", nargs="+", default=["f1-bf16", "f2-bf16", "f4-bf16"])
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    beexp = str(Path(sys.executable).with_name("beexp"))
    rows = []
    for config in args.config:
        settings = parse(config)
        episodes = int(args.budget_min * 60 / estimated_seconds(settings))
        overrides = [
            "method=model",
            f"train.episodes={episodes}",
            f"train.train_frequency={settings['train_frequency']}",
            f"train.bf16={str(settings['bf16']).lower()}",
            f"train.discount={settings['discount']}",
            "train.eval_every=50",
            "train.eval_episodes=10",
            "train.threads=2",
            f"seed={args.seed}",
            f"store.root={args.store}",
            "progress=false",
        ]
        start = time.perf_counter()
        out = subprocess.run([beexp, "train", *overrides], capture_output=True, text=True)
        wall = time.perf_counter() - start
        if out.returncode:
            sys.exit(out.stderr)
        best, run_id = newest_best_checkpoint(args.store)  # the run just trained
        evaluation = subprocess.run(
            [beexp, "eval", "method=model", f"checkpoint={best}", f"episodes={args.eval_episodes}",
             f"store.root={args.store}", "workers=2", "progress=false"],
            capture_output=True, text=True,
        )  # fmt: skip
        if evaluation.returncode:
            sys.exit(evaluation.stderr)
        store = Store(args.store)
        training = store.load("training", run_id=run_id)
        evals = store.load("runs").query("kind == 'eval' and train_run == @run_id")
        episodes_table = store.load("episodes", run_id=evals["run_id"].iloc[0])
        rows.append(
            {
                "config": config,
                "episodes": episodes,
                "updates": int(training["updates"].max()),
                "wall_min": wall / 60,
                "steps": episodes_table.sort_values("episode")["steps"].to_numpy(),
                "success": (episodes_table["outcome"] == "success").mean(),
                "run_id": run_id,
            }
        )
        print(f"{config}: {episodes} episodes in {wall / 60:.1f} min", file=sys.stderr)
    base = rows[0]["steps"]
    print("| config | episodes | updates | train wall min | greedy steps | success | Δ vs first |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        d = r["steps"] - base
        print(
            f"| {r['config']} | {r['episodes']} | {r['updates']} | {r['wall_min']:.1f} | "
            f"{r['steps'].mean():.1f} ± {r['steps'].std(ddof=1):.1f} | "
            f"{100 * r['success']:.0f} % | "
            f"{d.mean():+.1f} ± {d.std(ddof=1) / np.sqrt(len(d)):.1f} |"
        )
    pd.DataFrame([{k: v for k, v in r.items() if k != "steps"} for r in rows]).to_csv(
        Path(args.store) / "compare.csv", index=False
    )


if __name__ == "__main__":
    main()
