"""A scorer's choice among the prepared candidates and the memory of goals that failed."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from beexp.sim.decision import FailedGoals, PreparedDecision, choose
from beexp.sim.scoring.scorers import Scorer
from beexp.sim.settings import EnvConfig

BE_02, BE_5 = Scorer.parse("behavioral:0.2"), Scorer.parse("behavioral:5.0")


def prepared(gain: np.ndarray, path_m: np.ndarray) -> PreparedDecision:
    candidates = np.stack([np.arange(len(path_m)), np.zeros(len(path_m), int)], axis=1)
    per_metre = gain / np.maximum(path_m, 0.1)
    return PreparedDecision(
        candidates, path_m, per_metre, lambda i: candidates[i : i + 1], {}, gain
    )


@given(st.lists(st.tuples(st.floats(0, 50), st.floats(0.1, 30)), min_size=1, max_size=12))
def test_a_scorer_picks_the_arg_max_of_its_row(rows):
    gain = np.array([[g for g, _ in rows], [2 * g for g, _ in rows]])
    path_m = np.array([m for _, m in rows])
    decision = prepared(gain, path_m)
    rng = np.random.default_rng(0)
    for k, scorer in enumerate((BE_02, BE_5)):
        pick, utility = choose(scorer, decision, (BE_02, BE_5), None, rng, 0.1)
        per_metre = gain[k] / np.maximum(path_m, 0.1)
        assert pick == int(np.argmax(per_metre)) and utility == per_metre[pick]
    pick, utility = choose(Scorer.parse("nearest"), decision, (BE_02, BE_5), None, rng, 0.1)
    assert pick == int(np.argmin(path_m))


def test_no_candidate_no_choice():
    decision = prepared(np.zeros((2, 0)), np.zeros(0))
    assert choose(BE_02, decision, (BE_02, BE_5), None, None, 0.1)[0] is None
    assert math.isnan(choose(BE_02, decision, (BE_02, BE_5), None, None, 0.1)[1])


def test_failed_goals_count_only_while_the_robot_stays_on_their_cell():
    candidates = np.array([[1, 1], [2, 2], [3, 3]])
    feasible = np.arange(3)
    failed = FailedGoals()
    assert failed.keep(candidates, feasible, (0, 0)).tolist() == [0, 1, 2]
    failed.add((2, 2), (0, 0))
    failed.add((3, 3), (0, 0))
    assert failed.keep(candidates, feasible, (0, 0)).tolist() == [0]
    failed.add((1, 1), (5, 5))  # failed from another cell: the set starts afresh
    assert failed.keep(candidates, feasible, (5, 5)).tolist() == [1, 2]
    assert failed.keep(candidates, feasible, (6, 6)).tolist() == [0, 1, 2]  # the robot moved
    assert failed.keep(candidates, feasible, (5, 5)).tolist() == [0, 1, 2]  # and forgot them


@given(st.floats(-1, 1), st.floats(-100, 100), st.integers(0, 50), st.booleans())
def test_the_reward_is_eq_4_1_or_4_2(coverage_gain, entropy_drop, steps, failed):
    coverage = EnvConfig(reward_mode="coverage")
    shannon = EnvConfig(reward_mode="shannon")
    penalty = coverage.failure_penalty if failed else 0.0
    assert coverage.reward(coverage_gain, entropy_drop, steps, failed) == (
        coverage.coverage_weight * coverage_gain - coverage.step_penalty * steps - penalty
    )
    assert shannon.reward(coverage_gain, entropy_drop, steps, failed) == (
        shannon.entropy_weight * entropy_drop - shannon.step_penalty * steps - penalty
    )
