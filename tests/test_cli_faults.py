"""User mistakes and environment faults: each ends in one line on stderr
(``beexp: error: …``), exit status 2, no traceback and nothing half-written.

Commands run in-process through :func:`beexp.cli.main` in ``tmp_path`` (Hydra's ``outputs/``
lands there). A job that fails inside Hydra leaves it with ``SystemExit(2)``, as the console
script would. Faults a root user cannot provoke with ``chmod`` (a read-only folder, a full
disk) are simulated by making the write raise the OSError the OS would.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from beexp.cli import main

TINY = ("env.map_rows=40", "env.map_cols=40", "env.max_steps=15", "progress=false")
FIGURES_FAST = ("formats=[png]", "dpi=30", "bootstrap.resamples=50", "snapshot.enabled=false")


def run(capsys, *argv: str):
    """(exit status, stdout, stderr) of ``beexp <argv>`` in this process."""
    try:
        status = main(list(argv))
    except SystemExit as exc:  # a job's error inside Hydra
        status = exc.code
    out, err = capsys.readouterr()
    return status, out, err


def one_line_error(status, err, *words: str) -> str:
    assert status == 2, (status, err)
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("beexp: error: ") or lines[0].startswith("beexp figures: error: ")
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)


def _refuse_mkdir(monkeypatch, inside: Path, error: OSError) -> None:
    """Make every ``Path.mkdir`` inside ``inside`` (and of it) raise ``error``: a read-only
    folder even for root, or a full disk."""
    real = Path.mkdir
    inside = inside.resolve()

    def mkdir(self, *args, **kwargs):
        if Path(self).resolve().is_relative_to(inside):
            raise type(error)(error.errno, error.strerror, str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", mkdir)


def _user_method(tmp_path: Path, name: str, text: str) -> Path:
    folder = tmp_path / "conf"
    (folder / "method").mkdir(parents=True, exist_ok=True)
    (folder / "method" / f"{name}.yaml").write_text(text)
    return folder


# ------------------------------------------------------------ 1. a method named nan / inf
@pytest.mark.parametrize("name", ["nan", "inf"])
def test_a_method_file_hydra_reads_as_a_number_is_one_line(tmp_path, capsys, name):
    conf = _user_method(tmp_path, name, "scorers: [shannon]\n")
    status, _, err = run(capsys, "eval", "--config-dir", str(conf), f"method={name}",
                         "episodes=1", *TINY, f"store.root={tmp_path / 'runs'}")  # fmt: skip
    line = one_line_error(status, err, f"method={name}", "as a number", f"method=\"'{name}'\"")
    assert line == (
        f"beexp: error: method={name}: Hydra reads {name} as a number, not a config name: "
        f"quote it (method=\"'{name}'\") or rename {name}.yaml"
    )
    assert not (tmp_path / "runs").exists()


def test_a_quoted_method_name_runs(tmp_path, capsys):
    conf = _user_method(tmp_path, "nan", "scorers: [shannon]\n")
    status, _, err = run(capsys, "eval", "--config-dir", str(conf), "method='nan'",
                         "episodes=1", *TINY, f"store.root={tmp_path / 'runs'}")  # fmt: skip
    assert status == 0, err
    assert pd.read_parquet(tmp_path / "runs" / "runs")["method"].tolist() == ["nan"]


# ------------------------------------------------------------------ 2. an empty method YAML
@pytest.mark.parametrize("app", ["eval", "train"])
def test_an_empty_method_file_is_one_line(tmp_path, capsys, app):
    conf = _user_method(tmp_path, "empty", "")
    status, _, err = run(capsys, app, "--config-dir", str(conf), "method=empty",
                         f"store.root={tmp_path / 'runs'}")  # fmt: skip
    line = one_line_error(status, err)
    assert line == (
        "beexp: error: method 'empty': no scorers: method/empty.yaml is empty or does not set "
        "`scorers:` (or give method.scorers=VALUE)"
    )
    assert not (tmp_path / "runs").exists()


# ---------------------------------------------------------- 3. a folder that cannot be written
@pytest.fixture(scope="module")
def small_store(tmp_path_factory):
    root = tmp_path_factory.mktemp("store") / "runs"
    cwd = os.getcwd()
    os.chdir(root.parent)
    try:
        assert main(["eval", "episodes=2", *TINY, f"store.root={root}"]) == 0
    finally:
        os.chdir(cwd)
    return root


@pytest.mark.parametrize(
    "error, words",
    [
        (PermissionError(errno.EACCES, "Permission denied"), "Permission denied (EACCES)"),
        (OSError(errno.ENOSPC, "No space left on device"), "No space left on device (ENOSPC)"),
    ],
)
def test_figures_into_a_folder_it_cannot_write_is_one_line(
    tmp_path, capsys, monkeypatch, small_store, error, words
):
    out = tmp_path / "readonly"
    out.mkdir()
    _refuse_mkdir(monkeypatch, out, error)
    status, _, err = run(capsys, "figures", f"store.root={small_store}", f"out={out}",
                         *FIGURES_FAST)  # fmt: skip
    line = one_line_error(status, err, f"out={out}: cannot write there", words)
    assert line.startswith("beexp figures: error: ")
    assert list(out.iterdir()) == []  # nothing half-written


@pytest.mark.parametrize(
    "error, words",
    [
        (PermissionError(errno.EACCES, "Permission denied"), "Permission denied (EACCES)"),
        (OSError(errno.EROFS, "Read-only file system"), "Read-only file system (EROFS)"),
    ],
)
def test_demo_into_a_folder_it_cannot_write_is_one_line(
    tmp_path, capsys, monkeypatch, error, words
):
    out = tmp_path / "readonly" / "demo"
    _refuse_mkdir(monkeypatch, out.parent, error)
    status, stdout, err = run(capsys, "demo", "--episodes", "1", "--methods", "alpha_5.0",
                              "--out", str(out))  # fmt: skip
    one_line_error(status, err, f"--out={out}: cannot write there", words)
    assert stdout == ""  # refused before any episode ran
    assert not out.exists()


def test_demo_checks_its_folder_with_a_real_write(tmp_path, capsys, monkeypatch):
    """A folder that exists but refuses files (root ignores chmod, so the write is refused)."""
    import tempfile

    out = tmp_path / "demo"
    out.mkdir()

    def refused(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(out / ".beexp-demo-x"))

    monkeypatch.setattr(tempfile, "NamedTemporaryFile", refused)
    status, stdout, err = run(capsys, "demo", "--episodes", "1", "--methods", "alpha_5.0",
                              "--out", str(out))  # fmt: skip
    one_line_error(status, err, f"--out={out}: cannot write there", "Permission denied")
    assert stdout == "" and list(out.iterdir()) == []


# ------------------------------------------------------------------- 4. a full disk in eval
def test_a_full_disk_during_eval_is_one_line_and_keeps_the_stored_episodes(
    tmp_path, capsys, monkeypatch
):
    from beexp.experiment.store import Store

    root = tmp_path / "runs"
    assert run(capsys, "eval", "episodes=1", *TINY, f"store.root={root}")[0] == 0
    before = pd.read_parquet(root / "episodes")

    def full(self, run_id, chunk, tables):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Store, "write_chunk", full)
    status, _, err = run(capsys, "eval", "episodes=2", *TINY, f"store.root={root}")
    line = one_line_error(status, err, f"store.root={root}", "No space left on device (ENOSPC)")
    assert "the same command resumes the job" in line
    pd.testing.assert_frame_equal(pd.read_parquet(root / "episodes"), before)  # no data lost
    assert not list(root.rglob("*.tmp"))  # nothing half-written
    monkeypatch.undo()
    monkeypatch.chdir(tmp_path)
    assert run(capsys, "eval", "episodes=2", *TINY, f"store.root={root}")[0] == 0  # resumes
    assert sorted(pd.read_parquet(root / "episodes")["episode"]) == [0, 1]


def test_an_os_error_naming_its_file_names_it(tmp_path, capsys, monkeypatch):
    from beexp.experiment.store import Store

    root = tmp_path / "runs"
    part = root / "steps" / "part-x.parquet"

    def refused(self, run_id, chunk, tables):
        raise OSError(errno.EIO, "Input/output error", str(part))

    monkeypatch.setattr(Store, "write_chunk", refused)
    status, _, err = run(capsys, "eval", "episodes=1", *TINY, f"store.root={root}")
    one_line_error(status, err, f"store.root={root}: {part}: Input/output error (EIO)")


# ----------------------------------------------------------------------- 5. an unknown launcher
def test_an_unknown_launcher_is_one_line_before_hydra_runs(tmp_path, capsys):
    status, _, err = run(capsys, "eval", "-m", "hydra/launcher=nope", "episodes=1", *TINY,
                         f"store.root={tmp_path / 'runs'}")  # fmt: skip
    line = one_line_error(status, err)
    assert line.startswith("beexp: error: unknown hydra/launcher 'nope': available basic, joblib")
    assert not (tmp_path / "multirun").exists() and not (tmp_path / "runs").exists()


def test_a_known_launcher_passes_the_check(tmp_path, capsys):
    from beexp.cli.hydra_app import _check_group_choices

    _check_group_choices(["hydra/launcher=basic", "hydra/sweeper=basic"], [])
    with pytest.raises(ValueError, match="unknown hydra/sweeper 'x': available basic"):
        _check_group_choices(["hydra/sweeper=x"], [])


# ------------------------------------------------------------- 6. a map the episodes cannot use
def test_a_map_with_nowhere_to_start_writes_nothing(tmp_path, capsys):
    from PIL import Image

    grid = np.zeros((60, 60), np.uint8)  # occupied
    grid[30, 5:55] = 255  # a free corridor one cell wide: nowhere the robot fits
    image = tmp_path / "corridor.png"
    Image.fromarray(grid).save(image)
    root = tmp_path / "runs"
    status, _, err = run(capsys, "eval", "env=ros", f"env.map_path={image}", "episodes=1",
                         "progress=false", f"store.root={root}")  # fmt: skip
    one_line_error(status, err, "nowhere to start")
    assert not root.exists()  # no runs row, no store at all

    root.mkdir()  # an existing store gets no runs row either
    status, _, err = run(capsys, "eval", "env=ros", f"env.map_path={image}", "episodes=1",
                         "progress=false", f"store.root={root}")  # fmt: skip
    one_line_error(status, err, "nowhere to start")
    assert not (root / "runs").exists() or not list((root / "runs").glob("*.parquet"))


def test_a_map_file_whose_budget_is_above_10_7_steps_writes_nothing(tmp_path, capsys):
    root = tmp_path / "runs"
    status, _, err = run(capsys, "eval", "env=ros_floor", "env.max_steps_per_m2=1e7",
                         "episodes=1", "progress=false", f"store.root={root}")  # fmt: skip
    line = one_line_error(status, err, "max_steps_per_m2=10000000.0: a budget of ")
    assert "motion steps on this map (746.7 m² observable), above 10000000 (10^7)" in line
    assert "need max_steps_per_m2 <= 1.339e+04 on it" in line
    assert not root.exists()


# ------------------------------------------------------- 7. no more workers than episodes left
def test_workers_are_capped_by_the_episodes_left(tmp_path, capsys, monkeypatch):
    from beexp.experiment import workers

    asked = []
    real = workers.worker_pool

    def spy(workers):
        asked.append(workers)
        return real(workers)

    monkeypatch.setattr(workers, "worker_pool", spy)
    root = tmp_path / "runs"
    try:
        status, _, err = run(capsys, "eval", "episodes=2", "workers=1000", *TINY,
                             f"store.root={root}")  # fmt: skip
        assert status == 0, err
        assert asked == [2]  # two processes, not a thousand
        status, _, err = run(capsys, "eval", "episodes=1", "workers=4", *TINY,
                             f"store.root={tmp_path / 'one'}")  # fmt: skip
        assert status == 0, err
        assert asked == [2]  # one episode: run in this process, no pool
    finally:
        workers.close_pools()
    assert sorted(pd.read_parquet(root / "episodes")["episode"]) == [0, 1]


# ------------------------------------------ a value left unset, an interpolation to nothing
@pytest.mark.parametrize(
    "override, message",
    [
        ("env.max_steps=???", "beexp: error: env.max_steps=???: give it a value"),
        ("seed=???", "beexp: error: seed=???: give it a value"),
        ("workers=???", "beexp: error: workers=???: give it a value"),
        ("env.layout=${nope}", "beexp: error: env.layout: Interpolation key 'nope' not found"),
        ("progress=${nope}", "beexp: error: progress: Interpolation key 'nope' not found"),
    ],
)
def test_an_unset_or_dangling_value_is_one_line(tmp_path, capsys, override, message):
    status, _, err = run(capsys, "eval", "episodes=1", *TINY, override,
                         f"store.root={tmp_path / 'runs'}")  # fmt: skip
    assert one_line_error(status, err) == message
    assert not (tmp_path / "runs").exists()


def test_every_command_words_an_os_error_with_the_one_helper():
    from beexp.analysis import app
    from beexp.cli import hydra_app
    from beexp.errors import os_error_text
    from beexp.experiment import runner

    full = OSError(errno.ENOSPC, "No space left on device", "runs/x.parquet")
    assert os_error_text(full) == "runs/x.parquet: No space left on device (ENOSPC)"
    assert os_error_text(OSError("odd")) == "odd"
    assert os_error_text(OSError()) == "OSError"
    assert hydra_app.os_error_text is os_error_text  # beexp demo imports it from there
    assert app.os_error_text is os_error_text and runner.os_error_text is os_error_text
