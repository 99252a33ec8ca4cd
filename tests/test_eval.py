"""``beexp eval`` end to end: rows in the Parquet store, resuming, crash safety, sweeps, errors.

Most tests run the real command line in a subprocess (``python -m beexp.cli eval ...``) with
``cwd=tmp_path`` (Hydra writes ``outputs/`` there) and ``store.root=<tmp>/runs``. Episodes are
kept tiny (``env.max_steps=15``). Stores that several tests only read are built once per module.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pyarrow.parquet as pq
import pytest

import beexp.experiment.store
import beexp.files
from beexp.errors import BeexpError
from beexp.experiment.runner import episode_seed
from beexp.experiment.store import CHUNK_EPISODES, Store, load
from support.jobs import compose_job

REPO = Path(__file__).resolve().parents[1]
FAST = ("env.max_steps=15", "progress=false")
EVAL_TABLES = ("runs", "episodes", "decisions", "steps")  # the tables `beexp eval` writes
EPISODE_COLUMNS = (
    "run_id", "method", "episode", "seed", "return", "steps", "n_decisions", "path_m",
    "ent_per_step", "return_per_decision", "final_coverage", "t50", "t90", "t95", "t98",
    "outcome", "wall_s",
)  # fmt: skip


# ----------------------------------------------------------------------------- helpers
def _env() -> dict:
    env = dict(os.environ)
    env.pop("HYDRA_FULL_ERROR", None)  # would turn one-line errors into tracebacks
    return env


def eval_cmd(root: Path, *args: str) -> list[str]:
    """The command line; ``args`` first (flags such as -m must precede the overrides)."""
    return [sys.executable, "-m", "beexp.cli", "eval", *args, *FAST, f"store.root={root}"]


def beexp_eval(cwd: Path, root: Path, *args: str, timeout: float = 120):
    """Run ``beexp eval`` to completion and check that it succeeded."""
    cwd.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(
        eval_cmd(root, *args),
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=_env(),
        check=False,
    )
    assert proc.returncode == 0, f"beexp eval {args} failed:\n{proc.stdout}\n{proc.stderr}"
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def table(root: Path, name: str) -> pd.DataFrame:
    return pd.read_parquet(root / name)


def episodes_sorted(root: Path) -> pd.DataFrame:
    frame = table(root, "episodes")
    return frame.sort_values(["method", "episode"]).reset_index(drop=True)


def without_wall(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=["wall_s"])


def sorted_by(frame: pd.DataFrame, *keys: str) -> pd.DataFrame:
    return frame.sort_values(list(keys)).reset_index(drop=True)


def part_files(root: Path) -> dict[str, tuple[bytes, int]]:
    """Bytes and mtime of every file of the per-episode tables (hidden ones included)."""
    out = {}
    for name in ("episodes", "decisions", "steps"):
        for path in sorted((root / name).iterdir()):
            out[str(path.relative_to(root))] = (path.read_bytes(), path.stat().st_mtime_ns)
    return out


def assert_consistent(root: Path, n_episodes: int, method: str | None = None) -> pd.DataFrame:
    """Exactly episodes 0..n-1 once each; decisions/steps without duplicates, matching counts."""
    episodes = load(root, "episodes", method=method)
    decisions = load(root, "decisions", method=method)
    steps = load(root, "steps", method=method)
    assert sorted(episodes["episode"]) == list(range(n_episodes))
    assert not decisions.duplicated(["run_id", "episode", "decision"]).any()
    assert not steps.duplicated(["run_id", "episode", "step"]).any()
    assert len(decisions) == episodes["n_decisions"].sum()
    assert len(steps) == episodes["steps"].sum()
    per_episode = episodes.set_index("episode")
    assert (decisions.groupby("episode").size() == per_episode["n_decisions"]).all()
    assert (steps.groupby("episode").size() == per_episode["steps"]).all()
    assert set(decisions["episode"]) <= set(episodes["episode"])
    return episodes


# ------------------------------------------------------------------ shared (read-only) stores
@pytest.fixture(scope="module")
def three(tmp_path_factory):
    """``beexp eval episodes=3`` into a fresh store (workers=1, default method)."""
    cwd = tmp_path_factory.mktemp("three")
    root = cwd / "runs"
    proc = beexp_eval(cwd, root, "episodes=3")
    return SimpleNamespace(root=root, cwd=cwd, proc=proc)


def _multirun(tmp_path_factory, name: str, *extra: str):
    cwd = tmp_path_factory.mktemp(name)
    root = cwd / "runs"
    proc = beexp_eval(cwd, root, "-m", "method=alpha_0.2,random_frontier", "episodes=4", *extra)
    return SimpleNamespace(root=root, cwd=cwd, proc=proc)


@pytest.fixture(scope="module")
def two_methods(tmp_path_factory):
    return _multirun(tmp_path_factory, "multirun")


@pytest.fixture(scope="module")
def two_methods_joblib(tmp_path_factory):
    return _multirun(tmp_path_factory, "multirun_joblib", "hydra/launcher=joblib")


# ------------------------------------------------------------------------ 1. what is written
def test_eval_writes_episode_decision_step_and_run_rows(three):
    episodes = table(three.root, "episodes")
    decisions = table(three.root, "decisions")
    steps = table(three.root, "steps")
    runs = table(three.root, "runs")

    assert set(EPISODE_COLUMNS) <= set(episodes.columns)
    assert len(episodes) == 3
    assert sorted(episodes["episode"]) == [0, 1, 2]
    assert set(episodes["method"]) == {"alpha_0.2"}
    assert episodes["run_id"].nunique() == 1
    run_id = episodes["run_id"].iloc[0]
    assert run_id.startswith("eval-alpha_0.2-")
    assert list(episodes.sort_values("episode")["seed"]) == [episode_seed(0, i) for i in range(3)]
    assert (episodes["steps"] <= 15).all() and (episodes["steps"] > 0).all()
    assert (episodes["n_decisions"] > 0).all()
    assert episodes["final_coverage"].between(0, 1).all()
    assert (episodes["wall_s"] > 0).all()

    assert len(decisions) == episodes["n_decisions"].sum()
    assert len(steps) == episodes["steps"].sum()
    assert set(decisions["run_id"]) == {run_id} and set(steps["run_id"]) == {run_id}
    assert set(decisions["method"]) == {"alpha_0.2"} and set(steps["method"]) == {"alpha_0.2"}
    assert_consistent(three.root, 3)

    assert len(runs) == 1
    run = runs.iloc[0]
    assert run["run_id"] == run_id
    assert run["status"] == "complete"
    assert run["kind"] == "eval"
    assert run["method"] == "alpha_0.2"
    assert run["episodes"] == 3
    assert "p_free" in run["config"] and "max_steps: 15" in run["config"]
    assert "behavioral:0.2" in run["config"]
    versions = json.loads(run["versions"])
    assert versions["beexp"] and versions["numpy"] and versions["python"]

    assert "alpha_0.2" in three.proc.stdout
    assert f"{run_id}: 3 episodes" in three.proc.stdout
    assert "Traceback" not in three.proc.stderr


# ------------------------------------------------------------------------------- 2. resuming
def test_rerun_of_the_same_command_adds_nothing(tmp_path):
    root = tmp_path / "runs"
    beexp_eval(tmp_path, root, "episodes=3")
    before = part_files(root)
    counts = {name: len(table(root, name)) for name in EVAL_TABLES}
    time.sleep(0.05)  # a rewrite would show as a newer mtime_ns
    proc = beexp_eval(tmp_path, root, "episodes=3")
    assert part_files(root) == before
    assert {name: len(table(root, name)) for name in EVAL_TABLES} == counts
    runs = table(root, "runs")
    assert len(runs) == 1 and runs["status"].iloc[0] == "complete"
    assert ": 3 episodes" in proc.stdout


def test_rerun_with_more_episodes_adds_exactly_the_missing_ones(tmp_path):
    root = tmp_path / "runs"
    beexp_eval(tmp_path, root, "episodes=3")
    first = without_wall(episodes_sorted(root))
    first_decisions = sorted_by(table(root, "decisions"), "episode", "decision")

    proc = beexp_eval(tmp_path, root, "episodes=30")
    episodes = assert_consistent(root, 30)
    assert len(episodes) == 30 and episodes["episode"].is_unique
    assert episodes["run_id"].nunique() == 1
    again = without_wall(episodes_sorted(root)).iloc[:3]
    pd.testing.assert_frame_equal(again, first)
    decisions = sorted_by(table(root, "decisions"), "episode", "decision")
    pd.testing.assert_frame_equal(
        decisions[decisions["episode"] < 3].reset_index(drop=True), first_decisions
    )
    runs = table(root, "runs")
    assert len(runs) == 1
    assert runs["status"].iloc[0] == "complete" and runs["episodes"].iloc[0] == 30
    assert ": 30 episodes" in proc.stdout


# -------------------------------------------------------------------- 4. crash safety (kill)
def test_sigkill_mid_run_leaves_a_readable_store_and_the_rerun_completes_it(tmp_path):
    root = tmp_path / "runs"
    args = ("episodes=60",)  # chunks of 25: 25 + 25 + 10
    assert CHUNK_EPISODES == 25
    with open(tmp_path / "killed.out", "w") as out, open(tmp_path / "killed.err", "w") as err:
        command = eval_cmd(root, *args)
        if any(a.startswith("store.root=") for a in args):  # the case's own (bad) root
            command = [c for c in command if c != f"store.root={root}"]
        proc = subprocess.Popen(command, cwd=tmp_path, stdout=out, stderr=err, env=_env())
        try:
            deadline = time.monotonic() + 90
            while not list((root / "episodes").glob("part-*-c00000.parquet")):
                assert proc.poll() is None, "the job ended before its first chunk was seen"
                assert time.monotonic() < deadline, "no chunk written within 90 s"
                time.sleep(0.002)
            os.kill(proc.pid, signal.SIGKILL)
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL

    # Every visible file is a complete Parquet file, and every table loads.
    for path in root.rglob("*.parquet"):
        if not path.name.startswith("."):
            pq.read_table(path)
    killed = {name: table(root, name) for name in EVAL_TABLES if (root / name).is_dir()}
    assert killed["runs"]["status"].tolist() == ["running"]
    n_killed = len(killed["episodes"])
    assert CHUNK_EPISODES <= n_killed < 60, "the kill must land mid-run"
    assert n_killed % CHUNK_EPISODES == 0  # only whole chunks are marked done
    assert sorted(killed["episodes"]["episode"]) == list(range(n_killed))

    beexp_eval(tmp_path, root, *args)
    episodes = assert_consistent(root, 60)
    assert len(episodes) == 60 and episodes["episode"].is_unique
    runs = table(root, "runs")
    assert len(runs) == 1 and runs["status"].iloc[0] == "complete"


def _compose_job(root: Path, *overrides: str):
    return compose_job("eval", *overrides, *FAST, f"store.root={root}")


class _Killed(BaseException):
    pass


@pytest.mark.parametrize("dies_at", ["decisions", "steps", "episodes"])
def test_crash_while_writing_a_chunk_is_repaired_by_the_rerun(
    dies_at, tmp_path, monkeypatch, three
):
    """Die (in-process) just before chunk 1's ``dies_at`` file is written; then re-run."""
    from beexp.experiment.runner import run_eval

    root = tmp_path / "runs"
    job = _compose_job(root, "episodes=30")
    assert job.run_id == table(three.root, "runs")["run_id"].iloc[0]  # same job as the CLI's
    real_write = beexp.experiment.store.write_atomic

    def dying_write(path, frame):
        if path.parent.name == dies_at and path.name.endswith("-c00001.parquet"):
            raise _Killed
        real_write(path, frame)

    monkeypatch.setattr(beexp.experiment.store, "write_atomic", dying_write)
    with pytest.raises(_Killed):
        run_eval(job)
    monkeypatch.setattr(beexp.experiment.store, "write_atomic", real_write)
    # Chunk 1 is not marked done until all of its files are there.
    assert sorted(table(root, "episodes")["episode"]) == list(range(CHUNK_EPISODES))
    assert table(root, "runs")["status"].tolist() == ["failed: _Killed: "]  # not "running"

    result = run_eval(job)
    assert list(result["episode"]) == list(range(30))
    assert_consistent(root, 30)
    assert table(root, "runs")["status"].tolist() == ["complete"]


