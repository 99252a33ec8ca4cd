"""`make bench`: speed of the simulator on this machine (docs/benchmarks.md).

Measures, in one run (the machine is shared: compare ratios):
  * fixed-α (0.2) episodes per second on the default office map, median of repeats, in one
    process and in two processes at once;
  * the median time of one decision (``step``: decide + drive) and of its decision part
    (frontiers → IG → planning);
  * each stage's mean time per call inside whole episodes (as the env calls it);
  * ms per decision on generated offices of 100², 200² and 400² cells;
  * the ratio against the plain pipeline (beexp.sim.plain) on the same episode.
Prints Markdown tables for docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import multiprocessing
import platform
import statistics
import time

import numpy as np

from beexp.sim.env import ExplorationEnv
from beexp.sim.plain import PlainExplorationEnv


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
        "decisions": np.mean([i["n_decisions"] for i in infos]),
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


def two_process_rate(episodes: int) -> float:
    """Episodes/s of two processes running fixed-α episodes at once (sum of their rates)."""
    context = multiprocessing.get_context("fork")
    barrier = context.Barrier(2)
    queue = context.Queue()
    workers = [
        context.Process(target=_rate_worker, args=(barrier, queue, episodes, w)) for w in range(2)
    ]
    for w in workers:
        w.start()
    rates = [queue.get() for _ in workers]
    for w in workers:
        w.join()
    return sum(rates)


def _rate_worker(barrier, queue, episodes: int, worker: int) -> None:
    env = ExplorationEnv(scorers=["behavioral:0.2"])
    episode(env, 0)
    barrier.wait()
    start = time.perf_counter()
    for i in range(episodes):
        episode(env, 10_000 * worker + i)
    queue.put(episodes / (time.perf_counter() - start))


STAGES = {  # (env part, method) → what it is; all run through the env, as in an episode
    ("_pipeline", "candidates"): "frontier mask + labels + candidates",
    ("_pipeline", "cost"): "costmap (Eq. 3.14, incremental)",
    ("_pipeline", "distances"): "Dijkstra to the candidates",
    ("_pipeline", "information"): "IG, candidates × 7 entropies",
    ("", "_drive"): "motion steps to the goal: scans, log-odds updates, coverage counts",
}


def instrument(env, stages) -> tuple[dict, dict]:
    """Wrap each (env part, method) of ``stages`` so that its calls add their seconds and
    their count to the two dicts returned (keyed by stage), which the caller may reset."""
    spent = dict.fromkeys(stages, 0.0)
    calls = dict.fromkeys(stages, 0)

    def timed(name, method):
        def run(*args):
            start = time.perf_counter()
            out = method(*args)
            spent[name] += time.perf_counter() - start
            calls[name] += 1
            return out

        return run

    for name in stages:
        part, method = name
        owner = getattr(env, part) if part else env
        setattr(owner, method, timed(name, getattr(owner, method)))
    return spent, calls


def stage_times(episodes: int, **kwargs) -> tuple[dict, dict]:
    """Mean ms per call of each stage over whole episodes, and the mean calls per decision."""
    env = ExplorationEnv(scorers=["behavioral:0.2"], **kwargs)
    episode(env, 0)
    spent, calls = instrument(env, STAGES)
    decisions = 0
    for seed in range(episodes):
        decisions += episode(env, seed)["n_decisions"]
    per_call = {name: 1e3 * spent[name] / max(calls[name], 1) for name in STAGES}
    per_decision = {name: calls[name] / decisions for name in STAGES}
    return per_call, per_decision


def size_curve(
    sizes=(100, 200, 400), decisions: int = 40, seeds: int = 3, observation: str = "full"
) -> list[dict]:
    """ms per decision on generated offices of sizes² cells (0.1 m): median of ``decisions``
    decisions from each of ``seeds`` episodes, with the cells a decision changes and the
    cells known by then. ``observation``: ``full`` (the thesis' whole-map frame, what
    training and a model's eval build) or ``none`` (what ``beexp eval`` runs a fixed or
    random scorer with)."""
    return [_decisions_on(n, decisions, seeds, observation) for n in sizes]


def _decisions_on(n: int, decisions: int, seeds: int, observation: str = "full") -> dict:
    env = ExplorationEnv(
        scorers=["behavioral:0.2"],
        layout="office",
        map_rows=n,
        map_cols=n,
        max_steps=10**6,
        observation=observation,
    )
    env.reset(seed=0)
    env.step(0)  # compile / load the kernels
    step_ms, changed, known = [], [], []
    for seed in range(seeds):
        env.reset(seed=seed)
        for _ in range(decisions):
            place = len(env._changes)
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(0)
            step_ms.append(1e3 * (time.perf_counter() - start))
            changed.append(len(env._changes.since(place)[0]))  # once per scan that changed it
            known.append(int(np.count_nonzero(env._known)))
            if terminated or truncated:
                break
    return {
        "cells": n * n,
        "step_ms": statistics.median(step_ms),
        "mean_ms": statistics.fmean(step_ms),
        "changed": float(np.mean(changed)),
        "known": float(np.mean(known)),
        "decisions": len(step_ms),
    }


def plain_twin_ratio(seed: int = 0) -> tuple[float, float]:
    """Wall seconds of one episode with the kernels and with the plain twin pipeline."""
    fast = ExplorationEnv(scorers=["behavioral:0.2"])
    episode(fast, seed)
    start = time.perf_counter()
    a = episode(fast, seed)
    fast_s = time.perf_counter() - start
    start = time.perf_counter()
    b = episode(PlainExplorationEnv(scorers=["behavioral:0.2"]), seed)
    plain_s = time.perf_counter() - start
    same = (a["steps"], a["n_decisions"]) == (b["steps"], b["n_decisions"])
    print(f"plain twin episode: same steps/decisions as the kernels: {same}")
    return fast_s, plain_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--no-plain", action="store_true", help="skip the plain-twin episode")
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
    print(
        f"| fixed-α episodes/s, two processes at once ({args.episodes} episodes each) "
        f"| {two_process_rate(args.episodes):.1f} |"
    )
    per_call, per_decision = stage_times(args.episodes)
    for name, title in STAGES.items():
        print(
            f"| {title}, mean ms per call ({per_decision[name]:.1f} calls per decision) "
            f"| {per_call[name]:.3f} |"
        )
    print(
        "\n| map (generated office, 0.1 m) | decisions | one decision, median ms (mean) "
        "| same, observation=none | cells changed per decision | cells known |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for row, bare in zip(size_curve(), size_curve(observation="none"), strict=True):
        side = int(round(row["cells"] ** 0.5))
        print(
            f"| {side} × {side} | {row['decisions']} | {row['step_ms']:.2f} "
            f"({row['mean_ms']:.2f}) | {bare['step_ms']:.2f} ({bare['mean_ms']:.2f}) "
            f"| {row['changed']:.0f} | {row['known']:.0f} |"
        )
    if not args.no_plain:
        fast_s, plain_s = plain_twin_ratio()
        print(
            f"| one episode: kernels / plain twin pipeline, s | {fast_s:.3f} / {plain_s:.1f} "
            f"(×{plain_s / fast_s:.0f}) |"
        )


if __name__ == "__main__":
    main()
