"""``beexp store check [--repair]`` on stores built by tiny real evals and then damaged, and the
one-line refusals of ``beexp eval`` / ``beexp figures`` on a corrupt or read-only store."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

import beexp.experiment.store as store_module
from beexp.cli import main
from beexp.errors import BeexpError
from beexp.experiment.runner import run_eval
from beexp.experiment.store import CorruptStoreError, Store, chunk_name, load
from beexp.experiment.store_check import check_store
from beexp.files import temporary_name, write_atomic
from support.jobs import compose_job

FAST = ("env.max_steps=15", "progress=false")
EPISODES = 3
REPAIR_HINT = "`beexp store check --repair store.root="


def _eval_job(root: Path, method: str, *overrides: str):
    return compose_job(
        "eval", f"method={method}", f"store.root={root}", f"episodes={EPISODES}", *FAST, *overrides
    )


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A store of two finished tiny runs (alpha_0.2, alpha_5.0): (root, {method: run id})."""
    root = tmp_path_factory.mktemp("built") / "runs"
    runs = {}
    for method in ("alpha_0.2", "alpha_5.0"):
        job = _eval_job(root, method)
        run_eval(job)
        runs[method] = job.run_id
    return root, runs


@pytest.fixture
def store(built, tmp_path):
    """A fresh copy of the built store for one test to damage: (root, {method: run id})."""
    root, runs = built
    copy = tmp_path / "runs"
    shutil.copytree(root, copy)
    return copy, runs


def _chunk(root: Path, table: str, run_id: str) -> Path:
    return root / table / chunk_name(run_id, 0)


def _check(capsys, root: Path, *flags: str) -> tuple[int, list[str]]:
    """``beexp store check`` in-process: (exit status, stdout lines)."""
    capsys.readouterr()
    status = main(["store", "check", *flags, f"store.root={root}"])
    return status, capsys.readouterr().out.splitlines()


