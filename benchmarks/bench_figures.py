"""`beexp figures` wall time on a thesis-sized store: 11 methods x 500 episodes (docs/figures.md).

The store is synthesised, not simulated: per episode ~230 motion steps (steps table) and ~100
decisions (decisions table, with the seven analysis-α choices), the Table 5.1 methods with
their real resolved configs in the runs table (so the snapshot replays a real episode; its step
count then differs from the synthetic one, which the command reports as a warning). ``model``
gets a step-dependent α schedule, ``random_alpha`` a uniform one. A training table of 4
ablations x 3000 episodes is added. The whole command (``python -m beexp.analysis.app``, imports
included) is timed.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from beexp.analysis.config import TABLE_5_1_METHODS
from beexp.experiment.methods import load_method
from beexp.experiment.provenance import run_row
from beexp.experiment.seeds import episode_seed
from beexp.experiment.store import CHUNK_EPISODES, Store
from beexp.sim.env import SIMULATION_VERSION
from beexp.sim.settings import ANALYSIS_ALPHAS

ABLATIONS = ("dueling_per_coverage", "dueling_per_shannon", "per_coverage", "dueling_coverage")


def base_config() -> dict:
    """The resolved eval config of alpha_0.2 with the default env, as the runner stores it."""
    from omegaconf import OmegaConf

    from beexp.experiment.jobs import compose

    cfg, _ = compose("eval", ["progress=false"])
    return OmegaConf.to_container(cfg, resolve=True)


def method_alphas(name: str) -> list[float]:
    method = load_method(name)
    return [
        float(s.split(":")[1]) if s.startswith("behavioral:") else np.nan for s in method.scorers
    ]


def synthesise(root: Path, episodes: int, rng: np.random.Generator) -> None:
    store = Store(root)
    store.check_format(create=True)
    config = base_config()
    for m_index, name in enumerate(TABLE_5_1_METHODS):
        method = load_method(name)
        run_id = f"eval-{name}-synthetic"
        config["method"] = {"scorers": list(method.scorers), "policy": method.policy}
        config["episodes"] = episodes
        store.write_run(
            run_id,
            run_row(run_id, "eval", method=name, method_config=name, policy=method.policy,
                    scorers=method.scorers, env="default", simulation=SIMULATION_VERSION,
                    map_name="fixed:open", episodes=episodes, seed=0,
                    config_yaml=yaml.safe_dump(config)) | {"status": "complete"},
        )  # fmt: skip
        alphas = method_alphas(name)
        for chunk in range(0, episodes, CHUNK_EPISODES):
            ep_rows, dec_frames, choice_frames, step_frames = [], [], [], []
            for i in range(chunk, min(chunk + CHUNK_EPISODES, episodes)):
                n_dec = int(rng.integers(85, 116))
                increments = rng.integers(1, 4, size=n_dec)
                steps = np.cumsum(increments)
                total = int(steps[-1])
                coverage = np.minimum(1.0, np.sqrt(np.arange(1, total + 1) / (0.8 * total)))
                t = {k: float(np.argmax(coverage >= k) + 1) for k in (0.5, 0.9, 0.95, 0.98)}
                if rng.random() < 0.03:  # a few censored episodes
                    t[0.98] = np.nan
                ret = 700 - total + rng.normal(0, 20)
                ep_rows.append(
                    {
                        "run_id": run_id, "method": name, "episode": i,
                        "seed": episode_seed(0, i), "env": "default",
                        "simulation": SIMULATION_VERSION, "map": "fixed:open",
                        "map_digest": "0" * 16, "ablation": None, "checkpoint": None,
                        "checkpoint_sha256": None, "train_run": None,
                        "start_row": 50, "start_col": 50,
                        "return": ret, "steps": total, "n_decisions": n_dec,
                        "path_m": 0.46 * total, "ent_per_step": 25 + rng.normal(0, 1),
                        "return_per_decision": ret / n_dec, "final_coverage": 1.0,
                        "t50": t[0.5], "t90": t[0.9], "t95": t[0.95], "t98": t[0.98],
                        "outcome": "success" if np.isfinite(t[0.98]) else "truncated",
                        "wall_s": 0.2,
                    }
                )  # fmt: skip
                if name == "model":
                    taken = np.concatenate([[0], steps[:-1]])
                    p5 = 1 / (1 + np.exp(-(0.6 - 0.01 * taken)))
                    action = (rng.random(n_dec) < p5).astype(np.int64)
                elif len(alphas) > 1:
                    action = rng.integers(0, len(alphas), size=n_dec)
                else:
                    action = np.zeros(n_dec, np.int64)
                decision = {
                    "run_id": run_id, "method": name, "episode": i,
                    "decision": np.arange(n_dec), "step": steps, "action": action,
                    "alpha": np.asarray(alphas)[action],
                    "scorer": np.asarray(method.scorers)[action],
                    "coverage": coverage[steps - 1], "map_entropy": rng.random(n_dec) * 6000,
                    "n_candidates": rng.integers(1, 30, n_dec),
                    "chosen_row": rng.integers(0, 100, n_dec),
                    "chosen_col": rng.integers(0, 100, n_dec), "utility": rng.random(n_dec),
                    "reward": rng.normal(5, 2, n_dec), "goal_reached": True, "replans": 0,
                }  # fmt: skip
                base_r, base_c = rng.integers(0, 100, n_dec), rng.integers(0, 100, n_dec)
                for k, a in enumerate(ANALYSIS_ALPHAS):
                    moved = rng.random(n_dec) < 0.08 * k
                    choice_frames.append(
                        pd.DataFrame(
                            {
                                "run_id": run_id, "method": name, "episode": i,
                                "decision": np.arange(n_dec), "alpha": a,
                                "row": np.where(moved, rng.integers(0, 100, n_dec), base_r),
                                "col": np.where(moved, rng.integers(0, 100, n_dec), base_c),
                            }
                        )
                    )  # fmt: skip
                dec_frames.append(pd.DataFrame(decision))
                step_frames.append(
                    pd.DataFrame(
                        {
                            "run_id": run_id, "method": name, "episode": i,
                            "step": np.arange(1, total + 1), "coverage": coverage,
                            "map_entropy": 6000 * (1 - coverage),
                        }
                    )
                )  # fmt: skip
            store.write_chunk(
                run_id,
                chunk // CHUNK_EPISODES,
                {
                    "episodes": pd.DataFrame(ep_rows),
                    "decisions": pd.concat(dec_frames, ignore_index=True),
                    "alpha_choices": pd.concat(choice_frames, ignore_index=True),
                    "steps": pd.concat(step_frames, ignore_index=True),
                },
            )
        del m_index
    rows = []
    for a_index, ablation in enumerate(ABLATIONS):
        n = 3000
        e = np.arange(n)
        steps = 165 - (25 - 3 * a_index) * (1 - np.exp(-e / 700)) + rng.normal(0, 12, n)
        rows.append(
            pd.DataFrame(
                {
                    "run_id": f"train-model-{ablation}", "method": "model", "ablation": ablation,
                    "episode": e, "return": 350 + 0.05 * e + rng.normal(0, 60, n),
                    "steps": np.round(steps).astype(np.int64),
                    "n_decisions": np.round(steps / 5).astype(np.int64),
                    "epsilon": np.maximum(0.05, 1 - e / 2000),
                    "loss": rng.random(n), "q_mean": rng.random(n), "updates": e * 6,
                    "final_coverage": 1.0, "eval_steps": np.nan, "eval_success": np.nan,
                    "eval_return": np.nan, "wall_s": 3.0,
                }
            )
        )  # fmt: skip
    store.write_table("training", "part-train.parquet", pd.concat(rows, ignore_index=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "runs"
        start = time.perf_counter()
        synthesise(root, args.episodes, np.random.default_rng(0))
        synth_s = time.perf_counter() - start
        decisions = len(pd.read_parquet(root / "decisions", columns=["episode"]))
        times = []
        for r in range(args.repeats):
            command = [
                sys.executable, "-m", "beexp.analysis.app",
                f"store.root={root}", f"out={tmp}/analysis{r}",
            ]  # fmt: skip
            start = time.perf_counter()
            proc = subprocess.run(command, capture_output=True, text=True, check=False)
            times.append(time.perf_counter() - start)
            if proc.returncode != 0:
                sys.exit(f"beexp figures failed:\n{proc.stdout}\n{proc.stderr}")
        print(proc.stdout.strip())
        print(proc.stderr.strip())
    print("| measure | value |\n| --- | --- |")
    print(
        f"| synthetic store: {len(TABLE_5_1_METHODS)} methods x {args.episodes} episodes, "
        f"{decisions} decisions (synthesis {synth_s:.1f} s) | |"
    )
    print(f"| `beexp figures` wall s (median of {args.repeats}) | {statistics.median(times):.1f} |")


if __name__ == "__main__":
    main()
