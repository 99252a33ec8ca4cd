"""The [cluster] extra: a sweep through Hydra's submitit launcher (``submitit_local``, the same
code path as ``submitit_slurm`` without a scheduler) writes a correct store (docs/cluster.md)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from beexp.experiment.store import load

pytest.importorskip("hydra_plugins.hydra_submitit_launcher")


@pytest.mark.slow
def test_a_submitit_local_sweep_writes_every_job_into_one_store(tmp_path):
    root, sweep = tmp_path / "runs", tmp_path / "sweep"
    cmd = [
        sys.executable, "-m", "beexp.cli", "eval", "-m",
        "method=alpha_0.2,random_frontier", "episodes=3", "progress=false",
        "hydra/launcher=submitit_local", f"store.root={root}", f"hydra.sweep.dir={sweep}",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    episodes = load(root, "episodes")
    assert episodes.groupby("method")["episode"].apply(sorted).to_dict() == {
        "alpha_0.2": [0, 1, 2],
        "random_frontier": [0, 1, 2],
    }
    decisions = load(root, "decisions")
    per_episode = decisions.groupby(["method", "episode"]).size()
    expected = episodes.set_index(["method", "episode"])["n_decisions"]
    assert per_episode.sort_index().tolist() == expected.sort_index().tolist()
    assert set(load(root, "runs")["status"]) == {"complete"}
    # each job's summary went through logging into its own job log
    for folder, method in (("0_alpha_0.2", "alpha_0.2"), ("1_random_frontier", "random_frontier")):
        log = (sweep / folder / "eval.log").read_text()
        assert f"{method}: 3 episodes in" in log
    # the same sweep again finds both jobs complete: nothing is added
    again = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert len(load(root, "episodes")) == 6


@pytest.mark.slow
def test_a_seed_sweep_trains_one_run_per_seed_in_parallel_jobs(tmp_path):
    """``beexp train -m seed=0,1 hydra/launcher=submitit_local``: one training run per seed
    (two run ids, each complete with its own training table), as a seed group is trained."""
    from support.agents import TINY_TRAIN

    root, sweep = tmp_path / "runs", tmp_path / "sweep"
    cmd = [
        sys.executable, "-m", "beexp.cli", "train", "-m", *TINY_TRAIN, "seed=0,1",
        "progress=false", "tensorboard=false", "hydra/launcher=submitit_local",
        f"store.root={root}", f"hydra.sweep.dir={sweep}",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    runs = load(root, "runs")
    assert sorted(runs["seed"]) == [0, 1] and set(runs["status"]) == {"complete"}
    assert runs["run_id"].nunique() == 2
    training = load(root, "training")
    assert training.groupby("run_id")["episode"].apply(sorted).tolist() == [[0, 1, 2, 3]] * 2
    assert not (root / "tensorboard").exists()  # tensorboard=false writes no events
