"""Learner settings of the DQN (thesis §4.4), free of torch so configs load without it."""

from __future__ import annotations

import typing
from dataclasses import dataclass

from beexp.errors import BeexpError

LOSSES = ("huber", "mse")
ALGORITHMS = ("dqn", "rollout")
# Learner settings added after the first training runs, each with the value that keeps the
# learner as it was: a run's identity leaves such a setting out while it holds that value
# (:func:`beexp.experiment.train_job.TrainJob.run_id`), so earlier run ids stay valid.
NEUTRAL_LEARNER = {"algorithm": "dqn", "label_share": 0.25}
RUNTIME_SETTINGS = ("device", "threads")  # where a run computes, not what: never in its id


def learner_identity(settings: dict) -> dict:
    """The learner settings that make a training run's numbers (its run id's ``dqn`` part):
    ``settings`` (``train.*``) without the runtime ones and the neutral values."""
    return {
        k: v
        for k, v in settings.items()
        if k not in RUNTIME_SETTINGS and NEUTRAL_LEARNER.get(k, object()) != v
    }


DEVICES = ("auto", "cpu", "cuda")
DISCOUNTS = ("decision", "step")


@dataclass
class DQNConfig:
    """Learner settings (``train.*`` in the configs; the ablation sets dueling/prioritized).

    Attributes:
        algorithm: ``dqn``: Double DQN from the replay (thesis §4.4); ``rollout``: Q fitted to
            Monte-Carlo returns of every candidate of sampled decisions, each candidate tried
            on a copy of the env and the episode finished by the nearest frontier (one step
            of policy improvement over it; a policy that chooses candidates only,
            docs/frontier-policy.md).
        label_share: (``rollout``) the share of decisions whose candidates are tried.
        episodes: training episodes (thesis: 3000).
        gamma: discount factor γ.
        discount: ``decision``: γ per decision (the thesis' DQN); ``step``: γ^Δsteps, Δsteps
            the decision's motion steps (semi-MDP discounting; a decision lasts 1-27 steps).
        lr: Adam learning rate; fused_adam: use the fused Adam kernel (3× faster on CPU).
        batch_size: transitions per update.
        buffer_capacity: replay slots (≈ 20 kB each for the thesis observation on 100 × 100 grids).
        learning_starts: decisions collected before the first update.
        train_frequency: decisions between gradient phases (default 4, as DQN as published;
            chosen by an equal-wall-clock comparison, docs/train.md).
        gradient_steps: updates in each gradient phase: after decision d, with d ≥
            ``learning_starts`` and d a multiple of ``train_frequency``.
        target_update: updates between target-network copies.
        eps_start, eps_end, eps_fraction: ε-greedy, linear from start to end over this
            fraction of the training episodes, then constant.
        per_alpha, per_beta0, per_eps: PER priority exponent, initial importance exponent β
            (annealed linearly to 1 over training) and the ε added to |δ|.
        loss: ``huber`` (smooth L1, δ = 1; default) or ``mse``.
        grad_clip: max gradient norm.
        hidden: width of the fully connected layer.
        reward_scale: rewards are multiplied by this before learning (returns are logged
            unscaled); keeps Q values near 1 so the Huber loss is not always linear.
        device: ``auto`` (CUDA when present, else CPU), ``cpu`` or ``cuda``.
        bf16: bfloat16 autocast for the forward/backward passes: ``true``, ``false`` or
            ``null`` (the default: on where the device computes bfloat16 natively — CUDA with
            bf16, a CPU with AVX512-BF16 or AMX —, off elsewhere,
            :func:`beexp.agents.dqn.native_bf16`). Where native, 1.7× the fp32 updates per
            second and a better policy for the same time; where emulated (an AVX2-only CPU),
            ~11× slower than fp32 per update (docs/train.md).
        threads: torch CPU threads (0: leave torch's default).
        checkpoint_every: episodes between checkpoints (and training-table writes).
        eval_every: episodes between greedy validations (0: none); ``best.pt`` is the network
            of the validation with the fewest mean steps among those with the highest success
            rate, and the last network when there is none.
        eval_episodes: validation episodes (fixed seeds of their own stream, the same at every
            validation, never a training or ``beexp eval`` episode: :mod:`beexp.experiment.seeds`).
    """

    algorithm: str = NEUTRAL_LEARNER["algorithm"]
    label_share: float = NEUTRAL_LEARNER["label_share"]
    episodes: int = 3000
    gamma: float = 0.99
    discount: str = "decision"
    lr: float = 1e-4
    fused_adam: bool = True
    batch_size: int = 32
    buffer_capacity: int = 100_000
    learning_starts: int = 1000
    train_frequency: int = 4
    gradient_steps: int = 1
    target_update: int = 1000
    eps_start: float = 1.0
    eps_end: float = 0.05
    eps_fraction: float = 0.5
    per_alpha: float = 0.6
    per_beta0: float = 0.4
    per_eps: float = 1e-3
    loss: str = "huber"
    grad_clip: float = 1.0
    hidden: int = 512
    reward_scale: float = 0.01
    device: str = "auto"
    bf16: typing.Optional[bool] = None  # noqa: UP045 (OmegaConf reads typing.Optional)
    threads: int = 0
    checkpoint_every: int = 25
    eval_every: int = 100
    eval_episodes: int = 20

    def __post_init__(self):
        if self.loss not in LOSSES:
            raise BeexpError(f"train.loss={self.loss!r}: allowed {', '.join(LOSSES)}")
        if self.device not in DEVICES:
            raise BeexpError(f"train.device={self.device!r}: allowed {', '.join(DEVICES)}")
        for name in (
            "episodes",
            "batch_size",
            "buffer_capacity",
            "train_frequency",
            "gradient_steps",
            "target_update",
            "checkpoint_every",
            "eval_episodes",
            "hidden",
        ):
            if getattr(self, name) < 1:
                raise BeexpError(f"train.{name}={getattr(self, name)}: must be >= 1")
        if self.algorithm not in ALGORITHMS:
            raise BeexpError(f"train.algorithm={self.algorithm!r}: allowed {', '.join(ALGORITHMS)}")
        if not 0 < self.label_share <= 1:
            raise BeexpError(f"train.label_share={self.label_share}: must lie in (0, 1]")
        if self.discount not in DISCOUNTS:
            raise BeexpError(f"train.discount={self.discount!r}: allowed {', '.join(DISCOUNTS)}")
        if self.eval_every < 0:
            raise BeexpError(f"train.eval_every={self.eval_every}: must be >= 0 (0: none)")
        if self.threads < 0:
            raise BeexpError(
                f"train.threads={self.threads}: must be >= 0 (0: torch's default; N: N threads)"
            )
        if not 0 <= self.gamma < 1:
            raise BeexpError(f"train.gamma={self.gamma}: must lie in [0, 1)")
        if not self.lr > 0:
            raise BeexpError(f"train.lr={self.lr}: must be > 0")
        if not 0 <= self.eps_end <= self.eps_start <= 1 or not 0 < self.eps_fraction <= 1:
            raise BeexpError(
                f"train.eps_start={self.eps_start}, eps_end={self.eps_end}, eps_fraction="
                f"{self.eps_fraction}: need 0 <= end <= start <= 1 and 0 < fraction <= 1"
            )
