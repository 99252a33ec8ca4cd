"""Eval jobs: paired episodes of one method, in parallel, into the result store.

A job is identified by what determines its numbers — method, env settings, seed, checkpoint —
hashed into its ``run_id``; ``episodes``, ``workers`` and the progress bar are not part of it.
Re-running a job therefore resumes it: only episodes missing from the store are run.
Episode *i* is reset with :func:`episode_seed` (seed, i), whatever ``workers`` is, so every
method sees the same maps and starts.
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
import sys
from dataclasses import dataclass
from functools import cached_property

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from beexp.errors import BeexpError, os_error_text
from beexp.experiment.config import env_settings
from beexp.experiment.methods import Method, make_policy
from beexp.experiment.policy_source import ModelSource, locate_checkpoint
from beexp.experiment.provenance import failed_status, make_run_id, now, run_row
from beexp.experiment.rollout import EpisodeResult, make_env, policy_rng, run_episode
from beexp.experiment.seeds import episode_seed
from beexp.experiment.store import CHUNK_EPISODES, Store, check_store_root, chunk_of
from beexp.files import file_digest
from beexp.formatting import mean_sd, sample_sd
from beexp.sim.env import SIMULATION_VERSION
from beexp.sim.settings import COVERAGE_THRESHOLDS, coverage_column, identity_settings


@dataclass(frozen=True)
class EvalJob:
    """A validated eval job (see :class:`beexp.experiment.config.EvalSchema` for the fields)."""

    method: Method
    env_kwargs: dict
    env_choice: str
    episodes: int
    seed: int
    workers: int
    store_root: str
    model: ModelSource | None  # the trained policy of a ``model`` method, None otherwise
    progress: bool
    config_yaml: str
    env_label: str  # env_choice with the command line's env.* overrides (runs.env)
    map_source: str  # where the maps come from (runs.map)

    @classmethod
    def from_config(
        cls,
        cfg: DictConfig,
        method_name: str,
        env_choice: str,
        ablation: str | None = None,
        env_label: str | None = None,
    ) -> EvalJob:
        """Check every value and build the job; raises a one-line BeexpError before any work.

        Args:
            cfg: a composed :class:`beexp.experiment.config.EvalSchema` config.
            method_name, env_choice: the names of the chosen method and env configs.
            ablation: the chosen ablation config, if any (``method=model`` then uses the
                newest training run of that ablation).
            env_label: the env's label for the store (default ``env_choice``).
        """
        check_store_root(cfg.store.root)  # episodes, workers, seed: jobs.check_config
        method = Method.from_spec(method_name, cfg.method)
        # A trained model's episodes earn the reward of the composed ablation (ablation=NAME).
        env_kwargs = method.env_kwargs(env_settings(cfg, ablation=method.policy == "model"))
        # Building the env validates every setting (and loads a map file) now.
        env = make_env(method, **env_kwargs)
        # Only a trained model reads a checkpoint or an ablation; for the others (e.g. a sweep
        # over method=model,alpha_0.2 checkpoint=PATH) they are ignored, not part of the run id.
        model = None
        if method.policy == "model":
            model = locate_checkpoint(
                cfg.store.root,
                method.name,
                method.scorers,
                cfg.checkpoint,
                ablation,
                env.unwrapped.config.observation,
            )
        make_policy(
            method,
            policy_rng(0),
            model and model.path,
            env.observation_space.shape,
            env.unwrapped.config.observation,
        )
        map_source = env.unwrapped.map_source
        env.close()
        return cls(
            method=method,
            env_kwargs=env_kwargs,
            env_choice=env_choice,
            episodes=int(cfg.episodes),
            seed=int(cfg.seed),
            workers=int(cfg.workers),
            store_root=str(cfg.store.root),
            model=model,
            progress=bool(cfg.progress),
            config_yaml=OmegaConf.to_yaml(cfg, resolve=True),
            env_label=env_label or env_choice,
            map_source=map_source,
        )

    @property
    def episode_env_kwargs(self) -> dict:
        """The env the episodes run in: ``env_kwargs``, and no observation
        (``observation=none``) for a policy that reads none; the episodes are the same."""
        if self.method.policy == "model":
            return self.env_kwargs
        return {**self.env_kwargs, "observation": "none"}

    @property
    def checkpoint(self) -> str | None:
        return self.model.path if self.model else None

    @property
    def label(self) -> str:
        """The method column of the job's rows: ``model@<policy>`` for a trained policy."""
        return self.model.method_label(self.method.name) if self.model else self.method.name

    @property
    def policy_columns(self) -> dict:
        """The policy's provenance, on the runs row and on every episode row."""
        m = self.model
        return {
            "ablation": m and m.ablation,
            "checkpoint": m and m.path,
            "checkpoint_sha256": m and m.sha256,
            "train_run": m and m.train_run,
        }

    @cached_property  # hashes the checkpoint file: once per job, not once per episode row
    def identity(self) -> dict:
        return {
            "kind": "eval",
            "simulation": SIMULATION_VERSION,
            "method": {
                "name": self.method.name,
                "scorers": list(self.method.scorers),
                "policy": self.method.policy,
            },
            "env": identity_settings(self.env_kwargs),
            "seed": self.seed,
            "checkpoint": None if self.checkpoint is None else _file_digest(self.checkpoint),
        }

    @cached_property
    def run_id(self) -> str:
        return make_run_id("eval", self.method.name, self.identity)


