"""``beexp store merge`` (:mod:`beexp.experiment.store_merge`) on stores built by tiny real
evals: the union of runs and chunks, a resume that plays only the missing episodes, a last
chunk that grew, the refusals (stores that disagree, not a store, the target itself) that write
nothing, a run being written, and training runs."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from beexp.cli import main
from beexp.errors import BeexpError
from beexp.experiment.runner import run_eval
from beexp.experiment.store import CHUNK_EPISODES, Store, chunk_name, load
from beexp.experiment.store_check import check_store
from beexp.experiment.store_merge import VARYING_COLUMNS, merge_stores
from beexp.files import write_atomic
from support.jobs import compose_job

FAST = ("env.max_steps=15", "progress=false")


def _eval(root: Path, method: str, episodes: int):
    job = compose_job(
        "eval", f"method={method}", f"store.root={root}", f"episodes={episodes}", *FAST
    )
    run_eval(job)
    return job.run_id


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*.parquet"))}


def _episodes(root: Path, run_id: str) -> pd.DataFrame:
    frame = load(root, "episodes", run_id=run_id).drop(columns=list(VARYING_COLUMNS))
    return frame.sort_values("episode").reset_index(drop=True)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Stores a (alpha_0.2: episodes 0–24), b (alpha_0.2: 0–49, alpha_5.0: 0–2) and whole
    (alpha_0.2: 0–49 in one store, the reference): (folder, {name: run id})."""
    base = tmp_path_factory.mktemp("merge")
    runs = {"alpha_0.2": _eval(base / "a", "alpha_0.2", CHUNK_EPISODES)}
    _eval(base / "b", "alpha_0.2", 2 * CHUNK_EPISODES)
    runs["alpha_5.0"] = _eval(base / "b", "alpha_5.0", 3)
    _eval(base / "whole", "alpha_0.2", 2 * CHUNK_EPISODES)
    return base, runs


@pytest.fixture
def stores(built, tmp_path):
    base, runs = built
    for name in ("a", "b", "whole"):
        shutil.copytree(base / name, tmp_path / name)
    return tmp_path, runs