def test_a_write_that_dies_midway_leaves_no_file(tmp_path, monkeypatch):
    real = beexp.files.pq.write_table

    def half_write(table_, where, *args, **kwargs):
        Path(where).write_bytes(b"PAR1 half")
        raise _Killed

    target = tmp_path / "episodes" / "part-x-c00000.parquet"
    monkeypatch.setattr(beexp.files.pq, "write_table", half_write)
    with pytest.raises(_Killed):
        beexp.files.write_atomic(target, pd.DataFrame({"episode": [0]}))
    assert list((tmp_path / "episodes").iterdir()) == []
    monkeypatch.setattr(beexp.files.pq, "write_table", real)
    beexp.files.write_atomic(target, pd.DataFrame({"episode": [0]}))
    assert pd.read_parquet(target)["episode"].tolist() == [0]


def test_temporaries_left_by_a_kill_match_no_glob_and_the_next_job_removes_them(tmp_path):
    """A SIGKILL inside a write leaves ``.part-….parquet.<random>.tmp`` (the ``finally`` that
    deletes it never runs). No ``*.parquet`` glob matches it, and the next job of the run
    deletes it; every file a reader can glob then reads with pyarrow."""
    import pyarrow.parquet as pq

    from beexp.experiment.runner import run_eval
    from beexp.files import temporary_name

    root = tmp_path / "runs"
    job = _compose_job(root, "episodes=3")
    left = []
    for name in ("episodes", "decisions", "runs"):
        stray = temporary_name(root / name / f"part-{job.run_id}-c00000.parquet")
        stray.parent.mkdir(parents=True, exist_ok=True)
        stray.write_bytes(b"PAR1 half a file")
        left.append(stray)
        assert stray.name.startswith(".") and not stray.match("*.parquet")
    run_eval(job)
    assert not any(p.exists() for p in left)
    for folder in root.iterdir():
        if folder.name == "locks" or not folder.is_dir():
            continue
        files = sorted(folder.iterdir())
        assert files and all(not p.name.startswith(".") for p in files), folder
        for path in folder.glob("*.parquet"):
            pq.read_table(path)
    # DuckDB's and polars' globs fail on any non-Parquet file a ``*.parquet`` pattern matches
    import duckdb
    import polars

    for name in ("episodes", "decisions", "steps", "runs"):
        glob = str(root / name / "*.parquet")
        rows = (
            duckdb.connect().execute(f"select count(*) from read_parquet('{glob}')").fetchone()[0]
        )
        assert rows == len(polars.read_parquet(glob)) == len(load(root, name)) > 0


