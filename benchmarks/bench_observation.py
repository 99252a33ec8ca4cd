"""`make bench`: the window design's observation frame (docs/simulation.md, Observation) at
map sizes from the thesis' 100 × 100 cells to 640 × 480 (docs/benchmarks.md, "The window
observation"): a 10 m window at 0.025 m (400 × 400 cells) and the whole-map overview, both
block-averaged to 100 × 100, on a random belief. Beside it, in the same run, the overview's
block means into fresh arrays divided by integer counts, as the frame computed them before
:class:`beexp.sim.observation.BlockMean` kept its buffers (the same bits, checked): the ratio
is the figure to compare across machines.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from functools import partial

import numpy as np

from beexp.sim.observation import BlockMean, WindowObservation

SIZES = ((100, 100), (200, 200), (400, 400), (480, 640))


def block_mean_fresh(grid, rows, cols):
    """The block means into fresh arrays, divided by integer counts (the same bits)."""
    out = np.asarray(grid, np.float64)
    for axis, n in ((0, rows), (1, cols)):
        size = out.shape[axis]
        if n == size:
            continue
        starts = (np.arange(n) * size) // n
        counts = np.maximum(np.diff(starts, append=size), 1)
        out = np.add.reduceat(out, starts, axis=axis)
        out = out / (counts[:, None] if axis == 0 else counts[None, :])
    return out


def median_ms(call, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"{platform.processor() or platform.machine()}, median of {args.repeats}")
    print("\n| map cells | window frame, ms | overview, kept buffers, ms | overview, fresh arrays, "
          "ms | ratio |")  # fmt: skip
    print("| --- | --- | --- | --- | --- |")
    for shape in SIZES:
        probability = rng.random(shape)
        observer = WindowObservation(shape, resolution_m=0.025, window_m=10.0, cells=100)
        overview = BlockMean(shape, 100, 100)
        robot = (shape[0] // 2, shape[1] // 2)
        assert np.array_equal(overview(probability), block_mean_fresh(probability, 100, 100))
        calls = {
            "frame": partial(observer.frame, probability, robot),
            "kept": partial(overview, probability),
            "fresh": partial(block_mean_fresh, probability, 100, 100),
        }
        ms = {name: median_ms(call, args.repeats) for name, call in calls.items()}
        print(f"| {shape[0]} × {shape[1]} | {ms['frame']:.2f} | {ms['kept']:.2f} | "
              f"{ms['fresh']:.2f} | ×{ms['fresh'] / ms['kept']:.1f} |")  # fmt: skip


if __name__ == "__main__":
    main()
