"""`make bench`: the map-size curve per stage (docs/benchmarks.md, "Map size, per stage"): where a
heuristic decision's time goes as the map grows from the thesis' 100 × 100 cells to a
640 × 480-cell office at 0.025 m, the resolution SLAM writes.

For each map (generated offices: 100², 200² and 400² cells at 0.1 m, 640 × 480 at 0.025 m), the
first ``--decisions`` decisions of ``--episodes`` episodes of α = 0.2 (``observation=none``, what
``beexp eval`` runs a heuristic with), each decision's time in every stage as the env calls it
(the stages of ``bench_env.py``, the drive split into its motion steps and its A* re-plans), the
cells its scans changed and its re-plans. Prints the medians per decision and the means (the
re-plans are rare but long, so the two differ most there), each the median of ``--rounds``
rounds (the episodes are the same in every round, so the rounds differ by the machine only).
Then the same for the window model (``models/model_window.pt``, ``observation=window``): a
decision from its observation to the next, and the network's forward pass within it.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
from bench_env import STAGES, instrument

from beexp.sim.env import ExplorationEnv

MAPS = ((100, 100, 0.1), (200, 200, 0.1), (400, 400, 0.1), (480, 640, 0.025))  # rows, cols, m
REPLAN = ("", "_plan_to")  # the drive's A* re-plan (its costmap included)
COLUMNS = (*STAGES, REPLAN)
TITLES = {**STAGES, REPLAN: "A* re-plans (inside the drive)"}


def decisions_on(rows: int, cols: int, resolution_m: float, decisions: int, episodes: int):
    """Per decision: the step's ms, each stage's ms (``COLUMNS``; the drive net of its
    re-plans), the cells its scans changed and its re-plans."""
    env = ExplorationEnv(scorers=["behavioral:0.2"], layout="office", map_rows=rows,
                         map_cols=cols, resolution_m=resolution_m, max_steps=10**6,
                         observation="none")  # fmt: skip
    env.reset(seed=0)
    env.step(0)  # compile / load the kernels, build the map's set-up
    spent, calls = instrument(env, COLUMNS)
    out = []
    for seed in range(episodes):
        env.reset(seed=seed)
        for _ in range(decisions):
            for name in COLUMNS:
                spent[name], calls[name] = 0.0, 0
            place = len(env._changes)
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(0)
            row = {"step": 1e3 * (time.perf_counter() - start)}
            row.update({name: 1e3 * spent[name] for name in COLUMNS})
            row[("", "_drive")] -= row[REPLAN]  # the motion steps alone
            row["changed"] = len(env._changes.since(place)[0])
            row["replans"] = calls[REPLAN]
            out.append(row)
            if terminated or truncated:
                break
    return out


def window_model_decisions(
    rows: int, cols: int, resolution_m: float, decisions: int, episodes: int
) -> list[dict]:
    """Per decision of the window model (``models/model_window.pt``, ``observation=window``):
    its ms from the observation to the next one, the network's forward pass and the step."""
    from beexp.agents.policy import GreedyQPolicy
    from beexp.agents.shipped import models_dir

    env = ExplorationEnv(scorers=["behavioral:0.2", "behavioral:5.0"], layout="office",
                         map_rows=rows, map_cols=cols, resolution_m=resolution_m,
                         max_steps=10**6, observation="window")  # fmt: skip
    policy = GreedyQPolicy(models_dir() / "model_window.pt", env.observation_space.shape,
                           ("behavioral:0.2", "behavioral:5.0"), "window")  # fmt: skip
    observation, info = env.reset(seed=0)
    env.step(policy(observation, info))  # compile / load the kernels, build the map's set-up
    out = []
    for seed in range(episodes):
        observation, info = env.reset(seed=seed)
        for _ in range(decisions):
            start = time.perf_counter()
            action = policy(observation, info)
            chosen = time.perf_counter()
            observation, _, terminated, truncated, info = env.step(action)
            done = time.perf_counter()
            out.append({"window_model": 1e3 * (done - start), "forward": 1e3 * (chosen - start)})
            if terminated or truncated:
                break
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=40)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=3, help="each figure: the rounds' median")
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}"
    )
    print("\n| stage | " + " | ".join(f"{c} × {r} at {m} m" for r, c, m in MAPS) + " |")
    print("| --- |" + " ---: |" * len(MAPS))
    rounds = [[decisions_on(r, c, m, args.decisions, args.episodes) for r, c, m in MAPS]
              for _ in range(args.rounds)]  # fmt: skip

    def row(title, key, how=statistics.median, fmt="{:.2f}"):
        cells = [fmt.format(statistics.median(how([d[key] for d in one[j]]) for one in rounds))
                 for j in range(len(MAPS))]  # fmt: skip
        print(f"| {title} | " + " | ".join(cells) + " |")

    row("decisions measured", "step", len, "{}")
    row("one decision, median ms", "step")
    row("one decision, mean ms", "step", statistics.fmean)
    for name in COLUMNS:
        row(f"{TITLES[name]}, median ms", name)
    for name in COLUMNS:
        row(f"{TITLES[name]}, mean ms", name, statistics.fmean)
    row("cells changed per decision, mean", "changed", statistics.fmean, "{:.0f}")
    row("A* re-plans per decision, mean", "replans", statistics.fmean)
    row("decisions with a re-plan, share", "replans", lambda v: np.mean(np.array(v) > 0))
    window = [[window_model_decisions(r, c, m, args.decisions, args.episodes) for r, c, m in MAPS]
              for _ in range(args.rounds)]  # fmt: skip
    for title, key in (
        ("window-model decision (network + step, `model_window.pt`), median ms", "window_model"),
        ("its network forward pass, median ms", "forward"),
    ):
        medians = [[statistics.median(d[key] for d in one[j]) for one in window]
                   for j in range(len(MAPS))]  # fmt: skip
        print(f"| {title} | " + " | ".join(f"{statistics.median(m):.2f}" for m in medians) + " |")


if __name__ == "__main__":
    main()
