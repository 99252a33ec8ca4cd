"""`make bench`: DQN update speed, replay memory and the estimated training time
(docs/benchmarks.md).

* Double-DQN updates per second at batch 32 on 6 × 100 × 100 inputs: fp32 with the default
  Adam, fp32 with fused Adam, bf16 autocast with fused Adam (median of timed updates);
* forward latency at batch 1 (one greedy decision);
* peak resident memory of a default-capacity replay (100 000 slots) filled to capacity;
* the estimated wall time of 3000 training episodes at the default train_frequency (and at one
  update per decision).
"""

from __future__ import annotations

import argparse
import copy
import resource
import statistics
import time

import numpy as np
import torch

from beexp.agents.config import DQNConfig
from beexp.agents.dqn import make_optimizer, native_bf16, resolve_device, td_update, use_bf16
from beexp.agents.network import QNetwork
from beexp.agents.replay import ReplayBuffer
from beexp.sim.env import ExplorationEnv


def batch_of(batch_size: int, rng) -> dict:
    obs = rng.random((batch_size, 6, 100, 100), dtype=np.float32)
    return {
        "obs": obs,
        "next_obs": obs[::-1].copy(),
        "action": rng.integers(0, 2, batch_size),
        "reward": rng.random(batch_size, np.float32),
        "terminal": np.zeros(batch_size, np.float32),
        "weight": np.ones(batch_size, np.float32),
    }


def updates_per_second(config: DQNConfig, device, repeats: int) -> float:
    torch.manual_seed(0)
    online = QNetwork(6, (100, 100), 2, config.hidden, True).to(device)
    target = copy.deepcopy(online)
    optimizer = make_optimizer(online, config, device)
    batch = batch_of(config.batch_size, np.random.default_rng(0))
    for _ in range(3):
        td_update(online, target, optimizer, batch, config, device)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        td_update(online, target, optimizer, batch, config, device)
        if device.type == "cuda":
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return 1.0 / statistics.median(times)


def forward_ms(device, repeats: int = 50) -> float:
    network = QNetwork(6, (100, 100), 2).to(device)
    x = torch.rand(1, 6, 100, 100, device=device)
    with torch.no_grad():
        network(x)
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            network(x)
            times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def replay_peak_mb(capacity: int) -> tuple[float, float]:
    """(RSS before, peak RSS after filling) in MB."""
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    buffer = ReplayBuffer(capacity, (2, 100, 100), 3, prioritized=True)
    frame = np.random.default_rng(0).random((2, 100, 100))
    buffer.start_episode(frame)
    for i in range(capacity):
        buffer.add(i % 2, 1.0, False, frame)
    buffer.sample(32, 0.4, np.random.default_rng(0))
    return before, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def decisions_per_episode(episodes: int = 5) -> tuple[float, float]:
    """(decisions per episode, ms of env time per decision) with fixed α."""
    env = ExplorationEnv()
    counts, seconds = [], 0.0
    for seed in range(episodes):
        env.reset(seed=seed)
        done, start = False, time.perf_counter()
        while not done:
            _, _, terminated, truncated, info = env.step(0)
            done = terminated or truncated
        seconds += time.perf_counter() - start
        counts.append(info["n_decisions"])
    return float(np.mean(counts)), 1e3 * seconds / sum(counts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--capacity", type=int, default=DQNConfig().buffer_capacity)
    args = parser.parse_args()
    device = resolve_device("auto")
    rates = {
        "fp32, Adam": updates_per_second(
            DQNConfig(fused_adam=False, bf16=False), device, args.repeats
        ),
        "fp32, fused Adam": updates_per_second(DQNConfig(bf16=False), device, args.repeats),
        "bf16 autocast, fused Adam": updates_per_second(DQNConfig(bf16=True), device, args.repeats),
    }
    decisions, env_ms = decisions_per_episode()
    forward = forward_ms(device)
    before, peak = replay_peak_mb(args.capacity)
    print(
        f"device: {device} ({torch.get_num_threads()} threads), torch {torch.__version__}, "
        f"CPU capability {torch.backends.cpu.get_cpu_capability()}, "
        f"native bf16: {native_bf16(device)} (train.bf16=null: {use_bf16(DQNConfig(), device)})"
    )
    print("| measure | value |\n| --- | --- |")
    for name, rate in rates.items():
        print(f"| updates/s at batch 32, {name} | {rate:.1f} |")
    print(f"| forward, batch 1, ms | {forward:.2f} |")
    print(
        f"| replay of {args.capacity} slots filled: peak RSS MB (before) | {peak:.0f} "
        f"({before:.0f}) |"
    )
    c = DQNConfig()
    bf16 = use_bf16(c, device)
    rate = rates["bf16 autocast, fused Adam" if bf16 else "fp32, fused Adam"]
    for frequency in sorted({1, c.train_frequency}):
        updates = c.gradient_steps / frequency
        per_decision_s = updates / rate + (forward + env_ms) / 1e3
        minutes = 3000 * decisions * per_decision_s / 60
        print(
            f"| estimated 3000 episodes ({decisions:.0f} decisions each, {updates:g} updates per "
            f"decision, {'bf16' if bf16 else 'fp32'}) | {minutes:.0f} min |"
        )


if __name__ == "__main__":
    main()
