"""DQN checkpoints: one torch file per checkpoint, loaded with ``weights_only=True``.

A checkpoint is a dict of tensors and plain values (no pickled objects):
``format``, ``architecture`` (observation, in_channels, shape, n_actions, hidden, dueling;
checkpoints from before the window design have no ``observation``: they read ``full``), ``scorers``
(the α set the actions stand for), ``network`` (state dict), ``run_id``, ``config`` (YAML);
the *latest* checkpoint of a training run adds ``target``, ``optimizer``, counters, RNG states,
the steps history and the replay position (the replay's arrays live beside it in
``replay.npz``).
"""

from __future__ import annotations

from pathlib import Path

import torch

from beexp.errors import BeexpError
from beexp.files import write_with

FORMAT = "beexp-dqn/1"


def save_checkpoint(path: Path, payload: dict) -> None:
    """Write ``payload`` to ``path`` atomically (:func:`beexp.files.write_with`)."""
    write_with(Path(path), lambda temporary: torch.save({"format": FORMAT, **payload}, temporary))


def load_checkpoint(path) -> dict:
    """Load a checkpoint safely (``weights_only=True``); a bad file raises a one-line error."""
    path = Path(path)
    if path.is_dir():
        raise BeexpError(f"checkpoint {str(path)!r} is a folder: give the .pt file")
    if not path.is_file():
        raise BeexpError(f"checkpoint {str(path)!r} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated zip, foreign pickle, unsafe globals, ...
        raise BeexpError(
            f"checkpoint {str(path)!r} cannot be read safely ({type(exc).__name__}): it is "
            "truncated, corrupt, or not a beexp checkpoint"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise BeexpError(f"checkpoint {str(path)!r} is not a beexp DQN checkpoint ({FORMAT})")
    return payload


def load_network(network, state_dict, path) -> None:
    """``network.load_state_dict(state_dict)``; a tensor of another shape is one line."""
    try:
        network.load_state_dict(state_dict)
    except (RuntimeError, KeyError, TypeError) as exc:
        lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
        detail = (lines[1:] or lines or [""])[0]
        raise BeexpError(
            f"checkpoint {str(path)!r} does not fit its recorded architecture: {detail[:160]}"
        ) from None


def check_compatible(payload: dict, architecture: dict, scorers, path) -> None:
    """Refuse a checkpoint whose observation design, network or α set differ from what the run
    needs."""
    saved = {"observation": "full", **payload.get("architecture", {})}
    if saved["observation"] != architecture["observation"]:
        raise BeexpError(
            f"checkpoint {str(path)!r} was trained on observation={saved['observation']!r}, "
            f"this run has observation={architecture['observation']!r}: set "
            f"env.observation={saved['observation']}"
        )
    if saved != architecture:
        differences = ", ".join(
            f"{k}={saved.get(k)!r} (need {v!r})"
            for k, v in architecture.items()
            if saved.get(k) != v
        )
        hint = ""
        if saved.get("shape") != architecture.get("shape") and saved["observation"] == "full":
            hint = " (a checkpoint of observation=full reads one map size, one of window any)"
        raise BeexpError(f"checkpoint {str(path)!r} has another architecture: {differences}{hint}")
    if list(payload.get("scorers", [])) != list(scorers):
        raise BeexpError(
            f"checkpoint {str(path)!r} was trained for actions {payload.get('scorers')}, "
            f"this run needs {list(scorers)}"
        )
