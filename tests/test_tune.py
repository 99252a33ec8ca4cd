"""The tuned heuristic (beexp.experiment.tune): the grid, its validation episodes and the
choice, against direct runs of the same episodes; the shipped method file against its CSV."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from beexp.experiment import tune
from beexp.experiment.methods import Method, load_method
from beexp.experiment.rollout import make_env, run_episode
from beexp.experiment.seeds import validation_seed

TINY = ("env=office_random", "env.map_rows=40", "env.map_cols=40", "env.starts=train")
ROOT = Path(__file__).resolve().parents[1]


def test_the_grid_is_alpha_by_length_power_and_the_nearest_frontier():
    specs = tune.grid_specs((0.2, 5.0), (0.0, 1.0, 2.0))
    assert specs == ["behavioral:0.2/m^0.0", "behavioral:5.0/m^0.0", "behavioral:0.2",
                     "behavioral:5.0", "behavioral:0.2/m^2.0", "behavioral:5.0/m^2.0",
                     "nearest"]  # fmt: skip
    assert len(tune.grid_specs()) == 7 * 6 + 1


def test_tuning_plays_the_training_validation_episodes_and_ranks_by_mean_steps():
    env_kwargs, per_seed = tune.training_env(list(TINY))
    assert env_kwargs["starts"] == "train" and per_seed == 20
    specs = ["behavioral:0.2", "behavioral:0.5/m^2.0", "nearest"]
    episodes = tune.tune(env_kwargs, [0, 3], 2, specs)
    assert len(episodes) == 3 * 2 * 2
    for spec in specs:  # each row is that scorer's episode of the validation seed stream
        method = Method("x", (spec,))
        env = make_env(method, **env_kwargs)
        expected = [run_episode(env, method, validation_seed(s, i)).steps
                    for s in (0, 3) for i in range(2)]  # fmt: skip
        assert episodes.loc[episodes["scorer"] == spec, "steps"].tolist() == expected
    ranking = tune.ranking(episodes)
    means = episodes.groupby("scorer")["steps"].mean()
    assert ranking["steps"].tolist() == sorted(means.tolist())
    assert ranking.iloc[0]["steps"] == means.min()


def test_ties_go_to_the_simpler_rule():
    episodes = pd.DataFrame(
        {
            "scorer": ["behavioral:5.0/m^2.0", "behavioral:0.2/m^2.0", "behavioral:0.2", "nearest"],
            "steps": [10, 10, 10, 10],
            "success": [True] * 4,
        }  # fmt: skip
    )
    assert tune.ranking(episodes)["scorer"].tolist() == [
        "behavioral:0.2", "behavioral:0.2/m^2.0", "behavioral:5.0/m^2.0", "nearest",
    ]  # fmt: skip


def test_the_command_writes_the_grid_and_refuses_bad_input(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(tune, "grid_specs", lambda: ["behavioral:0.2", "nearest"])
    out = tmp_path / "grid.csv"
    assert tune.main(["--out", str(out), "--seeds", "1", "--episodes", "1", *TINY]) == 0
    written = pd.read_csv(out)
    assert sorted(written["scorer"]) == ["behavioral:0.2", "nearest"]
    assert "scorer" in capsys.readouterr().out
    assert tune.main(["--out", str(out), "--seeds", "a,b"]) == 2
    assert "--seeds 'a,b'" in capsys.readouterr().err
    for bad in ("env.max_steps=-1", "env=nowhere"):
        assert tune.main(["--out", str(out), bad]) == 2
        assert "\n" not in capsys.readouterr().err.strip()


def test_the_shipped_tuned_heuristic_is_the_best_of_its_committed_grid():
    grid = ROOT / "results" / "tuned" / "default.csv"
    if not grid.is_file():
        pytest.skip("results/tuned/default.csv is not in this checkout")
    episodes = pd.read_csv(grid)
    assert episodes.groupby("scorer").size().eq(100).all()  # 5 seeds x 20 validation episodes
    assert load_method("tuned_heuristic").scorers == (tune.ranking(episodes).iloc[0]["scorer"],)
