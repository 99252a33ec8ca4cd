"""What the analysis reads from the result store (thesis §5: 500 paired episodes per method).

Only the store is read, through :func:`beexp.experiment.store.load`: ``episodes``, ``decisions``,
``alpha_choices``, ``runs`` and the optional ``training`` table (one row per training episode,
written by ``beexp train``; the analysis uses run_id, method, ablation, episode, steps and
return). Columns: :mod:`beexp.experiment.schema`.

Selection rules:

- Only eval runs are analysed (``runs.kind == "eval"``, when the runs table is there).
- Method labels: a trained policy is stored as ``model@<policy>``; a name without ``@``
  (``model`` in ``methods``, ``reference``, ``expected``) stands for the one label of that
  base name (:func:`resolve_method`).
- ``methods`` (a list) keeps those methods in that order; a listed method that is not in the
  store is skipped with a note. By default every method is kept, in the order of
  ``expected`` (thesis Table 5.1) and then by name.
- ``env_label`` keeps the episodes of one env label (``default``, ``default[p_free=0.25]``).
- A method must come from one run: pairing by episode index is only meaningful within one
  env/seed. When a method has several runs, ``runs`` (a list of run ids) picks among them;
  ``runs`` leaves the methods it names no run of untouched.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from beexp.errors import BeexpError
from beexp.experiment.store import CorruptStoreError, load

TRAINING_TABLE = "training"


@dataclass
class StoreData:
    """The analysed part of a store.

    Attributes:
        root: the store root.
        methods: analysed methods, in display order.
        episodes: their episodes (one run per method).
        decisions: their decisions, or None when the store has no decisions table.
        choices: their ``alpha_choices`` rows, or None when the store has none.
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
    choices: pd.DataFrame | None = None
    notes: list[str] = field(default_factory=list)


def _optional(root: Path, table: str, **filters) -> pd.DataFrame | None:
    """The table, or None when the store has none; a corrupt file of it is still an error."""
    try:
        return load(root, table, **filters)
    except CorruptStoreError:
        raise
    except BeexpError:
        return None


def load_runs(root: Path) -> pd.DataFrame | None:
    """The whole ``runs`` table (eval and training runs), or None when the store has none."""
    return _optional(Path(root), "runs")


def load_training(root: Path) -> pd.DataFrame | None:
    """The ``training`` table, or None when the store has none (or it is empty)."""
    frame = _optional(root, TRAINING_TABLE)
    return frame if frame is not None and len(frame) else None


def method_base(label: str) -> str:
    """The method config a label comes from: ``model@run`` → ``model``."""
    return label.split("@", 1)[0]


def resolve_method(name: str, labels) -> str | None:
    """The label among ``labels`` that ``name`` means: itself, or for a name without ``@`` the
    single label of that base name (the first, in ``labels`` order, if there are several)."""
    labels = list(labels)
    if name in labels:
        return name
    if "@" not in name:
        based = [label for label in labels if method_base(label) == name]
        if based:
            return based[0]
    return None


def display_order(methods, expected=()) -> list[str]:
    """``methods`` ordered as in ``expected`` (Table 5.1; by base name), then by name."""
    rank = {name: i for i, name in enumerate(expected)}

    def key(m):
        return (rank.get(m, rank.get(method_base(m), len(rank))), m)

    return sorted(set(methods), key=key)


def load_store(root, methods=None, runs=None, expected=(), env=None) -> StoreData:
    """Read and select what the analysis uses; raises a one-line BeexpError on bad input.

    Args:
        root: the store root folder.
        methods: optional list of methods to keep, in display order.
        runs: optional list of run ids: a method with a listed run keeps only its listed runs
            (needed when a method has several), the others are kept whole.
        expected: the methods the full analysis expects (Table 5.1); those absent get a note.
        env: keep only episodes of this env label (``episodes.env``); None: every env.
    """
    root = Path(root)
    if not root.is_dir():
        raise BeexpError(f"store.root={root}: no such folder (run `beexp eval` first)")
    episodes = load(root, "episodes")
    notes = []
    run_table = load_runs(root)
    if run_table is not None and "kind" in run_table:
        eval_runs = run_table.loc[run_table["kind"] == "eval", "run_id"]
        episodes = episodes[episodes["run_id"].isin(eval_runs)]
        if episodes.empty:
            raise BeexpError(f"the store at {root} has no eval episodes")
    if env is not None:
        envs = sorted(episodes["env"].unique())
        if env not in envs:
            raise BeexpError(f"env_label={env}: no eval episodes of it in the store at {root} "
                             f"(it holds {', '.join(envs)})")  # fmt: skip
        episodes = episodes[episodes["env"] == env]
    if runs is not None:
        episodes = _pick_runs(episodes, list(runs), root)
    present = display_order(episodes["method"].unique(), expected)
    if methods is not None:
        wanted = list(dict.fromkeys(methods))
        missing = [m for m in wanted if resolve_method(m, present) is None]
        if missing:
            notes.append(f"Not in the store, skipped: {', '.join(missing)}.")
        present = [
            m for m in dict.fromkeys(resolve_method(m, present) for m in wanted) if m is not None
        ]
        if not present:
            raise BeexpError(
                f"methods={wanted}: none is in the store at {root} "
                f"(it holds {', '.join(display_order(episodes['method'].unique(), expected))})"
            )
        episodes = episodes[episodes["method"].isin(present)]
    else:
        missing = [m for m in expected if resolve_method(m, present) is None]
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
    # Keep only decisions of episodes whose chunk is complete (its episodes row exists).
    keys = episodes[["run_id", "episode"]]
    decisions = _optional(root, "decisions", run_id=run_ids)
    if decisions is not None:
        decisions = decisions.merge(keys, on=["run_id", "episode"], how="inner")
    else:
        notes.append("The store has no decisions table: α composition and agreement skipped.")
    choices = _optional(root, "alpha_choices", run_id=run_ids)
    if choices is not None:
        choices = choices.merge(keys, on=["run_id", "episode"], how="inner")
    episodes = episodes.sort_values(["method", "episode"]).reset_index(drop=True)
    return StoreData(
        root=root,
        methods=present,
        episodes=episodes,
        decisions=decisions,
        runs=run_table,
        training=load_training(root),
        choices=choices,
        notes=notes,
    )


def _pick_runs(episodes: pd.DataFrame, runs: list[str], root: Path) -> pd.DataFrame:
    """Keep only the listed runs of the methods they belong to; other methods stay whole."""
    unknown = [r for r in runs if r not in set(episodes["run_id"])]
    if unknown:
        raise BeexpError(
            f"runs={runs}: {', '.join(unknown)} not an eval run in the store at {root} "
            f"(it holds {', '.join(sorted(episodes['run_id'].unique()))})"
        )
    picked = set(episodes.loc[episodes["run_id"].isin(runs), "method"])
    keep = ~episodes["method"].isin(picked) | episodes["run_id"].isin(runs)
    return episodes[keep]
