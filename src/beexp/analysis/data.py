"""What the analysis reads from the result store (thesis §5: 500 paired episodes per method).

Only the store is read, through :func:`beexp.store.load`: ``episodes``, ``decisions``, ``runs``
and the optional ``training`` table (one row per training episode, written by ``beexp train``;
columns ``beexp.agents.trainer.TRAINING_COLUMNS``; the analysis uses run_id, method, ablation,
episode, steps and return).

Selection rules:

- Only eval runs are analysed (``runs.kind == "eval"``, when the runs table is there).
- ``methods`` (a list) keeps those methods in that order; a listed method that is not in the
  store is skipped with a note. By default every method is kept, in the order of
  ``expected`` (thesis Table 5.1) and then by name.
- A method must come from one run: pairing by episode index is only meaningful within one
  env/seed. When a method has several runs, ``runs`` (a list of run ids) must pick them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from beexp.errors import BeexpError
from beexp.store import load

TRAINING_TABLE = "training"


@dataclass
class StoreData:
    """The analysed part of a store.

    Attributes:
        root: the store root.
        methods: analysed methods, in display order.
        episodes: their episodes (one run per method).
        decisions: their decisions, or None when the store has no decisions table.
        runs: one row per analysed run (None without a runs table).
        training: the training table, or None.
        notes: what was left out and why, for the report.
    """

    root: Path
    methods: list[str]
    episodes: pd.DataFrame
    decisions: pd.DataFrame | None
    runs: pd.DataFrame | None
    training: pd.DataFrame | None
    notes: list[str] = field(default_factory=list)


def _optional(root: Path, table: str, **filters) -> pd.DataFrame | None:
    try:
        return load(root, table, **filters)
    except BeexpError:
        return None


def load_training(root: Path) -> pd.DataFrame | None:
    """The ``training`` table, or None when the store has none (or it is empty)."""
    frame = _optional(root, TRAINING_TABLE)
    return frame if frame is not None and len(frame) else None


def display_order(methods, expected=()) -> list[str]:
    """``methods`` ordered as in ``expected`` (Table 5.1), then the others by name."""
    rank = {name: i for i, name in enumerate(expected)}
    return sorted(set(methods), key=lambda m: (rank.get(m, len(rank)), m))


def load_store(root, methods=None, runs=None, expected=()) -> StoreData:
    """Read and select what the analysis uses; raises a one-line BeexpError on bad input.

    Args:
        root: the store root folder.
        methods: optional list of methods to keep, in display order.
        runs: optional list of run ids to keep (needed when a method has several runs).
        expected: the methods the full analysis expects (Table 5.1); those absent get a note.
    """
    root = Path(root)
    if not root.is_dir():
        raise BeexpError(f"store.root={root}: no such folder (run `beexp eval` first)")
    episodes = load(root, "episodes", run_id=runs)
    if episodes.empty:
        raise BeexpError(
            f"the store at {root} has no episodes" + (f" for runs={runs}" if runs else "")
        )
    notes = []
    run_table = _optional(root, "runs", run_id=runs)
    if run_table is not None and "kind" in run_table:
        eval_runs = run_table.loc[run_table["kind"] == "eval", "run_id"]
        episodes = episodes[episodes["run_id"].isin(eval_runs)]
        if episodes.empty:
            raise BeexpError(f"the store at {root} has no eval episodes")
    present = display_order(episodes["method"].unique(), expected)
    if methods is not None:
        wanted = list(dict.fromkeys(methods))
        missing = [m for m in wanted if m not in present]
        if missing:
            notes.append(f"Not in the store, skipped: {', '.join(missing)}.")
        present = [m for m in wanted if m in present]
        if not present:
            raise BeexpError(
                f"methods={wanted}: none is in the store at {root} "
                f"(it holds {', '.join(display_order(episodes['method'].unique(), expected))})"
            )
        episodes = episodes[episodes["method"].isin(present)]
    else:
        missing = [m for m in expected if m not in present]
        if missing:
            notes.append(f"Methods of Table 5.1 not in the store, skipped: {', '.join(missing)}.")
    per_method = episodes.groupby("method")["run_id"].unique()
    several = {m: sorted(ids) for m, ids in per_method.items() if len(ids) > 1}
    if several:
        method, ids = next(iter(sorted(several.items())))
        raise BeexpError(
            f"method {method} has {len(ids)} runs in the store ({', '.join(ids)}): "
            f"pick one per method with runs=[...]"
        )
    run_ids = sorted(episodes["run_id"].unique())
    if run_table is not None:
        run_table = run_table[run_table["run_id"].isin(run_ids)].reset_index(drop=True)
        status = (
            run_table["status"] if "status" in run_table else pd.Series("complete", run_table.index)
        )
        unfinished = run_table.loc[status != "complete", "method"]
        if len(unfinished):
            notes.append(
                f"Runs still running or interrupted (their finished chunks are used): "
                f"{', '.join(sorted(unfinished))}."
            )
    decisions = _optional(root, "decisions", run_id=run_ids)
    if decisions is not None:
        # Keep only decisions of episodes whose chunk is complete (its episodes row exists).
        keys = episodes[["run_id", "episode"]]
        decisions = decisions.merge(keys, on=["run_id", "episode"], how="inner")
    else:
        notes.append("The store has no decisions table: α composition and agreement skipped.")
    episodes = episodes.sort_values(["method", "episode"]).reset_index(drop=True)
    return StoreData(
        root=root,
        methods=present,
        episodes=episodes,
        decisions=decisions,
        runs=run_table,
        training=load_training(root),
        notes=notes,
    )
