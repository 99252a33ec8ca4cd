"""Which trained network a ``method=model`` evaluation uses, and the label it is stored under.

``checkpoint=`` names a file or a training run id (``train-<ablation>-<hash>``: that run's
``best.pt``). Without it, the newest training run in the store for the method's actions and
the env's observation design (and of ``ablation=`` when given) is used, else the shipped model
for them (:mod:`beexp.agents.shipped`).
Each trained network gets its own method label, ``<method>@<tag>``: ``model@<training run
without its train- prefix>`` for a run's ``best.pt``, with ``:<file stem>`` for another file of
a run, ``model@shipped`` for the shipped model (found as such or given by path), so
evaluations of different networks never share a label in the store. Nothing here imports
torch unless a file has to be opened to find its training run.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from beexp.errors import BeexpError
from beexp.experiment.store import BEST_CHECKPOINT, CHECKPOINTS_DIR, Store
from beexp.files import file_digest

TRAIN_RUN = re.compile(r"^train-(?P<ablation>.+)-[0-9a-f]{10}$")


@dataclass(frozen=True)
class ModelSource:
    """A located checkpoint.

    Attributes:
        path: the checkpoint file.
        sha256: its SHA-256.
        train_run: the training run it comes from (None: unknown).
        ablation: that run's ablation (None: unknown).
        tag: the label after ``<method>@``.
        how: where it was found, for the one line the eval prints.
    """

    path: str
    sha256: str
    train_run: str | None
    ablation: str | None
    tag: str
    how: str

    def method_label(self, method: str) -> str:
        return f"{method}@{self.tag}"


def training_runs(store_root) -> pd.DataFrame:
    """The store's training runs, newest first (empty without a runs table)."""
    try:
        runs = Store(store_root).load("runs")
    except BeexpError:
        return pd.DataFrame(columns=["run_id", "ablation", "scorers", "config", "updated_at"])
    runs = runs[runs["kind"] == "train"]
    return runs.sort_values("updated_at", ascending=False, kind="stable")


def best_checkpoint(store_root, run_id: str) -> Path:
    """The ``best.pt`` of training run ``run_id`` in the store at ``store_root``."""
    return Store(store_root).best_checkpoint(run_id)


def ablation_of(run_id: str | None) -> str | None:
    """The ablation a training run id names (``train-<ablation>-<hash>``), None otherwise."""
    match = TRAIN_RUN.match(run_id or "")
    return match.group("ablation") if match else None


def observation_of(config_yaml: str) -> str:
    """The observation design (``EnvConfig.observation``) of a run's resolved config: its
    method's, when the method has one (:class:`beexp.experiment.methods.Method`), else its
    env's; runs from before the designs have none: ``full``."""
    import yaml

    config = yaml.safe_load(config_yaml or "") or {}
    method = config.get("method") or {}
    if method.get("observation"):
        return str(method["observation"])
    return str((config.get("env") or {}).get("observation", "full"))


def newest_best_checkpoint(
    store_root, ablation: str | None = None, scorers=None, observation: str | None = None
) -> tuple[Path, str]:
    """(best checkpoint, run id) of the newest training run that has one, among those of
    ``ablation``, of the actions ``scorers`` and of the ``observation`` design (each: when
    given).

    Raises:
        BeexpError: there is none.
    """
    runs = training_runs(store_root)
    if ablation is not None:
        runs = runs[runs["ablation"] == ablation]
    if scorers is not None:
        wanted = [str(s) for s in scorers]
        runs = runs[runs["scorers"].map(lambda r: list(r) == wanted).astype(bool)]
    if observation is not None:
        runs = runs[runs["config"].map(lambda c: observation_of(c) == observation).astype(bool)]
    for run_id in runs["run_id"]:
        path = best_checkpoint(store_root, run_id)
        if path.is_file():
            return path, str(run_id)
    of = f" of ablation {ablation!r}" if ablation is not None else ""
    if scorers is not None:
        of += f" for actions {[str(s) for s in scorers]}"
    if observation not in (None, "full"):
        of += f" on observation={observation}"
    raise BeexpError(
        f"no trained model{of} in the store at {store_root}: run `beexp train method=model"
        f"{f' ablation={ablation}' if ablation else ''}` first, or pass checkpoint=PATH"
    )


def _from_run(store_root, run_id: str, how: str) -> ModelSource:
    path = best_checkpoint(store_root, run_id)
    return ModelSource(
        str(path),
        file_digest(path),
        run_id,
        ablation_of(run_id),
        run_id.removeprefix("train-"),
        how,
    )


def from_file(path: Path, method: str = "model") -> ModelSource:
    """The source of a checkpoint file; its training run read from the file (imports torch).
    A file with a shipped model's SHA-256 is that shipped model, wherever it lies."""
    from beexp.agents.checkpoint import load_checkpoint  # imports torch
    from beexp.agents.shipped import manifest

    sha = file_digest(path)
    run_id = str(load_checkpoint(path).get("run_id") or "") or None
    shipped = [name for name, entry in manifest().items() if entry.get("sha256") == sha]
    if shipped:
        tag = _shipped_tag(shipped[0], method)
    elif run_id is None:
        tag = f"{path.stem}-{sha[:8]}"
    else:
        other_file = "" if path.name == BEST_CHECKPOINT else f":{path.stem}"
        tag = run_id.removeprefix("train-") + other_file
    return ModelSource(str(path), sha, run_id, ablation_of(run_id), tag, "checkpoint=PATH")


def _shipped_tag(name: str, method: str) -> str:
    return "shipped" if name == method else f"shipped:{name}"


def locate_checkpoint(
    store_root,
    method: str,
    scorers,
    checkpoint: str | None = None,
    ablation: str | None = None,
    observation: str = "full",
) -> ModelSource:
    """The checkpoint a ``method=model`` eval uses (see the module docstring for the order).

    Raises:
        BeexpError: ``checkpoint`` is neither a file nor a training run with a best
            checkpoint; no training run (of ``ablation``) and no shipped model fits.
    """
    if checkpoint:
        if TRAIN_RUN.match(str(checkpoint)) and not Path(checkpoint).exists():
            if not best_checkpoint(store_root, checkpoint).is_file():
                raise BeexpError(
                    f"checkpoint={checkpoint}: no training run of that id with a "
                    f"{BEST_CHECKPOINT} in {Path(store_root) / CHECKPOINTS_DIR}"
                )
            return _from_run(store_root, checkpoint, f"training run {checkpoint}")
        path = Path(checkpoint)
        if not path.is_file():
            what = "is a folder" if path.is_dir() else "does not exist"
            raise BeexpError(
                f"checkpoint={checkpoint}: {what}; give a .pt file or a training run id "
                "(train-<ablation>-<hash>)"
            )
        return from_file(path, method)
    try:
        _, run_id = newest_best_checkpoint(store_root, ablation, scorers, observation)
        return _from_run(store_root, run_id, f"newest training run in {store_root}")
    except BeexpError as no_run:
        from beexp.agents.shipped import shipped_checkpoint

        found = shipped_checkpoint(scorers, prefer=method, observation=observation)
        if found is None:
            raise no_run from None
        path, name, entry = found
        run_id = entry.get("run_id") or None
        if ablation is not None and ablation_of(run_id) != ablation:
            raise no_run from None
        how = f"shipped model {name!r} (SHA-256 verified)"
        tag = _shipped_tag(name, method)
        return ModelSource(str(path), entry["sha256"], run_id, ablation_of(run_id), tag, how)
