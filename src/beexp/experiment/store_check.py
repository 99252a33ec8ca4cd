"""``beexp store check``: verify every file of a result store.

Modelled on ``git fsck`` and SQLite's ``PRAGMA integrity_check``: :func:`check_store` reads every
file and returns one :class:`Problem` per thing wrong (a path and what is wrong with it, what
a repair does about it and which run to re-run); :mod:`beexp.experiment.store_repair` carries
the repairs out.

What is checked:

- the root is a writable folder and holds this beexp's store format (``beexp-store.json``);
- every part file of every table reads as Parquet, row by row, with its table's schema
  (:data:`beexp.experiment.schema.SCHEMAS`), under a part file name of that table, holding rows
  of its own run (and, for chunk files, of its own chunk);
- runs vs episodes: a ``complete`` eval run holds every episode its row counts; episodes
  (and training rows) have a run row;
- every ``decisions``, ``alpha_choices`` and ``steps`` row joins to an episode of its chunk (an
  ``episodes`` file is a chunk's "done" mark, written last) and each episode has as many step
  rows as its ``steps``; a finished chunk has all four files;
- no orphan temporaries (``.<name>.<hex>.tmp``, left by a kill inside a write, also a partial
  ``.latest.pt.<hex>.tmp`` in ``checkpoints/<run_id>/``); checkpoints and replay arrays are
  whole zip archives;
- the lock folder is a folder. A run whose lock a live process holds is being written: its
  files are skipped (neither reported nor repaired).

A chunk of an eval run is marked to be moved aside whole (its four files), so that the re-run,
which redoes every chunk without an ``episodes`` file, writes it again.
"""

from __future__ import annotations

import os
import zipfile
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from beexp.errors import BeexpError
from beexp.experiment.jobs import env_label_overrides
from beexp.experiment.schema import TABLES
from beexp.experiment.store import (
    CHECKPOINTS_DIR,
    CHUNK_EPISODES,
    CHUNK_TABLES,
    FORMAT_FILE,
    TEMPORARY,
    Store,
    check_store_root,
    chunk_name,
    part_problem,
    part_run,
)

QUARANTINE = "quarantine"
MOVE, REMOVE = "move aside", "remove"
_COLUMNS = {  # what the cross-table checks read of each table
    "runs": None,
    "episodes": ["run_id", "episode", "method", "env", "steps"],
    "decisions": ["run_id", "episode"],
    "alpha_choices": ["run_id", "episode"],
    "steps": ["run_id", "episode"],
    "training": ["run_id"],
}


@dataclass(frozen=True)
class Problem:
    """One thing wrong in a store.

    Attributes:
        path: the file or folder at fault (a missing file's path when it is missing).
        what: what is wrong with it, one line.
        action: what ``--repair`` does: :data:`MOVE` (``moves`` into the quarantine),
            :data:`REMOVE` (an orphan temporary) or None (nothing it can do).
        moves: the files moved aside together (a whole chunk).
        rerun: the run to re-run once repaired, if any.
    """

    path: Path
    what: str
    action: str | None = None
    moves: tuple[Path, ...] = ()
    rerun: str | None = None

    def line(self) -> str:
        return f"{self.path}: {self.what}"


@dataclass
class CheckReport:
    """What :func:`check_store` found.

    Attributes:
        root: the store.
        problems: in the order found (files first, then cross-table checks).
        files: how many files were checked.
        busy: run id → pid of the runs being written now (their files were skipped).
        unfinished: runs whose row says ``running`` or ``failed: …`` (not a problem: their
            command resumes them).
        reruns: run id → how to re-run it (a command, or which command).
    """

    root: Path
    problems: list[Problem] = field(default_factory=list)
    files: int = 0
    busy: dict[str, str] = field(default_factory=dict)
    unfinished: list[str] = field(default_factory=list)
    reruns: dict[str, str] = field(default_factory=dict)

    def summary(self) -> str:
        """The final line of ``beexp store check``."""
        busy = f"; {len(self.busy)} run(s) being written now, skipped" if self.busy else ""
        unfinished = (
            f"; {len(self.unfinished)} unfinished run(s), which their command resumes"
            if self.unfinished
            else ""
        )
        if not self.problems:
            return f"{self.root}: ok, {self.files} files checked{busy}{unfinished}"
        fixable = sum(p.action is not None or p.rerun is not None for p in self.problems)
        return (
            f"{self.root}: {len(self.problems)} problem(s) in {self.files} files checked, "
            f"{fixable} of them repaired by `beexp store check --repair "
            f"store.root={self.root}` and the re-runs it names{busy}{unfinished}"
        )


