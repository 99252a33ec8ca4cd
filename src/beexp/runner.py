"""Eval jobs: paired episodes of one method, in parallel, into the result store.

A job is identified by what determines its numbers — method, env settings, seed, checkpoint —
hashed into its ``run_id``; ``episodes``, ``workers`` and the progress bar are not part of it.
Re-running a job therefore resumes it: only episodes missing from the store are run.
Episode *i* is reset with :func:`episode_seed` (seed, i), whatever ``workers`` is, so every
method sees the same maps and starts.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import importlib.metadata
import json
import multiprocessing
import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from beexp.env import COVERAGE_THRESHOLDS, SIMULATION_VERSION
from beexp.errors import BeexpError
from beexp.methods import Method, make_policy
from beexp.rollout import EpisodeResult, make_env, policy_rng, run_episode
from beexp.seeds import check_seed, episode_seed
from beexp.store import CHUNK_EPISODES, Store, check_store_root, chunk_of, file_digest

PACKAGES = ("beexp", "numpy", "scipy", "numba", "gymnasium", "scikit-learn", "hydra-core", "torch")


@dataclass(frozen=True)
class EvalJob:
    """A validated eval job (see :class:`beexp.config.EvalSchema` for the fields)."""

    method: Method
    env_kwargs: dict
    env_choice: str
    episodes: int
    seed: int
    workers: int
    store_root: str
    checkpoint: str | None
    checkpoint_source: str  # where ``checkpoint`` came from (method=model), "" otherwise
    progress: bool
    config_yaml: str

    @classmethod
    def from_config(cls, cfg: DictConfig, method_name: str, env_choice: str) -> EvalJob:
        """Check every value and build the job; raises a one-line BeexpError before any work.

        Args:
            cfg: a composed :class:`beexp.config.EvalSchema` config.
            method_name, env_choice: the names of the chosen method and env configs.
        """
        for name in ("episodes", "workers"):
            if cfg[name] < 1:
                raise BeexpError(f"{name}={cfg[name]}: must be >= 1")
        check_seed(cfg.seed)
        check_store_root(cfg.store.root)
        method = Method(method_name, tuple(cfg.method.scorers), str(cfg.method.policy))
        env_kwargs = OmegaConf.to_container(cfg.env, resolve=True)
        # Building the env validates every setting (and loads a map file) now.
        env = make_env(method, **env_kwargs)
        # Only a trained model reads a checkpoint; for the others (e.g. a sweep over
        # method=model,alpha_0.2 checkpoint=PATH) it is ignored and not part of the run id.
        checkpoint, checkpoint_source = None, ""
        if method.policy == "model":
            from beexp.agents.shipped import resolve_model_checkpoint

            checkpoint, checkpoint_source = resolve_model_checkpoint(
                cfg.store.root, method.scorers, cfg.checkpoint
            )
        make_policy(method, policy_rng(0), checkpoint, env.observation_space.shape)
        env.close()
        return cls(
            method=method,
            env_kwargs=env_kwargs,
            env_choice=env_choice,
            episodes=int(cfg.episodes),
            seed=int(cfg.seed),
            workers=int(cfg.workers),
            store_root=str(cfg.store.root),
            checkpoint=checkpoint,
            checkpoint_source=checkpoint_source,
            progress=bool(cfg.progress),
            config_yaml=OmegaConf.to_yaml(cfg, resolve=True),
        )

    @property
    def identity(self) -> dict:
        return {
            "kind": "eval",
            "simulation": SIMULATION_VERSION,
            "method": {
                "name": self.method.name,
                "scorers": list(self.method.scorers),
                "policy": self.method.policy,
            },
            "env": self.env_kwargs,
            "seed": self.seed,
            "checkpoint": None if self.checkpoint is None else _file_digest(self.checkpoint),
        }

    @property
    def run_id(self) -> str:
        digest = hashlib.sha1(json.dumps(self.identity, sort_keys=True).encode()).hexdigest()
        return f"eval-{self.method.name}-{digest[:10]}"


def _file_digest(path) -> str:
    """sha1 of a file: a retrained checkpoint at the same path is another job."""
    return file_digest(path, "sha1")


def episode_tables(job_run_id: str, method: str, episode: int, seed: int, result: EpisodeResult):
    """The rows of one episode for the episodes, decisions and steps tables."""
    t = result.time_to_coverage
    episode_row = {
        "run_id": job_run_id,
        "method": method,
        "episode": episode,
        "seed": seed,
        "start_row": result.start[0],
        "start_col": result.start[1],
        "return": result.return_,
        "steps": result.steps,
        "decision_steps": result.decision_steps,
        "path_m": result.path_m,
        "ent_per_step": result.entropy_gain_per_step,
        "return_per_decision": result.return_per_decision,
        "final_coverage": result.final_coverage,
        **{f"t{round(100 * k)}": t[k] for k in COVERAGE_THRESHOLDS},
        "outcome": result.outcome,
        "wall_s": result.wall_s,
    }
    decisions = []
    for index, d in enumerate(result.decisions):
        row = {
            "run_id": job_run_id,
            "method": method,
            "episode": episode,
            "decision": index,
            "step": d["steps"],
            "action": d["action"],
            "alpha": d["alpha"],
            "scorer": d["scorer"],
            "coverage": d["coverage"],
            "map_entropy": d["map_entropy"],
            "n_candidates": d["n_candidates"],
            "chosen_row": -1 if d["candidate"] is None else d["candidate"][0],
            "chosen_col": -1 if d["candidate"] is None else d["candidate"][1],
            "utility": d["utility"],
            "reward": d["reward"],
            "goal_reached": d["goal_reached"],
            "replans": d["replans"],
        }
        for alpha, cell in d["alpha_choices"].items():
            row[f"best_row_alpha_{alpha}"] = cell[0]
            row[f"best_col_alpha_{alpha}"] = cell[1]
        decisions.append(row)
    steps = {
        "run_id": job_run_id,
        "method": method,
        "episode": episode,
        "step": np.arange(1, result.steps + 1),
        "coverage": result.step_coverage,
        "map_entropy": result.step_entropy,
    }
    return episode_row, decisions, steps


# -------------------------------------------------------------- episode workers (processes)
_WORKER: dict = {}


def _init_worker(method: Method, env_kwargs: dict, run_id: str, checkpoint) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER.update(
        env=make_env(method, **env_kwargs), method=method, run_id=run_id, checkpoint=checkpoint
    )


def _run_one(task: tuple[int, int]):
    episode, seed = task
    env, method = _WORKER["env"], _WORKER["method"]
    result = run_episode(env, method, seed, _WORKER["checkpoint"])
    return episode, episode_tables(_WORKER["run_id"], method.name, episode, seed, result)


def package_versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_commit() -> str | None:
    """The checkout's commit (``-dirty`` with uncommitted changes); None outside a checkout."""

    def git(*args):
        return subprocess.run(
            ["git", *args],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
            check=False,
        )

    try:
        head, status = (
            git("rev-parse", "HEAD"),
            git("status", "--porcelain", "--untracked-files=no"),
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + ("-dirty" if status.stdout.strip() else "")


def run_eval(job: EvalJob) -> pd.DataFrame:
    """Run the job's missing episodes into the store; returns the job's episodes table.

    The whole job holds the run's lock (:meth:`beexp.store.Store.job_lock`): a second process
    of the same job exits with one line. The runs row ends ``complete``, or ``failed: <reason>``
    when the job raised; only a process killed outright leaves ``running`` behind, and the next
    job of the run (which can take the lock, so no process holds it) rewrites it.
    """
    store = Store(job.store_root)
    with store.job_lock(job.run_id):
        return _run_eval_locked(job, store)


def failed_status(exc: BaseException) -> str:
    """``failed: <the exception's first line>`` for a runs row."""
    text = str(exc).strip().splitlines()
    return f"failed: {type(exc).__name__}: {text[0] if text else ''}"[:300]


def _run_eval_locked(job: EvalJob, store: Store) -> pd.DataFrame:
    from tqdm import tqdm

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
    run_row = {
        "run_id": run_id,
        "kind": "eval",
        "method": job.method.name,
        "env": job.env_choice,
        "ablation": "",
        "policy": job.method.policy,
        "checkpoint": job.checkpoint or "",
        "checkpoint_sha1": _file_digest(job.checkpoint) if job.checkpoint else "",
        "status": "running",
        # never below the episodes already in the store (a re-run with fewer keeps them)
        "episodes": max(job.episodes, max(done) + 1 if done else 0),
        "seed": job.seed,
        "config": job.config_yaml,
        "versions": json.dumps(package_versions()),
        "git_commit": git_commit() or "",
        "host": platform.node(),
        "updated_at": dt.datetime.now(dt.UTC).isoformat(),
    }
    if tasks:
        store.write_run(run_id, run_row)
        try:
            _run_tasks(job, store, run_id, tasks, todo_chunks, tqdm)
        except BaseException as exc:  # also KeyboardInterrupt: the row must not stay "running"
            run_row.update(
                status=failed_status(exc), updated_at=dt.datetime.now(dt.UTC).isoformat()
            )
            store.write_run(run_id, run_row)
            raise
    run_row.update(status="complete", updated_at=dt.datetime.now(dt.UTC).isoformat())
    store.write_run(run_id, run_row)
    episodes = store.load("episodes", run_id=run_id)
    return episodes[episodes["episode"] < job.episodes].sort_values("episode")


def _run_tasks(job: EvalJob, store: Store, run_id: str, tasks, todo_chunks, tqdm) -> None:
    pending: dict[int, dict] = {}
    chunk_sizes = {
        c: min((c + 1) * CHUNK_EPISODES, job.episodes) - c * CHUNK_EPISODES for c in todo_chunks
    }
    bar = tqdm(
        total=len(tasks),
        desc=job.method.name,
        disable=not job.progress,
        file=sys.stderr,
        leave=False,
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


def _results(job: EvalJob, run_id: str, tasks):
    arguments = (job.method, job.env_kwargs, run_id, job.checkpoint)
    if job.workers == 1:
        _init_worker(*arguments)
        yield from map(_run_one, tasks)
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(job.workers, _init_worker, arguments) as pool:
        yield from pool.imap(_run_one, tasks)


def _frames(chunk: dict[int, tuple]) -> dict[str, pd.DataFrame]:
    episodes = [chunk[i] for i in sorted(chunk)]
    return {
        "episodes": pd.DataFrame([e[0] for e in episodes]),
        "decisions": pd.DataFrame([row for e in episodes for row in e[1]]),
        "steps": pd.concat([pd.DataFrame(e[2]) for e in episodes], ignore_index=True),
    }


def summary(episodes: pd.DataFrame) -> str:
    """Mean ± sd of steps, path, return and coverage, and the success rate, as a text table."""
    columns = [
        ("steps", "steps"),
        ("path_m", "path m"),
        ("return", "return"),
        ("final_coverage", "coverage"),
    ]
    lines = []
    header = f"{'method':<18}{'n':>5}" + "".join(f"{title:>18}" for _, title in columns)
    lines.append(header + f"{'success':>9}")
    for method, group in episodes.groupby("method", sort=False):
        cells = "".join(
            f"{group[c].mean():>10.2f} ± {group[c].std(ddof=0):<5.2f}" for c, _ in columns
        )
        success = (group["outcome"] == "success").mean()
        lines.append(f"{method:<18}{len(group):>5}{cells}{success:>9.2f}")
    return "\n".join(lines)