@pytest.mark.parametrize("start", ["together", "staggered"])
def test_two_processes_of_the_same_job_write_every_episode_once(tmp_path, start):
    """Two identical commands: started together, or the second once the first holds the
    run's lock. One runs the job, the other exits 2 with one line naming the run's holder (or,
    had it come after the first was done, finds the job complete and exits 0). Either way the
    store holds every episode exactly once with its decisions and steps, and a re-run finds it
    complete."""
    root = tmp_path / "runs"
    cmd = [
        sys.executable,
        "-m",
        "beexp.cli",
        "eval",
        "method=alpha_0.2",
        "episodes=100",
        "progress=false",
        f"store.root={root}",
    ]  # fmt: skip  (~7 s: outlasts a start-up)

    def launch():
        return subprocess.Popen(cmd, cwd=tmp_path, env=_env(), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)  # fmt: skip

    first = launch()
    if start == "staggered":
        lock_dir = root / "locks"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (lock_dir.is_dir() and any(lock_dir.iterdir())):
            time.sleep(0.01)
    second = launch()
    results = {p.pid: (p, *p.communicate(timeout=300)) for p in (first, second)}
    codes = sorted(p.returncode for p, _, _ in results.values())
    assert codes in ([0, 2], [0, 0]), [err for _, _, err in results.values()]
    if start == "staggered":
        assert first.returncode == 0 and second.returncode == 2
    for proc, _, err in results.values():
        if proc.returncode == 2:
            line = err.strip()
            assert "\n" not in line and "is being written by another process (pid" in line
            holder = next(p for p in results if p != proc.pid)
            assert f"pid {holder}" in line
    episodes = table(root, "episodes")
    assert sorted(episodes["episode"]) == list(range(100))  # exactly once each
    assert_consistent(root, 100)
    again = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True,
                           timeout=120)  # fmt: skip
    assert again.returncode == 0 and "100 episodes" in again.stdout


