"""`make bench`: the set-up of a map (docs/benchmarks.md, "Map set-up"): its observable cells
(beexp.sim.maps.observable), the one part of an env's first reset that grows with the map
times the sensor's reach, on the shipped real maps at the resolutions SLAM writes.

For each map, in one run: the definition (one :func:`trace_visible` pass over
every trie node from every reachable cell), :func:`compute_observable` cold (no cache, the
sensor's subtree and arrival tries built as in a process's first map), the
same map again in the process (memory), and in a fresh process state from the disk cache;
each the median of ``--repeats``, the first two alternating. Both answers are checked equal.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from functools import partial
from pathlib import Path

import numba
import numpy as np

from beexp.experiment.jobs import compose_job
from beexp.experiment.rollout import make_env
from beexp.sim.maps import observable
from beexp.sim.perception.rays import trace_visible

MAPS = (("default", 0.1), ("ros_hall", 0.05), ("ros_tb3", 0.025), ("ros_sample", 0.025),
        ("ros_hall", 0.025))  # fmt: skip


@numba.njit(cache=True, nogil=True)
def trace_per_cell(occupied, poses, d_row, d_col, parent, stamp, out):
    """The definition: one :func:`trace_visible` (hits included) per pose, every trie node."""
    count = 0
    for k in range(poses.shape[0]):
        count += trace_visible(occupied, poses[k, 0], poses[k, 1], d_row, d_col, parent, True,
                               stamp, 1, out[count:])  # fmt: skip
    return count


def definition_cells(occupied, reachable, trie) -> np.ndarray:
    poses = np.argwhere(reachable).astype(np.int64)
    stamp = np.zeros(occupied.size, np.int64)
    out = np.empty(occupied.size, np.int64)
    count = trace_per_cell(occupied, poses, trie.d_row, trie.d_col, trie.parent, stamp, out)
    seen = np.sort(out[:count])
    return seen[~occupied.reshape(-1)[seen]]


def world_of(env_name: str, resolution_m: float):
    overrides = [f"env={env_name}", f"env.resolution_m={resolution_m}"]
    job = compose_job("eval", "method=nearest_frontier", *overrides)
    env = make_env(job.method, **job.episode_env_kwargs).unwrapped
    env.reset(seed=0)
    return env._world, env._lidar.trie


def timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}")  # fmt: skip
    print("\n| map | cells | reachable | definition, s | `compute_observable`, cold, s | ratio "
          "| again in the process, ms | from the disk cache, ms |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    folder = Path(tempfile.mkdtemp(prefix="beexp-bench-"))
    for env_name, resolution_m in MAPS:
        world, trie = world_of(env_name, resolution_m)
        occupied, reachable = world.occupied, world.reachable
        same = np.array_equal(definition_cells(occupied, reachable, trie), world.observable)
        definition = partial(definition_cells, occupied, reachable, trie)

        def cold(occupied=occupied, reachable=reachable, trie=trie):
            observable._subtrees.clear()  # a process's first map with this sensor: the
            observable._arrivals.clear()  # subtree and arrival tries are built too
            return observable.compute_observable(occupied, reachable, trie)

        kept = partial(observable.observable_cells, occupied, reachable, trie, folder)
        old, new = [], []
        for _ in range(args.repeats):
            old.append(timed(definition))
            new.append(timed(cold))
        observable._kept.clear()
        kept()  # computed and written
        memory = statistics.median(timed(kept) for _ in range(args.repeats))
        disk = []
        for _ in range(args.repeats):
            observable._kept.clear()  # as a fresh process finds it
            disk.append(timed(kept))
        on_disk = occupied.size >= observable.DISK_MIN_CELLS
        cached = f"{1e3 * statistics.median(disk):.1f}" if on_disk else "— (memory only)"
        o, n = statistics.median(old), statistics.median(new)
        print(f"| `{env_name}` at {resolution_m} m | {occupied.shape[0]} × {occupied.shape[1]} "
              f"| {int(reachable.sum())} | {o:.2f} | {n:.3f} | ×{o / n:.1f} "
              f"| {1e3 * memory:.2f} | {cached} |" + ("" if same else " CELLS DIFFER"))  # fmt: skip


if __name__ == "__main__":
    main()
