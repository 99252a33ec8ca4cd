"""Speed of this checkout against another git revision, measured in one run.

    python benchmarks/bench_versions.py --old REV [--rounds 3] [--episodes 20]

Checks REV out into a temporary git worktree and measures both trees in fresh processes,
alternating (so the shared machine's noise falls on both alike): fixed-α (0.2) episodes per
second on the default map and the median ms of one decision (``step``). Prints a Markdown
table with the median of the rounds and the ratio new / old. The first round of each tree
also compiles its numba kernels (excluded: each process warms up on one episode).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MEASURE = """
import json, statistics, sys, time
from beexp.sim.env import ExplorationEnv

episodes = int(sys.argv[1])
env = ExplorationEnv(scorers=["behavioral:0.2"])
step_ms = []


def episode(seed, timed):
    env.reset(seed=seed)
    done = False
    while not done:
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(0)
        if timed:
            step_ms.append(1e3 * (time.perf_counter() - start))
        done = terminated or truncated


episode(0, False)  # compile / load the kernels
start = time.perf_counter()
for seed in range(episodes):
    episode(seed, False)
rate = episodes / (time.perf_counter() - start)
for seed in range(5):
    episode(seed, True)
print(json.dumps({"rate": rate, "step_ms": statistics.median(step_ms)}))
"""


def measure(src: Path, episodes: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", MEASURE, str(episodes)],
        env=env,
        cwd=tempfile.gettempdir(),
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="git revision to compare against")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "old"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree), args.old],
            check=True,
        )
        try:
            runs = {"old": [], "new": []}
            for r in range(args.rounds):
                for name, src in (("old", tree / "src"), ("new", ROOT / "src")):
                    runs[name].append(measure(src, args.episodes))
                    print(f"round {r + 1} {name}: {runs[name][-1]}", file=sys.stderr)
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=True
            )
    print(
        f"| measure (median of {args.rounds} alternating rounds) | {args.old} | now | now / old |"
    )
    print("| --- | --- | --- | --- |")
    for key, title in (
        ("rate", "fixed-α episodes/s, default map"),
        ("step_ms", "one decision, ms"),
    ):
        old = statistics.median(r[key] for r in runs["old"])
        new = statistics.median(r[key] for r in runs["new"])
        print(f"| {title} | {old:.2f} | {new:.2f} | ×{new / old:.2f} |")


if __name__ == "__main__":
    main()
