"""Hydra structured configs: the schemas every composed ``beexp`` config is checked against.

Config groups mirror modules (``conf/env`` ↔ :mod:`beexp.sim.settings`, ``conf/method`` ↔
:mod:`beexp.experiment.methods`, ``conf/ablation`` ↔ :mod:`beexp.agents`). The env schema is
derived from :class:`beexp.sim.settings.EnvConfig` itself, so a setting is declared once: a
YAML key that is not an env setting, or a value of the wrong type, fails at composition.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from beexp.agents.config import DQNConfig
from beexp.sim.settings import EnvConfig

GROUPS = ("env", "method", "ablation")
# Env settings another group supplies: the method its scorers, the ablation its reward.
NOT_FROM_ENV_GROUP = ("scorers", "reward_mode")


def _schema_type(annotation):
    """An OmegaConf-friendly type: ``X | None`` → ``Optional[X]``, tuples → ``list``."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return typing.Optional[args[0]]  # noqa: UP045 (OmegaConf wants typing.Optional)
    return annotation


def _env_schema():
    hints = typing.get_type_hints(EnvConfig)
    specs = []
    for f in dataclasses.fields(EnvConfig):
        if f.name in NOT_FROM_ENV_GROUP:
            continue
        if isinstance(f.default, tuple):  # analysis_alphas, map_sides_m: lists of floats
            specs.append((f.name, list[float], field(default_factory=lambda d=f.default: list(d))))
        else:
            specs.append((f.name, _schema_type(hints[f.name]), field(default=f.default)))
    return dataclasses.make_dataclass("EnvSchema", specs)


EnvSchema = _env_schema()


def env_settings(cfg, ablation: bool = True) -> dict:
    """The env kwargs of a composed config: the env group's settings plus the reward
    (Eq. 4.1 or 4.2) of the composed ablation — the one place a reward is chosen — or
    :class:`EnvConfig`'s default when ``ablation`` is false or none is composed."""
    from omegaconf import OmegaConf

    kwargs = OmegaConf.to_container(cfg.env, resolve=True)
    chosen = cfg.get("ablation") if ablation else None
    kwargs["reward_mode"] = chosen.reward_mode if chosen else EnvConfig.reward_mode
    return kwargs


@dataclass
class MethodSchema:
    """A method (:class:`beexp.experiment.methods.Method`): its scorers, one per action, its
    policy, and the observation design its policy reads (null: the env's).

    The method's name is its config file's name (the group choice), as for built-ins.
    """

    scorers: list[str] = MISSING
    policy: str = "constant"
    observation: typing.Optional[str] = None  # noqa: UP045 (OmegaConf reads typing.Optional)


@dataclass
class AblationSchema:
    """DQN variant of thesis §5.3.2 (used by ``beexp train``)."""

    dueling: bool = True
    prioritized: bool = True
    reward_mode: str = "coverage"


@dataclass
class StoreSchema:
    """Where the Parquet result store lives."""

    root: str = "runs"


@dataclass
class EvalSchema:
    """``beexp eval``: run ``episodes`` paired episodes of one method into the store.

    Attributes:
        episodes: episodes per method; episode *i* has the same map and start for every method.
        seed: master seed; episode *i* is reset with a seed derived from (seed, i).
        workers: parallel episode processes inside the job (results do not depend on it).
        checkpoint: trained model for ``method=model`` (default: the newest best checkpoint).
        progress: show a progress bar.
    """

    env: EnvSchema = field(default_factory=EnvSchema)
    method: MethodSchema = field(default_factory=MethodSchema)
    ablation: AblationSchema = field(default_factory=AblationSchema)
    store: StoreSchema = field(default_factory=StoreSchema)
    episodes: int = 500
    seed: int = 0
    workers: int = 1
    checkpoint: typing.Optional[str] = None  # noqa: UP045
    progress: bool = True


@dataclass
class TrainSchema:
    """``beexp train``: train the DQN of ``method=model`` under one ablation.

    Attributes:
        train: learner settings (:class:`beexp.agents.dqn.DQNConfig`).
        seed: master seed of the env episodes, the network and the replay sampling.
        progress: show a progress bar.
        tensorboard: the training curves also as TensorBoard scalars in
            ``<store.root>/tensorboard/<run id>/`` (:mod:`beexp.experiment.tensorboard`):
            ``auto`` when the package is installed, ``true`` (required), ``false``.
    """

    env: EnvSchema = field(default_factory=EnvSchema)
    method: MethodSchema = field(default_factory=MethodSchema)
    ablation: AblationSchema = field(default_factory=AblationSchema)
    store: StoreSchema = field(default_factory=StoreSchema)
    train: DQNConfig = field(default_factory=DQNConfig)
    seed: int = 0
    progress: bool = True
    tensorboard: str = "auto"


def register_configs() -> None:
    """Put the schemas into Hydra's ConfigStore (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="eval_schema", node=EvalSchema)
    cs.store(name="train_schema", node=TrainSchema)


def builtin_config_dir() -> Path:
    """The shipped config folder (``beexp/conf``), also reachable as ``conf/`` in a checkout."""
    return Path(str(resources.files("beexp") / "conf"))


def group_options(group: str, extra_dirs=()) -> list[str]:
    """Names of a config group's options in the shipped configs and in ``extra_dirs``."""
    names = set()
    for root in (builtin_config_dir(), *map(Path, extra_dirs)):
        folder = root / group
        if folder.is_dir():
            names.update(p.stem for p in folder.glob("*.yaml"))
    return sorted(names)
