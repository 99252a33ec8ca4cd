"""``beexp figures`` (issue #5): statistics against known values, tables against hand
computations, every output file, bad input, and the snapshot replay of a real tiny run.

Stores are built in ``tmp_path`` (synthetic ones with :func:`beexp.files.write_atomic`, a real
one with :func:`beexp.experiment.runner.run_eval` on ``env.max_steps=15``); no test reads a real
``runs/``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy import stats

from beexp.analysis import agreement, schedule, tables
from beexp.analysis.app import main
from beexp.analysis.data import load_store
from beexp.analysis.output import Table, to_latex, to_markdown
from beexp.analysis.stats import (
    ecdf,
    ecdf_quantile,
    fit_logistic,
    logistic_band,
    moving_average,
    wilcoxon_p,
    wilson_interval,
)
from beexp.errors import BeexpError
from beexp.experiment.store import Store, load
from beexp.files import write_atomic
from beexp.sim.settings import ANALYSIS_ALPHAS
from support.jobs import compose_job
from support.stores import (
    choice_rows,
    decision_rows,
    episode_row,
    files_under,
    write_store,
)

# A tiny store: 3 methods x 4 episodes with hand-picked numbers.
STEPS = {
    "alpha_0.2": [100, 110, 120, 130],
    "alpha_5.0": [120, 125, 150, 140],
    "random_alpha": [100, 130, 115, 160],
}
RETURNS = {
    "alpha_0.2": [600, 580, 560, 500],
    "alpha_5.0": [400, 450, 420, 380],
    "random_alpha": [500, 610, 520, 470],
}
OUTCOMES = {
    "alpha_0.2": ["success"] * 4,
    "alpha_5.0": ["success", "truncated", "success", "success"],
    "random_alpha": ["success", "success", "incomplete", "truncated"],
}


def tiny_episodes():
    rows = []
    for method, steps in STEPS.items():
        for i, s in enumerate(steps):
            rows.append(
                episode_row(
                    method,
                    i,
                    steps=s,
                    **{"return": float(RETURNS[method][i])},
                    outcome=OUTCOMES[method][i],
                    path_m=0.5 * s,
                    final_coverage=0.9 + 0.02 * i,
                    t98=np.nan if OUTCOMES[method][i] == "truncated" else 140.0,
                )
            )
    return rows


@pytest.fixture
def tiny_store(tmp_path):
    decisions = []
    rng = np.random.default_rng(3)
    for method in STEPS:
        for i in range(4):
            n = 6
            alphas = [0.2] * n if method == "alpha_0.2" else [5.0] * n
            if method == "random_alpha":
                alphas = list(rng.choice([0.2, 5.0], n))
            decisions += decision_rows(method, i, alphas, list(range(5, 5 * n + 1, 5)))
    return write_store(tmp_path / "runs", tiny_episodes(), decisions)


# ----------------------------------------------------------------------------- statistics
def test_wilson_interval_known_values():
    p, lo, hi = wilson_interval(5, 10)
    assert (
        p == 0.5 and lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    )
    p, lo, hi = wilson_interval(0, 10)
    assert p == 0 and lo == 0 and hi == pytest.approx(0.2775, abs=1e-4)
    p, lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(1 - 0.2775, abs=1e-4) and hi == 1
    p, lo, hi = wilson_interval(0, 0)  # documented: no information → NaN and [0, 1]
    assert math.isnan(p) and (lo, hi) == (0.0, 1.0)
    p, lo, hi = wilson_interval([0, 5, 3], [0, 10, 10])  # vectorised, n = 0 inside
    assert np.isnan(p[0]) and lo[1] == pytest.approx(0.2366, abs=1e-4) and hi.shape == (3,)


def test_wilcoxon_against_scipy():
    """The BCa bootstrap of the same table is tested in tests/test_stats.py."""
    d = np.array([3.0, -1.0, 4.0, 1.0, 5.0, -2.0, 6.0, 2.0, 0.0, 7.0])
    assert wilcoxon_p(d) == stats.wilcoxon(d).pvalue
    assert wilcoxon_p(np.zeros(5)) == 1.0 and math.isnan(wilcoxon_p([]))


def test_logistic_regression_recovers_a_known_slope():
    rng = np.random.default_rng(0)
    x = rng.uniform(1, 200, 20_000)
    y = rng.random(len(x)) < 1 / (1 + np.exp(-(-1.0 + 0.015 * x)))
    fit = fit_logistic(x, y, groups=np.arange(len(x)) // 20)
    assert fit.converged
    se0, se1 = fit.se
    assert abs(fit.slope - 0.015) < 4 * se1 and abs(fit.intercept + 1.0) < 4 * se0
    from sklearn.linear_model import LogisticRegression

    sk = LogisticRegression(C=np.inf, tol=1e-10, max_iter=1000).fit(x[:, None], y)
    assert fit.slope == pytest.approx(sk.coef_[0, 0], rel=1e-3)
    assert fit.intercept == pytest.approx(sk.intercept_[0], rel=1e-3)
    # Fisher SE equals the closed form from the Hessian; the cluster SE is of the same size.
    assert fit.se_cluster[1] == pytest.approx(se1, rel=0.3)
    p, lo, hi = logistic_band(fit, np.array([10.0, 100.0, 190.0]))
    truth = 1 / (1 + np.exp(-(-1.0 + 0.015 * np.array([10.0, 100.0, 190.0]))))
    assert np.all(lo < p) and np.all(p < hi) and np.all((lo < truth) & (truth < hi))
    with pytest.raises(ValueError):
        fit_logistic(x, np.zeros(len(x)))


def test_ecdf_keeps_censored_episodes_and_moving_average():
    x, y, censored = ecdf([3.0, np.nan, 1.0, 2.0])
    assert list(x) == [1, 2, 3] and list(y) == [0.25, 0.5, 0.75] and censored == 1
    assert ecdf_quantile([3.0, np.nan, 1.0, 2.0], 0.5) == 2.0
    assert math.isnan(ecdf_quantile([np.nan, np.nan, 1.0], 0.5))
    assert np.allclose(moving_average([1, 2, 3, 4, np.nan, 6], 2), [1, 1.5, 2.5, 3.5, 4, 6])


# ----------------------------------------------------------------------------- tables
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


# ----------------------------------------------------------------------------- α schedule
def test_decisions_are_binned_at_the_step_they_are_taken():
    rows = decision_rows("m", 0, [0.2, 5.0, 0.2, 5.0], [9, 10, 11, 25])
    frame = pd.DataFrame(rows)
    assert list(schedule.taken_step(frame)) == [0, 9, 10, 11]
    composition = schedule.alpha_composition(frame, bin_steps=10)
    counts = composition.set_index(["label", "alpha"])["count"]
    # taken at 0 and 9 → bin 1–10; taken at 10 and 11 → bin 11–20.
    assert counts[("1–10", 0.2)] == 1 and counts[("1–10", 5.0)] == 1
    assert counts[("11–20", 0.2)] == 1 and counts[("11–20", 5.0)] == 1


def test_step_and_episode_weighted_composition_differ_as_they_should():
    # One long episode with 10 decisions at α = 5 inside steps 1–10, four short ones with two
    # decisions at α = 0.2 each: pooled, α = 5 is 10/18 of the bin; per episode it is 1/5.
    rows = decision_rows("random_alpha", 0, [5.0] * 10, list(range(1, 11)))
    for e in range(1, 5):
        rows += decision_rows("random_alpha", e, [0.2, 0.2], [3, 6])
    composition = schedule.alpha_composition(pd.DataFrame(rows), bin_steps=10)
    five = composition[(composition["alpha"] == 5.0) & (composition["bin"] == 0)].iloc[0]
    assert five["n_decisions"] == 18 and five["n_episodes"] == 5
    assert five["share_step"] == pytest.approx(10 / 18)
    assert five["share_episode"] == pytest.approx(1 / 5)
    _, lo, hi = wilson_interval(10, 18)
    assert (five["lo_step"], five["hi_step"]) == (pytest.approx(lo), pytest.approx(hi))
    _, lo, hi = wilson_interval(1, 5)  # n = episodes
    assert (five["lo_episode"], five["hi_episode"]) == (pytest.approx(lo), pytest.approx(hi))
    shares = (
        composition[composition["bin"] == 0].groupby("bin")[["share_step", "share_episode"]].sum()
    )
    assert np.allclose(shares.to_numpy(), 1.0)  # each bar sums to 1
    assert schedule.multi_alpha_methods(pd.DataFrame(rows), ["random_alpha"]) == ["random_alpha"]


def test_agreement_matrix_on_crafted_choices():
    choices = []
    for i in range(4):  # α ≤ 1 always pick (1, 1); α ≥ 2 pick (2, 2) except in frame 0
        choices.append({a: (1, 1) if a <= 1.0 or i == 0 else (2, 2) for a in ANALYSIS_ALPHAS})
    rows = choice_rows(decision_rows("m", 0, [0.2] * 5, [1, 2, 3, 4, 5]), [*choices, None])
    rows = [r for r in rows if not (r["decision"] == 4 and r["alpha"] == 0.2)]  # one α missing
    rows += choice_rows(decision_rows("n", 0, [0.2], [1]), [choices[1]])  # another run
    matrix, n = agreement.alpha_agreement(pd.DataFrame(rows))
    assert n == 5 and list(matrix.index) == list(ANALYSIS_ALPHAS)
    assert matrix.loc[0.2, 0.5] == 1.0 and matrix.loc[2.0, 5.0] == 1.0
    assert matrix.loc[0.2, 5.0] == 0.2 and np.allclose(np.diag(matrix), 1.0)


# ----------------------------------------------------------------------------- the command


def synthetic_training():
    rng = np.random.default_rng(0)
    frames = []
    for k, ablation in enumerate(("dueling_per_coverage", "per_coverage")):
        e = np.arange(120)
        frames.append(pd.DataFrame({
            "run_id": f"train-{ablation}", "method": "model", "ablation": ablation, "episode": e,
            "return": 300 + e + rng.normal(0, 5, len(e)), "steps": 165 - 0.2 * e - k * 5.0,
            "decision_steps": 30.0, "epsilon": 1 - e / 120, "loss": 0.1, "q_mean": 1.0,
            "wall_s": 1.0,
        }))  # fmt: skip
    return pd.concat(frames, ignore_index=True)


def eval_job(root: Path, method: str):
    return compose_job("eval", f"method={method}", "env.max_steps=15", "episodes=2",
                       "progress=false", f"store.root={root}")  # fmt: skip


@pytest.fixture(scope="module")
def real_store(tmp_path_factory):
    """Two methods x 2 tiny real episodes by the runner, plus a synthetic training table."""
    from beexp.experiment.runner import run_eval

    root = tmp_path_factory.mktemp("real") / "runs"
    for method in ("alpha_0.2", "random_alpha"):
        run_eval(eval_job(root, method))
    write_atomic(root / "training" / "part-train.parquet", synthetic_training())
    return root


def test_every_output_is_written_and_the_snapshot_replays_the_run(real_store, tmp_path, capsys):
    out = tmp_path / "analysis"
    assert main([f"store.root={real_store}", f"out={out}", "bootstrap.resamples=500",
                 "training.window=10", "formats=[png,pdf]"]) == 0  # fmt: skip
    captured = capsys.readouterr()
    assert "warning" not in captured.err and captured.out.count("\n") == 1
    figures = ["time_to_coverage_cdf", "time_to_coverage_violin", "alpha_composition_random_alpha",
               "alpha_agreement", "training_steps", "training_return", "training_ablation",
               "snapshot_alpha_0.2_ep0"]  # fmt: skip
    table_names = ["comparison", "paired", "time_to_coverage", "alpha_composition_random_alpha",
                   "alpha_trend", "alpha_agreement", "training"]  # fmt: skip
    expected = {f"figures/{f}.{x}" for f in figures for x in ("png", "pdf")}
    expected |= {f"tables/{t}.{x}" for t in table_names for x in ("md", "tex", "csv")}
    expected |= {"figures/snapshot_alpha_0.2_ep0_mid.png", "figures/snapshot_alpha_0.2_ep0_end.png",
                 "figures/snapshot_alpha_0.2_ep0.gif", "report.md"}  # fmt: skip
    assert files_under(out) == expected  # nothing else, no staging folder left
    magic = {"png": b"\x89PNG", "pdf": b"%PDF", "gif": b"GIF8"}
    for name in expected:
        content = (out / name).read_bytes()
        assert len(content) > 100, name
        if name.rsplit(".", 1)[1] in magic:
            assert content.startswith(magic[name.rsplit(".", 1)[1]]), name
    report = (out / "report.md").read_text()
    for link in [line.split("](")[1].split(")")[0] for line in report.splitlines() if "](" in line]:
        assert (out / link).is_file(), link
    assert "Replay matches the store" in report and "Reference method: alpha_0.2" in report
    assert "| alpha_0.2 |" in report  # the comparison table is embedded

    # The replay: same steps as stored, one GIF frame per decision plus the start.
    from PIL import Image

    stored = pd.read_parquet(real_store / "episodes")
    stored = stored[(stored["method"] == "alpha_0.2") & (stored["episode"] == 0)].iloc[0]
    gif = Image.open(out / "figures/snapshot_alpha_0.2_ep0.gif")
    assert gif.n_frames == stored["decision_steps"] + 1
    end = Image.open(out / "figures/snapshot_alpha_0.2_ep0_end.png")
    assert end.size == (1216, 400)  # 3 panels of 100 x 100 cells at 4 px plus gaps


def test_snapshot_of_another_method_and_episode(real_store, tmp_path, capsys):
    from beexp.analysis import snapshot

    runs = pd.read_parquet(real_store / "runs")
    episodes = pd.read_parquet(real_store / "episodes")
    run = runs[runs["method"] == "random_alpha"].iloc[0]
    episode = episodes[(episodes["method"] == "random_alpha") & (episodes["episode"] == 1)].iloc[0]
    shot = snapshot.replay_episode(run, episode, gif_scale=0.25)
    assert shot.matches and shot.steps == episode["steps"] and shot.mid.shape == shot.end.shape
    assert shot.mid_info[0] >= episode["steps"] / 2
    assert len(shot.frames) == episode["decision_steps"] + 1 and shot.frames[0].width == 304
    # A model run without a checkpoint is skipped with a note, not an error.
    config = yaml.safe_load(run["config"])
    config["method"] = {"scorers": ["behavioral:0.2", "behavioral:5.0"], "policy": "model"}
    model_run = run.copy()
    model_run["config"], model_run["method"] = yaml.safe_dump(config), "model"
    with pytest.raises(BeexpError, match="checkpoint"):
        snapshot.replay_episode(model_run, episode)


def test_one_method_store_still_works(tmp_path, capsys):
    root = write_store(
        tmp_path / "runs",
        [episode_row("alpha_0.2", i, steps=100 + i) for i in range(5)],
        decision_rows("alpha_0.2", 0, [0.2] * 3, [2, 4, 6]),
    )
    out = tmp_path / "out"
    assert main([f"store.root={root}", f"out={out}", "formats=[png]"]) == 0
    report = (out / "report.md").read_text()
    assert "Paired comparison skipped: only one method" in report
    assert "α composition skipped" in report and "Training curves skipped" in report
    assert "Snapshot skipped" in report  # no runs table, nothing to replay
    assert "Methods of Table 5.1 not in the store, skipped: model, alpha_0.5" in report
    assert {"figures/time_to_coverage_cdf.png", "figures/alpha_agreement.png"} <= files_under(out)


def test_censored_episodes_are_counted(tmp_path, capsys):
    rows = [episode_row("alpha_0.2", i, t98=np.nan if i < 3 else 100.0 + i) for i in range(6)]
    rows += [episode_row("alpha_5.0", i, t98=np.nan) for i in range(6)]  # all censored
    root = write_store(tmp_path / "runs", rows)
    out = tmp_path / "out"
    assert main([f"store.root={root}", f"out={out}", "formats=[png]"]) == 0
    ttc = pd.read_csv(out / "tables/time_to_coverage.csv").set_index("method")
    assert ttc.loc["alpha_0.2", "t98_censored"] == 3 and ttc.loc["alpha_5.0", "t98_censored"] == 6
    assert ttc.loc["alpha_0.2", "t98_median"] == 105.0  # the CDF reaches 3/6 at 105
    assert math.isnan(ttc.loc["alpha_5.0", "t98_median"])  # never reaches 1/2
    report = (out / "report.md").read_text()
    assert "Censoring: 9 (episode, threshold) pairs" in report
    assert "The store has no decisions table" in report


def test_tables_from_the_command_match_the_library(tiny_store, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([f"store.root={tiny_store}", f"out={out}", "formats=[png]", "reference=alpha_5.0",
                 "bootstrap.resamples=300", "snapshot.enabled=false"]) == 0  # fmt: skip
    comparison = pd.read_csv(out / "tables/comparison.csv").set_index("method")
    assert comparison.loc["random_alpha", "steps_mean"] == np.mean(STEPS["random_alpha"])
    paired = pd.read_csv(out / "tables/paired.csv")
    assert set(paired["method"]) == {"alpha_0.2", "random_alpha"}
    assert set(paired["reference"]) == {"alpha_5.0"}
    assert (out / "tables/alpha_composition_random_alpha.md").read_text().startswith("| steps |")
    trend = pd.read_csv(out / "tables/alpha_trend.csv")
    assert list(trend["method"]) == ["random_alpha"] and "slope_se_cluster" in trend


@pytest.mark.parametrize(
    ("setup", "args", "message"),
    [
        ("missing", [], "no such folder"),
        ("empty", [], "no 'episodes' table"),
        ("tiny", ["foo=1"], "unknown key 'foo'"),
        ("tiny", ["+foo=1"], "unknown key 'foo'"),
        ("tiny", ["snapshot.episode=abc"], "could not be converted"),
        ("tiny", ["reference=nope"], "reference=nope"),
        ("tiny", ["snapshot.method=nope"], "snapshot.method=nope"),
        ("tiny", ["methods=[nope]"], "none is in the store"),
        ("tiny", ["bootstrap.confidence=2"], "bootstrap.confidence=2"),
        ("tiny", ["paired.metrics=[outcome]"], "not a numeric episodes column"),
        ("tiny", ["-m"], "unknown option"),
    ],
)
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, setup, args, message):
    root = tmp_path / "runs"
    if setup == "empty":
        (root / "episodes").mkdir(parents=True)
    elif setup == "tiny":
        write_store(root, tiny_episodes())
    out = tmp_path / "out"
    assert main([f"store.root={root}", f"out={out}", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("beexp figures: error:") and message in err
    assert "Traceback" not in err
    assert not out.exists()


def test_several_runs_of_a_method_must_be_chosen(tmp_path, capsys):
    rows = [episode_row("alpha_0.2", i) for i in range(3)]
    rows += [{**episode_row("alpha_0.2", i), "run_id": "eval-alpha_0.2-other"} for i in range(3)]
    root = write_store(tmp_path / "runs", rows)
    assert main([f"store.root={root}", f"out={tmp_path / 'out'}"]) == 2
    assert "pick one per method with runs=" in capsys.readouterr().err
    data = load_store(root, runs=["eval-alpha_0.2-other"])
    assert set(data.episodes["run_id"]) == {"eval-alpha_0.2-other"}


def test_runs_and_env_filters_keep_what_they_do_not_name(tmp_path, capsys):
    """runs=[...] picks among a method's runs and leaves the other methods whole (it used to
    drop them and call them "not in the store"); env= keeps one env label."""
    rows = [{**episode_row("alpha_0.2", i), "env": "default"} for i in range(3)]
    rows += [{**episode_row("alpha_0.2", i), "run_id": "eval-alpha_0.2-other",
              "env": "default[p_free=0.25]"} for i in range(3)]  # fmt: skip
    rows += [{**episode_row("alpha_5.0", i), "env": "default"} for i in range(3)]
    root = write_store(tmp_path / "runs", rows)
    data = load_store(root, runs=["eval-alpha_0.2-test"])
    assert data.methods == ["alpha_0.2", "alpha_5.0"] and len(data.episodes) == 6
    assert not any("alpha_5.0" in note for note in data.notes)
    by_env = load_store(root, env="default[p_free=0.25]")
    assert set(by_env.episodes["run_id"]) == {"eval-alpha_0.2-other"}
    assert load_store(root, env="default").methods == ["alpha_0.2", "alpha_5.0"]
    with pytest.raises(BeexpError, match=r"env_label=nope: .*holds default, default\[p_fr"):
        load_store(root, env="nope")
    with pytest.raises(BeexpError, match="runs=.*eval-none not an eval run"):
        load_store(root, runs=["eval-none"])
    fast = ["formats=[png]", "bootstrap.resamples=50", "snapshot.enabled=false"]
    assert main([f"store.root={root}", f"out={tmp_path / 'out'}", "env_label=default", *fast]) == 0


def test_a_failing_run_leaves_out_untouched(tiny_store, tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    from beexp.analysis import figures

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(figures, "time_to_coverage_violin", broken)
    with pytest.raises(RuntimeError):
        main([f"store.root={tiny_store}", f"out={out}", "formats=[png]"])
    assert files_under(out) == {"keep.txt"} and os.listdir(out) == ["keep.txt"]


def test_markdown_and_latex_rendering():
    text = pd.DataFrame({"a_b": ["1 ± 2", "50 %"]}, index=pd.Index(["x|y", "z_1"], name="m"))
    table = Table(
        "t",
        "caption & more",
        pd.DataFrame(),
        text,
        bold=pd.DataFrame({"a_b": [True, False]}, index=text.index),
        marks={"a_b": "↑"},
    )
    markdown = to_markdown(table)
    assert "| m | a_b |" in markdown and "x\\|y" in markdown and "**1 ± 2** ↑" in markdown
    latex = to_latex(table)
    assert r"\caption{caption \& more}" in latex and r"z\_1 & 50 \% \\" in latex
    assert r"\textbf{1 $\pm$ 2}$\uparrow$" in latex


def test_a_model_run_is_the_reference_and_its_snapshot_needs_a_checkpoint(
    real_store, tmp_path, capsys
):
    # Relabel the real random_alpha run as a `model` run (policy model, same scorers).
    root = tmp_path / "runs"
    Store(root).check_format(create=True)
    for table in ("episodes", "decisions", "alpha_choices", "runs"):
        frame = pd.read_parquet(real_store / table)
        frame["method"] = frame["method"].replace("random_alpha", "model")
        if table == "runs":
            configs = []
            for method, config in zip(frame["method"], frame["config"], strict=True):
                parsed = yaml.safe_load(config)
                if method == "model":
                    parsed["method"]["policy"] = "model"
                configs.append(yaml.safe_dump(parsed))
            frame["config"] = configs
        write_atomic(root / table / "part-all.parquet", frame)
    out = tmp_path / "out"
    args = [f"store.root={root}", f"out={out}", "formats=[png]", "bootstrap.resamples=200"]
    assert main([*args, "snapshot.method=model"]) == 0
    report = (out / "report.md").read_text()
    assert "Reference method: model (the learned policy (default))" in report
    assert "Snapshot of model skipped" in report and "snapshot.checkpoint=PATH" in report
    assert "figures/alpha_composition_model.png" in files_under(out)
    paired = pd.read_csv(out / "tables/paired.csv")
    assert list(paired["method"]) == ["alpha_0.2"] and list(paired["reference"]) == ["model"]


TINY_TRAIN = (
    "env.map_rows=40", "env.map_cols=40", "train.episodes=4", "train.checkpoint_every=2",
    "train.hidden=16", "train.buffer_capacity=300", "train.learning_starts=10",
    "train.batch_size=8", "train.target_update=10", "train.threads=1", "train.device=cpu",
    "seed=3", "progress=false",
)  # fmt: skip


def test_a_trained_model_run_is_replayed_and_its_training_curves_drawn(tmp_path, capsys):
    """End to end with the real trainer: a tiny `beexp train`, `beexp eval method=model`, and
    `beexp figures` replaying the model episode with the store's best checkpoint."""
    from beexp.experiment.runner import run_eval
    from beexp.experiment.train import run_train

    root = tmp_path / "runs"
    run_train(compose_job("train", *TINY_TRAIN, f"store.root={root}"))
    # after the training run: the job uses its best checkpoint (before it, the shipped one)
    evaluate = ["method=model", "env.map_rows=40", "env.map_cols=40", "env.max_steps=15"]
    job = compose_job("eval", *evaluate, "episodes=2", "progress=false", f"store.root={root}")
    run_id = job.run_id
    run_eval(job)
    out = tmp_path / "out"
    assert main([f"store.root={root}", f"out={out}", "formats=[png]", "training.window=2"]) == 0
    assert "warning" not in capsys.readouterr().err
    report = (out / "report.md").read_text()
    assert "Model replayed with checkpoint" in report and "Replay matches the store" in report
    label = f"model@{load(root, 'runs', run_id=run_id)['train_run'].iloc[0][len('train-') :]}"
    assert set(load(root, "episodes")["method"]) == {label}
    snap = f"figures/snapshot_{label.replace('@', '_')}_ep0.gif"
    wanted = {"figures/training_steps.png", "figures/training_ablation.png", snap}
    assert wanted <= files_under(out)
    training = pd.read_csv(out / "tables/training.csv")
    assert list(training["episodes"]) == [4] and list(training["ablation"]) == [
        "dueling_per_coverage"
    ]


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
