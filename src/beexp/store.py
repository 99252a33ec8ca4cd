"""The Parquet result store (DESIGN.md §5).

Layout under ``root`` (default ``runs/``): one folder per table, each holding Parquet part
files, so ``pandas.read_parquet(f"{root}/episodes")`` (or pyarrow, duckdb, polars) loads a
whole sweep at once. Every row carries ``run_id`` and ``method``.

| table | one row per | written |
| --- | --- | --- |
| ``runs`` | job: kind, method, status, resolved config, versions, git commit | start, end |
| ``episodes`` | episode: see :data:`EPISODE_COLUMNS` | per chunk |
| ``decisions`` | decision: see :data:`DECISION_COLUMNS` | per chunk |
| ``steps`` | motion step: coverage, map entropy | per chunk |
| ``training`` | training episode: see ``beexp.agents.trainer.TRAINING_COLUMNS`` | per checkpoint |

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
import hashlib
import os
import uuid
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from beexp.errors import BeexpError

TABLES = ("runs", "episodes", "decisions", "steps", "training")
CHUNK_EPISODES = 25

# Column meanings of the episodes table (defined once; analysis reads these names).
EPISODE_COLUMNS = {
    "run_id": "job that produced the row",
    "method": "method name",
    "episode": "episode index i (0-based); same map and start for every method",
    "seed": "seed given to env.reset",
    "start_row": "start cell row",
    "start_col": "start cell column",
    "return": "sum of decision rewards (Eq. 4.1 or 4.2)",
    "steps": "motion steps",
    "decision_steps": "decisions",
    "path_m": "path driven, metres",
    "ent_per_step": "Shannon map-entropy reduction per motion step, nats",
    "return_per_decision": "return / decision_steps",
    "final_coverage": "coverage (0-1) at the end",
    "t50": "first motion step with coverage >= 0.50 (NaN: never, censored)",
    "t90": "same for 0.90",
    "t95": "same for 0.95",
    "t98": "same for 0.98",
    "outcome": "success, incomplete (terminated below 95 %) or truncated",
    "wall_s": "wall time of the episode, seconds",
}

DECISION_COLUMNS = {
    "decision": "decision index within the episode (0-based)",
    "step": "motion steps so far, after this decision's motion",
    "action": "action index into the method's scorers",
    "alpha": "Prelec alpha of the scorer used (1 for Shannon, NaN for non-entropy scorers)",
    "scorer": "scorer used, e.g. behavioral:0.2",
    "coverage": "coverage after the decision",
    "map_entropy": "Shannon map entropy after the decision, nats",
    "n_candidates": "reachable frontier candidates at the decision",
    "chosen_row": "row of the chosen candidate (-1: none)",
    "chosen_col": "column of the chosen candidate (-1: none)",
    "utility": "utility of the chosen candidate (Eq. 4.6; -path for nearest, NaN for random)",
    "reward": "reward of the decision",
    "goal_reached": "the robot arrived at the chosen candidate (False: it became unreachable or "
    "max_steps cut the decision)",
    "replans": "times the decision's path was re-planned because it became blocked",
    "best_row_alpha_<a>": "row of the candidate BE(a) would have chosen, a in the analysis set",
    "best_col_alpha_<a>": "its column",
}


def file_digest(path, algorithm: str = "sha256") -> str:
    """Hex digest of a file's bytes (``hashlib`` algorithm name), read in 1 MiB blocks."""
    digest = hashlib.new(algorithm)
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def chunk_of(episode: int) -> int:
    return episode // CHUNK_EPISODES


def chunk_name(run_id: str, chunk: int) -> str:
    return f"part-{run_id}-c{chunk:05d}.parquet"


def temporary_name(path: Path) -> Path:
    """Where ``path`` is written before it is renamed into place (matches no ``*.parquet``)."""
    return path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"


def write_atomic(path: Path, frame: pd.DataFrame) -> None:
    """Write ``frame`` as Parquet to ``path`` so that ``path`` is either absent or complete."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = temporary_name(path)
    try:
        pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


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
        write_atomic(self.table_dir("runs") / f"part-{run_id}.parquet", pd.DataFrame([row]))

    def write_chunk(self, run_id: str, chunk: int, tables: dict[str, pd.DataFrame]) -> None:
        """Write one chunk's rows; the ``episodes`` table goes last and marks it done."""
        for name in ("decisions", "steps", "episodes"):
            write_atomic(self.table_dir(name) / chunk_name(run_id, chunk), tables[name])

    def drop_unfinished_chunks(self, run_id: str) -> None:
        """Delete ``decisions``/``steps`` files of chunks whose ``episodes`` file is missing.

        Such files are left by a job killed inside a chunk; a re-run would overwrite them,
        but not if it no longer needs that chunk (fewer episodes), so they go first.
        """
        done = {p.name for p in self.table_dir("episodes").glob(f"part-{run_id}-c*.parquet")}
        for name in ("decisions", "steps"):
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
        filters = []
        for column, wanted in (("method", method), ("run_id", run_id)):
            if wanted is not None:
                wanted = [wanted] if isinstance(wanted, str) else list(wanted)
                filters.append((column, "in", wanted))
        return pd.read_parquet(folder, filters=filters or None)


def load(root, table: str, method=None, run_id=None) -> pd.DataFrame:
    """Shortcut for ``Store(root).load(table, method, run_id)``."""
    return Store(root).load(table, method, run_id)
