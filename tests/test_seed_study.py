"""scripts/seed_study.py tables: every table of docs/results.md's seed sections rebuilt from
the committed episode file alone, per env (the held-out starts, then unseen maps)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from support.stores import episode_row

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "seed_study.py"
HELD_OUT, UNSEEN = "default[starts=eval]", "office_random"


def episodes_file(tmp_path: Path) -> Path:
    rng = np.random.default_rng(0)
    rows = []
    labels = {HELD_OUT: ["alpha_0.2", "nearest_frontier", "tuned_heuristic",
                         "model@dueling_per_coverage-aaaaaaaaaa",
                         "model@dueling_per_coverage-bbbbbbbbbb",
                         "model@dueling_per_coverage-aaaaaaaaaa:latest",
                         "model@dueling_per_coverage-bbbbbbbbbb:latest"],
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
               "decision_steps", "path_m", "return", "final_coverage", "t50", "t90", "t95",
               "t98", "outcome", "ent_per_step", "return_per_decision"]  # fmt: skip
    pd.DataFrame(rows)[columns].to_parquet(path)
    return path


def test_the_tables_are_rebuilt_per_env_from_the_episode_file(tmp_path):
    path = episodes_file(tmp_path)
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "tables", "--episodes", str(path), "--reps", "50",
         "--tuned", str(tmp_path / "none.csv")],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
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
