"""scripts/migrate_store.py: a format-1 store (beexp 0.1) upgraded in place equals the store
beexp 0.2 writes for the same jobs. The format-1 store is made from a fresh format-2 one by
undoing every change of the format (per-α columns, -1 for none, string timestamps, no env/map/
policy columns), so the round trip checks each step of the migration."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from beexp.errors import BeexpError
from beexp.experiment.runner import run_eval
from beexp.experiment.store import FORMAT_FILE, load
from beexp.files import write_atomic
from beexp.sim.env import SIMULATION_VERSION
from support.jobs import compose_job

REPO = Path(__file__).resolve().parents[1]
MIGRATE = REPO / "scripts" / "migrate_store.py"
ACCURACY = ("correct_coverage", "unsafe_free", "false_occupied", "misclassified", "collisions",
            "pose_error_m")  # fmt: skip
NEW_EPISODE_COLUMNS = ["env", "simulation", "map", "map_digest", "ablation", "checkpoint",
                       "checkpoint_sha256", "train_run"]  # fmt: skip
OLD_NAMES = {"n_decisions": "decision_steps"}  # formats 1–3
DECISION_ACCURACY = ["misclassified", "unsafe_free"]  # formats 1–4 had none
KEYS = {
    "episodes": ["run_id", "episode"],
    "decisions": ["run_id", "episode", "decision"],
    "alpha_choices": ["run_id", "episode", "decision", "alpha"],
    "steps": ["run_id", "episode", "step"],
}


def _as_format_1(new: Path, old: Path) -> None:
    """Write the store at ``new`` as beexp 0.1 wrote it, into ``old``."""
    for path in (new / "runs").glob("*.parquet"):
        run = pd.read_parquet(path)
        run = run.drop(columns=["method_config", "scorers", "simulation", "map", "train_run",
                                "checkpoint_sha256"])  # fmt: skip
        run["method"] = run["method"].str.split("@").str[0]
        run["checkpoint_sha1"] = ""
        run["updated_at"] = run["updated_at"].map(lambda t: t.isoformat())
        run = run.fillna({"ablation": "", "checkpoint": "", "git_commit": ""})
        write_atomic(old / "runs" / path.name, run)
    for path in (new / "episodes").glob("*.parquet"):
        dropped = pd.read_parquet(path).drop(columns=[*NEW_EPISODE_COLUMNS, *ACCURACY])
        write_atomic(old / "episodes" / path.name, dropped.rename(columns=OLD_NAMES))
    (old / "steps").mkdir()
    for path in (new / "steps").glob("*.parquet"):
        shutil.copy2(path, old / "steps" / path.name)
    for path in (new / "decisions").glob("*.parquet"):
        decisions = pd.read_parquet(path).drop(columns=DECISION_ACCURACY)
        for column in ("chosen_row", "chosen_col"):
            decisions[column] = decisions[column].fillna(-1).astype(np.int64)
        choices = pd.read_parquet(new / "alpha_choices" / path.name)
        for alpha, part in choices.groupby("alpha"):
            cells = part.set_index(["episode", "decision"])
            index = pd.MultiIndex.from_frame(decisions[["episode", "decision"]])
            decisions[f"best_row_alpha_{alpha}"] = cells["row"].reindex(index).to_numpy()
            decisions[f"best_col_alpha_{alpha}"] = cells["col"].reindex(index).to_numpy()
        write_atomic(old / "decisions" / path.name, decisions)


@pytest.mark.slow
def test_a_format_1_store_migrates_to_what_beexp_0_2_writes(tmp_path):
    new = tmp_path / "new"
    for method in ("alpha_0.2", "random_frontier"):
        run_eval(compose_job("eval", f"method={method}", "episodes=3", "env.max_steps=60",
                             "progress=false", f"store.root={new}"))  # fmt: skip
    old = tmp_path / "old"
    _as_format_1(new, old)
    assert not (old / FORMAT_FILE).exists()
    proc = subprocess.run(
        [sys.executable, str(MIGRATE), str(old), "--simulation", str(SIMULATION_VERSION)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (old / "format1-backup" / "decisions").is_dir()
    for table, keys in KEYS.items():
        got = load(old, table).sort_values(keys).reset_index(drop=True)
        want = load(new, table).sort_values(keys).reset_index(drop=True)
        if table == "episodes":  # format 1 did not count collisions: null after migrating
            assert got.pop("collisions").isna().all()
            want.pop("collisions")
        pd.testing.assert_frame_equal(got, want, check_exact=True, obj=table)
    runs_old = load(old, "runs").sort_values("run_id").reset_index(drop=True)
    runs_new = load(new, "runs").sort_values("run_id").reset_index(drop=True)
    same = ["run_id", "kind", "method", "method_config", "policy", "simulation", "map",
            "status", "episodes", "seed", "config", "updated_at"]  # fmt: skip
    pd.testing.assert_frame_equal(runs_old[same], runs_new[same])
    again = subprocess.run(
        [sys.executable, str(MIGRATE), str(old), "--simulation", str(SIMULATION_VERSION)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert again.returncode == 2 and "format 5 already" in again.stderr


def without_decision_accuracy(old: Path) -> None:
    """Drop the decision rows' accuracy columns (formats before 5 had none)."""
    for path in (old / "decisions").glob("*.parquet"):
        write_atomic(path, pd.read_parquet(path).drop(columns=DECISION_ACCURACY))


