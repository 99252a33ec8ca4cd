"""Training curves from the ``training`` table (thesis Fig. 5.2, 5.3 and the ablation, Fig. 5.6).

Curves are per group: (method, ablation) for Fig. 5.2/5.3 and ablation for Fig. 5.6. When a
group has several training runs (seeds), their values are averaged per training episode
first; the smoothed curve is a trailing moving average over ``window`` episodes
(:func:`beexp.analysis.stats.moving_average`).
"""

from __future__ import annotations

import pandas as pd

from beexp.analysis.output import Table
from beexp.analysis.stats import moving_average


def _label(keys) -> str:
    keys = keys if isinstance(keys, tuple) else (keys,)
    return " · ".join(str(k) for k in keys)


def training_curves(training: pd.DataFrame, column: str, by, window: int) -> pd.DataFrame:
    """Per group and training episode: mean ``column`` over runs, and its moving average.

    Args:
        training: the training table.
        column: e.g. ``steps`` or ``return``.
        by: grouping column(s), e.g. ``["method", "ablation"]`` or ``"ablation"``.
        window: moving-average window in episodes.

    Returns:
        Columns group (label), episode, runs (runs averaged), value, smoothed; sorted by group
        and episode.
    """
    by = [by] if isinstance(by, str) else list(by)
    out = []
    for keys, group in training.groupby(by, sort=True, dropna=False):
        per_episode = group.groupby("episode")[column].agg(["mean", "size"]).sort_index()
        out.append(
            pd.DataFrame(
                {
                    "group": _label(keys),
                    "episode": per_episode.index.to_numpy(),
                    "runs": per_episode["size"].to_numpy(),
                    "value": per_episode["mean"].to_numpy(),
                    "smoothed": moving_average(per_episode["mean"].to_numpy(), window),
                }
            )
        )
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def validation_points(training: pd.DataFrame, column: str, by) -> pd.DataFrame:
    """The periodic greedy validation (``eval_steps``, ``eval_return``) per group and episode,
    averaged over runs; empty when the table has no such column or no validation."""
    by = [by] if isinstance(by, str) else list(by)
    if column not in training.columns:
        return pd.DataFrame(columns=["group", "episode", "value"])
    rows = training.dropna(subset=[column])
    out = [
        pd.DataFrame(
            {
                "group": _label(keys),
                "episode": (means := group.groupby("episode")[column].mean()).index.to_numpy(),
                "value": means.to_numpy(),
            }
        )
        for keys, group in rows.groupby(by, sort=True, dropna=False)
    ]
    return (
        pd.concat(out, ignore_index=True)
        if out
        else pd.DataFrame(columns=["group", "episode", "value"])
    )


def training_table(training: pd.DataFrame, window: int) -> Table:
    """Per (method, ablation): runs, episodes, and mean steps / return over the first and the last
    ``window`` training episodes (the start and the plateau of Fig. 5.2, 5.3, 5.6)."""
    rows = []
    for (method, ablation), group in training.groupby(["method", "ablation"], sort=True):
        episodes = sorted(group["episode"].unique())
        first = group[group["episode"].isin(episodes[:window])]
        last = group[group["episode"].isin(episodes[-window:])]
        rows.append(
            {
                "method": method,
                "ablation": ablation,
                "runs": group["run_id"].nunique(),
                "episodes": len(episodes),
                "steps_first": first["steps"].mean(),
                "steps_last": last["steps"].mean(),
                "return_first": first["return"].mean(),
                "return_last": last["return"].mean(),
            }
        )
    data = pd.DataFrame(rows)
    text = pd.DataFrame(
        index=pd.Index(
            [f"{m} · {a}" for m, a in zip(data["method"], data["ablation"], strict=True)],
            name="method · ablation",
        )
    )
    text["runs"] = data["runs"].astype(str).to_numpy()
    text["episodes"] = data["episodes"].astype(str).to_numpy()
    text[f"steps, first {window}"] = [f"{v:.1f}" for v in data["steps_first"]]
    text[f"steps, last {window}"] = [f"{v:.1f}" for v in data["steps_last"]]
    text[f"return, first {window}"] = [f"{v:.1f}" for v in data["return_first"]]
    text[f"return, last {window}"] = [f"{v:.1f}" for v in data["return_last"]]
    return Table(
        name="training",
        caption=(
            f"Training (thesis Fig. 5.2, 5.3, 5.6): mean steps and return over the first and the "
            f"last {window} training episodes."
        ),
        data=data,
        text=text,
    )
