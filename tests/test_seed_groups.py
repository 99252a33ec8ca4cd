"""Training-seed groups in ``beexp figures`` (beexp.analysis.verdict.seed_groups and the seeds
section): grouping by training configuration, and the aggregate statistics against a direct
computation on a small synthetic store (docs/figures.md, "Training seeds")."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest
import yaml

from beexp.analysis.aggregate import performance_profile, performance_profile_interval
from beexp.analysis.app import main
from beexp.analysis.verdict import seed_groups
from support.stores import episode_row, files_under, write_store

EPISODES = 12


def training_config(seed: int, prioritized: bool = True, newer: bool = False) -> str:
    config = {"env": {"layout": "fixed"}, "ablation": {"prioritized": prioritized},
              "train": {"episodes": 3000}, "seed": seed,
              "store": {"root": f"/tmp/r{seed}"}}  # fmt: skip
    if newer:  # a later beexp: runtime settings, and new settings at their neutral values
        config["tensorboard"] = "auto"
        config["train"].update(threads=1, algorithm="dqn")
        config["env"].update(beam_dropout=0.0, starts="all")
    return yaml.safe_dump(config)


def runs_rows(labels_to_training: dict[str, tuple[str | None, str]]) -> list[dict]:
    rows = []
    for label, (train_run, config) in labels_to_training.items():
        rows.append({"run_id": f"eval-{label}-test", "kind": "eval", "method": label,
                     "env": "default", "status": "complete", "episodes": EPISODES, "seed": 0,
                     "config": "", "train_run": train_run or ""})  # fmt: skip
        if train_run is None:
            continue
        rows.append({"run_id": train_run, "kind": "train", "method": label.split("@")[0],
                     "env": "default", "status": "complete", "episodes": 3000, "seed": 0,
                     "config": config, "train_run": train_run})  # fmt: skip
    return rows


FACTORS = {"model@run-a": 0.9, "model@run-b": 1.05, "model@run-c": 0.5, "model@shipped": 0.7}


@pytest.fixture
def seed_store(tmp_path):
    rng = np.random.default_rng(7)
    nearest = 100 + rng.integers(0, 40, EPISODES)
    jitter = {label: rng.normal(0, 5, EPISODES) for label in FACTORS}
    rows = []
    for e in range(EPISODES):
        rows.append(episode_row("nearest_frontier", e, steps=int(nearest[e]), env="default"))
        rows.append(episode_row("alpha_0.2", e, steps=int(nearest[e]) + 10, env="default"))
        for label, factor in FACTORS.items():
            steps = int(round(nearest[e] * factor + jitter[label][e]))
            rows.append(episode_row(label, e, steps=steps, env="default"))
    runs = runs_rows(
        {
            "model@run-a": ("train-a", training_config(0)),
            "model@run-b": ("train-b", training_config(1, newer=True)),
            "model@run-c": ("train-c", training_config(2, prioritized=False)),
            **{label: (None, "") for label in ("model@shipped", "nearest_frontier", "alpha_0.2")},
        }
    )
    return write_store(tmp_path / "runs", rows, runs=runs), pd.DataFrame(rows)


def test_seeds_of_one_training_config_group_and_other_configs_do_not(seed_store):
    root, _ = seed_store
    from beexp.analysis.data import load_runs

    labels = [*FACTORS, "nearest_frontier", "alpha_0.2"]
    # run-c differs in the ablation, not only the seed; run-b's config is a later beexp's,
    # the same run but for runtime and neutral settings; a shipped network is no store seed
    pair = ["model@run-a", "model@run-b"]
    assert seed_groups(labels, load_runs(root)) == {"model[2 seeds]": pair}
    # without the training runs' configs every run of a base is one group
    assert seed_groups(labels) == {"model[3 seeds]": ["model@run-a", "model@run-b", "model@run-c"]}
    assert seed_groups(["model@run-a", "nearest_frontier"]) == {}
    # the final networks (latest.pt) of the same runs are a group beside the best ones
    finals = ["model@run-a:latest", "model@run-b:latest"]
    assert seed_groups([*labels, *finals]) == {
        "model[3 seeds]": ["model@run-a", "model@run-b", "model@run-c"],
        "model:latest[2 seeds]": finals,
    }


def test_the_ablations_of_one_base_are_groups_of_their_own():
    """A run id names its ablation (``<ablation>-<hash>``): the seeds of §5.3.2's variants are
    never pooled, and a base trained under one ablation only keeps its plain name."""
    default = ["model@dueling_per_coverage-0123456789", "model@dueling_per_coverage-abcdef0123"]
    plain = ["model@per_coverage-0a0a0a0a0a", "model@per_coverage-1b1b1b1b1b"]
    lone = ["model@dueling_coverage-2c2c2c2c2c"]  # one seed: no group
    finals = [f"{label}:latest" for label in plain]
    labels = [*default, *plain, *lone, *finals, "nearest_frontier"]
    assert seed_groups(labels) == {
        "model/dueling_per_coverage[2 seeds]": default,
        "model/per_coverage[2 seeds]": plain,
        "model:latest[2 seeds]": finals,
    }
    assert seed_groups(default) == {"model[2 seeds]": default}


def direct_iqm(values: np.ndarray) -> float:
    ordered = np.sort(values.ravel())
    cut = len(ordered) // 4
    return float(ordered[cut : len(ordered) - cut].mean())


def direct_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(a run of x has fewer steps than a run of y), averaged over episodes; ties ½."""
    per_task = []
    for task in range(x.shape[1]):
        pairs = list(itertools.product(x[:, task], y[:, task]))
        per_task.append(np.mean([1.0 if a < b else 0.5 if a == b else 0.0 for a, b in pairs]))
    return float(np.mean(per_task))


