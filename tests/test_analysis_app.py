"""`beexp figures` (beexp.analysis.app) end to end: outputs, snapshots, bad input, filters."""

from __future__ import annotations

import math
import os

import numpy as np
import pandas as pd
import pytest
import yaml

from beexp.analysis.app import main
from beexp.analysis.data import load_store
from beexp.errors import BeexpError
from beexp.experiment.store import Store, load
from beexp.files import write_atomic
from support.jobs import compose_job
from support.stores import (
    STEPS,
    decision_rows,
    episode_row,
    files_under,
    tiny_episodes,
    write_store,
)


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
    assert gif.n_frames == stored["n_decisions"] + 1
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
    assert len(shot.frames) == episode["n_decisions"] + 1 and shot.frames[0].width == 304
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
