"""The processes that play an eval job's episodes: a pool per process and worker count, kept
for the later jobs of a multirun (they skip starting workers and loading the kernels again);
a worker builds its env once per job. ``workers=1`` plays in this process."""

from __future__ import annotations

import atexit
import multiprocessing
import os
import sys

from beexp.experiment.episode_rows import episode_tables
from beexp.experiment.eval_job import EvalJob
from beexp.experiment.rollout import make_env, run_episode
from beexp.experiment.seeds import episode_seed

_WORKER: dict = {}  # in a worker: the job whose env it holds ("job") and that env ("env")
_POOLS: dict = {}  # workers → a pool kept for the jobs of this process (a multirun's)
_ATEXIT: list = []  # close_pools, once registered


def init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def run_one(task: tuple[EvalJob, int, int]):
    """Episode ``episode`` of ``job`` with ``seed``; a worker builds its env once per job."""
    job, episode, seed = task
    if _WORKER.get("job") is None or _WORKER["job"].run_id != job.run_id:
        _WORKER.clear()  # the last job's env first: two maps' worth of scratch at most
        _WORKER.update(env=make_env(job.method, **job.episode_env_kwargs), job=job)
    result = run_episode(_WORKER["env"], job.method, seed, job.checkpoint)
    return episode, episode_tables(job, episode, seed, result)


def check_first_map(job: EvalJob) -> None:
    """Reset an env of the job with episode 0's seed, so that a map the episodes cannot use
    (nowhere to start, a budget out of range) is one line before anything is written to the
    store. The env is kept as this process's env of the job (:func:`run_one`), so a fixed or
    file map is set up once."""
    _WORKER.clear()
    env = make_env(job.method, **job.episode_env_kwargs)
    env.reset(seed=episode_seed(job.seed, 0))
    _WORKER.update(env=env, job=job)


def results(job: EvalJob, tasks):
    jobs = [(job, episode, seed) for episode, seed in tasks]
    workers = min(job.workers, len(jobs))  # no more processes than episodes left to run
    if workers == 1:
        init_worker()
        yield from map(run_one, jobs)
        return
    pool = worker_pool(workers)
    try:
        yield from pool.imap(run_one, jobs)
    except BaseException:  # a failed or interrupted job: its workers may still be busy
        _POOLS.pop(workers).terminate()
        raise


def worker_pool(workers: int):
    """A pool of ``workers`` processes, started once per process and kept for its later jobs:
    the jobs of a multirun (``-m``) skip starting workers and loading the kernels again. One
    pool at a time: a pool of another size is closed first."""
    if workers not in _POOLS:
        close_pools()
        _POOLS[workers] = process_context().Pool(workers, init_worker)
        if not _ATEXIT:
            _ATEXIT.append(atexit.register(close_pools))
    return _POOLS[workers]


def close_pools() -> None:
    for pool in _POOLS.values():
        pool.close()
        pool.join()
    _POOLS.clear()


def process_context():
    """``fork`` (workers start in ~0.1 s with every module imported) unless torch is loaded:
    its thread pools do not survive a fork, so a trained policy's workers are ``spawn``ed
    (~1.5 s each to import and build the env). Episodes do not depend on the choice. A fork
    pool started before torch was loaded stays safe: its workers import torch themselves."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context(
        "fork" if "fork" in methods and "torch" not in sys.modules else "spawn"
    )
