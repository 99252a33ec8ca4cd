"""Eval jobs: paired episodes of one method, in parallel, into the result store.

A job (:class:`beexp.experiment.eval_job.EvalJob`) is identified by what determines its
numbers — method, env settings, seed, checkpoint — hashed into its ``run_id``; ``episodes``,
``workers`` and the progress bar are not part of it. Re-running a job therefore resumes it:
only episodes missing from the store are run. Episode *i* is reset with :func:`episode_seed`
(seed, i), whatever ``workers`` is (:mod:`beexp.experiment.workers`), so every method sees the
same maps and starts; its rows are :mod:`beexp.experiment.episode_rows`.
"""

from __future__ import annotations

import sys

import pandas as pd

from beexp.errors import BeexpError, os_error_text
from beexp.experiment import workers
from beexp.experiment.episode_rows import chunk_frames
from beexp.experiment.eval_job import EvalJob
from beexp.experiment.provenance import failed_status, now, run_row
from beexp.experiment.seeds import episode_seed
from beexp.experiment.store import CHUNK_EPISODES, Store, chunk_of
from beexp.sim.env import SIMULATION_VERSION


def run_eval(job: EvalJob) -> pd.DataFrame:
    """Run the job's missing episodes into the store; returns the job's episodes table.

    The whole job holds the run's lock (:meth:`beexp.experiment.store.Store.job_lock`): a second
    process
    of the same job exits with one line. The runs row ends ``complete``, or ``failed: <reason>``
    when the job raised; only a process killed outright leaves ``running`` behind, and the next
    job of the run (which can take the lock, so no process holds it) rewrites it.
    """
    workers.check_first_map(job)
    try:
        store = Store(job.store_root)
        with store.job_lock(job.run_id):
            return _run_eval_locked(job, store)
    except OSError as exc:  # a full disk, a read-only store: the chunks written are kept
        raise BeexpError(_store_error(job, exc)) from None


def _store_error(job: EvalJob, exc: OSError) -> str:
    """One line for a store that could not be written or read: the path and the error."""
    return (
        f"store.root={job.store_root}: {os_error_text(exc)}; the episodes already stored are "
        "kept, and the same command resumes the job"
    )


def _run_eval_locked(job: EvalJob, store: Store) -> pd.DataFrame:
    run_id = job.run_id
    store.drop_unfinished_chunks(run_id)
    done = store.done_episodes(run_id)
    todo = [i for i in range(job.episodes) if i not in done]
    # Chunks are re-run whole, so a partly written chunk is finished with the same file names.
    todo_chunks = sorted({chunk_of(i) for i in todo})
    tasks = [
        (i, episode_seed(job.seed, i))
        for c in todo_chunks
        for i in range(c * CHUNK_EPISODES, min((c + 1) * CHUNK_EPISODES, job.episodes))
    ]
    row = run_row(
        run_id,
        "eval",
        method=job.label,
        method_config=job.method.name,
        policy=job.method.policy,
        scorers=job.method.scorers,
        env=job.env_label,
        simulation=SIMULATION_VERSION,
        map_name=job.map_source,
        # never below the episodes already in the store (a re-run with fewer keeps them)
        episodes=max(job.episodes, max(done) + 1 if done else 0),
        seed=job.seed,
        config_yaml=job.config_yaml,
        **job.model_columns,
    )
    if tasks:
        store.write_run(run_id, row)
        try:
            _run_tasks(job, store, run_id, tasks, todo_chunks)
        except BaseException as exc:  # also KeyboardInterrupt: the row must not stay "running"
            row.update(status=failed_status(exc), updated_at=now())
            try:
                store.write_run(run_id, row)
            except OSError:  # a full disk: the row stays "running", the next job rewrites it
                pass
            raise
    row.update(status="complete", updated_at=now())
    store.write_run(run_id, row)
    episodes = store.load("episodes", run_id=run_id)
    return episodes[episodes["episode"] < job.episodes].sort_values("episode")


def _run_tasks(job: EvalJob, store: Store, run_id: str, tasks, todo_chunks) -> None:
    """Run ``tasks`` and write each chunk when whole; log one line when done.

    The bar is :func:`beexp.experiment.progress.progress_bar` (drawn on a terminal only).
    """
    import time

    from beexp.experiment.progress import log_job_done, progress_bar

    pending: dict[int, dict] = {}
    chunk_sizes = {
        c: min((c + 1) * CHUNK_EPISODES, job.episodes) - c * CHUNK_EPISODES for c in todo_chunks
    }
    start = time.perf_counter()
    bar = progress_bar(
        len(tasks), job.method.name, job.progress, leave=False, unit="ep", file=sys.stderr
    )
    try:
        for episode, tables in workers.results(job, tasks):
            chunk = chunk_of(episode)
            pending.setdefault(chunk, {})[episode] = tables
            if len(pending[chunk]) == chunk_sizes[chunk]:
                store.write_chunk(run_id, chunk, chunk_frames(pending.pop(chunk)))
            bar.update()
    finally:
        bar.close()
    log_job_done(job.method.name, len(tasks), time.perf_counter() - start, job.store_root)
