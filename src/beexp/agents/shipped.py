"""The trained policy shipped with beexp (``models/``): weights-only, checksummed, with a card.

``beexp eval method=model`` uses the newest training run's ``best.pt`` when the store holds
one, else the shipped checkpoint listed in ``models/MANIFEST.json`` for the method's action
set (:mod:`beexp.experiment.model_source`). A shipped file is a beexp checkpoint (``torch.load``
with ``weights_only=True``) whose network tensors are stored as float16 to keep it small; its
SHA-256 is checked against the manifest before it is used, so a corrupted or replaced file
fails with one line before any episode runs.

``python -m beexp.agents.shipped RUN_CHECKPOINT NAME`` exports a training run's ``best.pt``
into ``models/`` (file, manifest entry); the model card beside it is written by hand.
"""

from __future__ import annotations

import argparse
import json
from importlib import resources
from pathlib import Path

from beexp.errors import BeexpError
from beexp.files import file_digest

MANIFEST = "MANIFEST.json"


def models_dir() -> Path:
    """The shipped models folder (``beexp/models``, also ``models/`` in a checkout)."""
    return Path(str(resources.files("beexp") / "models"))


def sha256(path) -> str:
    return file_digest(path, "sha256")


def manifest(folder: Path | None = None) -> dict:
    """``{name: {file, sha256, scorers, ...}}`` of the shipped models (empty if none)."""
    path = (folder or models_dir()) / MANIFEST
    if not path.is_file():
        return {}
    return json.loads(path.read_text())


def shipped_checkpoint(
    scorers, folder: Path | None = None, prefer: str | None = None, observation: str = "full"
) -> tuple[Path, str, dict] | None:
    """The verified shipped checkpoint for the action set ``scorers`` and the ``observation``
    design (an entry without one is ``full``), its name and manifest entry, or None. Of
    several (e.g. ``model`` and ``model_office``), the one named ``prefer`` (the method's
    name), else the first by name.

    Raises:
        BeexpError: the file is missing or its SHA-256 differs from the manifest.
    """
    folder = folder or models_dir()
    entries = sorted(manifest(folder).items(), key=lambda item: (item[0] != prefer, item[0]))
    for name, entry in entries:
        if list(entry["scorers"]) != [str(s) for s in scorers]:
            continue
        if entry.get("observation", "full") != observation:
            continue
        path = folder / entry["file"]
        if not path.is_file():
            raise BeexpError(f"shipped model {name!r}: {path} is missing")
        digest = sha256(path)
        if digest != entry["sha256"]:
            raise BeexpError(
                f"shipped model {path}: SHA-256 {digest[:16]}… differs from the manifest's "
                f"{entry['sha256'][:16]}…: the file is corrupt or was replaced"
            )
        return path, name, entry
    return None


def export(checkpoint, name: str, folder: Path | None = None) -> Path:
    """Write a training checkpoint's network into ``folder`` as a small weights-only file."""
    import torch

    from beexp.agents.checkpoint import load_checkpoint, save_checkpoint

    folder = Path(folder or models_dir())
    payload = load_checkpoint(checkpoint)
    keep = ("architecture", "scorers", "run_id", "config", "episode")
    small = {key: payload[key] for key in keep if key in payload}
    small["network"] = {k: v.to(torch.float16) for k, v in payload["network"].items()}
    for key, tensor in small["network"].items():
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise BeexpError(
                f"checkpoint {str(checkpoint)!r}: non-finite weights ({key} holds NaN or inf "
                "in float16, whose largest value is 65504): not exported"
            )
    path = folder / f"{name}.pt"
    save_checkpoint(path, small)
    entries = manifest(folder)
    entries[name] = {
        "file": path.name,
        "sha256": sha256(path),
        "scorers": list(payload["scorers"]),
        "observation": payload.get("architecture", {}).get("observation", "full"),
        "run_id": payload.get("run_id", ""),
        "episode": int(payload.get("episode", -1)),
    }
    (folder / MANIFEST).write_text(json.dumps(entries, indent=2, sort_keys=True) + "\n")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description="Export a trained checkpoint into models/.")
    parser.add_argument("checkpoint")
    parser.add_argument("name")
    parser.add_argument("--folder", default=None)
    args = parser.parse_args()
    path = export(args.checkpoint, args.name, args.folder and Path(args.folder))
    print(f"{path} ({path.stat().st_size / 1e6:.1f} MB), sha256 {sha256(path)}")


if __name__ == "__main__":
    main()