def _file_digest(path) -> str:
    """sha1 of a file: a retrained checkpoint at the same path is another job."""
    return file_digest(path, "sha1")


def episode_tables(job: EvalJob, episode: int, seed: int, result: EpisodeResult):
    """One episode's part of the episodes, decisions, alpha_choices and steps tables: the
    episode's row (a dict), then the other three as columns (name → values, all of one
    length), which :func:`_frames` joins a chunk at a time."""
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


# -------------------------------------------------------------- episode workers (processes)
_WORKER: dict = {}  # in a worker: the job whose env it holds ("job") and that env ("env")
_POOLS: dict = {}  # workers → a pool kept for the jobs of this process (a multirun's)
_ATEXIT: list = []  # _close_pools, once registered


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _run_one(task: tuple[EvalJob, int, int]):
    """Episode ``episode`` of ``job`` with ``seed``; a worker builds its env once per job."""
    job, episode, seed = task
    if _WORKER.get("job") is None or _WORKER["job"].run_id != job.run_id:
        _WORKER.clear()  # the last job's env first: two maps' worth of scratch at most
        _WORKER.update(env=make_env(job.method, **job.episode_env_kwargs), job=job)
    result = run_episode(_WORKER["env"], job.method, seed, job.checkpoint)
    return episode, episode_tables(job, episode, seed, result)


def run_eval(job: EvalJob) -> pd.DataFrame:
    """Run the job's missing episodes into the store; returns the job's episodes table.

    The whole job holds the run's lock (:meth:`beexp.experiment.store.Store.job_lock`): a second
    process
    of the same job exits with one line. The runs row ends ``complete``, or ``failed: <reason>``
    when the job raised; only a process killed outright leaves ``running`` behind, and the next
    job of the run (which can take the lock, so no process holds it) rewrites it.
    """
    _check_first_map(job)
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


def _check_first_map(job: EvalJob) -> None:
    """Reset an env of the job with episode 0's seed, so that a map the episodes cannot use
    (nowhere to start, a budget out of range) is one line before anything is written to the
    store. The env is kept as this process's env of the job (:func:`_run_one`), so a fixed or
    file map is set up once."""
    _WORKER.clear()
    env = make_env(job.method, **job.episode_env_kwargs)
    env.reset(seed=episode_seed(job.seed, 0))
    _WORKER.update(env=env, job=job)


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
        **job.policy_columns,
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
        for episode, tables in _results(job, run_id, tasks):
            chunk = chunk_of(episode)
            pending.setdefault(chunk, {})[episode] = tables
            if len(pending[chunk]) == chunk_sizes[chunk]:
                store.write_chunk(run_id, chunk, _frames(pending.pop(chunk)))
            bar.update()
    finally:
        bar.close()
    log_job_done(job.method.name, len(tasks), time.perf_counter() - start, job.store_root)


def _results(job: EvalJob, run_id: str, tasks):
    jobs = [(job, episode, seed) for episode, seed in tasks]
    workers = min(job.workers, len(jobs))  # no more processes than episodes left to run
    if workers == 1:
        _init_worker()
        yield from map(_run_one, jobs)
        return
    pool = _worker_pool(workers)
    try:
        yield from pool.imap(_run_one, jobs)
    except BaseException:  # a failed or interrupted job: its workers may still be busy
        _POOLS.pop(workers).terminate()
        raise


def _worker_pool(workers: int):
    """A pool of ``workers`` processes, started once per process and kept for its later jobs:
    the jobs of a multirun (``-m``) skip starting workers and loading the kernels again. One
    pool at a time: a pool of another size is closed first."""
    if workers not in _POOLS:
        _close_pools()
        _POOLS[workers] = _process_context().Pool(workers, _init_worker)
        if not _ATEXIT:
            _ATEXIT.append(atexit.register(_close_pools))
    return _POOLS[workers]


def _close_pools() -> None:
    for pool in _POOLS.values():
        pool.close()
        pool.join()
    _POOLS.clear()


def _process_context():
    """``fork`` (workers start in ~0.1 s with every module imported) unless torch is loaded:
    its thread pools do not survive a fork, so a trained policy's workers are ``spawn``ed
    (~1.5 s each to import and build the env). Episodes do not depend on the choice. A fork
    pool started before torch was loaded stays safe: its workers import torch themselves."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context(
        "fork" if "fork" in methods and "torch" not in sys.modules else "spawn"
    )


def _frames(chunk: dict[int, tuple]) -> dict[str, pd.DataFrame]:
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


def summary(episodes: pd.DataFrame) -> str:
    """Mean ± sample sd of steps, path, return and coverage (the sd to the mean's decimals,
    :func:`beexp.formatting.mean_sd`) and the success rate, as a text table."""
    columns = [
        ("steps", "steps"),
        ("path_m", "path m"),
        ("return", "return"),
        ("final_coverage", "coverage"),
    ]
    lines = []
    width = max([18, *(len(m) + 2 for m in episodes["method"].unique())])
    header = f"{'method':<{width}}{'n':>5}" + "".join(f"{title:>20}" for _, title in columns)
    lines.append(header + f"{'success':>9}")
    for method, group in episodes.groupby("method", sort=False):
        cells = "".join(f"{mean_sd(group[c].mean(), sample_sd(group[c])):>20}" for c, _ in columns)
        success = (group["outcome"] == "success").mean()
        lines.append(f"{method:<{width}}{len(group):>5}{cells}{success:>9.2f}")
    return "\n".join(lines)