# ------------------------------------------------------------------------------ 5. sweeps
@pytest.mark.parametrize("store", ["two_methods", "two_methods_joblib"])
def test_multirun_over_two_methods_pairs_the_episodes(store, request):
    s = request.getfixturevalue(store)
    episodes = table(s.root, "episodes")
    assert sorted(set(episodes["method"])) == ["alpha_0.2", "random_frontier"]
    assert episodes.groupby("method").size().to_dict() == {"alpha_0.2": 4, "random_frontier": 4}
    for method in ("alpha_0.2", "random_frontier"):
        assert_consistent(s.root, 4, method=method)
    key = ["episode", "start_row", "start_col", "seed"]
    a = sorted_by(episodes[episodes["method"] == "alpha_0.2"][key], "episode")
    b = sorted_by(episodes[episodes["method"] == "random_frontier"][key], "episode")
    pd.testing.assert_frame_equal(a, b)
    assert list(a["seed"]) == [episode_seed(0, i) for i in range(4)]
    assert episodes.groupby("method")["return"].sum().nunique() == 2  # the methods did differ
    runs = table(s.root, "runs")
    assert sorted(runs["method"]) == ["alpha_0.2", "random_frontier"]
    assert set(runs["status"]) == {"complete"}
    assert "alpha_0.2" in s.proc.stdout and "random_frontier" in s.proc.stdout


