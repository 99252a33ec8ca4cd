"""Where numba caches the compiled kernels (``@numba.njit(cache=True)``).

numba writes its cache beside the source (``__pycache__``) when it can. An install into a
read-only location (a system site-packages, a container image, a shared cluster module) cannot
take it; then, unless the user chose ``NUMBA_CACHE_DIR``, the cache goes to the user's cache
folder (``$XDG_CACHE_HOME/beexp/numba``, default ``~/.cache/beexp/numba``). It must be set before
numba is imported, so ``beexp/__init__.py`` calls :func:`configure` first.
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir(package_dir, environ, writable=None) -> str | None:
    """The ``NUMBA_CACHE_DIR`` to set, or None to leave numba's choice (in-tree or the user's).

    ``writable(path)`` says whether the package folder takes files (default: ``os.access``).
    """
    if environ.get("NUMBA_CACHE_DIR"):
        return None
    if (writable or (lambda path: os.access(path, os.W_OK)))(package_dir):
        return None
    base = environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return str(Path(base) / "beexp" / "numba")


def configure() -> None:
    chosen = cache_dir(Path(__file__).parent, os.environ)
    if chosen is not None:
        os.environ["NUMBA_CACHE_DIR"] = chosen