def test_a_merge_is_the_union_of_runs_and_chunks_and_leaves_the_sources_alone(stores, capsys):
    root, runs = stores
    before = _files(root / "b")
    capsys.readouterr()
    assert main(["store", "merge", str(root / "b"), f"store.root={root / 'a'}"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == (
        f"{root / 'a'}: 2 chunk(s) copied (1 new run(s)), 0 training run(s) copied, 1 chunk(s) "
        "already there; 0 run(s) left (listed above)"
    )
    assert _files(root / "b") == before  # the source is only read
    for run_id in runs.values():
        pd.testing.assert_frame_equal(_episodes(root / "a", run_id), _episodes(root / "b", run_id))
    pd.testing.assert_frame_equal(
        _episodes(root / "a", runs["alpha_0.2"]), _episodes(root / "whole", runs["alpha_0.2"])
    )
    assert not check_store(root / "a").problems
    # merged again: nothing to copy
    report = merge_stores([root / "b"], root / "a")
    assert (report.chunks_added, report.chunks_kept, report.runs_added) == (0, 3, [])


def test_a_resume_after_a_merge_plays_only_the_missing_episodes(stores):
    root, runs = stores
    merge_stores([root / "a"], root / "new")
    run_id = runs["alpha_0.2"]
    assert Store(root / "new").done_episodes(run_id) == set(range(CHUNK_EPISODES))
    merged = _files(root / "new")
    job = compose_job("eval", "method=alpha_0.2", f"store.root={root / 'new'}",
                      f"episodes={2 * CHUNK_EPISODES}", *FAST)  # fmt: skip
    run_eval(job)
    after = _files(root / "new")
    for table in ("episodes", "decisions", "steps"):  # chunk 0 is not played again
        name = f"{table}/{chunk_name(run_id, 0)}"
        assert after[name] == merged[name]
    assert f"episodes/{chunk_name(run_id, 1)}" in after
    pd.testing.assert_frame_equal(
        _episodes(root / "new", run_id), _episodes(root / "whole", run_id)
    )


def test_a_last_chunk_that_grew_replaces_the_smaller_one(stores, tmp_path):
    root, runs = stores
    run_id = _eval(tmp_path / "short", "alpha_5.0", 2)  # chunk 0 with episodes 0–1
    report = merge_stores([root / "b"], tmp_path / "short")
    assert report.chunks_added == 3  # alpha_0.2's two, and alpha_5.0's chunk 0 with 0–2
    assert sorted(_episodes(tmp_path / "short", run_id)["episode"]) == [0, 1, 2]
    # the other way round the target keeps its larger chunk
    assert merge_stores([tmp_path / "short"], root / "b").chunks_kept >= 1
    assert not check_store(tmp_path / "short").problems


def test_stores_that_disagree_on_an_episode_are_refused_and_nothing_is_written(stores, capsys):
    root, runs = stores
    path = root / "b" / "episodes" / chunk_name(runs["alpha_0.2"], 0)
    frame = pd.read_parquet(path)
    frame.loc[0, "steps"] += 1
    write_atomic(path, frame)
    before = _files(root / "a")
    capsys.readouterr()
    assert main(["store", "merge", str(root / "b"), f"store.root={root / 'a'}"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and f"run {runs['alpha_0.2']}, chunk 0:" in err[0], err
    assert "hold different episodes" in err[0] and "nothing was merged" in err[0]
    assert _files(root / "a") == before


@pytest.mark.parametrize(
    "args, words",
    [
        (["store", "merge", "{root}/nowhere", "store.root={root}/a"], "not a result store"),
        (["store", "merge", "{root}/a", "store.root={root}/a"], "is the target store itself"),
        (["store", "merge", "store.root={root}/a"], "give the stores to merge from"),
        (["store", "merge", "--root", "{root}/a", "{root}/b", "store.root={root}/x"],
         "two stores given"),
    ],
)  # fmt: skip
def test_usage_errors_are_one_line_status_2_and_write_nothing(stores, capsys, args, words):
    root, _ = stores
    before = _files(root / "a")
    capsys.readouterr()
    assert main([a.format(root=root) for a in args]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("beexp: error: ") and words in err[0], err
    assert _files(root / "a") == before


def test_a_run_being_written_is_left_and_named(stores, monkeypatch):
    root, runs = stores
    busy = runs["alpha_5.0"]
    real = Store.lock_holder
    monkeypatch.setattr(
        Store, "lock_holder", lambda self, run_id: "4242" if run_id == busy else real(self, run_id)
    )
    report = merge_stores([root / "b"], root / "a")
    assert report.left == [
        f"{busy}: being written in {root / 'b'} (pid 4242); not merged, merge again when it "
        "has finished"
    ]
    assert not (root / "a" / "runs" / f"part-{busy}.parquet").exists()
    assert report.chunks_added == 1  # alpha_0.2's second chunk


def test_training_runs_are_copied_whole_only_where_the_target_has_none(tmp_path):
    def training_store(root: Path, run_id: str, episodes: int) -> None:
        store = Store(root)
        with store.job_lock(run_id):
            for chunk in range(episodes):
                (store.root / "training").mkdir(parents=True, exist_ok=True)
                (store.root / "training" / chunk_name(run_id, chunk)).write_bytes(b"rows")
            store.checkpoint_dir(run_id).mkdir(parents=True)
            (store.checkpoint_dir(run_id) / "latest.pt").write_bytes(b"weights")

    training_store(tmp_path / "src", "train-x", 2)
    training_store(tmp_path / "dst", "train-y", 1)
    report = merge_stores([tmp_path / "src"], tmp_path / "dst")
    assert report.training_added == ["train-x"]
    assert (tmp_path / "dst" / "checkpoints" / "train-x" / "latest.pt").read_bytes() == b"weights"
    assert sorted(p.name for p in (tmp_path / "dst" / "training").iterdir()) == [
        chunk_name("train-x", 0), chunk_name("train-x", 1), chunk_name("train-y", 0)
    ]  # fmt: skip
    again = merge_stores([tmp_path / "dst"], tmp_path / "src")
    assert again.training_added == ["train-y"]
    assert again.left == [
        f"train-x: a training run {tmp_path / 'src'} has already; left as it is there"
    ]


def test_merge_refuses_a_store_of_another_format(stores, tmp_path):
    root, _ = stores
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "beexp-store.json").write_text('{"format": 2}\n')
    with pytest.raises(BeexpError, match="has format 2"):
        merge_stores([tmp_path / "old"], root / "a")