def check_store(root) -> CheckReport:
    """Check every file of the store at ``root`` (see the module docstring).

    Raises:
        BeexpError: ``root`` is not a folder (a usage error, not a problem of a store).
    """
    path = check_store_root(root)
    if not path.is_dir():
        raise BeexpError(f"store.root={root}: no such folder")
    return _Checker(Store(path)).run()


class _Checker:
    """One pass over a store; :meth:`run` returns the report."""

    def __init__(self, store: Store):
        self.store, self.root = store, store.root
        self.report = CheckReport(self.root)
        self.rows: dict[str, dict[str, dict[int | None, pd.DataFrame]]] = defaultdict(dict)
        self.files: dict[str, dict[str, dict[int | None, Path]]] = defaultdict(dict)
        self.bad_runs: set[str] = set()  # runs with a file already reported

    def problem(self, path, what, action=None, moves=(), rerun=None) -> None:
        self.report.problems.append(Problem(Path(path), what, action, tuple(moves), rerun))

    def run(self) -> CheckReport:
        if not os.access(self.root, os.W_OK):
            self.problem(
                self.root,
                f"not writable: jobs cannot lock or write runs here (chmod -R u+w {self.root})",
            )
        try:
            self.store.check_format()
        except BeexpError as exc:
            self.problem(self.root / FORMAT_FILE, str(exc))
            return self.report  # the other checks assume this format's tables
        self._check_locks()
        self._check_temporaries()
        for table in TABLES:
            self._check_table(table)
        self._check_chunks()
        self._check_runs()
        self._check_checkpoints()
        for problem in self.report.problems:
            if problem.rerun and problem.rerun not in self.report.reruns:
                self.report.reruns[problem.rerun] = self._rerun_hint(problem.rerun)
        return self.report

    # ------------------------------------------------------------------------- files
    def _check_locks(self) -> None:
        folder = self.root / "locks"
        if folder.exists() and not folder.is_dir():
            self.problem(folder, "not a folder: jobs keep their lock files here", MOVE, [folder])
            return
        for lock in sorted(folder.glob("*.lock")) if folder.is_dir() else ():
            self.report.files += 1
            holder = self.store.lock_holder(lock.stem)
            if holder is not None:
                self.report.busy[lock.stem] = holder

    def _check_temporaries(self) -> None:
        for path in sorted(self.root.rglob(".*.tmp")):
            relative = path.relative_to(self.root).parts
            if relative[0] == QUARANTINE or not TEMPORARY.match(path.name) or not path.is_file():
                continue
            self.report.files += 1
            run_id = self._temporary_run(relative)
            if run_id in self.report.busy or (run_id is None and self.report.busy):
                continue  # being written now
            self.problem(
                path,
                f"orphan temporary file ({path.stat().st_size} bytes) that a killed write left",
                REMOVE,
            )

    @staticmethod
    def _temporary_run(relative: tuple[str, ...]) -> str | None:
        """The run a temporary belongs to, from its place in the store."""
        if len(relative) == 3 and relative[0] == CHECKPOINTS_DIR:
            return relative[1]
        if len(relative) == 2 and relative[0] in TABLES:
            found = part_run(relative[0], TEMPORARY.match(relative[1])["name"])
            return found and found[0]
        return None

    def _check_table(self, table: str) -> None:
        """Every entry of the table's folder: a part file of the table, whole, of its run."""
        folder = self.root / table
        if not folder.exists():
            return
        if not folder.is_dir():
            self.problem(
                folder, f"not a folder: the {table} table's part files go here", MOVE, [folder]
            )
            return
        for path in sorted(folder.iterdir()):
            if path.name.startswith("."):
                continue  # temporaries are checked above; readers skip hidden files
            self.report.files += 1
            found = part_run(table, path.name) if path.is_file() else None
            if found is None:
                kind = "a folder" if path.is_dir() else "not a part file of the table"
                self.problem(
                    path,
                    f"{kind} (part-<run_id>{'' if table == 'runs' else '-c<chunk>'}"
                    ".parquet): readers of the folder read it too",
                    MOVE,
                    [path],
                )
                continue
            run_id, chunk = found
            if run_id in self.report.busy:
                continue
            self.files[run_id].setdefault(table, {})[chunk] = path
            what = part_problem(table, path, read_rows=True) or self._rows_problem(
                table, path, run_id, chunk
            )
            if what:
                self.bad_runs.add(run_id)
                self.problem(
                    path, what, MOVE, self._chunk_files(table, run_id, chunk, path), run_id
                )

    def _rows_problem(self, table: str, path: Path, run_id: str, chunk) -> str | None:
        """Rows of another run or chunk in ``path``; else None (the rows are kept)."""
        rows = pq.read_table(path, columns=_COLUMNS[table]).to_pandas()
        others = sorted(set(rows["run_id"]) - {run_id})
        if others:
            return f"holds rows of run {', '.join(others)}, its name says run {run_id}"
        if table == "runs" and len(rows) != 1:
            return f"holds {len(rows)} rows, a run's file holds one"
        if "episode" in rows and table != "training":
            first = chunk * CHUNK_EPISODES
            outside = sorted(set(rows["episode"]) - set(range(first, first + CHUNK_EPISODES)))
            if outside:
                return (
                    f"holds episodes {_ranges(outside)}, chunk {chunk} is episodes "
                    f"{first}-{first + CHUNK_EPISODES - 1}"
                )
        if table == "episodes":
            episodes = sorted(rows["episode"])
            if episodes != list(range(chunk * CHUNK_EPISODES, chunk * CHUNK_EPISODES + len(rows))):
                return f"episodes {_ranges(episodes)} are not one unbroken run of its chunk"
        self.rows[run_id].setdefault(table, {})[chunk] = rows
        return None

    def _chunk_files(self, table: str, run_id: str, chunk, path: Path) -> list[Path]:
        """What to move aside for a bad file: its whole chunk for an eval chunk table (so that
        the re-run writes the chunk again), else the file itself."""
        if table not in CHUNK_TABLES:
            return [path]
        name = chunk_name(run_id, chunk)
        return [self.root / t / name for t in CHUNK_TABLES if (self.root / t / name).exists()]

    def _check_checkpoints(self) -> None:
        """Checkpoints and replay arrays (zip archives) are whole."""
        folder = self.root / CHECKPOINTS_DIR
        if folder.exists() and not folder.is_dir():
            self.problem(
                folder, "not a folder: training runs keep their checkpoints here", MOVE, [folder]
            )
            return
        for path in sorted(folder.glob("*/*")) if folder.is_dir() else ():
            run_id = path.parent.name
            if path.suffix not in (".pt", ".npz") or run_id in self.report.busy:
                continue
            self.report.files += 1
            try:
                with zipfile.ZipFile(path) as archive:
                    broken = archive.testzip()
            except (zipfile.BadZipFile, OSError, EOFError) as exc:
                broken = type(exc).__name__
            if broken:
                self.problem(
                    path,
                    f"not a whole {'checkpoint' if path.suffix == '.pt' else 'replay'}"
                    f" file, truncated or corrupt ({broken})",
                    MOVE,
                    [path],
                    run_id,
                )

    # ------------------------------------------------------------------ across tables
    def _check_chunks(self) -> None:
        """Chunk files against their chunk's episodes file (the chunk's "done" mark)."""
        for run_id, tables in self.rows.items():
            done = tables.get("episodes", {})
            for chunk, episodes in done.items():
                name = chunk_name(run_id, chunk)
                for table in CHUNK_TABLES[:-1]:
                    if chunk not in self.files[run_id].get(table, {}):
                        self.problem(
                            self.root / table / name,
                            f"missing: its chunk has an episodes file ({name})",
                            MOVE,
                            self._chunk_files(table, run_id, chunk, None),
                            run_id,
                        )
                        continue
                    rows = tables.get(table, {}).get(chunk)
                    if rows is None:
                        continue  # reported as a bad file
                    what = _join_problem(table, rows, episodes)
                    if what:
                        self.problem(
                            self.root / table / name,
                            what,
                            MOVE,
                            self._chunk_files(table, run_id, chunk, None),
                            run_id,
                        )
            status = self._run_row(run_id, "status")
            for table in CHUNK_TABLES[:-1]:
                for chunk, path in self.files[run_id].get(table, {}).items():
                    if chunk in done or chunk in self.files[run_id].get("episodes", {}):
                        continue
                    if status == "complete" or status is None:
                        state = "its run is complete" if status else "its run has no run row"
                        self.problem(
                            path,
                            f"rows of no episode: chunk {chunk} has no episodes file and {state}",
                            MOVE,
                            [path],
                        )

    def _check_runs(self) -> None:
        """Run rows against episodes: a complete run holds its episodes; rows have a run."""
        for run_id in sorted(self.files):
            if run_id in self.bad_runs:
                continue  # its bad file is the problem to repair first
            row = self._run_row(run_id)
            runs_path = self.root / "runs" / f"part-{run_id}.parquet"
            if row is None:
                tables = sorted(t for t in self.files[run_id] if t != "runs")
                self.problem(
                    runs_path,
                    f"missing: run {run_id} has {', '.join(tables)} rows but no run row",
                    rerun=run_id,
                )
                continue
            if row["status"] != "complete":
                self.report.unfinished.append(run_id)
                continue
            if row["kind"] != "eval":
                continue
            held = set()
            for rows in self.rows[run_id].get("episodes", {}).values():
                held |= set(rows["episode"])
            missing = sorted(set(range(int(row["episodes"]))) - held)
            if missing:
                self.problem(
                    runs_path,
                    f"run {run_id} is complete with {row['episodes']} "
                    f"episodes, the store holds {len(held)}: missing episode(s) "
                    f"{_ranges(missing)}",
                    rerun=run_id,
                )

    def _run_row(self, run_id: str, column: str | None = None):
        """The run's row (a Series) or one of its values; None without a readable row."""
        rows = self.rows[run_id].get("runs", {}).get(None)
        if rows is None:
            return None
        return rows.iloc[0] if column is None else rows.iloc[0][column]

    def _rerun_hint(self, run_id: str) -> str:
        """How to re-run ``run_id``: its eval command, rebuilt from its run row (the command
        that wrote it is the sure one: the row's ``config`` holds every setting)."""
        row = self._run_row(run_id)
        if row is None:
            episodes = next(iter(self.rows[run_id].get("episodes", {}).values()), None)
            if episodes is None or episodes.empty:
                return "the command that wrote it (its run row is lost)"
            first = episodes.iloc[0]
            return (
                f"the `beexp eval` command that wrote it (method {first['method']}, env "
                f"{first['env']}; its run row is lost)"
            )
        if row["kind"] != "eval":
            return "the `beexp train` command that wrote it (its config is in runs.config)"
        env, overrides = env_label_overrides(row["env"])
        words = [
            "beexp eval",
            f"method={row['method_config']}",
            f"env={env}",
            *(f"env.{o}" for o in overrides),
            f"seed={row['seed']}",
            f"episodes={row['episodes']}",
        ]
        if row["checkpoint"] is not None and pd.notna(row["checkpoint"]):
            words.append(f"checkpoint={row['checkpoint']}")
        return " ".join([*words, f"store.root={self.root}"])


def _join_problem(table: str, rows: pd.DataFrame, episodes: pd.DataFrame) -> str | None:
    """Rows of ``table`` of one chunk that do not join to the chunk's ``episodes`` rows."""
    extra = sorted(set(rows["episode"]) - set(episodes["episode"]))
    if extra:
        return f"rows of episode(s) {_ranges(extra)}, which its chunk's episodes file lacks"
    if table == "steps":
        counted = rows.groupby("episode").size()
        for episode, steps in zip(episodes["episode"], episodes["steps"], strict=True):
            if counted.get(episode, 0) != steps:
                return (
                    f"episode {episode} has {counted.get(episode, 0)} step rows, its "
                    f"episodes row says {steps} steps"
                )
    return None


def _ranges(values) -> str:
    """``[0, 1, 2, 5]`` → ``0-2, 5``."""
    values = sorted(int(v) for v in values)
    spans, start = [], None
    for i, v in enumerate(values):
        start = v if start is None else start
        if i + 1 == len(values) or values[i + 1] != v + 1:
            spans.append(str(v) if start == v else f"{start}-{v}")
            start = None
    return ", ".join(spans)
