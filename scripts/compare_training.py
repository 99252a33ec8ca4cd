"""Learner settings at an equal compute budget (docs/train.md): which train_frequency, bf16
or fp32, per-decision or per-step discounting gives the best greedy policy for the same CPU
time, selected on validation episodes only.

    python scripts/compare_training.py --store runs-compare --budget-min 6 \
        --config f1-bf16 f2-bf16 f4-bf16 f4-fp32 f4-bf16-step

Each config trains with ``beexp train`` on the fixed office's training starts
(``env.starts=train``) for the number of episodes its estimated cost per episode on the
2-core development machine fits into the budget (a fixed cost model, so the comparison does
not depend on what else the machine runs), then its ``best.pt`` (chosen by the in-training
greedy validation) plays ``--validation-episodes`` further validation episodes of the same
seed (the validation stream after those the training validated on: never a training or
``beexp eval`` episode). Prints a Markdown table: episodes, updates, wall time, validation
steps (mean ± sd), success, and the paired difference against the first config.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from beexp.experiment.model_source import newest_best_checkpoint
from beexp.experiment.store import Store

# seconds per episode on the 2-core development machine (26 decisions per episode, the default
# map): simulation + greedy forwards 0.16 s, plus (26 / train_frequency) updates at batch 32.
UPDATE_S = {"bf16": 0.063, "fp32": 0.105}
EPISODE_S = 0.16
DECISIONS = 26
IN_TRAINING_VALIDATION = 10  # validation episodes 0-9 pick best.pt; the comparison plays later ones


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


def validation_play(checkpoint, overrides, seed: int, count: int):
    """(steps, success) arrays of ``checkpoint`` on validation episodes
    ``IN_TRAINING_VALIDATION … + count - 1`` of ``seed``, in the env its training validated in."""
    from beexp.experiment.methods import load_method
    from beexp.experiment.rollout import make_env, run_episode
    from beexp.experiment.seeds import validation_seed
    from beexp.experiment.tune import training_env

    env_kwargs, _ = training_env(overrides)
    method = load_method("model")
    env = make_env(method, **env_kwargs)
    first = IN_TRAINING_VALIDATION
    results = [run_episode(env, method, validation_seed(seed, i), checkpoint=checkpoint)
               for i in range(first, first + count)]  # fmt: skip
    return (np.array([r.steps for r in results]),
            np.array([r.outcome == "success" for r in results]))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", default="runs-compare")
    parser.add_argument("--budget-min", type=float, default=6.0)
    parser.add_argument("--config", nargs="+", default=["f1-bf16", "f2-bf16", "f4-bf16"])
    parser.add_argument("--validation-episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1, help="train.threads")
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
            "env.starts=train",
            "train.eval_every=50",
            f"train.eval_episodes={IN_TRAINING_VALIDATION}",
            f"train.threads={args.threads}",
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
        steps, success = validation_play(best, overrides, args.seed, args.validation_episodes)
        training = Store(args.store).load("training", run_id=run_id)
        rows.append(
            {
                "config": config,
                "episodes": episodes,
                "updates": int(training["updates"].max()),
                "wall_min": wall / 60,
                "steps": steps,
                "success": success.mean(),
                "run_id": run_id,
            }
        )
        print(f"{config}: {episodes} episodes in {wall / 60:.1f} min", file=sys.stderr)
    base = rows[0]["steps"]
    print("| config | episodes | updates | train wall min | validation steps | success "
          "| Δ vs first |")  # fmt: skip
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
