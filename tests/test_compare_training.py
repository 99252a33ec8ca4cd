"""scripts/compare_training.py: the settings comparison over training seeds. Its table against
a direct computation on synthetic files, the selection rule, and one tiny end-to-end run."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from support.scripts import SCRIPTS, load_script

SCRIPT = SCRIPTS / "compare_training.py"


def compare():
    return load_script("compare_training")


def write_runs(folder: Path, means: dict, seeds, episodes: int, spread: float, rng) -> None:
    for config, mean in means.items():
        for seed in seeds:
            steps = np.round(mean + rng.normal(0, spread, episodes)).astype(int)
            pd.DataFrame({"episode": np.arange(episodes) + 10, "steps": steps,
                          "success": True, "config": config, "seed": seed,
                          "run_id": f"train-{config}-{seed}", "wall_min": 1.0,
                          "train_episodes": 100, "updates": 500}).to_csv(
                folder / f"{config}-s{seed}.csv", index=False)  # fmt: skip


def test_the_matrices_hold_each_configs_seeds_over_the_same_episodes(tmp_path):
    ct = compare()
    rng = np.random.default_rng(0)
    write_runs(tmp_path, {"f1-bf16": 100, "f4-bf16": 102}, [0, 1, 2], 8, 5.0, rng)
    write_runs(tmp_path, {"f4-fp32": 130}, [0, 1], 8, 5.0, rng)  # seed 2 not trained
    frame = ct.load(tmp_path)
    scores = ct.score_matrices(frame)
    assert {c: m.shape for c, m in scores.items()} == {"f1-bf16": (3, 8), "f4-bf16": (3, 8),
                                                       "f4-fp32": (2, 8)}  # fmt: skip
    for config, matrix in scores.items():
        for row, seed in enumerate(range(len(matrix))):
            want = frame[(frame["config"] == config) & (frame["seed"] == seed)]
            np.testing.assert_array_equal(matrix[row], want.sort_values("episode")["steps"])


def test_the_table_and_the_rule_follow_the_direct_computation(tmp_path, capsys):
    ct = compare()
    rng = np.random.default_rng(3)
    # f1 best, f4 one step behind within a wide spread (tied), fp32 far behind (not tied)
    write_runs(tmp_path, {"f1-bf16": 100, "f4-bf16": 101, "f4-fp32": 160}, [0, 1, 2], 40,
               20.0, rng)  # fmt: skip
    ct.tables(type("Args", (), {"results": str(tmp_path), "reps": 300})())
    out = capsys.readouterr().out
    scores = ct.score_matrices(ct.load(tmp_path))
    rows = {line.split("|")[1].strip(): line.split("|") for line in out.splitlines()
            if line.startswith("| f")}  # fmt: skip
    for config, matrix in scores.items():
        assert rows[config][6].strip() == f"{matrix.mean():.1f}"
        assert rows[config][3].strip() == str(len(matrix))
        if config != ct.DEFAULT:
            delta = matrix.mean() - scores[ct.DEFAULT].mean()
            assert rows[config][8].strip().startswith(f"{delta:+.1f} [")
    best = min(scores, key=lambda c: scores[c].mean())
    assert best == "f1-bf16"
    assert "f4-fp32" not in out.splitlines()[-1].split("tied with it")[1].split(";")[0]
    assert out.splitlines()[-1].endswith("selects f4-bf16")  # the cheaper of the tied two


def test_a_tiny_run_plays_the_same_comparison_episodes_for_every_seed_and_resumes(tmp_path):
    results = tmp_path / "results"
    command = [sys.executable, str(SCRIPT), "run", "--seeds", "0,1", "--config", "f4-bf16",
               "--budget-min", "0.01", "--validation-episodes", "2", "--store",
               str(tmp_path / "store"), "--out", str(results)]  # fmt: skip
    subprocess.run(command, check=True, capture_output=True, text=True)
    frames = [pd.read_csv(results / f"f4-bf16-s{seed}.csv") for seed in (0, 1)]
    ct = compare()
    budgeted = int(0.01 * 60 / ct.estimated_seconds(ct.parse("f4-bf16")))
    for frame in frames:
        assert frame["episode"].tolist() == [10, 11]  # validation episodes of seed 0, after 0-9
        assert frame["train_episodes"].iloc[0] == budgeted
    assert frames[0]["run_id"].iloc[0] != frames[1]["run_id"].iloc[0]
    baselines = pd.read_csv(results / "baselines.csv")
    assert sorted(baselines["method"].unique()) == sorted(compare().BASELINES)
    assert set(baselines["episode"]) == {10, 11}  # the same comparison episodes
    again = subprocess.run(command, check=True, capture_output=True, text=True)
    assert again.stderr.count(": done") == 2  # each (config, seed) file found: not re-trained
