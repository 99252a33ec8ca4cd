"""The Parquet result store (docs/eval.md, "The result store").

Layout under ``root`` (default ``runs/``): one folder per table, each holding Parquet part
files of one schema (:mod:`beexp.experiment.schema`), so
``pandas.read_parquet(f"{root}/episodes")``,
``pyarrow.dataset``, polars (``pl.read_parquet("runs/episodes/*.parquet")``) and DuckDB
(``read_parquet('runs/episodes/*.parquet')``) load a whole sweep at once. Every row carries
``run_id`` and ``method``.

| table | one row per | written |
| --- | --- | --- |
| ``runs`` | job: kind, method, env, policy, status, config, versions, commit | start, end |
| ``episodes`` | episode: metrics, env, map, policy | per chunk |
| ``decisions`` | decision: scorer, α, choice, coverage, reward | per chunk |
| ``alpha_choices`` | decision × analysis α: the candidate BE(α) would have chosen | per chunk |
| ``steps`` | motion step: coverage, map entropy | per chunk |
| ``training`` | training episode: return, steps, ε, loss, validation | per checkpoint |

Beside the tables: ``beexp-store.json`` (the store's format,
:data:`beexp.experiment.schema.STORE_FORMAT`),
``locks/`` (one OS lock file per run) and ``checkpoints/<run_id>/`` (training runs).

Crash safety: a file is written under a hidden temporary name, ``.<name>.<random>.tmp``
(readers skip names starting with ``.``, and no ``*.parquet`` glob matches it, so DuckDB and
polars never see one), and renamed into place, so no reader ever sees half a file; the next
job of the same run removes temporaries a kill left behind. Episodes are written in
fixed chunks of :data:`CHUNK_EPISODES` by index; a chunk's ``episodes`` file is written last
and marks the chunk done. A killed job leaves at most unfinished chunks, whose files the re-run
overwrites under the same names: no row is lost or duplicated.

Every part file a read opens is checked first (:func:`part_problem`: readable Parquet; schemas
are left to ``beexp store check``); a bad one raises :class:`CorruptStoreError`, one line naming
the file and ``beexp store check --repair`` (:mod:`beexp.experiment.store_check`), never a
traceback. A write the OS refuses (a read-only ``store.root``) is one line naming the folder.
"""

from __future__ import annotations

import contextlib
import fcntl
import glob
import json
import os
import re
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from beexp.errors import BeexpError
from beexp.experiment.schema import SCHEMAS, STORE_FORMAT, TABLES, to_arrow
from beexp.files import write_atomic, write_text_atomic

CHUNK_EPISODES = 25
CHUNK_TABLES = ("decisions", "alpha_choices", "steps", "episodes")  # write order: episodes last
FORMAT_FILE = "beexp-store.json"
CHECKPOINTS_DIR = "checkpoints"  # <root>/checkpoints/<training run id>/
BEST_CHECKPOINT, LATEST_CHECKPOINT = "best.pt", "latest.pt"
TEMPORARY = re.compile(r"^\.(?P<name>.+)\.[0-9a-f]{32}\.tmp$")  # beexp.files.temporary_name
_PART = re.compile(r"^part-(?P<run_id>.+?)(?:-c(?P<chunk>\d{5}))?\.parquet$")


class CorruptStoreError(BeexpError):
    """A file of the store that cannot be read as its table's part: names the file and the
    repair (``beexp store check --repair``)."""

    def __init__(self, root, path, problem: str):
        self.path, self.problem = Path(path), problem
        super().__init__(
            f"corrupt store file {path}: {problem}: run `beexp store check --repair "
            f"store.root={root}` (it moves the file aside and names the runs to re-run), then "
            "this command again"
        )


def chunk_of(episode: int) -> int:
    return episode // CHUNK_EPISODES


def chunk_name(run_id: str, chunk: int) -> str:
    return f"part-{run_id}-c{chunk:05d}.parquet"


def check_store_root(root) -> Path:
    """``root`` as a Path; a one-line BeexpError if it (or a parent) is a file, not a folder."""
    path = Path(root)
    for part in (path, *path.parents):
        if part.exists() and not part.is_dir():
            raise BeexpError(f"store.root={root}: {part} is a file, need a folder (or a new path)")
    return path


