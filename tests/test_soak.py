"""The soak (beexp.experiment.soak): every heuristic on maps at 0.05 m makes progress in
every decision, and the soak's checks do catch a decision that re-plans without moving."""

import pytest

from beexp.experiment import soak
from beexp.sim.navigation import motion


def test_the_small_soak_passes_for_every_heuristic():
    methods = soak.heuristics()
    assert {"nearest_frontier", "random_frontier", "alpha_0.2", "shannon", "renyi"} <= set(methods)
    checks = soak.run_soak(soak.small_cases(), methods)
    text, passed = soak.report(checks)
    assert len(checks) == len(methods) * sum(c.episodes for c in soak.small_cases())
    assert passed, text
    assert all(c.over_bound == 0 and not c.runaway for c in checks)
    assert sum(c.decisions for c in checks) > 10 * len(checks)
    assert max(c.max_replans for c in checks) >= 2  # the hall makes decisions re-plan


def test_the_full_soak_has_every_shipped_map_and_at_least_2000_episodes():
    cases = soak.full_cases()
    episodes = sum(c.episodes for c in cases) * len(soak.heuristics())
    assert episodes >= 2000
    shipped = {
        c.env["map_path"].split("/")[-1].removesuffix(".yaml") for c in cases if "map_path" in c.env
    }
    assert shipped == set(soak.SHIPPED_MAPS)
    resolutions = {c.env["resolution_m"] for c in cases if "layout" in c.env}
    assert {0.1, 0.05, 0.025} <= resolutions


@pytest.fixture
def stalling_case(diagonal_pocket_map):
    """The diagonal pocket (tests/conftest.py) as a soak case with its stalling start."""
    map_path, start = diagonal_pocket_map
    return soak.Case(
        "diagonal pocket", dict(map_path=map_path, resolution_m=0.05, max_steps=200), 1, start
    )


def test_the_soak_passes_where_a_replan_stalls(stalling_case):
    check = soak.check_episode(stalling_case, "nearest_frontier", 0)
    assert check.ends["stalled"] >= 1 and check.over_bound == 0
    assert check.outcome != "truncated" and not check.unexplained


def test_the_soak_flags_a_decision_that_replans_without_moving(stalling_case, monkeypatch):
    """With the progress rule switched off (a re-plan never counts as stalled), the same
    episode re-plans at every motion step without moving: the soak reports it."""
    replan = motion.Driving._replan
    monkeypatch.setattr(
        motion.Driving, "_replan", lambda self, goal, _, s, log: replan(self, goal, False, s, log)
    )
    check = soak.check_episode(stalling_case, "nearest_frontier", 0)
    assert check.over_bound == 1 and check.max_replans == 200
    assert check.outcome == "truncated" and check.unexplained
    assert "stalled" in check.explanation()
    _, passed = soak.report([check])
    assert not passed
