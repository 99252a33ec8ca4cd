"""Re-simulate one stored episode and picture it (thesis Fig. 2.1).

The store keeps no maps or trajectories, but every episode is a pure function of its run's
resolved config (``runs.config``: the ``env`` settings and the method's ``scorers`` and
``policy``) and its reset ``seed``: the episode is replayed with the same env and the same
policy stream as :func:`beexp.experiment.rollout.run_episode`, and the replay is checked against
the stored
``steps`` and ``n_decisions``.

Methods with policy ``model`` need the trained checkpoint: the one given, else the file the
eval run used (``runs.checkpoint``); the replay's step check confirms it is the same policy.
Without a checkpoint file the method is skipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from beexp.errors import BeexpError
from beexp.experiment.methods import Method
from beexp.experiment.rollout import make_env, run_episode


@dataclass
class Snapshot:
    """A replayed episode.

    Attributes:
        method, episode, seed: what was replayed.
        steps, n_decisions: the replay's motion and decision steps.
        stored_steps, stored_n_decisions: the store's values for the episode.
        mid, end: (H, W, 3) uint8 renders (ground truth | belief | occupancy) at the first
            decision that reaches half the stored steps, and at the end.
        mid_info, end_info: (steps, decisions, coverage) at those renders.
        frames: GIF frames, one per decision (plus the start), as palette images.
        checkpoint: the model checkpoint used (None for other policies).
    """

    method: str
    episode: int
    seed: int
    steps: int
    n_decisions: int
    stored_steps: int
    stored_n_decisions: int
    mid: np.ndarray
    end: np.ndarray
    mid_info: tuple
    end_info: tuple
    frames: list = field(default_factory=list)
    checkpoint: str | None = None

    @property
    def matches(self) -> bool:
        return (self.steps, self.n_decisions) == (self.stored_steps, self.stored_n_decisions)


def run_settings(config_yaml: str) -> tuple[dict, list, str]:
    """(env settings, scorers, policy) from a run's resolved config YAML."""
    config = yaml.safe_load(config_yaml) or {}
    method = config.get("method") or {}
    if "scorers" not in method:
        raise BeexpError("the run's config has no method.scorers: it cannot be replayed")
    env = dict(config.get("env") or {})
    env.pop("scorers", None)  # the method supplies the env's scorers
    return env, list(method["scorers"]), str(method.get("policy", "constant"))


def eval_checkpoint(run: pd.Series) -> str | None:
    """The checkpoint file a ``model`` eval run used (None for other runs)."""
    value = run.get("checkpoint")
    return str(value) if isinstance(value, str) and value else None


def resolve_checkpoint(run: pd.Series, checkpoint: str | None) -> str:
    """The checkpoint to replay a ``model`` run with: ``checkpoint``, else the run's own file.

    Raises:
        BeexpError: neither is an existing file.
    """
    path = checkpoint or eval_checkpoint(run)
    if path is None or not Path(path).is_file():
        missing = f" ({path} is gone)" if path else ""
        raise BeexpError(
            f"policy 'model' needs its trained checkpoint{missing}: give "
            "snapshot.checkpoint=PATH to replay it"
        )
    return str(path)


def _gif_frame(image: np.ndarray, scale: float):
    from PIL import Image

    frame = Image.fromarray(image)
    if scale != 1.0:
        size = (max(1, round(frame.width * scale)), max(1, round(frame.height * scale)))
        frame = frame.resize(size, Image.Resampling.NEAREST)
    return frame.convert("P", palette=Image.Palette.ADAPTIVE, colors=255)


def replay_episode(
    run: pd.Series,
    episode: pd.Series,
    checkpoint: str | None = None,
    gif_scale: float = 0.5,
) -> Snapshot:
    """Replay ``episode`` of ``run`` with rendering (Fig. 2.1); one GIF frame per decision.

    Args:
        run: the run's row of the runs table (``config``, ``method``).
        episode: the episode's row of the episodes table (``seed``, ``steps``, ...).
        checkpoint: model checkpoint for policy ``model`` (default: the run's own file).
        gif_scale: GIF frames are the renders scaled by this factor.

    Raises:
        BeexpError: the episode cannot be replayed (no config, model without checkpoint, an
            env setting that no longer validates, a map file that is gone).
    """
    env_settings, _, _ = run_settings(run["config"])
    method_spec = (yaml.safe_load(run["config"]) or {})["method"]  # run_settings checked it
    method = Method.from_spec(str(run["method"]), method_spec)  # with its observation design
    seed = int(episode["seed"])
    checkpoint = resolve_checkpoint(run, checkpoint) if method.policy == "model" else None
    env = make_env(method, render_mode="rgb_array", **env_settings)
    frames, moments = [], {}
    half = int(episode["steps"]) / 2.0

    def record(info: dict) -> None:  # after the reset and after every decision
        image = env.render()
        frames.append(_gif_frame(image, gif_scale))
        moments["end"] = (image, (info["steps"], info["n_decisions"], info["coverage"]))
        if "mid" not in moments and info["steps"] >= half:
            moments["mid"] = moments["end"]

    try:  # the episode exactly as the store's (beexp.experiment.rollout.run_episode)
        result = run_episode(env, method, seed, checkpoint, on_step=record)
    finally:
        env.close()
    image, end_info = moments["end"]
    mid, mid_info = moments.get("mid", moments["end"])
    return Snapshot(
        method=method.name,
        episode=int(episode["episode"]),
        seed=seed,
        steps=result.steps,
        n_decisions=result.n_decisions,
        stored_steps=int(episode["steps"]),
        stored_n_decisions=int(episode["n_decisions"]),
        mid=mid,
        end=image,
        mid_info=mid_info,
        end_info=end_info,
        frames=frames,
        checkpoint=checkpoint,
    )


def save_gif(snapshot: Snapshot, path, frame_ms: int = 250) -> None:
    """Write the replay's frames as an animated GIF (looping, ``frame_ms`` per frame)."""
    first, *rest = snapshot.frames
    first.save(path, format="GIF", save_all=True, append_images=rest, duration=frame_ms, loop=0)


def save_png(image: np.ndarray, path) -> None:
    """Write one render (H, W, 3) uint8 as PNG, pixel for pixel."""
    from PIL import Image

    Image.fromarray(image).save(path, format="PNG")
