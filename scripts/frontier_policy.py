"""The experiment of docs/frontier-policy.md: train ``model_frontier`` with several seeds,
evaluate every seed's ``best.pt`` and the baselines on paired episodes of held-out maps, and
print the verdict (``beexp.analysis.verdict``).

    python scripts/frontier_policy.py --seeds 0,1,2 --store runs-frontier

Each step is a ``beexp`` command (printed before it runs), so a re-run resumes or skips what is
done; two commands run at a time (``--parallel``). The training maps are generated offices and
classrooms (``env=mixed_random``, sides 8, 10 and 12 m; the training and validation seed
streams); every evaluation episode comes from ``beexp eval``'s own stream, on the fixed office
(never trained on), unseen generated offices and classrooms, and the shipped real maps.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

BEEXP = [sys.executable, "-m", "beexp.cli"]
TRAIN = (
    "method=model_frontier",
    "ablation=dueling_coverage",
    "env=mixed_random",
    "env.map_sides_m=[8,10,12]",
    "train.algorithm=rollout",
    "train.episodes=800",
    "train.hidden=128",
    "train.lr=3e-4",
    "train.label_share=0.1",
    "train.learning_starts=64",
    "train.gradient_steps=8",
    "train.buffer_capacity=50000",
    "train.eps_start=0.3",
    "train.eps_fraction=0.3",
    "train.eval_every=50",
    "train.eval_episodes=20",
    "train.threads=1",
    "progress=false",
)
ENVS = ("default:500", "office_random:500", "classroom:500", "ros_sample:200", "ros_hall:200",
        "ros_tb3:200")  # fmt: skip
BASELINES = ("nearest_frontier", "alpha_0.2")


def run(command: list[str]) -> None:
    print("+", " ".join(command[2:]), flush=True)
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)


def train_run_id(seed: int, store: str) -> str:
    from beexp.experiment.jobs import compose_job

    return compose_job("train", *TRAIN, f"seed={seed}", f"store.root={store}").run_id


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--store", default="runs-frontier")
    parser.add_argument("--envs", default=",".join(ENVS), help="ENV:EPISODES,...")
    parser.add_argument("--parallel", type=int, default=2)
    parser.add_argument("--skip-train", action="store_true", help="evaluate finished runs only")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    store = args.store
    out = Path("outputs/frontier-policy")
    with ThreadPoolExecutor(args.parallel) as pool:
        if not args.skip_train:
            trainings = [
                [
                    *BEEXP,
                    "train",
                    *TRAIN,
                    f"seed={s}",
                    f"store.root={store}",
                    f"hydra.run.dir={out}/train-{s}",
                ]  # fmt: skip
                for s in seeds
            ]
            list(pool.map(run, trainings))
        runs = [train_run_id(s, store) for s in seeds]
        evals = []
        for pair in args.envs.split(","):
            env, episodes = pair.split(":")
            common = [f"env={env}", f"episodes={episodes}", "workers=1", "progress=false",
                      f"store.root={store}"]  # fmt: skip
            for method in BASELINES:
                evals.append([*BEEXP, "eval", f"method={method}", *common,
                              f"hydra.run.dir={out}/eval-{env}-{method}"])  # fmt: skip
            for seed, run_id in zip(seeds, runs, strict=True):
                evals.append([*BEEXP, "eval", "method=model_frontier", f"checkpoint={run_id}",
                              *common, f"hydra.run.dir={out}/eval-{env}-{seed}"])  # fmt: skip
        list(pool.map(run, evals))
    envs = ",".join(pair.split(":")[0] for pair in args.envs.split(","))
    subprocess.run(
        [sys.executable, "-m", "beexp.analysis.verdict", "--store", store,
         "--learned", "model_frontier", "--baselines", ",".join(BASELINES), "--envs", envs],
        check=True,
    )  # fmt: skip


if __name__ == "__main__":
    main()
