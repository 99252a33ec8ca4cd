"""The Parquet result store (DESIGN.md §5).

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
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from beexp.errors import BeexpError
from beexp.experiment.schema import STORE_FORMAT, TABLES, to_arrow
from beexp.files import write_atomic, write_text_atomic

CHUNK_EPISODES = 25
CHUNK_TABLES = ("decisions", "alpha_choices", "steps", "episodes")  # write order: episodes last
FORMAT_FILE = "beexp-store.json"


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

    @contextlib.contextmanager
    def job_lock(self, run_id: str):
        """Hold the run's lock (``<root>/locks/<run_id>.lock``, an OS file lock) for a job.

        One process at a time writes a run: a second one of the same job fails at once with
        one line naming the run and the holder's pid (it does not wait: run the command again
        when the first is done, and it finds the work complete). The OS drops the lock when
        its process dies, however it dies.
        """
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

    def remove_temporaries(self, run_id: str) -> None:
        """Delete temporary files of ``run_id`` that a killed write left (call under the lock)."""
        for table in TABLES:
            folder = self.root / table
            if folder.is_dir():
                for path in folder.glob(f".part-{run_id}*.tmp"):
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
        done = {p.name for p in self.table_dir("episodes").glob(f"part-{run_id}-c*.parquet")}
        for name in CHUNK_TABLES[:-1]:
            for path in self.table_dir(name).glob(f"part-{run_id}-c*.parquet"):
                if path.name not in done:
                    path.unlink(missing_ok=True)

    def done_episodes(self, run_id: str) -> set[int]:
        """Episode indices of ``run_id`` whose chunk has been written completely."""
        folder = self.table_dir("episodes")
        done = set()
        for path in folder.glob(f"part-{run_id}-c*.parquet"):
            done.update(pq.read_table(path, columns=["episode"]).column(0).to_pylist())
        return done

    def load(self, table: str, method=None, run_id=None) -> pd.DataFrame:
        """The whole ``table`` as a DataFrame, optionally only some methods and/or runs.

        Args:
            table: one of :data:`TABLES`.
            method, run_id: a name or a list of names to keep.
        """
        folder = self.table_dir(table)
        if not folder.is_dir() or not any(folder.glob("*.parquet")):
            raise BeexpError(f"the store at {self.root} has no {table!r} table yet")
        self.check_format()
        filters = []
        for column, wanted in (("method", method), ("run_id", run_id)):
            if wanted is not None:
                wanted = [wanted] if isinstance(wanted, str) else list(wanted)
                filters.append((column, "in", wanted))
        return pd.read_parquet(folder, filters=filters or None)


def load(root, table: str, method=None, run_id=None) -> pd.DataFrame:
    """Shortcut for ``Store(root).load(table, method, run_id)``."""
    return Store(root).load(table, method, run_id)
