"""``beexp train``: the DQN training loop, its training table and checkpoints (thesis §4.4).

One decision of the env is one transition; after every ``train_frequency``-th decision (once
``learning_starts`` are stored) the learner makes ``gradient_steps`` Double-DQN updates. Per
episode the ``training`` table gets one row (``beexp.experiment.schema.columns("training")``); every
``eval_every`` episodes the greedy network plays ``eval_episodes`` fixed validation episodes
(their own seed stream, :mod:`beexp.experiment.seeds`) and the row records the result.

Checkpointing, every ``checkpoint_every`` episodes, in this order: the episodes' training rows;
the replay arrays under a name of their own (``replay-e<episode>.npz``); ``latest.pt``, which
names its replay file; then older replay files are deleted. ``best.pt`` is written when a
validation improves on the best so far (most successes, then fewest mean steps), or at the end
when there is no validation. A kill at any point leaves ``latest.pt`` and the replay file it
names consistent, and a resume checks that they are (a mismatch is refused). An interrupted run
resumes from ``latest.pt`` with the same command and redoes only the episodes after it, bit for
bit.
"""

from __future__ import annotations

import copy
import json
import sys
import time
from collections import deque

import numpy as np
import pandas as pd
import torch

from beexp.agents.checkpoint import (
    check_compatible,
    load_checkpoint,
    load_network,
    save_checkpoint,
)
from beexp.agents.dqn import (
    linear_decay,
    make_optimizer,
    resolve_device,
    rollout_update,
    td_update,
)
from beexp.agents.policy import architecture, build_network, greedy_action
from beexp.agents.replay import LabelledTables, ReplayBuffer
from beexp.errors import BeexpError
from beexp.experiment.provenance import failed_status, now, run_row
from beexp.experiment.rollout import make_env, play_out, run_episode
from beexp.experiment.seeds import training_seed, validation_seed
from beexp.experiment.store import BEST_CHECKPOINT, LATEST_CHECKPOINT, Store, chunk_name
from beexp.experiment.tensorboard import open_board
from beexp.experiment.train_job import TrainJob
from beexp.files import write_with
from beexp.sim.env import SIMULATION_VERSION, ExplorationEnv

PROGRESS_WINDOW = 50  # episodes in the progress bar's moving averages


