""":func:`beexp.experiment.store_repair.repair_store` on hand-made check reports: what it moves,
removes, leaves and names to re-run, where the quarantined files go, and its one-line error on
a read-only store. ``beexp store check --repair`` end to end on damaged real stores is
``tests/test_store_check.py``."""

from __future__ import annotations

import pytest

from beexp.errors import BeexpError
from beexp.experiment.store_check import MOVE, QUARANTINE, REMOVE, CheckReport, Problem
from beexp.experiment.store_repair import repair_store


def touch(path, text="x"):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_repair_moves_chunks_once_removes_temporaries_and_leaves_the_rest(tmp_path):
    chunk = [touch(tmp_path / "episodes" / "part-a-c00000.parquet"),
             touch(tmp_path / "steps" / "part-a-c00000.parquet")]  # fmt: skip
    temporary = touch(tmp_path / "runs" / ".part-b.parquet.tmp")
    kept = touch(tmp_path / "runs" / "part-c.parquet")
    report = CheckReport(tmp_path, reruns={"eval-a": "beexp eval …a", "eval-c": "beexp eval …c"})
    report.problems = [
        Problem(chunk[0], "unreadable", MOVE, tuple(chunk), "eval-a"),
        Problem(chunk[1], "rows differ", MOVE, tuple(chunk), "eval-a"),  # the same chunk again
        Problem(temporary, "orphan temporary", REMOVE),
        Problem(kept, "runs row says done, no episodes", None, (), "eval-c"),
        Problem(tmp_path / "odd", "cannot be repaired"),
    ]
    done = repair_store(report)
    assert [(s, t) for s, t in done.moved] == [
        (c, tmp_path / QUARANTINE / c.relative_to(tmp_path)) for c in chunk
    ]
    assert all(t.read_text() == "x" and not s.exists() for s, t in done.moved)
    assert done.removed == [temporary] and not temporary.exists()
    assert kept.exists()  # a re-run repairs it: nothing to move
    assert [p.what for p in done.left] == ["cannot be repaired"]
    assert done.reruns == {"eval-a": "beexp eval …a", "eval-c": "beexp eval …c"}
    assert done.summary() == (
        f"{tmp_path}: moved 2 file(s) to {tmp_path / QUARANTINE}/, removed 1 temporary "
        "file(s); re-run 2 run(s) (listed above); 1 problem(s) left that --repair cannot fix"
    )


def test_a_second_repair_of_the_same_name_keeps_the_first_quarantined_file(tmp_path):
    path = tmp_path / "episodes" / "part-a-c00000.parquet"
    targets = []
    for text in ("first", "second", "third"):
        touch(path, text)
        report = CheckReport(tmp_path, problems=[Problem(path, "bad", MOVE, (path,))])
        targets += [t for _, t in repair_store(report).moved]
    quarantine = tmp_path / QUARANTINE / "episodes"
    assert targets == [quarantine / path.name, quarantine / f"{path.name}.1",
                       quarantine / f"{path.name}.2"]  # fmt: skip
    assert [t.read_text() for t in targets] == ["first", "second", "third"]


def test_a_clean_report_repairs_nothing(tmp_path):
    done = repair_store(CheckReport(tmp_path))
    assert (done.moved, done.removed, done.left, done.reruns) == ([], [], [], {})
    assert (
        done.summary() == f"{tmp_path}: moved 0 file(s) to {tmp_path / QUARANTINE}/, "
        "removed 0 temporary file(s)"
    )
    assert not (tmp_path / QUARANTINE).exists()


def test_a_refused_move_is_one_line_naming_what_was_refused(tmp_path, monkeypatch):
    path = touch(tmp_path / "episodes" / "part-a-c00000.parquet")

    def refuse(source, target):
        raise PermissionError(13, "Permission denied", str(source))

    monkeypatch.setattr("beexp.experiment.store_repair.os.replace", refuse)
    with pytest.raises(BeexpError, match="is not writable") as error:
        repair_store(CheckReport(tmp_path, problems=[Problem(path, "bad", MOVE, (path,))]))
    message = str(error.value)
    # the folder is writable here, so the message names the file the OS refused
    assert "\n" not in message and f"{path} is not writable" in message
    assert path.read_text() == "x"  # nothing lost