def part_run(table: str, name: str) -> tuple[str, int | None] | None:
    """(run id, chunk) of the part file ``name`` of ``table`` (chunk None for ``runs``), or
    None when ``name`` is not a part file name of that table."""
    match = _PART.match(name)
    if match is None or (match["chunk"] is None) != (table == "runs"):
        return None
    return match["run_id"], None if match["chunk"] is None else int(match["chunk"])


def schema_difference(found: pa.Schema, table: str) -> str | None:
    """How ``found`` differs from ``SCHEMAS[table]`` (columns, order, types, nullability),
    or None when they are equal."""
    wanted = SCHEMAS[table]
    if found.equals(wanted, check_metadata=False):
        return None
    missing = [n for n in wanted.names if n not in found.names]
    extra = [n for n in found.names if n not in wanted.names]
    differences = [f"missing column {', '.join(missing)}"] if missing else []
    differences += [f"extra column {', '.join(extra)}"] if extra else []
    for field in wanted:
        if field.name in found.names:
            got = found.field(field.name)
            if got.type != field.type:
                differences.append(f"column {field.name} is {got.type}, need {field.type}")
            elif got.nullable != field.nullable:
                allowed = "may" if field.nullable else "may not"
                differences.append(f"column {field.name} {allowed} hold nulls")
    if not differences:
        differences.append("columns in another order")
    return f"schema differs from the {table} table's ({'; '.join(differences)})"


def part_problem(table: str, path: Path, read_rows: bool = False, schema: bool = True):
    """What is wrong with ``path`` as a part file of ``table``, or None: not readable, 0 bytes,
    not Parquet (truncated, corrupt), another schema (unless ``schema`` is false); ``read_rows``
    also decodes every row (``beexp store check``), else only the footer is read."""
    try:
        size = Path(path).stat().st_size
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    if size == 0:
        return "empty file (0 bytes), not Parquet"
    try:
        with pq.ParquetFile(path) as parquet:
            found = parquet.schema_arrow
            if read_rows:
                parquet.read()
    except (pa.ArrowException, OSError) as exc:
        return f"not a readable Parquet file, truncated or corrupt ({_arrow_reason(exc)})"
    return schema_difference(found, table) if schema else None


def _arrow_reason(exc: Exception) -> str:
    """pyarrow's reason without the file name it repeats: ``Parquet magic bytes not found in
    footer``."""
    reason = " ".join(str(exc).split())
    reason = re.sub(r"^.*?'[^']*': ", "", reason)  # "Could not open Parquet input source '…': "
    return reason.split(". ")[0].rstrip(".") or type(exc).__name__


def unwritable_store(root, exc: PermissionError) -> BeexpError:
    """The one-line error for a write the OS refused inside the store at ``root``: names the
    folder it could not write in (or the read-only file)."""
    where = Path(exc.filename or root)
    if not where.is_dir() and not (where.is_file() and os.access(where.parent, os.W_OK)):
        where = where.parent  # creating or removing a file: its folder is read-only
    return BeexpError(
        f"store.root={root}: {where} is not writable ({exc.strerror or 'Permission denied'}): "
        f"the store's folders must be writable by this user (chmod -R u+w {root}), or use "
        "another store.root"
    )


