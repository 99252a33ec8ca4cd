"""A file written so that a reader never sees half of it, with the standard library only (so the
simulator's caches use it too; :mod:`beexp.files` writes the tables with it): under a hidden
temporary name in the target's folder (``.<name>.<random>.tmp``: no ``*.parquet``, ``*.pt`` or
``*.npy`` glob matches it), then renamed into place, which POSIX makes atomic within a folder.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path


def temporary_name(path: Path) -> Path:
    """Where ``path`` is written before it is renamed into place (matches no ``*.parquet``)."""
    return path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"


def write_with(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(temporary)`` and rename the temporary onto ``path`` (atomic within the
    folder); the temporary is removed if ``write`` fails. Creates the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = temporary_name(path)
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