# ---------------------------------------------------------------------- 6, 10. determinism
def test_workers_do_not_change_the_numbers(three, tmp_path):
    root = tmp_path / "runs"
    beexp_eval(tmp_path, root, "episodes=3", "workers=2")
    pd.testing.assert_frame_equal(
        without_wall(episodes_sorted(root)), without_wall(episodes_sorted(three.root))
    )
    for name, keys in (("decisions", ("episode", "decision")), ("steps", ("episode", "step"))):
        pd.testing.assert_frame_equal(
            sorted_by(table(root, name), *keys), sorted_by(table(three.root, name), *keys)
        )


def test_same_config_gives_the_same_numbers(three, tmp_path):
    root = tmp_path / "runs"
    beexp_eval(tmp_path, root, "episodes=3")
    pd.testing.assert_frame_equal(
        without_wall(episodes_sorted(root)), without_wall(episodes_sorted(three.root))
    )
    for name, keys in (("decisions", ("episode", "decision")), ("steps", ("episode", "step"))):
        pd.testing.assert_frame_equal(
            sorted_by(table(root, name), *keys), sorted_by(table(three.root, name), *keys)
        )
    assert table(root, "runs")["run_id"].tolist() == table(three.root, "runs")["run_id"].tolist()


# --------------------------------------------------------------------------- 7. bad input
BAD_METHOD_DIR = {"method/bad.yaml": "scorers: [behavioral:0.0]\npolicy: constant\n"}
BAD_INPUTS = {
    # id: (args, config files, words the one line must contain)
    "unknown_method": (["method=nope"], {}, ["'nope'", "alpha_0.2", "random_frontier"]),
    "unknown_env": (["env=nope"], {}, ["'nope'", "default", "office_random", "ros"]),
    "unknown_ablation": (["ablation=nope"], {}, ["'nope'", "dueling_per_coverage"]),
    "negative_episodes": (["episodes=-1"], {}, ["episodes=-1"]),
    "zero_workers": (["workers=0"], {}, ["workers=0"]),
    "bad_p_free": (["env.p_free=0.9"], {}, ["p_free", "0.9"]),
    "unknown_env_key": (["env.bogus=1"], {}, ["bogus"]),
    "non_int_episodes": (["episodes=abc"], {}, ["abc"]),
    "user_method_alpha_0": (
        ["--config-dir", "{cd}", "method=bad"],
        BAD_METHOD_DIR,
        ["alpha", "0.0"],
    ),
    "missing_map_file": (["env=ros", "env.map_path={tmp}/missing.yaml"], {}, ["missing.yaml"]),
    "ros_without_map_path": (["env=ros"], {}, ["map_path"]),
    "multirun_second_unknown": (
        ["-m", "method=alpha_0.2,nope"],
        {},
        ["'nope'", "alpha_0.2", "random_frontier"],
    ),
    "negative_seed": (["seed=-1"], {}, ["seed=-1", "[0, 2^63)"]),
    "seed_above_2_63": (["seed=99999999999999999999"], {}, ["seed=99999999999999999999"]),
    "infinite_env_float": (["env.sensor_range_m=inf"], {}, ["sensor_range_m=inf", "finite"]),
    "user_method_alpha_inf": (
        ["--config-dir", "{cd}", "method=bad"],
        {"method/bad.yaml": "scorers: [behavioral:inf]\npolicy: constant\n"},
        ["behavioral:inf", "finite"],
    ),
    "user_method_python_tag": (
        ["--config-dir", "{cd}", "method=evil"],
        {"method/evil.yaml": 'scorers: !!python/object/apply:os.system ["echo hi"]\n'},
        ["not plain YAML", "python/object/apply:os.system", "evil.yaml, line 1"],
    ),
    "store_root_is_a_file": (["store.root={tmp}/afile"], {"@afile": "not a folder"}, ["afile"]),
    "checkpoint_missing": (["method=model", "checkpoint={tmp}/nope.pt"], {}, ["does not exist"]),
    "checkpoint_is_a_folder": (["method=model", "checkpoint={tmp}"], {}, ["is a folder"]),
}


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory):
    """Start every bad command at once (each ~2 s of start-up), in its own folder."""
    started = {}
    for name, (args, files, _) in BAD_INPUTS.items():
        tmp = tmp_path_factory.mktemp(f"bad_{name}")
        cd = tmp / "conf_dir"
        for rel, text in files.items():
            path = tmp / rel[1:] if rel.startswith("@") else cd / rel  # @name: in the tmp folder
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
        args = [a.format(cd=cd, tmp=tmp) for a in args]
        root = tmp / "runs"
        if not any(a.startswith("episodes=") for a in args):
            args.append("episodes=2")
        command = eval_cmd(root, *args)
        if any(a.startswith("store.root=") for a in args):  # the case's own (bad) root
            command = [c for c in command if c != f"store.root={root}"]
        proc = subprocess.Popen(
            command,
            cwd=tmp,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=_env(),
        )
        started[name] = (proc, tmp, root)
    yield started
    for proc, _, _ in started.values():
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("name", list(BAD_INPUTS))
def test_bad_input_fails_with_one_line_before_anything_runs(name, bad_runs):
    proc, tmp, root = bad_runs[name]
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode != 0, stdout
    assert "Traceback" not in stderr, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, f"stderr is not one line:\n{stderr}"
    line = lines[0]
    assert line.startswith("beexp: error: "), line
    for word in BAD_INPUTS[name][2]:
        assert word in line, f"{word!r} not in {line!r}"
    assert stdout == ""
    assert not root.exists(), f"the store was written: {sorted(map(str, root.rglob('*')))}"
    assert not (tmp / "outputs").exists(), "a Hydra job was started"