def marked_and_migrated(old: Path, found: int) -> subprocess.CompletedProcess:
    """Mark the store at ``old`` as format ``found``, check that beexp refuses it, migrate it."""
    (old / FORMAT_FILE).write_text(f'{{"format": {found}}}\n')
    with pytest.raises(BeexpError, match=f"has format {found}.*migrate_store.py ROOT upgrades"):
        load(old, "episodes")
    proc = subprocess.run([sys.executable, str(MIGRATE), str(old)], capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return proc


@pytest.mark.slow
def test_a_format_2_store_migrates_with_the_exact_sensors_accuracy(tmp_path):
    """Format 2 lacked the accuracy columns and named the decision count ``decision_steps``: a
    store written now, so changed and its marker at 2, migrates back to what beexp writes
    (collisions null: not recorded)."""
    new = tmp_path / "new"
    run_eval(compose_job("eval", "method=nearest_frontier", "episodes=2", "env.max_steps=60",
                         "progress=false", f"store.root={new}"))  # fmt: skip
    old = tmp_path / "old"
    shutil.copytree(new, old)
    for path in (old / "episodes").glob("*.parquet"):
        frame = pd.read_parquet(path).drop(columns=list(ACCURACY)).rename(columns=OLD_NAMES)
        write_atomic(path, frame)
    without_decision_accuracy(old)
    marked_and_migrated(old, 2)
    pd.testing.assert_frame_equal(load(old, "decisions"), load(new, "decisions"))
    got, want = load(old, "episodes"), load(new, "episodes")
    assert got.pop("collisions").isna().all() and (want.pop("collisions") == 0).all()
    pd.testing.assert_frame_equal(got, want, check_exact=True)
    assert (want["correct_coverage"] == want["final_coverage"]).all()
    assert (old / "format2-backup" / "episodes").is_dir()


def test_a_format_3_store_migrates_to_the_decision_count_s_new_name(tmp_path, trained):
    """Format 3 named the decision count ``decision_steps`` in the episodes and training
    tables; migrated, a store written now equals itself again, numbers untouched."""
    _, root, _ = trained
    new = tmp_path / "new"
    shutil.copytree(root, new)
    run_eval(compose_job("eval", "method=alpha_0.2", "episodes=2", "env.max_steps=60",
                         "progress=false", f"store.root={new}"))  # fmt: skip
    old = tmp_path / "old"
    shutil.copytree(new, old)
    for table in ("episodes", "training"):
        for path in (old / table).glob("*.parquet"):
            write_atomic(path, pd.read_parquet(path).rename(columns=OLD_NAMES))
    without_decision_accuracy(old)
    proc = marked_and_migrated(old, 3)
    assert "format 3 → 5" in proc.stdout
    for table in ("episodes", "training", "decisions"):
        got, want = load(old, table), load(new, table)
        assert len(got) > 0
        pd.testing.assert_frame_equal(got, want, check_exact=True, obj=table)
    assert "n_decisions" in load(old, "episodes")
    backup = sorted(p.name for p in (old / "format3-backup").iterdir())
    assert backup == ["decisions", "episodes", "training"]


@pytest.mark.slow
def test_a_format_4_store_migrates_with_the_exact_sensors_decision_accuracy(tmp_path):
    """Format 4 had no accuracy columns on decision rows: an exact run's migrate to 0, as beexp
    writes them now; a noisy run's to null (not recorded), its other columns untouched."""
    new = tmp_path / "new"
    for noise in ((), ("noise=moderate", "pose=slam")):
        run_eval(compose_job("eval", "method=nearest_frontier", "episodes=2", "env.max_steps=60",
                             *noise, "progress=false", f"store.root={new}"))  # fmt: skip
    old = tmp_path / "old"
    shutil.copytree(new, old)
    without_decision_accuracy(old)
    proc = marked_and_migrated(old, 4)
    assert "format 4 → 5" in proc.stdout
    got, want = (load(root, "decisions").sort_values(KEYS["decisions"]).reset_index(drop=True)
                 for root in (old, new))  # fmt: skip
    runs = load(new, "runs").set_index("run_id")["env"]
    noisy = got["run_id"].map(runs).str.contains("noise")
    assert noisy.any() and (~noisy).any()
    assert got.loc[noisy, DECISION_ACCURACY].isna().all().all()
    assert (want.loc[noisy, "misclassified"] > 0).any()  # the noisy run did record some
    pd.testing.assert_frame_equal(got[~noisy], want[~noisy], check_exact=True)
    pd.testing.assert_frame_equal(
        got.drop(columns=DECISION_ACCURACY), want.drop(columns=DECISION_ACCURACY), check_exact=True
    )
    assert sorted(p.name for p in (old / "format4-backup").iterdir()) == ["decisions"]
