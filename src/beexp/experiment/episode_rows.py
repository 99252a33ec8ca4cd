"""The store rows of an eval episode: its ``episodes`` row and its ``decisions``,
``alpha_choices`` and ``steps`` columns (:func:`episode_tables`), and a chunk's tables from
its episodes' parts (:func:`chunk_frames`), in the columns of
:data:`beexp.experiment.schema.SCHEMAS`."""

from __future__ import annotations

import pandas as pd

from beexp.experiment.eval_job import EvalJob
from beexp.experiment.rollout import EpisodeResult
from beexp.sim.env import SIMULATION_VERSION
from beexp.sim.records import stored_columns


def episode_tables(job: EvalJob, episode: int, seed: int, result: EpisodeResult):
    """One episode's part of the episodes, decisions, alpha_choices and steps tables: the
    episode's row (a dict), then the other three as columns (name → values, all of one
    length), which :func:`chunk_frames` joins a chunk at a time. The result's and its
    decision records' fields carry the column names (:meth:`EpisodeResult.row`,
    :func:`beexp.sim.records.stored_columns`)."""
    key = {"run_id": job.run_id, "method": job.label, "episode": episode}
    episode_row = {
        **key,
        "env": job.env_label,
        "simulation": SIMULATION_VERSION,
        **job.model_columns,
        **result.row(),
    }
    ds = result.decisions
    decisions = {
        **_repeated(key, len(ds)),
        "decision": list(range(len(ds))),
        **{name: [getattr(d, name) for d in ds] for name in stored_columns()},
    }
    picks = [(i, a, cell) for i, d in enumerate(ds) for a, cell in d.alpha_choices.items()]
    choices = {
        **_repeated(key, len(picks)),
        "decision": [i for i, _, _ in picks],
        "alpha": [a for _, a, _ in picks],
        "row": [cell[0] for _, _, cell in picks],
        "col": [cell[1] for _, _, cell in picks],
    }
    steps = {
        **_repeated(key, result.steps),
        "step": list(range(1, result.steps + 1)),
        "coverage": list(result.step_coverage),
        "map_entropy": list(result.step_entropy),
    }
    return episode_row, decisions, choices, steps


def _repeated(key: dict, n: int) -> dict:
    """The key columns of ``n`` rows."""
    return {name: [value] * n for name, value in key.items()}


def chunk_frames(chunk: dict[int, tuple]) -> dict[str, pd.DataFrame]:
    """A chunk's tables from its episodes' parts (:func:`episode_tables`), in episode order.
    Columns are joined as lists: a frame per episode or from row dicts costs the parent
    process more than it can spare beside the workers."""
    episodes = [chunk[i] for i in sorted(chunk)]
    frames = {"episodes": pd.DataFrame([e[0] for e in episodes])}
    for table, position in (("decisions", 1), ("alpha_choices", 2), ("steps", 3)):
        parts = [e[position] for e in episodes]
        frames[table] = pd.DataFrame(
            {name: [v for part in parts for v in part[name]] for name in parts[0]}
        )
    return frames