class Trainer:
    """Owns the env, networks, replay and RNG of one training run."""

    def __init__(self, job: TrainJob):
        self.job = job
        c = job.dqn
        if c.threads > 0:
            torch.set_num_threads(c.threads)
        self.device = resolve_device(c.device)
        self.env = make_env(job.method, **job.env_kwargs)
        self.validation_env = make_env(job.method, **job.env_kwargs)
        unwrapped = self.env.unwrapped
        self.n_actions = self.env.action_space.n
        shape = self.env.observation_space.shape
        self.arch = architecture(
            shape, self.n_actions, c.hidden, job.ablation.dueling, unwrapped.config.observation
        )
        # A candidate table is the whole state (no frame stack): the replay keeps it as it is.
        self.chooses_candidates = unwrapped.config.observation == "candidates"
        frame_stack = 1 if self.chooses_candidates else unwrapped.config.frame_stack
        self.frame_shape = (shape[0] // frame_stack, *shape[1:])
        torch.manual_seed(job.seed)
        self.rng = np.random.default_rng([job.seed, 0xD09])
        self.online = build_network(self.arch).to(self.device)
        self.target = copy.deepcopy(self.online)
        self.optimizer = make_optimizer(self.online, c, self.device)
        if c.algorithm == "rollout":
            self.replay = LabelledTables(c.buffer_capacity, shape)
        else:
            self.replay = ReplayBuffer(
                c.buffer_capacity,
                self.frame_shape,
                frame_stack,
                job.ablation.prioritized,
                c.per_alpha,
                c.per_eps,
                quantized=self.online.quantized,
            )
        self.episode = self.decisions = self.updates = 0
        self.steps_history: list[int] = []
        self.best_score = (float("inf"), float("inf"))  # (−success rate, mean steps)

    # ---------------------------------------------------------------------- persistence
    def _payload(self, latest: bool) -> dict:
        payload = {
            "architecture": self.arch,
            "scorers": list(self.job.method.scorers),
            "network": self.online.state_dict(),
            "run_id": self.job.run_id,
            "config": self.job.config_yaml,
            "episode": self.episode,
        }
        if latest:
            payload.update(
                target=self.target.state_dict(),
                optimizer=self.optimizer.state_dict(),
                decisions=self.decisions,
                updates=self.updates,
                rng=json.dumps(self.rng.bit_generator.state),
                torch_rng=torch.get_rng_state(),
                steps_history=list(self.steps_history),
                best_score=list(self.best_score),
                replay_position=self.replay.position,
                replay_size=self.replay.size,
                replay_file=self.replay_name(),
            )
        return payload

    def replay_name(self) -> str:
        return f"replay-e{self.episode:06d}.npz"

    def save(self, rows: list[dict]) -> None:
        """Checkpoint after ``rows`` (see the module docstring for the order and why)."""
        job, c = self.job, self.job.dqn
        folder = job.checkpoint_dir()
        chunk = (self.episode - 1) // c.checkpoint_every
        Store(job.store_root).write_table(
            "training", chunk_name(job.run_id, chunk), pd.DataFrame(rows)
        )
        replay_file = folder / self.replay_name()
        arrays = self.replay.state_arrays()

        def save_arrays(temporary):  # a handle: np.savez would append .npz to a path
            with open(temporary, "wb") as handle:
                np.savez(handle, **arrays)

        write_with(replay_file, save_arrays)
        if not c.eval_every and self.episode == c.episodes:  # no validation: the last network
            save_checkpoint(folder / BEST_CHECKPOINT, self._payload(latest=False))
        save_checkpoint(folder / LATEST_CHECKPOINT, self._payload(latest=True))
        for old in folder.glob("replay-e*.npz"):
            if old.name != replay_file.name:
                old.unlink()

    def resume(self) -> bool:
        """Restore from ``latest.pt`` if the run has one; returns whether it did.

        Raises:
            BeexpError: the replay file ``latest.pt`` names is missing or does not match it.
        """
        folder = self.job.checkpoint_dir()
        path = folder / LATEST_CHECKPOINT
        if not path.is_file():
            return False
        payload = load_checkpoint(path)
        check_compatible(payload, self.arch, self.job.method.scorers, path)
        replay_file = folder / str(payload.get("replay_file", "replay.npz"))
        if not replay_file.is_file():
            raise BeexpError(
                f"{path} names the replay file {replay_file.name}, which is missing: the run "
                "cannot resume; delete its checkpoint folder to start it again"
            )
        with np.load(replay_file, allow_pickle=False) as arrays:
            position, size = (int(v) for v in arrays["scalars"][:2])
            expected = int(payload["replay_position"]), int(payload["replay_size"])
            if (position, size) != expected:
                raise BeexpError(
                    f"{replay_file.name} holds replay position/size {position}/{size}, "
                    f"{path.name} expects {expected[0]}/{expected[1]}: refusing to resume"
                )
            self.replay.load_state_arrays(arrays)
        load_network(self.online, payload["network"], path)
        load_network(self.target, payload["target"], path)
        self.optimizer.load_state_dict(payload["optimizer"])
        self.episode, self.decisions = int(payload["episode"]), int(payload["decisions"])
        self.updates = int(payload["updates"])
        self.rng.bit_generator.state = json.loads(payload["rng"])
        torch.set_rng_state(payload["torch_rng"])
        self.steps_history = [int(s) for s in payload["steps_history"]]
        self.best_score = tuple(float(v) for v in payload["best_score"])
        return True

    def validate(self) -> dict:
        """The greedy network on the fixed validation episodes: mean steps, success, return."""
        job, c = self.job, self.job.dqn
        steps, success, returns = [], [], []

        def greedy(observation, info) -> int:
            return greedy_action(self.online, observation, self.device)

        self.online.eval()
        for i in range(c.eval_episodes):
            seed = validation_seed(job.seed, i)
            result = run_episode(self.validation_env, job.method, seed, policy=greedy)
            steps.append(result.steps)
            success.append(result.outcome == "success")
            returns.append(result.return_)
        self.online.train()
        return {
            "steps": float(np.mean(steps)),
            "success": float(np.mean(success)),
            "return": float(np.mean(returns)),
        }

    # --------------------------------------------------------------------------- loop
    def random_action(self, info: dict) -> int:
        """ε-greedy's random action: uniform over the actions, or over the candidate rows of
        the table (``info["action_mask"]``) when the policy chooses candidates."""
        if self.chooses_candidates:
            return int(self.rng.integers(max(1, int(info["action_mask"].sum()))))
        return int(self.rng.integers(self.n_actions))

    def label_decision(self, table: np.ndarray, losses: list, qs: list) -> None:
        """``train.algorithm=rollout``: with probability ``label_share``, the return of every
        candidate of this decision (:func:`candidate_returns`) joins the labelled tables, and
        from ``learning_starts`` labelled decisions on ``gradient_steps`` updates follow."""
        c = self.job.dqn
        if self.rng.random() >= c.label_share:
            return
        self.replay.add(table, candidate_returns(self.env.unwrapped) * c.reward_scale)
        if len(self.replay) < c.learning_starts:
            return
        for _ in range(c.gradient_steps):
            batch = self.replay.sample(c.batch_size, self.rng)
            out = rollout_update(self.online, self.optimizer, batch, c, self.device)
            losses.append(out["loss"])
            qs.append(out["q_mean"])
            self.updates += 1

    def run_episode(self) -> dict:
        job, c = self.job, self.job.dqn
        start = time.perf_counter()
        progress = self.episode / c.episodes
        epsilon = linear_decay(c.eps_start, c.eps_end, c.eps_fraction, progress)
        beta = c.per_beta0 + (1.0 - c.per_beta0) * progress
        obs, info = self.env.reset(seed=training_seed(job.seed, self.episode))
        rollout = c.algorithm == "rollout"
        if not rollout:
            self.replay.start_episode(obs[-self.frame_shape[0] :])
        losses, qs, total, done = [], [], 0.0, False
        while not done:
            if self.rng.random() < epsilon:
                action = self.random_action(info)
            else:
                action = greedy_action(self.online, obs, self.device)
            if rollout:
                self.label_decision(obs, losses, qs)
            steps_before = info["steps"]
            obs, reward, terminated, truncated, info = self.env.step(action)
            done = terminated or truncated
            duration = max(1, info["steps"] - steps_before)
            total += reward
            self.decisions += 1
            if rollout:
                continue
            # Truncation is stored as non-terminal: its target bootstraps (time is not state).
            self.replay.add(
                action, reward * c.reward_scale, terminated, obs[-self.frame_shape[0] :], duration
            )
            if self.decisions >= c.learning_starts and self.decisions % c.train_frequency == 0:
                for _ in range(c.gradient_steps):
                    batch = self.replay.sample(c.batch_size, beta, self.rng)
                    out = td_update(self.online, self.target, self.optimizer, batch, c, self.device)
                    self.replay.update_priorities(batch["index"], out["td_abs"])
                    losses.append(out["loss"])
                    qs.append(out["q_mean"])
                    self.updates += 1
                    if self.updates % c.target_update == 0:
                        self.target.load_state_dict(self.online.state_dict())
        if not rollout:
            self.replay.end_episode()
        self.steps_history.append(int(info["steps"]))
        row = {
            "run_id": job.run_id,
            "method": job.method.name,
            "ablation": job.ablation_name,
            "episode": self.episode,
            "return": total,
            "steps": int(info["steps"]),
            "n_decisions": int(info["n_decisions"]),
            "final_coverage": float(info["coverage"]),
            "epsilon": epsilon,
            "loss": float(np.mean(losses)) if losses else float("nan"),
            "q_mean": float(np.mean(qs)) if qs else float("nan"),
            "updates": self.updates,
            "eval_steps": float("nan"),
            "eval_success": float("nan"),
            "eval_return": float("nan"),
        }
        self.episode += 1
        if c.eval_every and (self.episode % c.eval_every == 0 or self.episode == c.episodes):
            validation = self.validate()
            row.update({f"eval_{k}": v for k, v in validation.items()})
            # best.pt: the most successful validation, then the fewest steps. Written now (a
            # resume from an older latest.pt redoes this validation and writes the same file).
            score = (-validation["success"], validation["steps"])
            if score < self.best_score:
                self.best_score = score
                save_checkpoint(job.checkpoint_dir() / BEST_CHECKPOINT, self._payload(latest=False))
        row["wall_s"] = time.perf_counter() - start
        return row


def candidate_returns(env: ExplorationEnv) -> np.ndarray:
    """(candidate_rows,) float32: the return of each row of the env's candidate table — the
    row's decision on a copy of the env (:meth:`ExplorationEnv.clone`), then row 0, the nearest
    frontier, at every later decision to the episode's end (Eq. 4.1's rewards, undiscounted);
    NaN on the rows without a candidate. The rollouts run in the simulator, as the head-room
    bound's do (docs/headroom.md); the policy trained on them reads only the table."""
    mask = env.action_mask()
    returns = np.full(len(mask), np.nan, np.float32)
    for row in np.flatnonzero(mask):
        trial = env.clone(observe=False)  # row 0 at every later decision: no table needed
        _, reward, terminated, truncated, info = trial.step(int(row))
        rest, _ = play_out(trial, 0, info, terminated or truncated)
        returns[row] = reward + rest
    return returns


def run_train(job: TrainJob) -> pd.DataFrame:
    """Train (or resume) the job to ``train.episodes``; returns its training table.

    Holds the run's lock for the whole job (a second process of it exits with one line); the
    runs row ends ``complete`` or ``failed: <reason>``.
    """
    store = Store(job.store_root)
    with store.job_lock(job.run_id):
        return _run_train_locked(job, store)


def _run_train_locked(job: TrainJob, store: Store) -> pd.DataFrame:
    from beexp.experiment.progress import progress_bar

    trainer = Trainer(job)
    trainer.resume()
    row = run_row(
        job.run_id,
        "train",
        method=job.method.name,
        method_config=job.method.name,
        policy=job.method.policy,
        scorers=job.method.scorers,
        env=job.env_label,
        simulation=SIMULATION_VERSION,
        map_name=trainer.env.unwrapped.map_source,
        episodes=job.dqn.episodes,
        seed=job.seed,
        config_yaml=job.config_yaml,
        ablation=job.ablation_name,
    )
    store.write_run(job.run_id, row)
    # on a terminal only: no carriage returns in a launcher's log
    bar = progress_bar(
        job.dqn.episodes,
        job.ablation_name,
        job.progress,
        initial=trainer.episode,
        unit="ep",
        file=sys.stderr,
    )
    board = open_board(job.tensorboard, job.store_root, job.run_id)
    try:
        _train_loop(job, trainer, bar, board)
    except BaseException as exc:  # also KeyboardInterrupt: the row must not stay "running"
        row.update(status=failed_status(exc), updated_at=now())
        store.write_run(job.run_id, row)
        raise
    finally:
        bar.close()
        if board is not None:
            board.close()
    row.update(status="complete", updated_at=now())
    store.write_run(job.run_id, row)
    return store.load("training", run_id=job.run_id).sort_values("episode")


def _train_loop(job: TrainJob, trainer: Trainer, bar, board=None) -> None:
    rows: list[dict] = []  # training rows since the last checkpoint
    returns: deque = deque(maxlen=PROGRESS_WINDOW)
    validated = "—"
    while trainer.episode < job.dqn.episodes:
        row = trainer.run_episode()
        rows.append(row)
        returns.append(row["return"])
        if np.isfinite(row["eval_steps"]):
            validated = f"{row['eval_steps']:.1f}/{100 * row['eval_success']:.0f}%"
        bar.set_postfix(
            eps=f"{row['epsilon']:.2f}",
            ret=f"{np.mean(returns):.0f}",
            steps=f"{np.mean(trainer.steps_history[-PROGRESS_WINDOW:]):.1f}",
            greedy=validated,
            upd=trainer.updates,
        )
        bar.update()
        if trainer.episode % job.dqn.checkpoint_every == 0 or trainer.episode == job.dqn.episodes:
            trainer.save(rows)
            if board is not None:  # after the store has them: a resume never writes a row twice
                board.write(rows)
            rows = []