def _cli(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    """``beexp <args>`` in a subprocess (Hydra's own error handling included)."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return subprocess.run(
        [sys.executable, "-m", "beexp.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )


def _one_line_error(proc: subprocess.CompletedProcess, prefix: str = "beexp: error: ") -> str:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(prefix), proc.stderr
    return lines[0]


# ------------------------------------------------------------------------- check and repair
def test_a_clean_store_checks_ok_with_status_0(store, capsys):
    root, _ = store
    status, lines = _check(capsys, root)
    assert status == 0
    assert lines == [f"{root}: ok, 12 files checked"]  # 2 runs × 5 tables + 2 lock files


def test_a_truncated_file_is_named_moved_aside_with_its_chunk_and_the_rerun_completes(
    store, capsys
):
    root, runs = store
    run_id = runs["alpha_0.2"]
    bad = _chunk(root, "episodes", run_id)
    original = bad.read_bytes()
    bad.write_bytes(original[: len(original) // 2])
    status, lines = _check(capsys, root)
    assert status == 1
    assert lines[0] == (
        f"{bad}: not a readable Parquet file, truncated or corrupt (Parquet magic bytes not "
        "found in footer)"
    )
    assert lines[1].startswith(f"{root}: 1 problem(s) in 12 files checked")
    assert len(lines) == 2

    status, lines = _check(capsys, root, "--repair")
    assert status == 0
    chunk = [_chunk(root, t, run_id) for t in ("decisions", "alpha_choices", "steps", "episodes")]
    for path in chunk:  # the whole chunk is moved aside, nothing is deleted
        moved = root / "quarantine" / path.relative_to(root)
        assert not path.exists() and moved.is_file()
        assert f"moved {path} -> {moved}" in lines
    assert (root / "quarantine" / bad.relative_to(root)).read_bytes() == original[
        : len(original) // 2
    ]
    rerun = next(line for line in lines if line.startswith(f"re-run {run_id}: "))
    command = rerun.split(": ", 1)[1]
    assert command == (
        f"beexp eval method=alpha_0.2 env=default env.max_steps=15 seed=0 "
        f"episodes={EPISODES} store.root={root}"
    )
    # The other run is untouched; the named command resumes the run and the store is clean.
    assert _chunk(root, "episodes", runs["alpha_5.0"]).is_file()
    words = command.split()[1:]
    proc = _cli(root.parent, *words, "progress=false", f"hydra.run.dir={root.parent / 'out'}")
    assert proc.returncode == 0, proc.stderr
    assert sorted(load(root, "episodes", run_id=run_id)["episode"]) == list(range(EPISODES))
    status, lines = _check(capsys, root)
    assert (status, lines[-1].split(":")[-1].strip()) == (0, "ok, 12 files checked")


def test_a_zero_byte_file_is_a_problem_and_eval_and_figures_refuse_in_one_line(store, capsys):
    root, runs = store
    bad = _chunk(root, "decisions", runs["alpha_5.0"])
    bad.write_bytes(b"")
    status, lines = _check(capsys, root)
    assert status == 1 and lines[0] == f"{bad}: empty file (0 bytes), not Parquet"
    # the eval of that run reads its chunk files before it runs anything
    out = root.parent / "out"
    proc = _cli(
        root.parent,
        "eval",
        "method=alpha_5.0",
        f"episodes={EPISODES}",
        *FAST,
        f"store.root={root}",
        f"hydra.run.dir={out}",
    )
    line = _one_line_error(proc)
    assert line == (
        f"beexp: error: corrupt store file {bad}: empty file (0 bytes), not Parquet: run "
        f"{REPAIR_HINT}{root}` (it moves the file aside and names the runs to re-run), then "
        "this command again"
    )
    capsys.readouterr()
    assert main(["figures", f"store.root={root}", f"out={root.parent / 'analysis'}"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"beexp figures: error: corrupt store file {bad}")
    assert REPAIR_HINT in err[0]
    assert not (root.parent / "analysis").exists()


def test_an_eval_of_another_method_reads_only_its_own_run_figures_refuses(store, capsys):
    """A corrupt file of one run: an eval of another method into the store (which reads only
    its own run's files) finishes, and ``beexp figures``, which reads every run, refuses."""
    root, runs = store
    bad = _chunk(root, "episodes", runs["alpha_0.2"])
    bad.write_bytes(bad.read_bytes()[:100])
    proc = _cli(
        root.parent,
        "eval",
        "method=shannon",
        f"episodes={EPISODES}",
        *FAST,
        f"store.root={root}",
        f"hydra.run.dir={root.parent / 'out'}",
    )
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    shannon = _eval_job(root, "shannon").run_id
    assert Store(root).done_episodes(shannon) == set(range(EPISODES))
    proc = _cli(root.parent, "figures", f"store.root={root}", f"out={root.parent / 'an'}")
    line = _one_line_error(proc, "beexp figures: error: ")
    assert f"corrupt store file {bad}: not a readable Parquet file" in line and REPAIR_HINT in line


def test_a_file_of_another_schema_is_named_by_check(store, capsys):
    """Readers take any columns (pandas reads the file, t98 silently null): the check names it."""
    root, runs = store
    bad = _chunk(root, "episodes", runs["alpha_0.2"])
    table = pq.read_table(bad)
    pq.write_table(table.drop(["t98"]), bad)
    status, lines = _check(capsys, root)
    assert status == 1
    assert lines[0] == f"{bad}: schema differs from the episodes table's (missing column t98)"
    steps = table.column("steps").cast("string")  # a column of another type
    pq.write_table(table.set_column(table.schema.get_field_index("steps"), "steps", steps), bad)
    status, lines = _check(capsys, root)
    assert lines[0] == (
        f"{bad}: schema differs from the episodes table's (column steps is string, need int64)"
    )
    assert _check(capsys, root, "--repair")[0] == 0
    assert (root / "quarantine" / "episodes" / bad.name).is_file() and not bad.exists()


def test_load_names_an_unreadable_file(store):
    root, runs = store
    bad = _chunk(root, "decisions", runs["alpha_0.2"])
    bad.write_bytes(bad.read_bytes()[:-20])
    with pytest.raises(CorruptStoreError) as caught:
        load(root, "decisions")
    assert caught.value.path == bad and "truncated or corrupt" in str(caught.value)
    assert len(load(root, "decisions", run_id=runs["alpha_5.0"])) > 0  # the other run's files


def test_orphan_temporaries_are_listed_and_removed_but_not_those_of_a_run_being_written(
    store, capsys
):
    root, runs = store
    first, second = runs["alpha_0.2"], runs["alpha_5.0"]
    orphans = [
        temporary_name(_chunk(root, "decisions", first)),
        temporary_name(root / "checkpoints" / "train-x-0123456789" / "latest.pt"),
    ]
    busy = temporary_name(_chunk(root, "steps", second))
    for path in (*orphans, busy):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"PAR1 half a file")
    with Store(root)._locked(second):  # a live writer of the second run
        busy.write_bytes(b"PAR1 half a file")  # (taking the lock removed its temporaries)
        status, lines = _check(capsys, root)
        assert status == 1
        assert sorted(lines[:-1]) == sorted(
            f"{p}: orphan temporary file (16 bytes) that a killed write left" for p in orphans
        )
        assert "1 run(s) being written now, skipped" in lines[-1]
        status, lines = _check(capsys, root, "--repair")
        assert status == 0
        assert not any(p.exists() for p in orphans) and busy.exists()
        removed = sorted(line for line in lines if line.startswith("removed "))
        assert removed == sorted(f"removed {p}" for p in orphans)
    busy.unlink()
    assert _check(capsys, root)[0] == 0


def test_a_missing_run_row_and_missing_episodes_name_the_runs_to_rerun(store, capsys):
    root, runs = store
    first, second = runs["alpha_0.2"], runs["alpha_5.0"]
    (root / "runs" / f"part-{first}.parquet").unlink()
    row = pd.read_parquet(root / "runs" / f"part-{second}.parquet")
    row["episodes"] = EPISODES + 2  # says complete with 5, the store holds 3
    Store(root).write_run(second, row.iloc[0].to_dict())
    status, lines = _check(capsys, root)
    assert status == 1
    assert lines[:2] == [
        f"{root / 'runs' / f'part-{first}.parquet'}: missing: run {first} has alpha_choices, "
        "decisions, episodes, steps rows but no run row",
        f"{root / 'runs' / f'part-{second}.parquet'}: run {second} is complete with 5 episodes, "
        "the store holds 3: missing episode(s) 3-4",
    ]
    status, lines = _check(capsys, root, "--repair")
    assert status == 0  # nothing to move: both are repaired by re-running
    assert (
        f"re-run {first}: the `beexp eval` command that wrote it (method alpha_0.2, env "
        "default[max_steps=15]; its run row is lost)" in lines
    )
    assert (
        f"re-run {second}: beexp eval method=alpha_5.0 env=default env.max_steps=15 seed=0 "
        f"episodes=5 store.root={root}"
    ) in lines
    assert not (root / "quarantine").exists()


def test_rows_that_join_to_no_episode_are_a_problem(store, capsys):
    root, runs = store
    run_id = runs["alpha_0.2"]
    path = _chunk(root, "steps", run_id)
    steps = pd.read_parquet(path)
    extra = steps[steps["episode"] == 0].assign(episode=7)
    write_atomic(path, store_module.to_arrow("steps", pd.concat([steps, extra])))
    status, lines = _check(capsys, root)
    assert status == 1
    assert lines[0] == f"{path}: rows of episode(s) 7, which its chunk's episodes file lacks"
    steps_short = steps.iloc[1:]  # episode 0 loses its first step row
    write_atomic(path, store_module.to_arrow("steps", steps_short))
    status, lines = _check(capsys, root)
    assert lines[0].startswith(f"{path}: episode 0 has ") and "its episodes row says" in lines[0]
    status, lines = _check(capsys, root, "--repair")
    assert status == 0 and not _chunk(root, "episodes", run_id).exists()
    assert (root / "quarantine" / "steps" / path.name).is_file()


def test_a_stray_file_in_a_table_folder_and_a_lock_folder_that_is_a_file(store, capsys):
    root, _ = store
    stray = root / "episodes" / "notes.txt"
    stray.write_text("pd.read_parquet of the folder would read this")
    shutil.rmtree(root / "locks")
    (root / "locks").write_text("")
    status, lines = _check(capsys, root)
    assert status == 1
    assert f"{root / 'locks'}: not a folder: jobs keep their lock files here" in lines
    assert (
        f"{stray}: not a part file of the table (part-<run_id>-c<chunk>.parquet): readers "
        "of the folder read it too" in lines
    )
    assert _check(capsys, root, "--repair")[0] == 0
    assert (root / "quarantine" / "locks").is_file() and not stray.exists()
    assert _check(capsys, root)[0] == 0


@pytest.mark.parametrize(
    "args, words",
    [
        (["store", "check", "bogus"], "bogus: unknown argument"),
        (["store", "frob"], "invalid choice: 'frob'"),
        (["store"], "the following arguments are required"),
        (["store", "check", "--root", "a", "store.root=b"], "two stores given (a, b)"),
        (["store", "check", "--root", "/nonexistent/store"], "no such folder"),
    ],
)
def test_usage_errors_are_one_line_and_status_2(args, words, capsys):
    assert main(args) == 2
    captured = capsys.readouterr()
    err = captured.err.splitlines()
    assert len(err) == 1 and err[0].startswith("beexp: error: ") and words in err[0], captured


def test_store_is_a_listed_command(capsys):
    assert main(["--help"]) == 0
    assert "  store     check every file of a result store" in capsys.readouterr().out


# ------------------------------------------------------------------------- read-only store
def test_a_read_only_store_root_is_one_line_naming_the_folder(store, monkeypatch, tmp_path):
    """A finished job into a read-only store: its lock file cannot be opened for writing."""
    root, runs = store
    job = _eval_job(root, "alpha_0.2")
    locks = root / "locks"
    if os.geteuid() != 0:  # the real thing; root ignores the permission bits
        for folder in (root, *[p for p in root.rglob("*") if p.is_dir()]):
            folder.chmod(0o555)
        for path in locks.iterdir():
            path.chmod(0o444)
        try:
            proc = _cli(
                tmp_path,
                "eval",
                "method=alpha_0.2",
                f"episodes={EPISODES}",
                *FAST,
                f"store.root={root}",
                f"hydra.run.dir={tmp_path / 'out'}",
            )
        finally:
            for folder in (root, *[p for p in root.rglob("*") if p.is_dir()]):
                folder.chmod(0o755)
        line = _one_line_error(proc)
        assert f"store.root={root}: {locks} is not writable" in line
        return
    real_open = open

    def refused(path, *args, **kwargs):
        if Path(path).parent == locks:
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(store_module, "open", refused, raising=False)
    monkeypatch.setattr(store_module.os, "access", lambda path, mode: Path(path) != locks)
    with pytest.raises(BeexpError) as caught:
        run_eval(job)
    assert str(caught.value) == (
        f"store.root={root}: {locks} is not writable (Permission denied): the store's folders "
        f"must be writable by this user (chmod -R u+w {root}), or use another store.root"
    )


def test_a_new_store_under_a_read_only_folder_names_that_folder(tmp_path, monkeypatch):
    root = tmp_path / "ro" / "runs"
    (tmp_path / "ro").mkdir()
    job = _eval_job(root, "alpha_0.2")
    real_mkdir = Path.mkdir

    def refused(self, *args, **kwargs):
        if self.is_relative_to(tmp_path / "ro") and self != tmp_path / "ro":
            raise PermissionError(13, "Permission denied", str(self))
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", refused)
    with pytest.raises(BeexpError) as caught:
        run_eval(job)
    assert str(caught.value).startswith(f"store.root={root}: {root} is not writable")
    assert not root.exists()


# ------------------------------------------------------------------- partial checkpoint
def test_a_partial_checkpoint_temporary_is_found_and_a_training_resume_removes_it(
    tmp_path, capsys, monkeypatch
):
    pytest.importorskip("torch")
    import beexp.experiment.train as train_module
    from beexp.experiment.train import run_train
    from support.agents import TINY_TRAIN

    root = tmp_path / "runs"
    job = compose_job("train", *TINY_TRAIN, f"store.root={root}")
    real_save = train_module.save_checkpoint
    calls = {"n": 0}

    class Killed(Exception):
        pass

    def killed_inside_the_second_latest(path, payload):
        calls["n"] += 1
        if Path(path).name == "latest.pt" and calls["n"] > 2:
            partial = temporary_name(Path(path))  # what a SIGKILL inside torch.save leaves
            partial.write_bytes((Path(path).parent / "latest.pt").read_bytes()[:200])
            raise Killed
        return real_save(path, payload)

    monkeypatch.setattr(train_module, "save_checkpoint", killed_inside_the_second_latest)
    with pytest.raises(Killed):
        run_train(job)
    monkeypatch.setattr(train_module, "save_checkpoint", real_save)
    folder = job.checkpoint_dir()
    partial = [p for p in folder.iterdir() if p.name.startswith(".latest.pt.")]
    assert len(partial) == 1 and partial[0].name.endswith(".tmp")
    report = check_store(root)
    assert f"{partial[0]}: orphan temporary file (200 bytes) that a killed write left" in [
        p.line() for p in report.problems
    ]
    table = run_train(job)  # the resume
    assert table["episode"].tolist() == [0, 1, 2, 3]
    assert not partial[0].exists()
    assert not [p for p in folder.iterdir() if p.name.endswith(".tmp")]
    assert _check(capsys, root)[0] == 0
