"""beexp.sim.candidates.frontier_tracking: the frontier kept from the changed cells equals the full
pipeline (frontier_candidates) exactly, after any sequence of changes (docs/testing.md)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.sim.candidates.frontier_tracking import FrontierTracker
from beexp.sim.candidates.frontiers import FrontierConfig, frontier_candidates
from beexp.sim.perception.belief import Thresholds
from beexp.sim.perception.sensing import probability

FAST = settings(max_examples=80, deadline=None, database=None)


@FAST
@given(
    seed=st.integers(0, 2**32 - 1),
    strict=st.booleans(),
    clearance=st.integers(0, 2),
    min_cells=st.integers(0, 4),
    border=st.integers(0, 2),
    spacing=st.integers(1, 12),
)
def test_tracked_frontier_equals_the_full_pipeline(
    seed, strict, clearance, min_cells, border, spacing
):
    rng = np.random.default_rng(seed)
    shape = tuple(int(x) for x in rng.integers(3, 40, 2))
    config = FrontierConfig(
        strict=strict,
        min_clearance_cells=clearance,
        min_component_cells=min_cells,
        border_cells=border,
        candidate_spacing_cells=spacing,
    )
    thresholds = Thresholds()
    log_odds = np.zeros(shape)  # all unknown, as an episode starts
    tracker = FrontierTracker(shape, config)
    changed = None  # the first call reads every cell
    for _ in range(12):
        free, unknown, occupied = thresholds.classify(probability(log_odds))
        got = tracker(free, unknown, occupied, changed)
        want = frontier_candidates(free, unknown, occupied, config)
        np.testing.assert_array_equal(got.reshape(-1, 2), want.reshape(-1, 2))
        # Change a random patch (a scan's square) and a few scattered cells, with repeats.
        r, c = (int(rng.integers(0, n)) for n in shape)
        size = int(rng.integers(1, 8))
        rr, cc = np.mgrid[r : min(r + size, shape[0]), c : min(c + size, shape[1])]
        patch = (rr * shape[1] + cc).ravel()
        scattered = rng.integers(0, log_odds.size, int(rng.integers(0, 6)))
        changed = np.concatenate([patch, scattered, patch[:2]])
        log_odds.reshape(-1)[changed] = rng.choice([-3.0, -1.0, 0.0, 0.1, 1.0, 3.0], len(changed))
    # No change since the last call: the same candidates again.
    free, unknown, occupied = thresholds.classify(probability(log_odds))
    first = tracker(free, unknown, occupied, changed)
    np.testing.assert_array_equal(first, tracker(free, unknown, occupied, np.zeros(0, np.int64)))
