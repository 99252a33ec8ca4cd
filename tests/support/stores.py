"""Synthetic result stores: rows of the store's tables with plausible values, written with
:func:`beexp.files.write_atomic` into a folder (the ``beexp figures`` tests and the seed-group
tests build their stores with them); the tiny store of hand-picked numbers (``STEPS``,
:func:`tiny_episodes`), a synthetic training table and the eval job of a tiny real run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from beexp.experiment.store import Store
from beexp.files import write_atomic
from beexp.sim.settings import ANALYSIS_ALPHAS
from support.jobs import compose_job

# A tiny store: 3 methods x 4 episodes with hand-picked numbers.
STEPS = {
    "alpha_0.2": [100, 110, 120, 130],
    "alpha_5.0": [120, 125, 150, 140],
    "random_alpha": [100, 130, 115, 160],
}
RETURNS = {
    "alpha_0.2": [600, 580, 560, 500],
    "alpha_5.0": [400, 450, 420, 380],
    "random_alpha": [500, 610, 520, 470],
}
OUTCOMES = {
    "alpha_0.2": ["success"] * 4,
    "alpha_5.0": ["success", "truncated", "success", "success"],
    "random_alpha": ["success", "success", "incomplete", "truncated"],
}


def episode_row(method, episode, **values):
    row = {
        "run_id": f"eval-{method}-test", "method": method, "episode": episode,
        "seed": 1000 + episode, "start_row": 10, "start_col": 20 + episode, "return": 500.0,
        "steps": 150, "n_decisions": 30, "path_m": 75.0, "ent_per_step": 45.0,
        "return_per_decision": 500.0 / 30, "final_coverage": 1.0,
        "t50": 40.0, "t90": 110.0, "t95": 130.0, "t98": 140.0, "outcome": "success", "wall_s": 0.1,
        "unsafe_free": 0.0, "false_occupied": 0.0, "misclassified": 0.0, "collisions": 0,
        "pose_error_m": 0.0,
    }  # fmt: skip
    row.update(values)
    row.setdefault("correct_coverage", row["final_coverage"])
    return row


def decision_rows(method, episode, alphas, steps):
    """Decision rows of one episode: alphas[i] used, steps[i] motion steps after decision i."""
    rows = []
    for i, (a, s) in enumerate(zip(alphas, steps, strict=True)):
        rows.append({"run_id": f"eval-{method}-test", "method": method, "episode": episode,
                     "decision": i, "step": s, "action": 0, "alpha": a,
                     "scorer": f"behavioral:{a}", "coverage": 0.5, "map_entropy": 100.0,
                     "n_candidates": 5, "chosen_row": 1, "chosen_col": 1, "utility": 1.0,
                     "reward": 1.0})  # fmt: skip
    return rows


def choice_rows(decisions, choices=None):
    """``alpha_choices`` rows of ``decisions``: choices[i][α] = (row, col), default (1, 1)."""
    rows = []
    for i, d in enumerate(decisions):
        for b in ANALYSIS_ALPHAS:
            cell = (1, 1) if choices is None or choices[i] is None else choices[i][b]
            rows.append({**{k: d[k] for k in ("run_id", "method", "episode", "decision")},
                         "alpha": b, "row": cell[0], "col": cell[1]})  # fmt: skip
    return rows


def write_store(
    root: Path,
    episodes: list[dict],
    decisions: list[dict] | None = None,
    runs: list[dict] | None = None,
    training: pd.DataFrame | None = None,
) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    Store(root).check_format(create=True)
    frame = pd.DataFrame(episodes)
    for run_id, part in frame.groupby("run_id"):
        write_atomic(root / "episodes" / f"part-{run_id}-c00000.parquet", part)
    if decisions:
        dec = pd.DataFrame(decisions)
        for run_id, part in dec.groupby("run_id"):
            write_atomic(root / "decisions" / f"part-{run_id}-c00000.parquet", part)
        choices = pd.DataFrame(choice_rows(decisions))
        for run_id, part in choices.groupby("run_id"):
            write_atomic(root / "alpha_choices" / f"part-{run_id}-c00000.parquet", part)
    for run in runs or []:
        write_atomic(root / "runs" / f"part-{run['run_id']}.parquet", pd.DataFrame([run]))
    if training is not None:
        write_atomic(root / "training" / "part-train.parquet", training)
    return root


def run_row(method, config=""):
    return {"run_id": f"eval-{method}-test", "kind": "eval", "method": method, "env": "default",
            "status": "complete", "episodes": 4, "seed": 0, "config": config}  # fmt: skip


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


def tiny_episodes():
    """The episode rows of the tiny store (``STEPS``, ``RETURNS``, ``OUTCOMES``)."""
    rows = []
    for method, steps in STEPS.items():
        for i, s in enumerate(steps):
            rows.append(
                episode_row(
                    method,
                    i,
                    steps=s,
                    **{"return": float(RETURNS[method][i])},
                    outcome=OUTCOMES[method][i],
                    path_m=0.5 * s,
                    final_coverage=0.9 + 0.02 * i,
                    t98=np.nan if OUTCOMES[method][i] == "truncated" else 140.0,
                )
            )
    return rows


def synthetic_training():
    """A training table of two ablations x 120 episodes with a trend in return and steps."""
    rng = np.random.default_rng(0)
    frames = []
    for k, ablation in enumerate(("dueling_per_coverage", "per_coverage")):
        e = np.arange(120)
        frames.append(pd.DataFrame({
            "run_id": f"train-{ablation}", "method": "model", "ablation": ablation, "episode": e,
            "return": 300 + e + rng.normal(0, 5, len(e)), "steps": 165 - 0.2 * e - k * 5.0,
            "n_decisions": 30.0, "epsilon": 1 - e / 120, "loss": 0.1, "q_mean": 1.0,
            "wall_s": 1.0,
        }))  # fmt: skip
    return pd.concat(frames, ignore_index=True)


def eval_job(root: Path, method: str):
    """The job of ``beexp eval`` with 2 episodes of at most 15 steps into ``root``."""
    return compose_job("eval", f"method={method}", "env.max_steps=15", "episodes=2",
                       "progress=false", f"store.root={root}")  # fmt: skip
