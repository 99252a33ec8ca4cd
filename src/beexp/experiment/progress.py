"""Progress bars on a terminal only, and one log line per finished job (docs/eval.md).

A bar is drawn only when it is enabled (the ``progress`` setting: ``false`` forces it off,
``true`` means "on if stderr is a terminal") *and* stderr is a terminal. Under a cluster
launcher, in a log file or a pipe, tqdm's carriage returns would fill the log with partial
lines, so there the job's log line (:func:`log_job_done`) is the only trace.

In a parallel Hydra sweep (the joblib launcher) each job's bar gets its own terminal row,
``position`` = the job number modulo the launcher's ``n_jobs``, and is cleared when it closes
(``leave=False``), so concurrent jobs do not write over each other's bars; the per-job log
lines stay.
"""

from __future__ import annotations

import logging
import os
import sys

log = logging.getLogger("beexp")


def on_terminal(stream=None) -> bool:
    """Whether ``stream`` (default: ``sys.stderr``) is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed file
        return False


def sweep_position() -> int | None:
    """This job's bar row in a parallel Hydra sweep (joblib launcher); None otherwise."""
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        if not HydraConfig.initialized():
            return None
        hydra = HydraConfig.get()
        if hydra.mode != RunMode.MULTIRUN or "joblib" not in str(hydra.launcher.get("_target_")):
            return None
        n_jobs = int(hydra.launcher.get("n_jobs") or -1)
        number = int(hydra.job.num)
    except Exception:  # no Hydra, or a launcher config without these keys: one row
        return None
    if n_jobs < 0:  # joblib: -1 = every CPU, -2 = all but one, ...
        n_jobs = max(1, (os.cpu_count() or 1) + 1 + n_jobs)
    return number % max(n_jobs, 1)


def progress_bar(total: int, desc: str, enabled: bool = True, **kwargs):
    """A tqdm bar on stderr, disabled unless ``enabled`` and stderr is a terminal.

    Args:
        total: the number of updates the bar expects.
        desc: the bar's label (a method or ablation name).
        enabled: the ``progress`` setting; False forces the bar off.
        **kwargs: further tqdm arguments (``initial``, ``leave``, ``unit``, ...).

    Returns:
        A ``tqdm`` instance; a disabled one accepts ``update``/``set_postfix``/``close`` and
        writes nothing.
    """
    from tqdm import tqdm

    options = dict(total=total, desc=desc, file=sys.stderr)
    options.update(kwargs)
    options["disable"] = not (enabled and on_terminal())
    position = sweep_position()
    if position is not None:
        options.update(position=position, leave=False)
    return tqdm(**options)


def log_job_done(name: str, episodes: int, seconds: float, where: str) -> None:
    """Log ``name: N episodes in T s (R ep/s) → where/`` on the ``beexp`` logger (INFO)."""
    rate = episodes / seconds if seconds > 0 else float("inf")
    log.info(
        "%s: %d episodes in %.1f s (%.1f ep/s) → %s/",
        name,
        episodes,
        seconds,
        rate,
        str(where).rstrip("/"),
    )