def test_the_seeds_table_agrees_with_a_direct_computation(seed_store, tmp_path, capsys):
    root, episodes = seed_store
    out = tmp_path / "out"
    args = [f"store.root={root}", f"out={out}", "formats=[png]", "reference=nearest_frontier",
            "runs=null", "snapshot.enabled=false", "seeds.resamples=300"]  # fmt: skip
    assert main(args) == 0, capsys.readouterr().err
    assert {"tables/seeds.csv", "figures/performance_profile_default.png"} <= files_under(out)
    table = pd.read_csv(out / "tables" / "seeds.csv").set_index("method")
    steps = episodes.pivot_table(index="method", columns="episode", values="steps")
    relative = steps / steps.loc["nearest_frontier"]
    group = relative.loc[["model@run-a", "model@run-b"]].to_numpy()
    row = table.loc["model[2 seeds]"]
    assert row["runs"] == 2 and row["episodes"] == EPISODES
    assert row["IQM rel."] == pytest.approx(direct_iqm(group))
    assert row["steps"] == pytest.approx(steps.loc[["model@run-a", "model@run-b"]].mean().mean())
    assert (row["seed_min"], row["seed_max"]) == pytest.approx(
        sorted(steps.loc[["model@run-a", "model@run-b"]].mean(axis=1))
    )
    assert row["iqm_lo"] <= row["IQM rel."] <= row["iqm_hi"]
    alpha = relative.loc[["alpha_0.2"]].to_numpy()
    assert row["P(better than alpha_0.2)"] == pytest.approx(direct_improvement(group, alpha))
    ones = np.ones((1, EPISODES))
    assert row["P(better than nearest_frontier)"] == pytest.approx(direct_improvement(group, ones))
    # every seed is reported on its own too, and the baselines as runs of one
    for label in ("model@run-a", "model@run-b"):
        assert table.loc[label, "runs"] == 1
        single = relative.loc[[label]].to_numpy()
        assert table.loc[label, "IQM rel."] == pytest.approx(direct_iqm(single))
    assert table.loc["nearest_frontier", "IQM rel."] == pytest.approx(1.0)
    assert "model@run-c" not in table.index and "model@shipped" not in table.index
    report = (out / "report.md").read_text()
    assert "model[2 seeds] = model@run-a, model@run-b" in report


def test_a_store_without_seed_groups_says_so(tmp_path, capsys):
    rows = [episode_row(m, e, steps=100 + e) for m in ("alpha_0.2", "model@x") for e in range(4)]
    root = write_store(tmp_path / "runs", rows)
    out = tmp_path / "out"
    assert main([f"store.root={root}", f"out={out}", "formats=[png]"]) == 0
    assert (
        "Seed groups skipped: no method has evaluations of two or more"
        in (out / "report.md").read_text()
    )


def test_the_profile_is_the_share_above_tau_and_its_band_holds_it():
    scores = np.array([[0.8, 1.0, 1.2, 1.4], [0.9, 1.1, 1.1, 0.7]])
    taus = np.array([0.75, 1.0, 1.15])
    direct = [np.mean([(row > t).mean() for row in scores]) for t in taus]
    np.testing.assert_allclose(performance_profile(scores, taus), direct)
    lo, hi = performance_profile_interval(scores, taus, np.random.default_rng(0), reps=400)
    assert np.all(lo <= direct) and np.all(np.asarray(direct) <= hi)
    assert np.all((0 <= lo) & (hi <= 1))
    with pytest.raises(ValueError, match="non-empty"):
        performance_profile_interval(np.zeros((0, 3)), taus)
