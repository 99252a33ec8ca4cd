"""scripts/seed_study.py tables: every table of docs/results.md's seed sections rebuilt from
the committed episode file alone, per env (the held-out starts, then unseen maps)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from support.scripts import SCRIPTS, load_script
from support.stores import episode_row

SCRIPT = SCRIPTS / "seed_study.py"
HELD_OUT, UNSEEN = "default[starts=eval]", "office_random"


def episodes_file(tmp_path: Path) -> Path:
    rng = np.random.default_rng(0)
    rows = []
    labels = {HELD_OUT: ["alpha_0.2", "nearest_frontier", "tuned_heuristic",
                         "model@dueling_per_coverage-aaaaaaaaaa",
                         "model@dueling_per_coverage-bbbbbbbbbb",
                         "model@dueling_per_coverage-aaaaaaaaaa:latest",
                         "model@dueling_per_coverage-bbbbbbbbbb:latest", "model@shipped"],
              UNSEEN: ["alpha_0.2", "nearest_frontier", "tuned_heuristic",
                       "model@dueling_per_coverage-aaaaaaaaaa",
                       "model@dueling_per_coverage-bbbbbbbbbb"]}  # fmt: skip
    for env, methods in labels.items():
        for method in methods:
            for episode in range(20):
                steps = int(rng.integers(140, 200))
                rows.append(episode_row(method, episode, env=env, steps=steps,
                                        run_id=f"eval-{method}-{env}"))  # fmt: skip
    path = tmp_path / "seeds" / "episodes.parquet"
    path.parent.mkdir()
    columns = ["method", "env", "episode", "seed", "start_row", "start_col", "steps",
               "n_decisions", "path_m", "return", "final_coverage", "t50", "t90", "t95",
               "t98", "outcome", "ent_per_step", "return_per_decision"]  # fmt: skip
    pd.DataFrame(rows)[columns].to_parquet(path)
    return path


def tables_output(path: Path, tmp_path: Path) -> str:
    """What ``seed_study.py tables`` prints for the episodes file ``path`` (no tuning grid)."""
    return subprocess.run(
        [sys.executable, str(SCRIPT), "tables", "--episodes", str(path), "--reps", "50",
         "--tuned", str(tmp_path / "none.csv")],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip


def test_the_tables_are_rebuilt_per_env_from_the_episode_file(tmp_path):
    path = episodes_file(tmp_path)
    out = tables_output(path, tmp_path)
    for env in (HELD_OUT, UNSEEN):
        for reference in ("alpha_0.2", "nearest_frontier", "tuned_heuristic"):
            assert f"### {env}: relative to {reference}" in out
    unseen = out.split(f"### {UNSEEN}: relative to alpha_0.2")[1].split("###")[0]
    assert "model[2 seeds]" in unseen and "model:latest" not in unseen  # best networks only
    held_out = out.split(f"### {HELD_OUT}: relative to alpha_0.2")[1].split("###")[0]
    assert "model[2 seeds]" in held_out and "model:latest[2 seeds]" in held_out
    table = out.split("### Table 5.1 on the held-out starts")[1]
    rows = [line for line in table.splitlines() if line.startswith("| model[2 seeds]")]
    assert len(rows) == 1 and "| 40 |" in rows[0]  # two seeds × 20 held-out episodes, pooled
    shipped = out.split("### The shipped networks on the held-out starts: relative to alpha_0.2")
    shipped = shipped[1].split("###")[0]
    row = next(line for line in shipped.splitlines() if "| model@shipped |" in line)
    frame = pd.read_parquet(path)
    mine = frame[(frame["method"] == "model@shipped")].set_index("episode")["steps"]
    ref = frame[(frame["method"] == "alpha_0.2") & (frame["env"] == HELD_OUT)]
    ratios = np.sort((mine / ref.set_index("episode")["steps"]).to_numpy())
    iqm = ratios[5:15].mean()  # 20 episodes: the middle half
    assert f"{iqm:.3f}" in row and "model@shipped" not in held_out  # not one of the seeds


def test_the_ablations_are_a_table_of_their_own_on_the_shared_seeds(tmp_path):
    """§5.3.2's variants: compared on the training seeds every variant has, never pooled into
    the thesis model's group; the IQM difference against a direct computation."""
    rng = np.random.default_rng(1)
    thesis = [f"model@dueling_per_coverage-{c * 10}" for c in "abc"]  # seeds 0, 1, 2
    variant = [f"model@per_coverage-{c * 10}" for c in "de"]  # seeds 0, 1
    labels = ["alpha_0.2", "nearest_frontier", "tuned_heuristic", *thesis, *variant]
    labels += [f"{label}:latest" for label in thesis + variant]
    rows, steps = [], {}
    for method in labels:
        steps[method] = rng.integers(140, 200, size=20)
        rows += [episode_row(method, e, env=HELD_OUT, steps=int(steps[method][e]),
                             run_id=f"eval-{method}") for e in range(20)]  # fmt: skip
    folder = tmp_path / "seeds"
    folder.mkdir()
    pd.DataFrame(rows).to_parquet(folder / "episodes.parquet")
    runs = [label.removeprefix("model@") for label in thesis + variant]
    seeds = [0, 1, 2, 0, 1]
    pd.DataFrame({"run_id": [f"train-{r}" for r in runs], "seed": seeds, "method": "model",
                  "episode": 2999, "eval_steps": 150.0, "eval_success": 1.0}).to_csv(
        folder / "validations.csv", index=False)  # fmt: skip
    out = tables_output(folder / "episodes.parquet", tmp_path)
    held_out = out.split(f"### {HELD_OUT}: relative to alpha_0.2")[1].split("###")[0]
    assert "model[3 seeds]" in held_out and "per_coverage" not in held_out
    table = out.split("### The ablations of §5.3.2")[1].split("###")[0]
    row = next(line for line in table.splitlines() if line.startswith("| per_coverage | best"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2:4] == ["2", "20"]  # seeds 0 and 1, 20 episodes

    def direct_iqm(names):
        ratios = np.sort(np.concatenate([steps[n] / steps["alpha_0.2"] for n in names]))
        cut = len(ratios) // 4
        return ratios[cut : len(ratios) - cut].mean()

    assert float(cells[8]) == pytest.approx(direct_iqm(variant) - direct_iqm(thesis[:2]), abs=1e-3)
    assert any(
        line.startswith("| dueling_per_coverage | final | 2 |") for line in table.splitlines()
    )


def test_the_shipped_run_is_the_median_seed_by_validation_ties_to_the_lower_final():
    """Per configuration the middle seed by best validation; seeds tied at the median go to the
    lower final validation, and each ablation is a configuration of its own."""
    study = load_script("seed_study")
    best = [152.3, 150.05, 147.4, 150.05, 148.85]  # seeds 1 and 3 tie at the median
    final = [158.5, 156.6, 150.0, 150.05, 154.35]
    table = pd.DataFrame({"method": "model_mixed", "ablation": "dueling_per_coverage",
                          "seed": range(5), "run": [f"train-x-{s}" for s in range(5)],
                          "best validation": best, "final validation": final})  # fmt: skip
    variant = pd.DataFrame({"method": "model", "ablation": "per_coverage", "seed": [0, 1, 2],
                            "run": ["a", "b", "c"], "best validation": [161.7, 160.8, 170.0],
                            "final validation": 160.0})  # fmt: skip
    chosen = study.median_runs(pd.concat([table, variant]))
    assert dict(zip(chosen["ablation"], chosen["seed"], strict=True)) == {"dueling_per_coverage": 3,
                                                              "per_coverage": 0}  # fmt: skip
    tied_other_way = table.assign(**{"final validation": [158.5, 150.0, 150.0, 156.6, 154.35]})
    assert study.median_runs(tied_other_way)["seed"].tolist() == [1]


def test_the_validation_table_sets_the_fixed_office_heuristics_beside_fixed_office_runs_only():
    """The heuristics' columns come from the tuning grid, played on the fixed office's
    validation episodes of each seed: beside a run of a configuration trained on generated maps
    (which validates on its own maps) they are empty."""
    study = load_script("seed_study")
    validations = pd.DataFrame({
        "run_id": [f"train-dueling_per_coverage-{r * 10}" for r in "ac"],
        "seed": [0, 0], "method": "model", "episode": [99, 99], "eval_steps": [160.0, 200.0],
        "eval_success": 1.0, "config": ["model", "model_office"]})  # fmt: skip
    grid = pd.DataFrame({"seed": 0, "scorer": ["behavioral:0.2", "nearest", study.TUNED],
                         "steps": [166.0, 155.0, 152.0]})  # fmt: skip
    table = study.seed_table(validations, grid).set_index("method")
    assert table.loc["model", ["alpha_0.2", "nearest_frontier", "tuned_heuristic"]].tolist() == [
        166.0, 155.0, 152.0]  # fmt: skip
    assert table.loc["model_office", ["alpha_0.2", "nearest_frontier"]].isna().all()


def test_a_configuration_trained_on_generated_maps_is_a_seed_group_of_its_own(tmp_path):
    """Runs of a TRAINED_ON configuration (named in the validations' ``config``) are relabelled
    ``<config>@<run>``: their seeds form ``model_office[2 seeds]`` beside ``model[2 seeds]``,
    not one pooled group, in the verdicts and in the validation table."""
    path = episodes_file(tmp_path)
    frame = pd.read_parquet(path)
    seeds = ["model@dueling_per_coverage-aaaaaaaaaa", "model@dueling_per_coverage-bbbbbbbbbb"]
    office = frame[frame["method"].isin(seeds)].copy()
    office["method"] = office["method"].str.replace("aaaaaaaaaa", "cccccccccc")
    office["method"] = office["method"].str.replace("bbbbbbbbbb", "dddddddddd")
    office["steps"] += 30  # a worse configuration: pooled with the other it would be hidden
    pd.concat([frame, office]).to_parquet(path)
    rows = []
    for run, seed, config in (("aaaaaaaaaa", 0, "model"), ("bbbbbbbbbb", 1, "model"),
                              ("cccccccccc", 0, "model_office"),
                              ("dddddddddd", 1, "model_office")):  # fmt: skip
        for episode, steps in ((49, 180.0), (99, 170.0)):
            rows.append({"run_id": f"train-dueling_per_coverage-{run}", "seed": seed,
                         "method": "model", "episode": episode, "eval_steps": steps,
                         "eval_success": 1.0, "config": config})  # fmt: skip
    pd.DataFrame(rows).to_csv(path.with_name("validations.csv"), index=False)
    out = tables_output(path, tmp_path)
    for env in (HELD_OUT, UNSEEN):
        table = out.split(f"### {env}: relative to alpha_0.2")[1].split("###")[0]
        assert "| model[2 seeds] |" in table and "| model_office[2 seeds] |" in table
        assert "[4 seeds]" not in table
        office_steps = office[office["env"] == env].groupby("method")["steps"].mean().mean()
        row = next(line for line in table.splitlines() if "| model_office[2 seeds] |" in line)
        assert f"| {office_steps:.1f} |" in row  # the mean of its seeds' means
    shipped = out.split("### The shipped run of each configuration")[1].split("###")[0]
    assert "| model_office |" in shipped and "| model |" in shipped


def test_export_keep_replaces_the_cells_a_store_played_and_keeps_the_others():
    from beexp.analysis.result_files import extended

    kept = pd.DataFrame({"method": ["a", "a", "b"], "env": ["x", "y", "x"], "steps": [1, 2, 3]})
    played = pd.DataFrame({"method": ["a", "c"], "env": ["x", "x"], "steps": [10, 30]})
    out = extended(kept, played, ["method", "env"]).sort_values(["method", "env"])
    assert out.to_dict("list") == {"method": ["a", "a", "b", "c"], "env": ["x", "y", "x", "x"],
                                   "steps": [10, 2, 3, 30]}  # fmt: skip
