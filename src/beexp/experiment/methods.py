"""Exploration methods as (scorers, policy) pairs (docs/scorers.md, thesis §5.1.1).

A method's scorers become the env's action list; its policy picks an action at every
decision. The built-in methods are the YAML files of ``beexp/conf/method`` (``scorers`` and
``policy``); a new method is a new file there (or in a user's Hydra config dir), not code.

| policy | picks |
| --- | --- |
| ``constant`` | always action 0 (one scorer: fixed α, Shannon, Rényi, nearest, random frontier) |
| ``uniform`` | an action uniformly at random at every decision (``random_alpha``) |
| ``model`` | the greedy action of a trained Q-network (``beexp train``): a scorer, or a |
| | frontier candidate for a method with ``observation: candidates`` |
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from beexp.errors import BeexpError
from beexp.sim.observation import OBSERVATIONS
from beexp.sim.scoring.scorers import Scorer
from beexp.sim.settings import NEUTRAL_SETTINGS

POLICIES = ("constant", "uniform", "model")


@dataclass(frozen=True)
class Method:
    """A method: the scorers it may use (one per action) and the policy choosing among them.

    ``observation``, when set, is the observation design the method's policy reads
    (``EnvConfig.observation``), which its env then has whatever the env config says: a
    policy that chooses frontiers reads ``candidates`` and its actions are the rows of the
    candidate table (its scorers name what a row without a candidate plays: the nearest).
    """

    name: str
    scorers: tuple[str, ...]
    policy: str = "constant"
    observation: str | None = None

    def __post_init__(self):
        try:
            scorers = tuple(str(Scorer.parse(s)) for s in self.scorers)
        except BeexpError as exc:
            raise BeexpError(f"method {self.name!r}: {exc}") from None
        object.__setattr__(self, "scorers", scorers)
        if self.policy not in POLICIES:
            raise BeexpError(
                f"method {self.name!r}: policy {self.policy!r}, allowed {', '.join(POLICIES)}"
            )
        if not self.scorers:
            raise BeexpError(f"method {self.name!r}: scorers is empty")
        if self.policy == "constant" and len(self.scorers) != 1:
            raise BeexpError(
                f"method {self.name!r}: policy 'constant' needs exactly one scorer, "
                f"got {len(self.scorers)}"
            )
        if self.observation is not None and self.observation not in OBSERVATIONS:
            raise BeexpError(
                f"method {self.name!r}: observation {self.observation!r}, allowed "
                f"{', '.join(OBSERVATIONS)} (or none given: the env's)"
            )

    @classmethod
    def from_spec(cls, name: str, spec) -> Method:
        """The method ``name`` of a method config (a YAML mapping or the composed
        ``cfg.method``: scorers, policy, observation)."""
        observation = spec.get("observation")
        return cls(
            name,
            tuple(spec.get("scorers") or ()),
            str(spec.get("policy") or "constant"),
            None if observation is None else str(observation),
        )

    def env_kwargs(self, env_kwargs: dict) -> dict:
        """``env_kwargs`` with the method's observation design, when it has one.

        Raises:
            BeexpError: the env settings ask for another design than the method reads.
        """
        if self.observation is None:
            return env_kwargs
        given = env_kwargs.get("observation", NEUTRAL_SETTINGS["observation"])
        if given not in (NEUTRAL_SETTINGS["observation"], "none", self.observation):
            raise BeexpError(
                f"env.observation={given}: method {self.name!r} reads observation="
                f"{self.observation}; leave env.observation unset"
            )
        return {**env_kwargs, "observation": self.observation}


def _method_files():
    return resources.files("beexp") / "conf" / "method"


def available_methods() -> list[str]:
    """Names of the built-in methods (the files of ``beexp/conf/method``), sorted."""
    return sorted(
        p.name[: -len(".yaml")] for p in _method_files().iterdir() if p.name.endswith(".yaml")
    )


def load_method(name: str) -> Method:
    """The built-in method ``name``; an unknown name raises a one-line BeexpError."""
    path = _method_files() / f"{name}.yaml"
    if not path.is_file():
        raise BeexpError(f"unknown method {name!r}: available {', '.join(available_methods())}")
    return Method.from_spec(name, yaml.safe_load(path.read_text()) or {})


class ConstantPolicy:
    """Always the first (only) scorer."""

    def __call__(self, observation, info) -> int:
        return 0


class UniformPolicy:
    """A uniformly random action at every decision, from a seeded generator."""

    def __init__(self, n_actions: int, rng: np.random.Generator):
        self.n_actions = n_actions
        self.rng = rng

    def __call__(self, observation, info) -> int:
        return int(self.rng.integers(self.n_actions))


def make_policy(
    method: Method,
    rng: np.random.Generator,
    checkpoint=None,
    observation_shape=None,
    observation: str = "full",
):
    """The policy of ``method``; ``rng`` feeds its random draws (the episode's policy stream).

    A ``model`` policy needs the ``checkpoint`` of a trained network, and the env's
    ``observation_shape`` and ``observation`` design (``EnvConfig.observation``) it must fit.
    """
    if method.policy == "constant":
        return ConstantPolicy()
    if method.policy == "uniform":
        return UniformPolicy(len(method.scorers), rng)
    if checkpoint is None:
        raise BeexpError(
            f"method {method.name!r} uses a trained model: pass checkpoint=PATH or train one "
            "with `beexp train method=model`"
        )
    stat = Path(checkpoint).stat() if Path(checkpoint).is_file() else None
    version = (stat.st_mtime_ns, stat.st_size) if stat else None
    return _greedy_policy(
        str(checkpoint), version, tuple(observation_shape), method.scorers, observation
    )


@functools.lru_cache(maxsize=4)
def _greedy_policy(
    checkpoint: str, version, observation_shape: tuple, scorers: tuple, observation: str
):
    """One loaded network per checkpoint file version (a retrained file is reloaded)."""
    from beexp.agents.policy import GreedyQPolicy  # torch: only for trained models

    return GreedyQPolicy(checkpoint, observation_shape, scorers, observation)