class Store:
    """A result store rooted at ``root``."""

    def __init__(self, root):
        self.root = Path(root)

    def check_format(self, create: bool = False) -> None:
        """Refuse, with one line, a store written in another format; ``create`` marks a new or
        empty store as this format (writers call it under a job's lock)."""
        marker = self.root / FORMAT_FILE
        if marker.is_file():
            try:
                found = json.loads(marker.read_text()).get("format")
            except (ValueError, AttributeError):
                found = "unreadable"
        elif any(
            (self.root / t).is_dir() and any((self.root / t).glob("*.parquet")) for t in TABLES
        ):
            found = 1  # stores before beexp 0.2 had no marker
        else:
            found = None
        if found is None:
            if create:
                self.root.mkdir(parents=True, exist_ok=True)
                write_text_atomic(marker, json.dumps({"format": STORE_FORMAT}) + "\n")
            return
        if found != STORE_FORMAT:
            upgrade = ""
            if found == 1:
                upgrade = " (scripts/migrate_store.py ROOT --simulation N upgrades it)"
            elif isinstance(found, int) and 2 <= found < STORE_FORMAT:
                upgrade = " (scripts/migrate_store.py ROOT upgrades it)"
            raise BeexpError(
                f"the store at {self.root} has format {found}, this beexp reads and writes "
                f"format {STORE_FORMAT}{upgrade}: use another store.root"
            )

    def write_table(self, table: str, name: str, frame: pd.DataFrame) -> None:
        """Write ``frame`` as the part file ``name`` of ``table``, cast to its schema."""
        write_atomic(self.table_dir(table) / name, to_arrow(table, frame))

    def table_dir(self, table: str) -> Path:
        if table not in TABLES:
            raise BeexpError(f"unknown table {table!r}: allowed {', '.join(TABLES)}")
        return self.root / table

    def checkpoint_dir(self, run_id: str) -> Path:
        """Where a training run keeps its checkpoints and replay arrays: ``best.pt``
        (:data:`BEST_CHECKPOINT`), ``latest.pt`` (:data:`LATEST_CHECKPOINT`), ``replay-*.npz``."""
        return self.root / CHECKPOINTS_DIR / run_id

    def best_checkpoint(self, run_id: str) -> Path:
        """The training run's best validated network."""
        return self.checkpoint_dir(run_id) / BEST_CHECKPOINT

    @contextlib.contextmanager
    def job_lock(self, run_id: str):
        """Hold the run's lock (``<root>/locks/<run_id>.lock``, an OS file lock) for a job.

        One process at a time writes a run: a second one of the same job fails at once with
        one line naming the run and the holder's pid (it does not wait: run the command again
        when the first is done, and it finds the work complete). The OS drops the lock when
        its process dies, however it dies. A write the OS refuses inside the store, here or in
        the job, is one line naming the folder (:func:`unwritable_store`).
        """
        try:
            with self._locked(run_id):
                yield
        except PermissionError as exc:
            if not self._holds(exc.filename):
                raise
            raise unwritable_store(self.root, exc) from None

    def _holds(self, filename) -> bool:
        """Whether ``filename`` is inside this store."""
        if not filename:
            return False
        root = self.root.resolve()
        return Path(filename).resolve().is_relative_to(root)

    @contextlib.contextmanager
    def _locked(self, run_id: str):
        folder = self.root / "locks"
        folder.mkdir(parents=True, exist_ok=True)
        handle = open(folder / f"{run_id}.lock", "a+")  # noqa: SIM115 (held across the yield)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            handle.close()
            raise BeexpError(
                f"run {run_id} is being written by another process (pid {holder}): run the "
                "same command again when it has finished"
            ) from None
        try:
            handle.seek(0)
            handle.truncate()
            handle.write(f"{os.getpid()}\n")
            handle.flush()
            self.check_format(create=True)
            self.remove_temporaries(run_id)
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()

    def lock_holder(self, run_id: str) -> str | None:
        """The pid (as written in its lock file) of the process writing ``run_id`` now, or
        None when no process holds the run's lock."""
        path = self.root / "locks" / f"{run_id}.lock"
        try:
            handle = open(path)  # noqa: SIM115 (closed below on every path)
        except OSError:
            return None
        with handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return handle.read().strip() or "unknown"
            fcntl.flock(handle, fcntl.LOCK_UN)
            return None

    def temporaries(self, run_id: str) -> list[Path]:
        """The temporary files of ``run_id`` (a killed write leaves them): in the tables and,
        for a training run, in its checkpoint folder (``.latest.pt.<hex>.tmp``)."""
        found = []
        for table in TABLES:
            folder = self.root / table
            if folder.is_dir():
                found += folder.glob(f".part-{glob.escape(run_id)}*.tmp")
        checkpoints = self.checkpoint_dir(run_id)
        if checkpoints.is_dir():
            found += (p for p in checkpoints.glob(".*.tmp") if TEMPORARY.match(p.name))
        return sorted(found)

    def remove_temporaries(self, run_id: str) -> None:
        """Delete temporary files of ``run_id`` that a killed write left (call under the lock)."""
        for path in self.temporaries(run_id):
            path.unlink(missing_ok=True)

    def write_run(self, run_id: str, row: dict) -> None:
        self.write_table("runs", f"part-{run_id}.parquet", pd.DataFrame([row]))

    def write_chunk(self, run_id: str, chunk: int, tables: dict[str, pd.DataFrame]) -> None:
        """Write one chunk's rows; the ``episodes`` table goes last and marks it done."""
        for name in CHUNK_TABLES:
            self.write_table(name, chunk_name(run_id, chunk), tables[name])

    def drop_unfinished_chunks(self, run_id: str) -> None:
        """Delete the other chunk files of chunks whose ``episodes`` file is missing.

        Such files are left by a job killed inside a chunk; a re-run would overwrite them,
        but not if it no longer needs that chunk (fewer episodes), so they go first.
        """
        done = {p.name for p in self.run_files("episodes", run_id)}
        for name in CHUNK_TABLES[:-1]:
            for path in self.run_files(name, run_id):
                if path.name not in done:
                    path.unlink(missing_ok=True)

    def part_files(self, table: str, run_id=None) -> list[Path]:
        """The files of ``table`` a read of one run id (or a list of them, or every run: None)
        opens, sorted by name: those runs' part files and any file not named as a part file
        of another run. Hidden files (temporaries) are no table's, as for every Parquet
        reader."""
        files = sorted(
            p for p in self.table_dir(table).glob("*.parquet") if not p.name.startswith((".", "_"))
        )
        if run_id is None:
            return files
        runs = {run_id} if isinstance(run_id, str) else set(run_id)
        named = [(p, part_run(table, p.name)) for p in files]
        return [p for p, found in named if found is None or found[0] in runs]

    def run_files(self, table: str, run_id: str) -> list[Path]:
        """The part files of ``table`` that ``run_id``'s jobs write (named after the run)."""
        return [
            p
            for p in self.part_files(table, run_id)
            if (part_run(table, p.name) or ("",))[0] == run_id
        ]

    def read_parts(self, table: str, paths: list[Path], columns=None, filters=None):
        """The rows of the part files ``paths`` of ``table`` as one DataFrame.

        Raises:
            CorruptStoreError: a file is not readable Parquet (its schema is left to
                ``beexp store check``: readers take any columns a table's files hold).
        """
        if not paths:
            return SCHEMAS[table].empty_table().select(columns or SCHEMAS[table].names).to_pandas()
        for path in paths:  # the footers: a bad file is named before any row is read
            problem = part_problem(table, path, schema=False)
            if problem:
                raise CorruptStoreError(self.root, path, problem)
        try:
            return pd.read_parquet(paths, columns=columns, filters=filters)
        except (pa.ArrowException, OSError) as exc:  # a bad page behind a good footer
            for path in paths:
                problem = part_problem(table, path, read_rows=True)
                if problem:
                    raise CorruptStoreError(self.root, path, problem) from None
            raise CorruptStoreError(self.root, self.table_dir(table), _arrow_reason(exc)) from None

    def done_episodes(self, run_id: str) -> set[int]:
        """Episode indices of ``run_id`` whose chunk has been written completely.

        Raises:
            CorruptStoreError: a part file of the run, of any table, is not readable Parquet
                (its footer is read): the job refuses to go on.
        """
        for table in CHUNK_TABLES[:-1]:
            for path in self.run_files(table, run_id):
                problem = part_problem(table, path, schema=False)
                if problem:
                    raise CorruptStoreError(self.root, path, problem)
        episodes = self.read_parts("episodes", self.run_files("episodes", run_id), ["episode"])
        return set(episodes["episode"].tolist())

    def load(self, table: str, method=None, run_id=None) -> pd.DataFrame:
        """The whole ``table`` as a DataFrame, optionally only some methods and/or runs
        (then only those runs' files are read).

        Args:
            table: one of :data:`TABLES`.
            method, run_id: a name or a list of names to keep.

        Raises:
            CorruptStoreError: a file read is not readable Parquet.
        """
        if not self.part_files(table):
            raise BeexpError(f"the store at {self.root} has no {table!r} table yet")
        self.check_format()
        filters = []
        for column, wanted in (("method", method), ("run_id", run_id)):
            if wanted is not None:
                wanted = [wanted] if isinstance(wanted, str) else list(wanted)
                filters.append((column, "in", wanted))
        return self.read_parts(table, self.part_files(table, run_id), filters=filters or None)


def load(root, table: str, method=None, run_id=None) -> pd.DataFrame:
    """Shortcut for ``Store(root).load(table, method, run_id)``."""
    return Store(root).load(table, method, run_id)
