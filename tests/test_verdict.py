"""The seed-group verdict (beexp.analysis.verdict) on a constructed episodes table."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from beexp.analysis.aggregate import iqm, probability_of_improvement
from beexp.analysis.verdict import markdown, paired_steps, seed_runs, verdict


def episodes_table() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for env, base in (("small", 50.0), ("large", 200.0)):
        nearest = base + rng.integers(0, 20, 30)
        for e, n in enumerate(nearest):
            rows.append({"env": env, "method": "nearest_frontier", "episode": e, "steps": n})
            rows.append({"env": env, "method": "alpha_0.2", "episode": e, "steps": n * 1.1})
            for seed, factor in enumerate((0.8, 0.9, 1.0)):
                label = f"model_x@run{seed}"
                rows.append({"env": env, "method": label, "episode": e, "steps": n * factor})
    rows.append({"env": "small", "method": "model_y@other", "episode": 0, "steps": 1.0})
    return pd.DataFrame(rows)


def test_seed_runs_are_the_labels_of_one_learned_method():
    assert seed_runs(episodes_table(), "model_x") == [f"model_x@run{k}" for k in range(3)]


def test_paired_steps_keep_the_episodes_every_label_played():
    table = episodes_table()
    steps = paired_steps(table, ["model_x@run0", "nearest_frontier", "model_y@other"], "small")
    assert steps.shape == (3, 1) and list(steps.columns) == [0]
    steps = paired_steps(table, ["model_x@run0", "nearest_frontier"], "large")
    np.testing.assert_allclose(steps.loc["model_x@run0"] / steps.loc["nearest_frontier"], 0.8)


def test_verdict_pools_the_seeds_with_intervals_and_improvement_probabilities():
    table = verdict(episodes_table(), "model_x", ["nearest_frontier", "alpha_0.2"], reps=300)
    assert list(table["env"].unique()) == ["large", "small"]
    group = table[(table["env"] == "small") & (table["method"] == "model_x[3 seeds]")].iloc[0]
    assert group["runs"] == 3 and group["episodes"] == 30
    assert group["IQM rel."] == pytest.approx(iqm(np.repeat([[0.8], [0.9], [1.0]], 30, 1)))
    lo, hi = group["IQM 95 %"]
    assert lo <= group["IQM rel."] <= hi and lo >= 0.8 and hi <= 1.0
    # per episode: seeds 0.8 and 0.9 beat 1.0, seed 1.0 ties: (1 + 1 + 0.5) / 3
    assert group["P(better than nearest_frontier)"] == pytest.approx(2.5 / 3)
    assert group["P(better than alpha_0.2)"] == pytest.approx(1.0)
    nearest = table[(table["env"] == "small") & (table["method"] == "nearest_frontier")].iloc[0]
    assert nearest["IQM rel."] == pytest.approx(1.0) and nearest["seed range"] is None
    assert nearest["P(better than alpha_0.2)"] == pytest.approx(
        probability_of_improvement(-np.ones((1, 30)), -np.full((1, 30), 1.1))
    )
    text = markdown(table)
    assert text.count("\n") == len(table) + 2 and "model_x[3 seeds]" in text


def test_an_env_without_every_method_is_refused_by_name():
    table = episodes_table()
    table = table[~((table["env"] == "small") & (table["method"] == "alpha_0.2"))]
    assert set(verdict(table, "model_x", ["nearest_frontier", "alpha_0.2"], reps=50)["env"]) == {
        "large"
    }
    with pytest.raises(ValueError, match="env 'small': no episodes of alpha_0.2"):
        verdict(table, "model_x", ["nearest_frontier", "alpha_0.2"], ["small"], reps=50)
    with pytest.raises(ValueError, match="no evaluation of a trained 'model_z'"):
        verdict(table, "model_z", ["nearest_frontier"])


def test_bound_episodes_join_the_store_episode_of_their_env_and_seed():
    from beexp.analysis.verdict import with_bounds

    episodes = episodes_table()
    episodes["seed"] = episodes["episode"] * 7 + 1
    episodes["start_row"], episodes["start_col"] = episodes["episode"], 3
    bounds = pd.DataFrame(
        {
            "label": ["clairvoyant[all/x]", "clairvoyant[all/x]", "other"],
            "env": ["small", "small", "small"],
            "seed": [1 + 7 * 4, 1 + 7 * 9, 1],
            "steps": [10, 11, 12],
            "t95": [9.0, 10.0, 11.0],
            "outcome": "success",
        }
    )
    combined = with_bounds(episodes, bounds, ["clairvoyant[all/x]"])
    added = combined[combined["method"] == "clairvoyant[all/x]"]
    assert sorted(added["episode"]) == [4, 9] and sorted(added["steps"]) == [10, 11]
    assert "other" not in set(combined["method"])
    table = verdict(combined, "model_x", ["nearest_frontier", "clairvoyant[all/x]"], ["small"], 50)
    assert set(table["episodes"]) == {2}
