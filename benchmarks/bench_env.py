"""`make bench`: speed of the simulator on this machine (issue #2 targets).

Measures, in one process and one run (the machine is shared: compare ratios):
  * fixed-α (0.2) episodes per second on the default office map, median of repeats;
  * the median time of one decision (``step``: decide + drive) and of its decision part
    (frontiers → IG → planning);
  * the ratio against the plain reference pipeline (beexp.sim.reference) on the same episode;
  * the hot kernels one by one.
Prints a Markdown table for docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

from beexp.sim.env import ExplorationEnv
from beexp.sim.reference import ReferenceExplorationEnv


def episode(env, seed) -> dict:
    env.reset(seed=seed)
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(0)
        done = terminated or truncated
    return info


def episodes_per_second(repeats: int, episodes: int, **kwargs) -> tuple[float, dict]:
    env = ExplorationEnv(scorers=["behavioral:0.2"], **kwargs)
    episode(env, 0)  # compile and cache
    rates, infos = [], []
    for r in range(repeats):
        start = time.perf_counter()
        infos = [episode(env, 1000 * r + i) for i in range(episodes)]
        rates.append(episodes / (time.perf_counter() - start))
    summary = {
        "steps": np.mean([i["steps"] for i in infos]),
        "decisions": np.mean([i["decision_steps"] for i in infos]),
    }
    return statistics.median(rates), summary


def decision_times(episodes: int) -> tuple[float, float]:
    """Median ms of a whole step and of its decision part (_prepare_decision)."""
    env = ExplorationEnv(scorers=["behavioral:0.2"])
    prepare_ms = []
    original = env._prepare_decision

    def timed():
        start = time.perf_counter()
        original()
        prepare_ms.append(1e3 * (time.perf_counter() - start))

    env._prepare_decision = timed
    step_ms = []
    for seed in range(episodes):
        env.reset(seed=seed)
        done = False
        while not done:
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(0)
            step_ms.append(1e3 * (time.perf_counter() - start))
            done = terminated or truncated
    return statistics.median(step_ms), statistics.median(prepare_ms)


def kernel_times(repeats: int = 200) -> dict:
    """Median ms of each hot kernel at a mid-episode state of the default map."""
    env = ExplorationEnv(scorers=["behavioral:0.2"])
    env.reset(seed=0)
    for _ in range(12):  # about half an episode (~26 decisions)
        env.step(0)
    c = env.config
    from beexp.sim.costmap import costmap
    from beexp.sim.planning import dijkstra
    from beexp.sim.sensing import probability

    p = probability(env._log_odds)
    free, unknown, occupied = c.thresholds.classify(p)
    candidates = env._candidates(free, unknown, occupied)
    cost = costmap(occupied, free, unknown, c.resolution_m, c.planner)
    log_odds = env._log_odds.copy()

    def scan():
        env._log_odds[...] = log_odds
        env._scan()

    jobs = {
        "scan + log-odds update (360 beams)": scan,
        "frontier mask + labels + candidates": lambda: env._candidates(free, unknown, occupied),
        f"IG, {len(candidates)} candidates x {len(env._entropy_scorers)} entropies": lambda: (
            env._information(occupied, candidates)
        ),
        "costmap (Eq. 3.14)": lambda: costmap(occupied, free, unknown, c.resolution_m, c.planner),
        f"Dijkstra to {len(candidates)} candidates": lambda: dijkstra(cost, env._robot, candidates),
    }
    out = {}
    for name, job in jobs.items():
        job()
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            job()
            times.append(1e3 * (time.perf_counter() - start))
        out[name] = statistics.median(times)
    return out


def reference_ratio(seed: int = 0) -> tuple[float, float]:
    """Wall seconds of one episode with the kernels and with the reference pipeline."""
    fast = ExplorationEnv(scorers=["behavioral:0.2"])
    episode(fast, seed)
    start = time.perf_counter()
    a = episode(fast, seed)
    fast_s = time.perf_counter() - start
    start = time.perf_counter()
    b = episode(ReferenceExplorationEnv(scorers=["behavioral:0.2"]), seed)
    reference_s = time.perf_counter() - start
    same = (a["steps"], a["decision_steps"]) == (b["steps"], b["decision_steps"])
    print(f"reference episode: same steps/decisions as the kernels: {same}")
    return fast_s, reference_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--no-reference", action="store_true")
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}"
    )
    rate, summary = episodes_per_second(args.repeats, args.episodes)
    rate_old, summary_old = episodes_per_second(args.repeats, args.episodes, stop_at_seen_goal=True)
    step_ms, prepare_ms = decision_times(5)
    print("| measure | value |\n| --- | --- |")
    print(
        f"| fixed-α episodes/s, default map (median of {args.repeats}×{args.episodes}) "
        f"| {rate:.1f} ({summary['steps']:.0f} steps, {summary['decisions']:.0f} decisions) |"
    )
    print(
        f"| same, old rule stop_at_seen_goal=True | {rate_old:.1f} "
        f"({summary_old['steps']:.0f} steps, {summary_old['decisions']:.0f} decisions) |"
    )
    print(f"| one decision (step: decide + drive), median ms | {step_ms:.2f} |")
    print(f"| decision part only (frontiers, IG, planning), median ms | {prepare_ms:.2f} |")
    for name, ms in kernel_times().items():
        print(f"| {name}, median ms | {ms:.3f} |")
    if not args.no_reference:
        fast_s, reference_s = reference_ratio()
        print(
            f"| one episode: kernels / reference pipeline, s | {fast_s:.3f} / {reference_s:.1f} "
            f"(×{reference_s / fast_s:.0f}) |"
        )


if __name__ == "__main__":
    main()
