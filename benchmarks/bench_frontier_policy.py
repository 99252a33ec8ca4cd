"""`make bench`: what a decision of the frontier-choosing policy costs (docs/frontier-policy.md).

On the default map (the fixed open office, 100 × 100 cells at 0.1 m), over the decisions of a
few episodes driven by the network:

* a decision of the nearest frontier (``env.step`` without an observation), the reference;
* a ``model_frontier`` decision: the greedy forward pass on the candidate table and the
  ``env.step`` that drives there and builds the next table;
* the forward pass alone;
* one labelled decision of ``train.algorithm=rollout`` (every candidate tried and finished);
* rollout updates per second at batch 32.

Medians of the per-decision times, one process, ``torch.set_num_threads(1)``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from beexp.agents.config import DQNConfig
from beexp.agents.dqn import make_optimizer, rollout_update
from beexp.agents.policy import architecture, build_network, greedy_action
from beexp.experiment.methods import load_method
from beexp.experiment.rollout import make_env
from beexp.experiment.train import candidate_returns


def decision_times(episodes: int) -> dict[str, list[float]]:
    torch.manual_seed(0)
    env = make_env(load_method("model_frontier")).unwrapped
    net = build_network(architecture(env.observation_space.shape, 0, 128, True, "candidates"))
    net.eval()
    cpu = torch.device("cpu")
    times = {"forward": [], "decision": [], "label": []}
    for seed in range(episodes):
        table, _ = env.reset(seed=seed)
        done, k = False, 0
        while not done:
            start = time.perf_counter()
            action = greedy_action(net, table, cpu)
            middle = time.perf_counter()
            table, _, terminated, truncated, _ = env.step(action)
            end = time.perf_counter()
            times["forward"].append(middle - start)
            times["decision"].append(end - start)
            done = terminated or truncated
            if k % 10 == 5 and not done:
                start = time.perf_counter()
                candidate_returns(env)
                times["label"].append(time.perf_counter() - start)
            k += 1
    nearest = make_env(load_method("nearest_frontier"), observation="none").unwrapped
    times["nearest"] = []
    for seed in range(episodes):
        nearest.reset(seed=seed)
        done = False
        while not done:
            start = time.perf_counter()
            _, _, terminated, truncated, _ = nearest.step(0)
            times["nearest"].append(time.perf_counter() - start)
            done = terminated or truncated
    return times


def updates_per_second(repeats: int) -> float:
    torch.manual_seed(0)
    net = build_network(architecture((64, 34), 0, 128, True, "candidates"))
    config = DQNConfig(bf16=False)
    optimizer = make_optimizer(net, config, torch.device("cpu"))
    rng = np.random.default_rng(0)
    tables = rng.random((32, 64, 34), dtype=np.float32)
    tables[:, 20:] = 0
    tables[:, :20, -1] = 1
    returns = np.where(tables[..., -1] > 0, rng.random((32, 64)), np.nan).astype(np.float32)
    batch = {"obs": tables, "returns": returns}
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        rollout_update(net, optimizer, batch, config, torch.device("cpu"))
        times.append(time.perf_counter() - start)
    return 1.0 / statistics.median(times[3:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    times = decision_times(args.episodes)
    print("| measure (default map, median) | value |\n| --- | --- |")
    print(f"| nearest-frontier decision, ms | {1e3 * statistics.median(times['nearest']):.2f} |")
    print(f"| model_frontier decision (forward + step), ms "
          f"| {1e3 * statistics.median(times['decision']):.2f} |")  # fmt: skip
    print(f"| forward pass alone, ms | {1e3 * statistics.median(times['forward']):.2f} |")
    print(f"| labelled decision (rollout), s | {statistics.median(times['label']):.3f} |")
    print(f"| rollout updates/s, batch 32 × 64 rows | {updates_per_second(40):.0f} |")


if __name__ == "__main__":
    main()