# ----------------------------------------------------------------- 8. a user-defined method
def test_user_method_from_config_dir(tmp_path):
    (tmp_path / "conf" / "method").mkdir(parents=True)
    (tmp_path / "conf" / "method" / "greedy5.yaml").write_text(
        "scorers: [behavioral:5.0]\npolicy: constant\n"
    )
    root = tmp_path / "runs"
    config_dir = str(tmp_path / "conf")
    proc = beexp_eval(
        tmp_path, root, "--config-dir", config_dir, "-m", "method=greedy5,alpha_5.0", "episodes=3"
    )
    episodes = table(root, "episodes")
    greedy = sorted_by(episodes[episodes["method"] == "greedy5"], "episode")
    builtin = sorted_by(episodes[episodes["method"] == "alpha_5.0"], "episode")
    assert len(greedy) == 3 and greedy["run_id"].str.startswith("eval-greedy5-").all()
    scorers = table(root, "decisions").query("method == 'greedy5'")["scorer"]
    assert set(scorers) == {"behavioral:5.0"}
    assert_consistent(root, 3, method="greedy5")
    # Same scorers and policy as the built-in alpha_5.0: same numbers under another name.
    numbers = [c for c in episodes.columns if c not in ("run_id", "method", "wall_s")]
    pd.testing.assert_frame_equal(greedy[numbers], builtin[numbers])
    assert "greedy5" in proc.stdout
    runs = table(root, "runs")
    assert "behavioral:5.0" in runs.set_index("method").loc["greedy5", "config"]


