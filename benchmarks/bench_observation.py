"""`make bench`: the window design's observation frame (docs/simulation.md, Observation) at
map sizes from the thesis' 100 × 100 cells to 640 × 480 (docs/benchmarks.md, "The window
observation"): a 10 m window at 0.025 m (400 × 400 cells) and the whole-map overview, both
block-averaged to 100 × 100, on a random belief. Beside it, in the same run, the same frame
built with fresh arrays and a division by integer counts, as it was built before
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

from beexp.sim.observation import WindowObservation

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


def frame_fresh(observer: WindowObservation, probability, robot) -> np.ndarray:
    """The window frame with a fresh window array and fresh block means (the same bits)."""
    n, w = observer.shape[0], observer.window
    rows, cols = observer.map_shape
    window = np.ones((w, w))
    top, left = robot[0] - w // 2, robot[1] - w // 2
    r0, r1, c0, c1 = max(top, 0), min(top + w, rows), max(left, 0), min(left + w, cols)
    window[r0 - top : r1 - top, c0 - left : c1 - left] = probability[r0:r1, c0:c1]
    out = np.empty((3, n, n), np.float32)
    out[0] = block_mean_fresh(window, n, n)
    out[1] = block_mean_fresh(probability, n, n)
    out[2] = 0.0
    out[2, robot[0] * n // rows, robot[1] * n // cols] = 1.0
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
    print("\n| map cells | window frame, kept buffers, ms | same, fresh arrays, ms | ratio |")
    print("| --- | --- | --- | --- |")
    for shape in SIZES:
        probability = rng.random(shape)
        observer = WindowObservation(shape, resolution_m=0.025, window_m=10.0, cells=100)
        robot = (shape[0] // 2, shape[1] // 2)
        kept = partial(observer.frame, probability, robot)
        fresh = partial(frame_fresh, observer, probability, robot)
        assert np.array_equal(kept(), fresh())
        ms = {
            name: median_ms(call, args.repeats) for name, call in (("kept", kept), ("fresh", fresh))
        }
        print(f"| {shape[0]} × {shape[1]} | {ms['kept']:.2f} | {ms['fresh']:.2f} | "
              f"×{ms['fresh'] / ms['kept']:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
