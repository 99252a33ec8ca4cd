"""Small worlds and the noisy scan kernel called as a dict, for the sensing tests
(test_noise, test_pose)."""

import numpy as np
from hypothesis import strategies as st

from beexp.sim.perception.noise import BeamTable, SensorNoise, noisy_scan_cells

RANGE = 12.0


def world(seed: int, size: int = 30) -> tuple[np.ndarray, tuple[int, int]]:
    rng = np.random.default_rng(seed)
    occupied = rng.random((size, size)) < 0.12
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    free = np.argwhere(~occupied)
    return occupied, tuple(int(v) for v in free[rng.integers(len(free))])


def kernel_cells(occupied, robot, trie, noise, uniform, normal, at=None, shift=0):
    """{flat cell: reads a hit} of the kernel's scan from ``robot`` fused at ``at``."""
    beams = BeamTable.of(trie)
    cells = occupied.size
    out, hits = np.zeros(len(trie.d_row), np.int64), np.zeros(len(trie.d_row), bool)
    n = noisy_scan_cells(occupied, *robot, *(robot if at is None else at), shift,
                         beams.d_row, beams.d_col, beams.length, beams.dist,
                         RANGE, noise.parameters, uniform, normal, np.zeros(cells, np.int64), 1,
                         np.zeros(cells, np.int64), out, hits)  # fmt: skip
    return dict(zip(out[:n].tolist(), hits[:n].tolist(), strict=True))


noises = st.builds(
    SensorNoise,
    sigma_cells=st.sampled_from([0.0, 0.3, 2.0]),
    sigma_per_cell=st.sampled_from([0.0, 0.02, 0.2]),
    dropout=st.sampled_from([0.0, 0.1, 1.0]),
    spurious=st.sampled_from([0.0, 0.2, 1.0]),
    max_range=st.sampled_from([0.0, 0.3, 1.0]),
)
