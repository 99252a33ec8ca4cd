"""A validated ``beexp eval`` job: the method, env settings, seed and checkpoint that
determine its numbers, hashed into its ``run_id`` (``episodes``, ``workers`` and the progress
bar are not part of it, so re-running a job resumes it)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from omegaconf import DictConfig, OmegaConf

from beexp.experiment.config import env_settings
from beexp.experiment.methods import Method, make_policy
from beexp.experiment.model_source import ModelSource, locate_checkpoint
from beexp.experiment.provenance import make_run_id
from beexp.experiment.rollout import make_env, policy_rng
from beexp.experiment.store import check_store_root
from beexp.files import file_digest
from beexp.sim.env import SIMULATION_VERSION
from beexp.sim.identity import identity_settings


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
    model: ModelSource | None  # the trained network of a ``model`` method, None otherwise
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
        """The method column of the job's rows: ``model@<tag>`` for a trained network."""
        return self.model.method_label(self.method.name) if self.model else self.method.name

    @property
    def model_columns(self) -> dict:
        """The trained network's provenance, on the runs row and on every episode row."""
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
