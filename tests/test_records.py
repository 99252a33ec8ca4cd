"""The decision and episode records carry the store's column names: the env's record of a
decision, the rollout's of an episode, and the schema agree name for name."""

import dataclasses

import pytest

from beexp.experiment.methods import load_method
from beexp.experiment.rollout import make_env, run_episode
from beexp.experiment.schema import SCHEMAS
from beexp.sim.records import DecisionRecord, stored_columns

DECISION_KEY = ("run_id", "method", "episode", "decision")
JOB_COLUMNS = ("run_id", "method", "episode", "env", "simulation", "ablation", "checkpoint",
               "checkpoint_sha256", "train_run")  # fmt: skip


def test_the_stored_fields_are_the_decisions_columns_in_order():
    schema = [name for name in SCHEMAS["decisions"].names if name not in DECISION_KEY]
    assert list(stored_columns()) == schema
    # the stored fields come first, the others (alpha_choices, steps, diagnostics) after
    names = [f.name for f in dataclasses.fields(DecisionRecord)]
    assert names[: len(schema)] == schema


@pytest.fixture(scope="module")
def episode():
    method = load_method("alpha_0.2")
    env = make_env(method, map_rows=40, map_cols=40, layout="random")
    return run_episode(env, method, seed=5)


def test_an_episode_row_has_the_episodes_columns_the_job_does_not_add(episode):
    assert set(episode.row()) == set(SCHEMAS["episodes"].names) - set(JOB_COLUMNS)
    row = episode.row()
    assert row["return"] == episode.return_ and row["steps"] == len(episode.step_coverage)
    assert row["t95"] == episode.time_to_coverage[0.95] or row["t95"] != row["t95"]


def test_the_decision_records_add_up_to_the_episode(episode):
    records = episode.decisions
    assert len(records) == episode.n_decisions
    assert records[-1].step == episode.steps and records[-1].coverage == episode.final_coverage
    assert [len(d.step_coverage) for d in records] == [
        b.step - a for a, b in zip([0] + [d.step for d in records], records, strict=False)
    ]
    for d in records:
        assert d.replans == len(d.replans_at_m)
        assert (d.chosen is None) == (d.chosen_row is None)
        if d.chosen is not None:
            assert d.chosen == d.alpha_choices[0.2]  # α = 0.2 picks what BE(0.2) ranks first
