"""Where a result came from: package versions, the git commit, the host and the runs row.

Both job kinds (``beexp eval``, ``beexp train``) build their ``runs`` row with
:func:`run_row`, so every row has the same fields (:data:`beexp.experiment.schema.SCHEMAS`
``["runs"]``).
"""

from __future__ import annotations

import datetime as dt
import importlib.metadata
import json
import platform
import subprocess
from pathlib import Path


def make_run_id(kind: str, name: str, identity: dict) -> str:
    """A run's id, ``<kind>-<name>-<10 hex digits>``: the digits are SHA-1 over the sorted JSON
    of ``identity``, everything that determines the run's numbers (``eval`` jobs: method,
    env, seed, checkpoint…; ``train`` jobs: actions, ablation, env, learner, seed)."""
    import hashlib

    digest = hashlib.sha1(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    return f"{kind}-{name}-{digest[:10]}"


PACKAGES = ("beexp", "numpy", "scipy", "numba", "gymnasium", "scikit-learn", "hydra-core", "torch")


def package_versions() -> dict:
    """``{package: version}`` of Python and the packages that set the numbers (None: absent)."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_commit() -> str | None:
    """The checkout's commit (``-dirty`` with uncommitted changes); None outside a checkout."""

    def git(*args):
        return subprocess.run(
            ["git", *args],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
            check=False,
        )

    try:
        head, status = (
            git("rev-parse", "HEAD"),
            git("status", "--porcelain", "--untracked-files=no"),
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + ("-dirty" if status.stdout.strip() else "")


def now() -> dt.datetime:
    """The current time, UTC (the runs table's ``updated_at``)."""
    return dt.datetime.now(dt.UTC)


def failed_status(exc: BaseException) -> str:
    """``failed: <the exception's first line>`` for a runs row."""
    text = str(exc).strip().splitlines()
    return f"failed: {type(exc).__name__}: {text[0] if text else ''}"[:300]


def run_row(
    run_id: str,
    kind: str,
    *,
    method: str,
    method_config: str,
    policy: str,
    scorers,
    env: str,
    simulation: int,
    map_name: str,
    episodes: int,
    seed: int,
    config_yaml: str,
    ablation: str | None = None,
    checkpoint: str | None = None,
    checkpoint_sha256: str | None = None,
    train_run: str | None = None,
) -> dict:
    """A ``runs`` row with status ``running``; the job updates ``status`` and ``updated_at``."""
    return {
        "run_id": run_id,
        "kind": kind,
        "method": method,
        "method_config": method_config,
        "policy": policy,
        "scorers": [str(s) for s in scorers],
        "env": env,
        "simulation": int(simulation),
        "map": map_name,
        "ablation": ablation,
        "checkpoint": checkpoint,
        "checkpoint_sha256": checkpoint_sha256,
        "train_run": train_run,
        "status": "running",
        "episodes": int(episodes),
        "seed": int(seed),
        "config": config_yaml,
        "versions": json.dumps(package_versions()),
        "git_commit": git_commit(),
        "host": platform.node(),
        "updated_at": now(),
    }
