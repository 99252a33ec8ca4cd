"""The clairvoyant head-room bound (beexp.experiment.headroom) against its definition."""

import pandas as pd
import pytest

from beexp.analysis.headroom import main, paired_table
from beexp.errors import BeexpError
from beexp.experiment.headroom import bound_episode, method_episode
from beexp.experiment.methods import available_methods

TINY = dict(layout="office", map_rows=50, map_cols=50, max_steps=150)


@pytest.mark.parametrize("candidates", ["mixed", "all"])
def test_a_set_holding_the_completions_pick_never_does_worse_than_the_completion(candidates):
    """When the completing heuristic's own pick is among the options, finishing with it is
    one of the options tried at every decision, so the bound takes at most its steps on
    every seed (and it looks ahead where the options differ)."""
    looked = 0
    for seed in range(4):
        bound = bound_episode("tiny", TINY, candidates, "nearest_frontier", seed)
        nearest = method_episode("tiny", TINY, "nearest_frontier", seed)
        assert bound.steps <= nearest.steps
        assert bound.label == f"clairvoyant[{candidates}/nearest_frontier]"
        looked += bound.looked_ahead
    assert looked > 0


def test_the_bound_is_labelled_apart_from_every_method_and_checks_its_inputs():
    assert not any(m.startswith("clairvoyant") for m in available_methods())
    with pytest.raises(BeexpError, match="candidates='nope'"):
        bound_episode("tiny", TINY, "nope", "nearest_frontier", 0)
    with pytest.raises(BeexpError, match="completion='random_alpha'"):
        bound_episode("tiny", TINY, "thesis", "random_alpha", 0)


def test_paired_table_differences_are_per_seed():
    episodes = pd.DataFrame(
        dict(
            env="e",
            label=["ref", "ref", "ref", "b", "b", "b"],
            seed=[1, 2, 3, 3, 2, 1],  # b's rows in another order: paired by seed
            steps=[100, 120, 140, 130, 110, 90],
            t95=1.0,
            outcome="success",
            wall_s=0.1,
        )
    )
    row = paired_table(episodes, "ref").set_index("label").loc["b"]
    assert row.diff_steps == -10 and row.diff_pct == pytest.approx(-10 / 120 * 100)
    assert row.lo == row.hi == -10  # every difference is -10


def test_the_command_writes_each_env_once_and_resumes(tmp_path, capsys):
    args = ["--envs", "default", "--episodes", "1", "--candidates", "thesis", "--workers", "1"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    first = pd.read_parquet(tmp_path / "default.parquet")
    assert set(first.label) == {
        "clairvoyant[thesis/nearest_frontier]",
        "nearest_frontier",
        "alpha_0.2",
    }
    assert (tmp_path / "report.md").read_text().count("| default |") == 6  # two tables
    assert main([*args, "--out", str(tmp_path)]) == 0
    assert "measured already" in capsys.readouterr().out
    assert main([*args[:-4], "--candidates", "nope", "--out", str(tmp_path)]) == 2
