"""Learner settings at an equal compute budget (docs/train.md): which train_frequency, bf16
or fp32, per-decision or per-step discounting gives the best greedy policy for the same CPU
time, over several training seeds, selected on validation episodes only.

    python scripts/compare_training.py run --seeds 0,1,2 --store runs-compare \
        --config f1-bf16 f2-bf16 f4-bf16 f4-fp32 f4-bf16-step
    python scripts/compare_training.py tables          # the doc's table, from results/settings/

``run`` trains each (config, seed) with ``beexp train`` on the fixed office's training starts
(``env.starts=train``) for the number of episodes its estimated cost per episode on the
2-core development machine fits into the budget (a fixed cost model, so the comparison does
not depend on what else the machine runs); the run's in-training greedy validation (its
seed's validation episodes 0–9) picks its ``best.pt``, which then plays the comparison
episodes: validation episodes ``10 …`` of master seed 0, the same for every run (never a
training, an in-training validation or a ``beexp eval`` episode, so the runs are paired over
them). Each (config, seed) writes one small CSV of its episodes to ``--out`` as it finishes,
so a stopped study resumes where it was and two processes (``--seeds 1`` and ``--seeds 2``)
can share the store. ``tables`` needs only those files.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

RESULTS = Path("results/settings")
# seconds per episode on the 2-core development machine (26 decisions per episode, the default
# map): simulation + greedy forwards 0.16 s, plus (26 / train_frequency) updates at batch 32.
UPDATE_S = {"bf16": 0.063, "fp32": 0.105}
EPISODE_S = 0.16
DECISIONS = 26
FULL_RUN = 3000  # episodes of a `beexp train` run: what the selection rule prices
IN_TRAINING_VALIDATION = 10  # validation episodes 0-9 pick best.pt; the comparison plays later ones
COMPARISON_SEED = 0  # the master seed whose validation stream the comparison episodes come from
DEFAULT = "f4-bf16"  # conf/train.yaml's settings
CONFIGS = ["f1-bf16", "f2-bf16", "f4-bf16", "f4-fp32", "f4-bf16-step"]
BASELINES = ("alpha_0.2", "alpha_5.0", "random_alpha", "nearest_frontier")  # on the same episodes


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


def train_overrides(config: str, seed: int, budget_min: float, store: str, threads: int):
    settings = parse(config)
    episodes = int(budget_min * 60 / estimated_seconds(settings))
    return [
        "method=model",
        f"train.episodes={episodes}",
        f"train.train_frequency={settings['train_frequency']}",
        f"train.bf16={str(settings['bf16']).lower()}",
        f"train.discount={settings['discount']}",
        "env.starts=train",
        "train.eval_every=50",
        f"train.eval_episodes={IN_TRAINING_VALIDATION}",
        f"train.threads={threads}",
        f"seed={seed}",
        f"store.root={store}",
        "progress=false",
    ]


def comparison_play(checkpoint, overrides, count: int, method_name: str = "model"):
    """(steps, success) arrays of ``checkpoint`` (None: a method that needs none) on
    validation episodes ``IN_TRAINING_VALIDATION … + count - 1`` of :data:`COMPARISON_SEED`,
    in the env its training validated in."""
    from beexp.experiment.methods import load_method
    from beexp.experiment.rollout import make_env, run_episode
    from beexp.experiment.seeds import validation_seed
    from beexp.experiment.tune import training_env

    env_kwargs, _ = training_env(overrides)
    method = load_method(method_name)
    env = make_env(method, **env_kwargs)
    first = IN_TRAINING_VALIDATION
    results = [run_episode(env, method, validation_seed(COMPARISON_SEED, i), checkpoint=checkpoint)
               for i in range(first, first + count)]  # fmt: skip
    return (np.array([r.steps for r in results]),
            np.array([r.outcome == "success" for r in results]))  # fmt: skip


def run_study(args) -> None:
    from beexp.experiment.jobs import compose_job
    from beexp.experiment.model_source import best_checkpoint
    from beexp.experiment.store import Store
    from beexp.files import write_text_atomic

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    baselines = out / "baselines.csv"
    if not baselines.exists():  # the heuristics on the comparison episodes, for reference
        overrides = train_overrides(DEFAULT, 0, args.budget_min, args.store, args.threads)
        frames = []
        for name in BASELINES:
            steps, success = comparison_play(None, overrides, args.validation_episodes, name)
            episodes = np.arange(len(steps)) + IN_TRAINING_VALIDATION
            frames.append(pd.DataFrame({"method": name, "episode": episodes, "steps": steps,
                                        "success": success}))  # fmt: skip
        write_text_atomic(baselines, pd.concat(frames).to_csv(index=False))
    for seed in (int(s) for s in args.seeds.split(",")):
        for config in args.config:
            path = out / f"{config}-s{seed}.csv"
            if path.exists():
                print(f"{path}: done", file=sys.stderr)
                continue
            overrides = train_overrides(config, seed, args.budget_min, args.store, args.threads)
            run_id = compose_job("train", *overrides).run_id
            print(f"+ beexp train {' '.join(overrides)}  ({run_id})", file=sys.stderr, flush=True)
            start = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "beexp.cli", "train", *overrides],
                                  capture_output=True, text=True)  # fmt: skip
            wall = time.perf_counter() - start
            if done.returncode:
                sys.exit(done.stderr)
            steps, success = comparison_play(best_checkpoint(args.store, run_id), overrides,
                                             args.validation_episodes)  # fmt: skip
            training = Store(args.store).load("training", run_id=run_id)
            frame = pd.DataFrame({"episode": np.arange(len(steps)) + IN_TRAINING_VALIDATION,
                                  "steps": steps, "success": success})  # fmt: skip
            frame = frame.assign(config=config, seed=seed, run_id=run_id, wall_min=wall / 60,
                                 train_episodes=int(training["episode"].max()) + 1,
                                 updates=int(training["updates"].max()))  # fmt: skip
            write_text_atomic(path, frame.to_csv(index=False))  # there only once complete
            print(f"{config} seed {seed}: {steps.mean():.1f} steps, {wall / 60:.1f} min",
                  file=sys.stderr, flush=True)  # fmt: skip


def load(results: Path = RESULTS) -> pd.DataFrame:
    files = sorted(Path(results).glob("*-s*.csv"))
    if not files:
        sys.exit(f"{results}: no <config>-s<seed>.csv files (run `compare_training.py run`)")
    return pd.concat([pd.read_csv(f) for f in files], ignore_index=True)


def score_matrices(frame: pd.DataFrame) -> dict[str, np.ndarray]:
    """Per config the (seeds, episodes) matrix of comparison steps: each row one training run
    (the config's seeds, in order), the columns the episodes every run played."""
    return {config: g.pivot(index="seed", columns="episode", values="steps").to_numpy(np.float64)
            for config, g in frame.groupby("config")}  # fmt: skip


def tables(args) -> None:
    from beexp.analysis.aggregate import two_group_interval

    frame = load(Path(args.results))
    scores = score_matrices(frame)
    baselines = Path(args.results) / "baselines.csv"
    if baselines.is_file():
        reference = pd.read_csv(baselines).groupby("method")["steps"].mean()
        print("The heuristics on the same episodes: " + ", ".join(
            f"{m} {reference[m]:.1f}" for m in BASELINES if m in reference) + "\n")  # fmt: skip
    configs = sorted(scores, key=lambda c: estimated_seconds(parse(c)))
    best = min(configs, key=lambda c: scores[c].mean())

    def delta(x, y):
        return x.mean() - y.mean()

    def interval(x, y):
        return two_group_interval(x, y, delta, rng=np.random.default_rng(0), reps=args.reps)

    print(f"{scores[best].shape[1]} comparison episodes per run; per seed: each run's mean, in "
          "seed order; Δ: difference of mean steps, 95 % bootstrap over runs and "
          "episodes\n")  # fmt: skip
    print("| setting | 3000 episodes cost (est.) | seeds | episodes | updates | validation steps "
          "| per seed | Δ vs the default [95 %] | Δ vs the best [95 %] |")  # fmt: skip
    print("| --- | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: |")
    equal = []
    for config in configs:
        rows = frame[frame["config"] == config].drop_duplicates("seed")
        x, per_seed = scores[config], scores[config].mean(axis=1)
        cells, bounds = [], {}
        for ref in (DEFAULT, best):
            if config == ref or ref not in scores:
                cells.append("—")
                continue
            bounds[ref] = lo, hi = interval(x, scores[ref])
            cells.append(f"{delta(x, scores[ref]):+.1f} [{lo:+.1f}, {hi:+.1f}]")
        if config == best or bounds[best][0] <= 0:  # best has the least mean
            equal.append(config)
        cost = FULL_RUN * estimated_seconds(parse(config)) / 60
        seeds = " / ".join(f"{v:.1f}" for v in per_seed)
        print(f"| {config} | {cost:.0f} min | {len(x)} | {rows['train_episodes'].mean():.0f} | "
              f"{rows['updates'].mean():.0f} | {x.mean():.1f} | {seeds} | {cells[0]} | "
              f"{cells[1]} |")  # fmt: skip
    # the cheapest of the tied; at equal cost the default (conf/train.yaml) stays
    chosen = min(equal, key=lambda c: (estimated_seconds(parse(c)), c != DEFAULT))
    print(f"\nbest: {best}; tied with it (interval includes 0): {', '.join(equal)}; "
          f"the rule (the cheapest, the default at equal cost) selects {chosen}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    study = sub.add_parser("run", help="train and play every (config, seed)")
    study.add_argument("--store", default="runs-compare")
    study.add_argument("--budget-min", type=float, default=6.0)
    study.add_argument("--config", nargs="+", default=CONFIGS)
    study.add_argument("--validation-episodes", type=int, default=100)
    study.add_argument("--seeds", default="0,1,2")
    study.add_argument("--threads", type=int, default=1, help="train.threads")
    study.add_argument("--out", default=str(RESULTS))
    show = sub.add_parser("tables", help="the doc's table from the committed files")
    show.add_argument("--results", default=str(RESULTS))
    show.add_argument("--reps", type=int, default=2000)
    args = parser.parse_args()
    (run_study if args.command == "run" else tables)(args)


if __name__ == "__main__":
    main()