# --------------------------------------------------------------------------- 9. read API
def test_load_filters_by_method_and_run_id(two_methods):
    root = two_methods.root
    alpha = load(root, "episodes", method="alpha_0.2")
    assert len(alpha) == 4 and set(alpha["method"]) == {"alpha_0.2"}
    both = load(root, "episodes", method=["alpha_0.2", "random_frontier"])
    assert len(both) == 8
    assert len(load(root, "episodes")) == 8

    run_id = alpha["run_id"].iloc[0]
    decisions = load(root, "decisions", run_id=run_id)
    assert set(decisions["run_id"]) == {run_id}
    assert len(decisions) == alpha["n_decisions"].sum()
    assert len(decisions) < len(load(root, "decisions"))
    store = beexp.experiment.store.Store(root)
    pd.testing.assert_frame_equal(
        sorted_by(store.load("steps", method="random_frontier", run_id=None), "episode", "step"),
        sorted_by(load(root, "steps", method="random_frontier"), "episode", "step"),
    )
    assert load(root, "episodes", method="nope").empty


def test_load_of_a_missing_table_or_store_is_a_one_line_error(tmp_path, three):
    for root, name in ((tmp_path / "nowhere", "episodes"), (three.root, "decisions_x")):
        with pytest.raises(BeexpError) as info:
            load(root, name)
        message = str(info.value)
        assert "\n" not in message and name in message
    (tmp_path / "empty" / "episodes").mkdir(parents=True)
    with pytest.raises(BeexpError, match="episodes"):
        load(tmp_path / "empty", "episodes")


def test_readers_skip_hidden_temporary_files(three, tmp_path):
    root = tmp_path / "runs"
    shutil.copytree(three.root, root)
    (root / "episodes" / ".tmp-0123-part-x.parquet").write_bytes(b"PAR1 half a file")
    assert len(load(root, "episodes")) == 3
    assert len(pd.read_parquet(root / "episodes")) == 3


# ------------------------------------------------------------ 11. a wheel in a fresh venv
def _copy_source(dest: Path) -> Path:
    """The files a wheel is built from (so the build leaves nothing in the checkout)."""
    dest.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, dest / name)
    shutil.copytree(
        REPO / "src",
        dest / "src",
        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc", "*.nbi", "*.nbc"),
    )
    return dest


def _run(cmd, timeout, **kwargs):
    env = _env()
    for name in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME"):
        env.pop(name, None)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, **kwargs)
    assert proc.returncode == 0, f"{cmd} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.mark.slow
def test_wheel_installs_into_a_fresh_venv_and_runs(tmp_path):
    source = _copy_source(tmp_path / "source")
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", str(wheels), str(source)], 300)
    (wheel,) = wheels.glob("beexp-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "beexp/conf/eval.yaml" in names
    assert "beexp/conf/method/alpha_0.2.yaml" in names
    shipped = {
        "beexp/conf/" + str(p.relative_to(REPO / "src/beexp/conf"))
        for p in (REPO / "src/beexp/conf").rglob("*.yaml")
    }
    assert shipped <= names, f"missing from the wheel: {sorted(shipped - names)}"

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], 120)
    python = venv / "bin" / "python"
    report = tmp_path / "report.json"
    _run([python, "-m", "pip", "install", "--dry-run", "--quiet", "--report", report, wheel], 600)
    wanted = sorted(
        i["metadata"]["name"].lower() for i in json.loads(report.read_text())["install"]
    )
    heavy = [n for n in wanted if n == "torch" or n.startswith("nvidia-")]
    if heavy:
        pytest.fail(f"installing the beexp wheel would pull in {heavy}: it must not need torch")
    _run([python, "-m", "pip", "install", "--quiet", wheel], 900)
    probe = "import beexp, importlib.util as u; print(beexp.__file__); print(u.find_spec('torch'))"
    where = _run([python, "-c", probe], 60).stdout.split()
    assert where[0].startswith(str(venv)) and where[1] == "None"

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    root = tmp_path / "runs"
    proc = _run(
        [venv / "bin" / "beexp", "eval", "episodes=2", *FAST, f"store.root={root}"],
        600,
        cwd=elsewhere,
    )
    assert "alpha_0.2" in proc.stdout
    episodes = pd.read_parquet(root / "episodes")
    assert sorted(episodes["episode"]) == [0, 1]
    versions = json.loads(pd.read_parquet(root / "runs")["versions"].iloc[0])
    assert versions["beexp"] == "0.2.0" and versions["torch"] is None


