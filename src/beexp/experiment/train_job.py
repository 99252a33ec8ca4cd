"""A validated ``beexp train`` job: what it trains, under which ablation, and its run id."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from beexp.agents.config import DQNConfig, learner_identity
from beexp.agents.dqn import resolve_device, use_bf16
from beexp.errors import BeexpError
from beexp.experiment.config import AblationSchema, env_settings
from beexp.experiment.methods import Method
from beexp.experiment.provenance import make_run_id
from beexp.experiment.rollout import make_env
from beexp.experiment.store import Store, check_store_root
from beexp.experiment.tensorboard import check_mode
from beexp.sim import budget
from beexp.sim.env import SIMULATION_VERSION
from beexp.sim.identity import identity_settings


@dataclass(frozen=True)
class TrainJob:
    """A validated training job."""

    method: Method
    env_choice: str
    ablation_name: str
    ablation: AblationSchema  # the DQN variant of thesis §5.3.2 (dueling, prioritized, reward)
    env_kwargs: dict
    dqn: DQNConfig
    seed: int
    store_root: str
    progress: bool
    config_yaml: str
    env_label: str  # env_choice with the command line's env.* overrides (runs.env)
    tensorboard: str = "auto"  # beexp.experiment.tensorboard.MODES

    @classmethod
    def from_config(
        cls,
        cfg: DictConfig,
        method_name: str,
        env_choice: str,
        ablation_name: str,
        env_label: str | None = None,
    ) -> TrainJob:
        check_store_root(cfg.store.root)  # the seed and episode counts: jobs.check_config
        tensorboard = check_mode(cfg.get("tensorboard", "auto"))
        method = Method.from_spec(method_name, cfg.method)
        if method.policy != "model":
            raise BeexpError(f"method {method_name!r} is not trainable: use method=model")
        ablation = AblationSchema(**OmegaConf.to_container(cfg.ablation, resolve=True))
        env_kwargs = method.env_kwargs(env_settings(cfg))
        if env_kwargs.get("observation") == "none":
            raise BeexpError(
                "env.observation=none: a learned policy needs an observation, full or window"
            )
        dqn = DQNConfig(**OmegaConf.to_container(cfg.train, resolve=True))
        if dqn.algorithm == "rollout" and method.observation != "candidates":
            raise BeexpError(
                f"train.algorithm=rollout tries every candidate of a decision: it trains a "
                f"method that chooses candidates (method=model_frontier), not {method_name!r}"
            )
        if dqn.algorithm == "rollout" and ablation.prioritized:
            raise BeexpError(
                f"ablation={ablation_name} has prioritized replay, which train.algorithm=rollout "
                "does not use (it samples its labelled decisions uniformly): use "
                "ablation=dueling_coverage"
            )
        env = make_env(method, **env_kwargs)  # validates every env setting now
        check_replay_memory(dqn, env.observation_space.shape, env.unwrapped.config)
        env.close()
        # bf16 null is resolved here, so the run id records what the run computes in
        # (a bf16 run and an fp32 run are different runs; ids from before null existed stay).
        dqn = replace(dqn, bf16=use_bf16(dqn, resolve_device(dqn.device)))
        return cls(
            method,
            env_choice,
            ablation_name,
            ablation,
            env_kwargs,
            dqn,
            int(cfg.seed),
            str(cfg.store.root),
            bool(cfg.progress),
            OmegaConf.to_yaml(cfg, resolve=True),
            env_label or env_choice,
            tensorboard,
        )

    @property
    def run_id(self) -> str:
        learner = learner_identity(asdict(self.dqn))
        identity = {
            "kind": "train",
            "simulation": SIMULATION_VERSION,
            "scorers": list(self.method.scorers),
            "ablation": asdict(self.ablation),
            "env": identity_settings(self.env_kwargs),
            "dqn": learner,
            "seed": self.seed,
        }
        return make_run_id("train", self.ablation_name, identity)

    def checkpoint_dir(self) -> Path:
        """The run's checkpoint folder (:meth:`beexp.experiment.store.Store.checkpoint_dir`);
        the job's lock removes the temporaries a kill mid-checkpoint left in it."""
        return Store(self.store_root).checkpoint_dir(self.run_id)


def check_replay_memory(dqn: DQNConfig, observation_shape, env_config) -> None:
    """Refuse (one line, :func:`beexp.sim.budget.check`) a replay whose slots would not fit the
    memory limit: ``buffer_capacity`` frames of uint8 levels (a grid design's newest frame) or
    float32 candidate tables (and their returns, for the rollout learner)."""
    if env_config.observation == "candidates":
        per_slot = 4 * math.prod(observation_shape) + 4 * observation_shape[0]
    else:
        per_slot = math.prod(observation_shape) // env_config.frame_stack
    budget.check(
        {"replay": float(dqn.buffer_capacity) * per_slot},
        f"train.buffer_capacity={dqn.buffer_capacity} of {per_slot / 1e3:.3g} kB slots",
        "lower train.buffer_capacity",
    )
