"""``run_episode``'s summary checked against the per-step record it is built from."""

import math

from beexp.experiment.methods import load_method
from beexp.experiment.rollout import make_env, run_episode
from beexp.sim.settings import COVERAGE_THRESHOLDS


def test_time_to_coverage_is_the_first_motion_step_at_the_threshold():
    method = load_method("alpha_5.0")
    result = run_episode(make_env(method), method, seed=3)
    assert len(result.step_coverage) == result.steps
    for threshold in COVERAGE_THRESHOLDS:
        first = next(
            (step for step, c in enumerate(result.step_coverage, start=1) if c >= threshold),
            math.nan,
        )
        assert result.time_to_coverage[threshold] == first or (
            math.isnan(first) and math.isnan(result.time_to_coverage[threshold])
        )
        if not math.isnan(first):  # motion step `first` reached it, the one before did not
            assert result.step_coverage[first - 1] >= threshold
            assert first == 1 or result.step_coverage[first - 2] < threshold
    assert result.return_ == sum(d.reward for d in result.decisions)
