"""``beexp store merge``: the runs of other result stores copied into one (docs/eval.md,
"Merging stores"), so that work done in several stores (two machines, node-local stores of a
cluster job, a study split over sessions) resumes and is read as one.

A run id names one job's configuration under one simulation version, and an evaluation's
episode ``i`` is a function of the job and ``i`` (docs/eval.md, "Paired episodes and seeds"),
so the same run in two stores holds the same episodes. A merge therefore takes, run by run:

- an **evaluation run**: every finished chunk (its four files, the ``episodes`` file last, as a
  job writes them) that the target lacks. A chunk both hold must hold the same episode rows
  (all but :data:`VARYING_COLUMNS`); if one differs, the merge stops before it writes a file
  and names the chunk. The target's run row is kept; a run new to the target gets the row of
  the first store that has it, written after its chunks. A later ``beexp eval`` of the same
  job in the target plays only the episodes still missing;
- a **training run** (a ``training`` table or checkpoints) only when the target has none of it:
  a training run's files are one sequence of checkpoints, so one in both stores is left as
  the target has it (and said);
- nothing of a run whose lock a live process holds, in a source or in the target (it is being
  written: said, and merged by a later merge).

Sources are read only. Every file is written under a temporary name and renamed
(:func:`beexp.atomic.write_with`), under the target run's lock, so a reader never sees half a
file and a merge stopped at any point leaves a store that ``beexp store check`` accepts or
repairs, and that a second merge completes.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from beexp.atomic import write_with
from beexp.errors import BeexpError
from beexp.experiment.store import (
    CHECKPOINTS_DIR,
    CHUNK_TABLES,
    FORMAT_FILE,
    TEMPORARY,
    Store,
    check_store_root,
    chunk_name,
    part_run,
)

VARYING_COLUMNS = ("wall_s", "checkpoint")  # may differ between two plays of the same run
RUN_ROW = "runs"


@dataclass
class MergeReport:
    """What a merge copied into ``target`` and what it left, with why."""

    target: Path
    runs_added: list[str] = field(default_factory=list)  # new to the target
    chunks_added: int = 0  # copied: new to the target, or more episodes than its own
    chunks_kept: int = 0  # in the target already, with the same episodes
    training_added: list[str] = field(default_factory=list)
    left: list[str] = field(default_factory=list)  # one line each: a run not merged, and why

    def summary(self) -> str:
        return (
            f"{self.target}: {self.chunks_added} chunk(s) copied ({len(self.runs_added)} new "
            f"run(s)), {len(self.training_added)} training run(s) copied, {self.chunks_kept} "
            f"chunk(s) already there; {len(self.left)} run(s) left (listed above)"
        )


@dataclass
class _Plan:
    """A merge's copies, (source file, target file), and their write order by run: its chunks
    (each chunk's files in :data:`CHUNK_TABLES` order) or training files, then its run row."""

    chunks: dict[str, dict[int, list[tuple[Path, Path]]]] = field(default_factory=dict)
    training: dict[str, list[tuple[Path, Path]]] = field(default_factory=dict)
    rows: dict[str, tuple[Path, Path]] = field(default_factory=dict)

    def by_run(self):
        for run_id in sorted(set(self.chunks) | set(self.training) | set(self.rows)):
            chunks = self.chunks.get(run_id, {})
            copies = [c for chunk in sorted(chunks) for c in chunks[chunk]]
            copies += self.training.get(run_id, [])
            copies += [self.rows[run_id]] if run_id in self.rows else []
            yield run_id, copies


def merge_stores(sources, target) -> MergeReport:
    """Copy the runs of the stores at ``sources`` into the store at ``target`` (the module
    docstring). Returns what was copied and left.

    Raises:
        BeexpError: a source is not a store of this format, is the target, or holds a chunk
            whose episodes differ from the target's (or an earlier source's); nothing is
            written then.
    """
    into = Store(check_store_root(target))
    into.check_format()
    stores = [_source(s, into) for s in sources]
    report = MergeReport(into.root)
    plan = _plan(stores, into, report)
    for run_id, copies in plan.by_run():
        with into.job_lock(run_id):
            for source, destination in copies:
                write_with(destination, lambda temporary, s=source: shutil.copyfile(s, temporary))
    return report


def _source(root, into: Store) -> Store:
    path = check_store_root(root)
    tables = path.is_dir() and any((path / t).is_dir() for t in (RUN_ROW, *CHUNK_TABLES))
    if not (path / FORMAT_FILE).is_file() and not tables:
        raise BeexpError(f"{root}: not a result store (no {FORMAT_FILE}); nothing was merged")
    if path.resolve() == into.root.resolve():
        raise BeexpError(f"{root} is the target store itself: give other stores to merge")
    store = Store(path)
    store.check_format()
    return store


def _chunks(store: Store, table: str) -> dict[str, dict[int, Path]]:
    """``{run id: {chunk: file}}`` of a chunked table."""
    found: dict[str, dict[int, Path]] = {}
    folder = store.root / table
    for path in sorted(folder.glob("part-*.parquet")) if folder.is_dir() else ():
        named = part_run(table, path.name)
        if named is not None:
            found.setdefault(named[0], {})[named[1]] = path
    return found


def _episode_rows(path: Path) -> pd.DataFrame:
    """A chunk's episode rows by episode index, without :data:`VARYING_COLUMNS`."""
    frame = pd.read_parquet(path)
    frame = frame.drop(columns=[c for c in VARYING_COLUMNS if c in frame])
    return frame.set_index("episode").sort_index()


def _more_episodes(have: Path, other: Path, run_id: str, chunk: int) -> bool:
    """Whether chunk file ``other`` holds episodes that ``have`` lacks (a last chunk that grew:
    a job of more episodes re-plays its last chunk whole). Raises where the two disagree on
    an episode both hold, or where each holds one the other lacks."""
    mine, theirs = _episode_rows(have), _episode_rows(other)
    common = mine.index.intersection(theirs.index)
    if not mine.loc[common].equals(theirs.loc[common]):
        raise BeexpError(
            f"run {run_id}, chunk {chunk}: {other} and {have} hold different episodes, so they "
            "are not the same run's; nothing was merged"
        )
    if len(common) < min(len(mine), len(theirs)):
        raise BeexpError(
            f"run {run_id}, chunk {chunk}: {other} and {have} each hold episodes the other "
            "lacks; nothing was merged"
        )
    return len(theirs) > len(mine)


def _plan(stores: list[Store], into: Store, report: MergeReport) -> _Plan:
    """Every copy of the merge, checked before any is made (a differing chunk raises)."""
    plan = _Plan()
    # (run, chunk) → (its episodes file, whether it is the target's)
    held = {(run, c): (path, True) for run, chunks in _chunks(into, "episodes").items()
            for c, path in chunks.items()}  # fmt: skip
    rows = {p.stem.removeprefix("part-") for p in (into.root / RUN_ROW).glob("part-*.parquet")}
    trained = set(_chunks(into, "training")) | _checkpointed(into)
    said: set[str] = set()

    def take_row(store: Store, run_id: str) -> None:
        row = store.root / RUN_ROW / f"part-{run_id}.parquet"
        if run_id not in rows and row.is_file():
            plan.rows[run_id] = (row, into.root / RUN_ROW / row.name)
            rows.add(run_id)

    for store in stores:
        tables = {t: _chunks(store, t) for t in CHUNK_TABLES}
        for run_id, chunks in sorted(tables["episodes"].items()):
            if _busy(store, into, run_id, report, said):
                continue
            for chunk, episodes in sorted(chunks.items()):
                files = [tables[t].get(run_id, {}).get(chunk) for t in CHUNK_TABLES]
                if any(f is None for f in files):
                    continue  # not a finished chunk (store check names it in the source)
                if (run_id, chunk) in held:
                    have, in_target = held[run_id, chunk]
                    if not _more_episodes(have, episodes, run_id, chunk):
                        report.chunks_kept += in_target
                        continue
                planned = plan.chunks.setdefault(run_id, {})
                report.chunks_added += chunk not in planned
                planned[chunk] = [
                    (path, into.root / table / chunk_name(run_id, chunk))
                    for path, table in zip(files, CHUNK_TABLES, strict=True)
                ]
                held[run_id, chunk] = (episodes, False)
            if run_id not in rows and run_id not in report.runs_added:
                report.runs_added.append(run_id)
            take_row(store, run_id)
        training = _chunks(store, "training")
        for run_id in sorted(set(training) | _checkpointed(store)):
            if _busy(store, into, run_id, report, said):
                continue
            if run_id in trained:
                report.left.append(
                    f"{run_id}: a training run {into.root} has already; left as it is there"
                )
                continue
            copies = [
                (p, into.root / "training" / p.name) for p in training.get(run_id, {}).values()
            ]
            folder = store.checkpoint_dir(run_id)
            for path in sorted(folder.iterdir()) if folder.is_dir() else ():
                if path.is_file() and not TEMPORARY.match(path.name):
                    copies.append((path, into.checkpoint_dir(run_id) / path.name))
            plan.training[run_id] = copies
            take_row(store, run_id)
            trained.add(run_id)
            report.training_added.append(run_id)
    return plan


def _checkpointed(store: Store) -> set[str]:
    folder = store.root / CHECKPOINTS_DIR
    return {p.name for p in folder.iterdir() if p.is_dir()} if folder.is_dir() else set()


def _busy(store: Store, into: Store, run_id: str, report: MergeReport, said: set[str]) -> bool:
    """Whether a live process writes ``run_id`` in ``store`` or the target (then said once)."""
    for where in (store, into):
        holder = where.lock_holder(run_id)
        if holder is not None:
            if run_id not in said:
                report.left.append(
                    f"{run_id}: being written in {where.root} (pid {holder}); not merged, "
                    "merge again when it has finished"
                )
                said.add(run_id)
            return True
    return False
