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
from beexp.sim.settings import COVERAGE_THRESHOLDS


@dataclass
class EpisodeResult:
    """One episode's outcome.

    Attributes:
        seed: the episode seed given to ``env.reset``.
        start: the start cell (row, col).
        return_: sum of decision rewards.
        steps, decision_steps: motion steps and decisions.
        path_m: path driven, metres.
        final_coverage: coverage (0–1) at the end.
        time_to_coverage: threshold → first motion step with coverage ≥ threshold, NaN if
            never reached (censored).
        entropy_gain_per_step: Shannon map-entropy reduction per motion step, nats.
        outcome: ``success``, ``incomplete`` or ``truncated``.
        decisions: one dict per decision (action, scorer, α, candidate, utility, coverage…).
        step_coverage, step_entropy: coverage and map entropy after every motion step.
        wall_s: wall time of the episode.
        map, map_digest: the map's source and identity (``beexp.sim.world.World``).
    """

    seed: int
    start: tuple = (-1, -1)
    map: str = ""
    map_digest: str = ""
    return_: float = 0.0
    steps: int = 0
    decision_steps: int = 0
    path_m: float = 0.0
    final_coverage: float = 0.0
    time_to_coverage: dict = field(default_factory=dict)
    entropy_gain_per_step: float = 0.0
    outcome: str = "running"
    decisions: list = field(default_factory=list)
    step_coverage: list = field(default_factory=list)
    step_entropy: list = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def return_per_decision(self) -> float:
        return self.return_ / self.decision_steps if self.decision_steps else math.nan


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
    result = EpisodeResult(
        seed=int(seed),
        start=tuple(int(v) for v in info["robot"]),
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
        result.return_ += reward
        result.step_coverage += info["step_coverage"]
        result.step_entropy += info["step_entropy"]
        result.decisions.append(
            {
                "action": info["action"],
                "scorer": info["scorer"],
                "alpha": info["alpha"],
                "candidate": info["candidate"],
                "utility": info["utility"],
                "n_candidates": info["n_candidates"],
                "reward": reward,
                "coverage": info["coverage"],
                "steps": info["steps"],
                "map_entropy": info["map_entropy"],
                "alpha_choices": info["alpha_choices"],
                "goal_reached": info["goal_reached"],
                "replans": info["replans"],
            }
        )
    result.time_to_coverage = time_to_coverage(result.step_coverage)
    result.steps = info["steps"]
    result.decision_steps = info["decision_steps"]
    result.path_m = float(info["path_m"])
    result.final_coverage = float(info["coverage"])
    result.outcome = info["outcome"]
    result.entropy_gain_per_step = (
        (entropy_start - info["map_entropy"]) / result.steps if result.steps else 0.0
    )
    result.wall_s = time.perf_counter() - start
    return result
