"""The store rows of an eval episode: its ``episodes`` row and its ``decisions``,
``alpha_choices`` and ``steps`` columns (:func:`episode_tables`), and a chunk's tables from
its episodes' parts (:func:`chunk_frames`), in the columns of
:data:`beexp.experiment.schema.SCHEMAS`."""

from __future__ import annotations

import pandas as pd

from beexp.experiment.eval_job import EvalJob
from beexp.experiment.rollout import EpisodeResult
from beexp.sim.env import SIMULATION_VERSION
from beexp.sim.settings import COVERAGE_THRESHOLDS, coverage_column


def episode_tables(job: EvalJob, episode: int, seed: int, result: EpisodeResult):
    """One episode's part of the episodes, decisions, alpha_choices and steps tables: the
    episode's row (a dict), then the other three as columns (name → values, all of one
    length), which :func:`chunk_frames` joins a chunk at a time."""
    key = {"run_id": job.run_id, "method": job.label, "episode": episode}
    t = result.time_to_coverage
    episode_row = {
        **key,
        "seed": seed,
        "env": job.env_label,
        "simulation": SIMULATION_VERSION,
        "map": result.map,
        "map_digest": result.map_digest,
        **job.policy_columns,
        "start_row": result.start[0],
        "start_col": result.start[1],
        "return": result.return_,
        "steps": result.steps,
        "decision_steps": result.decision_steps,
        "path_m": result.path_m,
        "ent_per_step": result.entropy_gain_per_step,
        "return_per_decision": result.return_per_decision,
        "final_coverage": result.final_coverage,
        **{coverage_column(k): t[k] for k in COVERAGE_THRESHOLDS},
        "outcome": result.outcome,
        "wall_s": result.wall_s,
    }
    ds = result.decisions
    chosen = [d["candidate"] or (None, None) for d in ds]
    decisions = {
        **_repeated(key, len(ds)),
        "decision": list(range(len(ds))),
        "step": [d["steps"] for d in ds],
        "action": [d["action"] for d in ds],
        "alpha": [d["alpha"] for d in ds],
        "scorer": [d["scorer"] for d in ds],
        "coverage": [d["coverage"] for d in ds],
        "map_entropy": [d["map_entropy"] for d in ds],
        "n_candidates": [d["n_candidates"] for d in ds],
        "chosen_row": [c[0] for c in chosen],
        "chosen_col": [c[1] for c in chosen],
        "utility": [d["utility"] for d in ds],
        "reward": [d["reward"] for d in ds],
        "goal_reached": [d["goal_reached"] for d in ds],
        "replans": [d["replans"] for d in ds],
    }
    picks = [(i, a, cell) for i, d in enumerate(ds) for a, cell in d["alpha_choices"].items()]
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
