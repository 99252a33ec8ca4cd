"""The tables of ``beexp figures`` (beexp.analysis.tables) against hand computations and scipy."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from beexp.analysis import tables
from beexp.analysis.app import main
from beexp.analysis.data import load_store
from beexp.analysis.output import to_latex, to_markdown
from beexp.analysis.stats import wilson_interval
from beexp.errors import BeexpError
from support.stores import STEPS, episode_row


def test_comparison_table_equals_a_hand_computation(tiny_store):
    data = load_store(tiny_store)
    assert data.methods == ["alpha_0.2", "alpha_5.0", "random_alpha"]  # Table 5.1 order
    table = tables.comparison_table(data.episodes, data.methods)
    row = table.data.set_index("method").loc["alpha_5.0"]
    steps = np.array(STEPS["alpha_5.0"], float)
    assert row["steps_mean"] == steps.sum() / 4
    assert row["steps_sd"] == pytest.approx(math.sqrt(((steps - steps.mean()) ** 2).sum() / 3))
    assert row["return_mean"] == (400 + 450 + 420 + 380) / 4
    assert row["path_m_mean"] == 0.5 * steps.mean()
    assert row["final_coverage_mean"] == pytest.approx((0.90 + 0.92 + 0.94 + 0.96) / 4)
    assert row["success_rate"] == 0.75 and row["n"] == 4
    _, lo, hi = wilson_interval(3, 4)
    assert (row["success_lo"], row["success_hi"]) == (pytest.approx(lo), pytest.approx(hi))
    assert table.text.loc["alpha_5.0", "Steps"] == "133.8 ± 13.8"  # sd to the mean's decimals


def test_best_per_column_is_marked(tiny_store):
    data = load_store(tiny_store)
    table = tables.comparison_table(data.episodes, data.methods)
    bold = table.bold
    assert bold.loc["alpha_0.2", "Steps"] and not bold.loc["random_alpha", "Steps"]  # min 115
    assert bold.loc["alpha_0.2", "Return"]  # max 560
    assert bold.loc["alpha_0.2", "Path m"] and bold.loc["alpha_0.2", "Success %"]
    assert bold["DecSteps"].all() and bold["Ent/Step"].all()  # ties: all marked
    markdown = to_markdown(table)
    assert "**115.0 ± 12.9** ↓" in markdown and "**560.0 ± 43.2** ↑" in markdown
    latex = to_latex(table)
    assert r"alpha\_0.2" in latex and r"\textbf{115.0 $\pm$ 12.9}$\downarrow$" in latex
    assert table.marks["Steps"] == "↓" and table.marks["Return/Dec"] == "↑"


def test_paired_comparison_against_scipy(tiny_store):
    data = load_store(tiny_store)
    reference, reason = tables.choose_reference(data.episodes, data.methods, None)
    assert reference == "alpha_0.2" and "lowest mean steps" in reason  # 115 < 133.75
    table = tables.paired_comparison(
        data.episodes, data.methods, reference, ("steps", "return"), n_resamples=2000, seed=7
    )
    rows = table.data.set_index(["method", "metric"])
    d = np.array(STEPS["random_alpha"], float) - np.array(STEPS["alpha_0.2"], float)
    row = rows.loc[("random_alpha", "steps")]
    assert row["mean_difference"] == d.mean() and row["n_pairs"] == 4 and row["mismatched"] == 0
    assert row["wilcoxon_p"] == stats.wilcoxon(d).pvalue
    assert row["ci_lo"] <= d.mean() <= row["ci_hi"]
    assert row["relative_pct"] == pytest.approx(100 * d.mean() / 115)
    again = tables.paired_comparison(
        data.episodes, data.methods, reference, ("steps",), 2000, seed=7
    )
    assert again.data.set_index("method").loc["random_alpha", "ci_lo"] == row["ci_lo"]
    with pytest.raises(BeexpError, match="reference=nope"):
        tables.choose_reference(data.episodes, data.methods, "nope")
    with_model = data.episodes.assign(method=data.episodes["method"].replace("alpha_5.0", "model"))
    assert tables.choose_reference(with_model, ["model", "alpha_0.2"], None)[0] == "model"


def test_pairs_join_on_the_episode_not_the_row_order(tiny_store):
    """A store whose rows are shuffled per method gives the same paired differences."""
    data = load_store(tiny_store)
    shuffled = data.episodes.sample(frac=1.0, random_state=4).reset_index(drop=True)
    assert (
        not shuffled.groupby("method")["episode"].apply(lambda e: e.is_monotonic_increasing).all()
    )
    pairs = tables.paired_frame(shuffled, "random_alpha", "alpha_0.2", "steps")
    d = np.array(STEPS["random_alpha"], float) - np.array(STEPS["alpha_0.2"], float)
    np.testing.assert_array_equal(pairs.sort_values("episode")["difference"], d)
    table = tables.paired_comparison(shuffled, data.methods, "alpha_0.2", ("steps",), 500)
    assert table.data.set_index("method").loc["random_alpha", "mean_difference"] == d.mean()


def test_paired_all_zero_differences():
    rows = [episode_row(m, i, steps=100 + i) for m in ("alpha_0.2", "alpha_0.5") for i in range(4)]
    table = tables.paired_comparison(
        pd.DataFrame(rows), ["alpha_0.2", "alpha_0.5"], "alpha_0.2", n_resamples=100
    )
    row = table.data.iloc[0]
    assert row["wilcoxon_p"] == 1.0 and row["mean_difference"] == 0 and row["ci_lo"] == 0


def test_the_bound_table_pairs_bound_episodes_with_the_store_and_figures_show_it(
    real_store, tmp_path, capsys
):
    from beexp.analysis.tables import bound_table, load_bounds, paired_bound_rows

    episodes = pd.read_parquet(real_store / "episodes")
    reference = episodes[episodes["method"] == "alpha_0.2"].sort_values("episode")
    folder = tmp_path / "headroom"
    folder.mkdir()
    bounds = pd.DataFrame(
        {
            "label": ["clairvoyant[all/nearest_frontier]"] * 2 + ["nearest_frontier"],
            "env": reference["env"].iloc[0],
            "seed": [reference["seed"].iloc[0], 12345, reference["seed"].iloc[1]],
            "steps": [reference["steps"].iloc[0] - 3, 1, 99],
            "t95": [10.0, 1.0, 5.0],
            "outcome": "success",
        }
    )
    bounds.to_parquet(folder / "default.parquet")
    loaded = load_bounds(folder)
    assert set(loaded["label"]) == {"clairvoyant[all/nearest_frontier]"}  # no reference rows
    rows = paired_bound_rows(loaded, episodes)
    assert rows["episode"].tolist() == [0]  # the seed 12345 pairs with no store episode
    table = bound_table(loaded, episodes, "alpha_0.2", n_resamples=200)
    assert table.data["n"].tolist() == [1]
    assert table.data["mean_difference"].tolist() == [-3.0]
    out = tmp_path / "analysis"
    assert main([f"store.root={real_store}", f"out={out}", "bootstrap.resamples=200",
                 f"bounds={folder}", "snapshot.enabled=false", "formats=[png]"]) == 0  # fmt: skip
    report = (out / "report.md").read_text()
    assert "| clairvoyant[all/nearest_frontier] |" in report
    assert (out / "tables/bound.csv").is_file()
    capsys.readouterr()
    assert main([f"store.root={real_store}", f"out={tmp_path / 'x'}", "bounds=/nonexistent"]) == 2
    err = capsys.readouterr().err
    assert "bounds=/nonexistent: no head-room bound episodes" in err
    assert not (tmp_path / "x").exists()