def test_model_eval_on_a_fresh_store_uses_the_shipped_checkpoint(tmp_path):
    """No training run in the store: method=model runs on models/ and says which file."""
    from beexp.agents.shipped import manifest, models_dir

    entry = manifest()["model"]  # the shipped policy (docs/results.md)
    proc = beexp_eval(tmp_path, tmp_path / "runs", "method=model", "episodes=2")
    path = models_dir() / entry["file"]
    assert f"checkpoint {path} (shipped model 'model' (SHA-256 verified))" in proc.stdout
    runs = Store(tmp_path / "runs").load("runs")
    assert runs["checkpoint"].tolist() == [str(path)]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--seed", "-1"], ["--seed=-1", "[0, 2^63)"]),
        (["--out", "{tmp}/afile"], ["--out=", "afile"]),
    ],
)
def test_demo_bad_input_is_one_line(tmp_path, args, words):
    (tmp_path / "afile").write_text("in the way")
    args = [a.format(tmp=tmp_path) for a in args]
    command = [sys.executable, "-m", "beexp.cli", "demo", "--episodes", "1", *args]
    proc = subprocess.run(
        command, cwd=tmp_path, capture_output=True, text=True, env=_env(), timeout=120
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and all(w in line for w in words), line


def test_train_without_torch_names_what_to_install(tmp_path):
    """A fake ``torch`` that cannot be imported stands for a plain wheel install."""
    fake = tmp_path / "no_torch" / "torch"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text(
        'raise ModuleNotFoundError("No module named \'torch\'", name="torch")\n'
    )
    env = {**_env(), "PYTHONPATH": str(fake.parent)}
    for command in (["train", "method=model"], ["eval", "method=model", "episodes=1"]):
        proc = subprocess.run([sys.executable, "-m", "beexp.cli", *command,
                               f"store.root={tmp_path / 'runs'}"], cwd=tmp_path,
                              capture_output=True, text=True, env=env, timeout=120)  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        line = proc.stderr.strip()
        assert "\n" not in line and "needs torch" in line and "beexp[train]" in line, line
    assert not (tmp_path / "runs").exists()


def test_a_rerun_with_fewer_episodes_keeps_runs_episodes_at_the_rows_stored(tmp_path):
    from beexp.experiment.runner import run_eval

    root = tmp_path / "runs"
    run_eval(_compose_job(root, "episodes=3"))
    fewer = run_eval(_compose_job(root, "episodes=2"))
    assert list(fewer["episode"]) == [0, 1]  # the job's view: its own episodes
    assert table(root, "runs")["episodes"].tolist() == [3]  # never below the rows present
    assert len(table(root, "episodes")) == 3


def test_a_window_model_runs_on_a_300_cell_map_server_map_within_its_budget(tmp_path):
    """``beexp eval method=model env=ros env.map_path=<300 × 300 map>`` runs (a
    checkpoint of the window design reads any map size) and finishes within the budget the
    map's area gives; the whole-map thesis model is refused there in one line."""
    from support.agents import window_checkpoint

    window_checkpoint(tmp_path / "w.pt")
    floor = ("env=ros", "env.map_path=pkg://beexp/data/maps/generated_floor.yaml")
    root = tmp_path / "runs"
    args = (*floor, "env.max_steps_per_m2=5.4", "episodes=1", "method=model")
    beexp_eval(tmp_path, root, *args, "env.observation=window", f"checkpoint={tmp_path / 'w.pt'}",
               timeout=300)  # fmt: skip
    episode = load(root, "episodes").iloc[0]
    assert episode["outcome"] == "success" and episode["final_coverage"] >= 0.95
    assert 500 < episode["steps"] < 4033  # beyond max_steps, within 5.4 steps per m² (747 m²)
    proc = subprocess.run(eval_cmd(root, *args), cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env=_env())  # fmt: skip
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert "model.pt' has another architecture: shape=[100, 100] (need [302, 302])" in line
    assert "one of window any" in line
