"""Run one episode of a method through the env and summarise it (metrics of thesis §5.1.1)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from beexp import ENV_ID
from beexp.experiment.methods import Method, make_policy
from beexp.sim.records import DecisionRecord
from beexp.sim.settings import COVERAGE_THRESHOLDS, coverage_column


@dataclass
class EpisodeResult:
    """One episode's outcome, under the names of the result store's ``episodes`` columns
    (:meth:`row`; ``return_`` because ``return`` is a Python keyword).

    Attributes:
        seed: the episode seed given to ``env.reset``.
        start_row, start_col: the start cell.
        map, map_digest: the map's source and identity (``beexp.sim.maps.world.World``).
        return_: sum of decision rewards.
        steps, n_decisions: motion steps and decisions.
        path_m: path driven, metres.
        ent_per_step: Shannon map-entropy reduction per motion step, nats.
        final_coverage: coverage (0–1) at the end.
        correct_coverage, unsafe_free, false_occupied, misclassified: the final belief against
            the ground truth (:meth:`beexp.sim.env.ExplorationEnv.map_accuracy`, docs/noise.md).
        collisions: motion steps the ground truth cut short.
        pose_error_m: the final distance between the believed and the true position, metres.
        time_to_coverage: threshold → first motion step with coverage ≥ threshold, NaN if
            never reached (censored): the columns t50 … t98.
        outcome: ``success``, ``incomplete`` or ``truncated``.
        wall_s: wall time of the episode.
        decisions: the env's record of every decision (:class:`DecisionRecord`).
        step_coverage, step_entropy: coverage and map entropy after every motion step.
    """

    seed: int
    start_row: int = -1
    start_col: int = -1
    map: str = ""
    map_digest: str = ""
    return_: float = 0.0
    steps: int = 0
    n_decisions: int = 0
    path_m: float = 0.0
    ent_per_step: float = 0.0
    final_coverage: float = 0.0
    correct_coverage: float = 0.0
    unsafe_free: float = 0.0
    false_occupied: float = 0.0
    misclassified: float = 0.0
    collisions: int = 0
    pose_error_m: float = 0.0
    time_to_coverage: dict = field(default_factory=dict)
    outcome: str = "running"
    wall_s: float = 0.0
    decisions: list[DecisionRecord] = field(default_factory=list)
    step_coverage: list = field(default_factory=list)
    step_entropy: list = field(default_factory=list)

    @property
    def return_per_decision(self) -> float:
        return self.return_ / self.n_decisions if self.n_decisions else math.nan

    def row(self) -> dict:
        """The episode's columns of the ``episodes`` table (those the job adds aside)."""
        t = self.time_to_coverage
        return {
            "seed": self.seed,
            "map": self.map,
            "map_digest": self.map_digest,
            "start_row": self.start_row,
            "start_col": self.start_col,
            "return": self.return_,
            "steps": self.steps,
            "n_decisions": self.n_decisions,
            "path_m": self.path_m,
            "ent_per_step": self.ent_per_step,
            "return_per_decision": self.return_per_decision,
            "final_coverage": self.final_coverage,
            **{coverage_column(k): t[k] for k in COVERAGE_THRESHOLDS},
            "correct_coverage": self.correct_coverage,
            "unsafe_free": self.unsafe_free,
            "false_occupied": self.false_occupied,
            "misclassified": self.misclassified,
            "collisions": self.collisions,
            "pose_error_m": self.pose_error_m,
            "outcome": self.outcome,
            "wall_s": self.wall_s,
        }


def time_to_coverage(step_coverage) -> dict[float, float]:
    """Threshold of :data:`COVERAGE_THRESHOLDS` → the first motion step (1-based) whose
    coverage reaches it (§5.1.1's t50 … t98), NaN if none does (censored)."""
    coverage = np.asarray(step_coverage)
    out = {}
    for threshold in COVERAGE_THRESHOLDS:
        reached = np.flatnonzero(coverage >= threshold)
        out[threshold] = float(reached[0] + 1) if len(reached) else math.nan
    return out


def play_out(env, action: int, info: dict, done: bool) -> tuple[float, dict]:
    """(sum of the rewards, last info) of stepping ``env`` with ``action`` at every decision
    until the episode ends (nothing when ``done``; ``info``: the last step's)."""
    total = 0.0
    while not done:
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        done = terminated or truncated
    return total, info


def make_env(method: Method, **env_kwargs) -> gym.Env:
    """The exploration env with ``method``'s scorers as its actions (and its observation
    design, when it has one: :meth:`Method.env_kwargs`)."""
    return gym.make(ENV_ID, scorers=list(method.scorers), **method.env_kwargs(env_kwargs))


def policy_rng(seed: int) -> np.random.Generator:
    """The policy's random stream of episode ``seed``, independent of the env's."""
    return np.random.default_rng([int(seed), 0x5EED])


def run_episode(
    env: gym.Env,
    method: Method,
    seed: int,
    checkpoint=None,
    on_step: Callable[[dict], None] | None = None,
    policy: Callable | None = None,
) -> EpisodeResult:
    """Reset ``env`` with ``seed`` and let ``method`` decide until the episode ends: the one
    episode loop of ``beexp eval``, the trainer's greedy validation and the snapshot replay.

    ``checkpoint`` is the trained network of a ``model`` method. ``on_step(info)``, if given,
    is called after the reset and after every decision with the env's info (e.g. to render
    the episode, :mod:`beexp.analysis.snapshot`); it must not draw from the env's generator.
    ``policy(observation, info) -> action``, if given, decides instead of ``method``'s policy
    (the trainer's network during training).
    """
    start = time.perf_counter()
    if policy is None:
        policy = make_policy(
            method,
            policy_rng(seed),
            checkpoint,
            env.observation_space.shape,
            env.unwrapped.config.observation,
        )
    observation, info = env.reset(seed=int(seed))
    if on_step is not None:
        on_step(info)
    entropy_start = info["map_entropy"]
    robot = info["robot"]
    result = EpisodeResult(
        seed=int(seed),
        start_row=int(robot[0]),
        start_col=int(robot[1]),
        map=info["map"],
        map_digest=info["map_digest"],
    )
    done = False
    while not done:
        action = policy(observation, info)
        observation, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        if on_step is not None:
            on_step(info)
        decision = info["decision"]
        result.return_ += reward
        result.step_coverage += decision.step_coverage
        result.step_entropy += decision.step_entropy
        result.decisions.append(decision)
    result.time_to_coverage = time_to_coverage(result.step_coverage)
    result.steps = info["steps"]
    result.n_decisions = info["n_decisions"]
    result.path_m = float(info["path_m"])
    result.final_coverage = float(info["coverage"])
    for name, value in env.unwrapped.map_accuracy().items():
        setattr(result, name, float(value))
    result.collisions = int(info["collisions"])
    result.pose_error_m = float(info["pose_error_m"])
    result.outcome = info["outcome"]
    result.ent_per_step = (
        (entropy_start - info["map_entropy"]) / result.steps if result.steps else 0.0
    )
    result.wall_s = time.perf_counter() - start
    return result
