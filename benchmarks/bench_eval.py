"""`make bench`: wall time of a 500-episode eval of alpha_0.2 with 2 workers (docs/benchmarks.md).

Runs the real command line into a temporary store, a few times, and prints the median.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    times = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as root:
            command = [
                sys.executable,
                "-m",
                "beexp.cli",
                "eval",
                "method=alpha_0.2",
                f"episodes={args.episodes}",
                f"workers={args.workers}",
                "progress=false",
                f"store.root={root}/runs",
                f"hydra.run.dir={root}/outputs",
            ]
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            times.append(time.perf_counter() - start)
    print("| measure | value |\n| --- | --- |")
    print(
        f"| `beexp eval method=alpha_0.2 episodes={args.episodes} workers={args.workers}`, "
        f"wall s (median of {args.repeats}) | {statistics.median(times):.1f} "
        f"({args.episodes / statistics.median(times):.1f} episodes/s) |"
    )


if __name__ == "__main__":
    main()
