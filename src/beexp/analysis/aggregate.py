"""Aggregate statistics over training runs and episodes, as Agarwal et al. (2021, "Deep RL at
the edge of the statistical precipice") define them and their `rliable` package computes
them: the interquartile mean (IQM), bootstrap intervals (rliable's stratified one and the
runs-and-tasks one our scores need), the probability of improvement and performance
profiles.

A score matrix is (runs, tasks): one row per independent training run (seed) of a method,
one column per task. Here a task is an evaluation episode — the same map and start for every
method (``episode_seed``) — so columns pair across methods; a heuristic is one run. rliable
1.2.0 itself does not import beside pandas 3 (its ``arch`` dependency fails in
``deprecate_kwarg``), so these are numpy implementations of its definitions, tested against
direct computations on fixed data (tests/test_aggregate.py).

Lower steps are better: pass ``-steps`` (or a normalised score where higher is better) so
that "improvement" and the profiles read as in rliable.
"""

from __future__ import annotations

import numpy as np
from scipy import stats


def iqm(scores) -> float:
    """Interquartile mean of every score (rliable ``aggregate_iqm``): the mean of the middle
    50 % after sorting, ``scipy.stats.trim_mean(·, 0.25)`` over the flattened matrix (it cuts
    ⌊n/4⌋ scores from each end)."""
    return float(stats.trim_mean(np.asarray(scores, np.float64).ravel(), 0.25))


def bootstrap_interval(
    scores,
    statistic=iqm,
    rng: np.random.Generator | None = None,
    reps: int = 2000,
    confidence: float = 0.95,
    scheme: str = "runs_and_tasks",
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over a (runs, tasks) score matrix (a
    statistic that returns an array gets a pointwise interval: two arrays).

    Schemes:

    * ``runs_and_tasks`` (the default here): whole runs (rows) and whole tasks (columns) are
      drawn with replacement. One trained network plays every episode, so a run's scores are
      correlated across the tasks and must move together; the episodes are a sample of
      starts and maps, so they are drawn too (a single run, a heuristic, still gets the
      episodes' spread). Conservative: on independent scores its variance is about the sum
      of the two one-way bootstraps'.
    * ``stratified`` (rliable's ``StratifiedBootstrap``): the runs are drawn within each task
      independently, the tasks fixed: right when each task's runs are separate trainings, as
      in a benchmark of games, not when one run plays every task.
    """
    scores = np.asarray(scores, np.float64)
    if scores.ndim != 2 or 0 in scores.shape:
        raise ValueError(f"scores: need a non-empty (runs, tasks) matrix, got shape {scores.shape}")
    if scheme not in ("runs_and_tasks", "stratified"):
        raise ValueError(f"scheme {scheme!r}: allowed runs_and_tasks, stratified")
    rng = np.random.default_rng(0) if rng is None else rng
    runs, tasks = scores.shape
    values = []
    for _ in range(reps):
        if scheme == "stratified":
            rows = rng.integers(runs, size=(runs, tasks))
            values.append(statistic(scores[rows, np.arange(tasks)[None, :]]))
        else:
            rows, columns = rng.integers(runs, size=runs), rng.integers(tasks, size=tasks)
            values.append(statistic(scores[np.ix_(rows, columns)]))
    alpha = (1 - confidence) / 2
    lo, hi = np.quantile(np.asarray(values, np.float64), [alpha, 1 - alpha], axis=0)
    if np.ndim(lo):  # a statistic with one value per point (a profile): pointwise intervals
        return lo, hi
    return float(lo), float(hi)


def two_group_interval(
    x,
    y,
    statistic,
    rng: np.random.Generator | None = None,
    reps: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic(x, y)`` for two methods' (runs, tasks)
    score matrices over the same tasks, e.g. the difference of their IQMs or the probability
    of improvement of one over the other: each method's runs are drawn with replacement on
    their own (they are separate trainings), the tasks once for both (an episode is the same
    map and start for every method), as in :func:`bootstrap_interval`'s ``runs_and_tasks``."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if x.ndim != 2 or y.ndim != 2 or 0 in x.shape or 0 in y.shape or x.shape[1] != y.shape[1]:
        raise ValueError(f"x, y: need (runs, tasks) matrices over the same tasks, got "
                         f"shapes {x.shape} and {y.shape}")  # fmt: skip
    rng = np.random.default_rng(0) if rng is None else rng
    tasks = x.shape[1]
    values = []
    for _ in range(reps):
        columns = rng.integers(tasks, size=tasks)
        rows_x, rows_y = rng.integers(len(x), size=len(x)), rng.integers(len(y), size=len(y))
        values.append(statistic(x[np.ix_(rows_x, columns)], y[np.ix_(rows_y, columns)]))
    alpha = (1 - confidence) / 2
    lo, hi = np.quantile(np.asarray(values, np.float64), [alpha, 1 - alpha])
    return float(lo), float(hi)


def probability_of_improvement(x, y) -> float:
    """P(X > Y) (rliable ``probability_of_improvement``): for each task the Mann–Whitney
    probability that a run of X scores above a run of Y (ties count ½), averaged over tasks.

    Args:
        x, y: (runs_x, tasks) and (runs_y, tasks) score matrices over the same tasks.
    """
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"x and y need the same tasks: {x.shape[1]} and {y.shape[1]} columns")
    above = (x[:, None, :] > y[None, :, :]).mean(axis=(0, 1))
    ties = (x[:, None, :] == y[None, :, :]).mean(axis=(0, 1))
    return float(np.mean(above + 0.5 * ties))


def performance_profile(scores, taus) -> np.ndarray:
    """The score distribution of rliable's performance profiles: for each τ of ``taus`` the
    share of tasks with a score above τ, averaged over runs (``run_score_distribution``)."""
    scores = np.asarray(scores, np.float64)
    taus = np.asarray(taus, np.float64)
    return (scores[None, :, :] > taus[:, None, None]).mean(axis=2).mean(axis=1)


def performance_profile_interval(
    scores,
    taus,
    rng: np.random.Generator | None = None,
    reps: int = 2000,
    confidence: float = 0.95,
) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise percentile bootstrap band of :func:`performance_profile` at each τ:
    :func:`bootstrap_interval` (whole runs and whole tasks drawn) of the profile."""
    taus = np.atleast_1d(np.asarray(taus, np.float64))
    return bootstrap_interval(
        scores, lambda drawn: performance_profile(drawn, taus), rng, reps, confidence
    )
