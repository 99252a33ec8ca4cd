"""Files written so that a reader never sees half of one, and file digests.

Every file of beexp that another process may read (Parquet parts, checkpoints, replay arrays,
the store's format marker) is written by :func:`write_atomic`: under a hidden temporary name
in the target's folder (``.<name>.<random>.tmp``: no ``*.parquet`` or ``*.pt`` glob matches
it), then renamed into place, which POSIX makes atomic within a folder.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from beexp.atomic import temporary_name, write_with

__all__ = ["file_digest", "temporary_name", "write_atomic", "write_text_atomic", "write_with"]


def file_digest(path, algorithm: str = "sha256") -> str:
    """Hex digest of a file's bytes (``hashlib`` algorithm name), read in 1 MiB blocks."""
    digest = hashlib.new(algorithm)
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_atomic(path: Path, frame: pd.DataFrame | pa.Table) -> None:
    """Write ``frame`` as Parquet to ``path`` so that ``path`` is either absent or complete."""
    if isinstance(frame, pd.DataFrame):
        frame = pa.Table.from_pandas(frame, preserve_index=False)
    write_with(path, lambda temporary: pq.write_table(frame, temporary))


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that ``path`` is either absent, the old or the new text."""
    write_with(path, lambda temporary: Path(temporary).write_text(text))
