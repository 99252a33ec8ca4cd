"""Composing a command's config and building its validated job: the one place the CLI, the
analysis and the tests turn ``beexp <app> <overrides>`` into a config or a job.

``compose`` runs Hydra's compose API on the shipped configs (``beexp.conf``) plus any
``--config-dir`` folders and returns the config without its ``hydra`` node and the group
choices; Hydra and OmegaConf errors propagate (the CLI turns them into one line).
``build_job`` validates the composed config into an :class:`~beexp.experiment.runner.EvalJob`
or a :class:`~beexp.experiment.train_job.TrainJob` (a BeexpError, one line, for a bad value).
"""

from __future__ import annotations

from pathlib import Path

from beexp.errors import BeexpError
from beexp.experiment.config import register_configs
from beexp.sim.observation import OBSERVATION_SETTINGS

TORCH_MISSING = (
    "{what} needs torch, which is not installed: pip install torch==2.13.0 (a CPU build; any "
    "other spec may pull a multi-GB CUDA one), then pip install 'beexp[train]'"
)


def compose(app: str, overrides=(), config_dirs=()):
    """(config, group choices) of ``beexp <app> <overrides>`` (``app``: eval, train, figures;
    the figures schema must be registered by the caller, :mod:`beexp.analysis.config`)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import open_dict

    register_configs()
    dirs = ",".join("file://" + str(Path(d).resolve()) for d in config_dirs)
    search = [f"hydra.searchpath=[{dirs}]"] if config_dirs else []
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module("beexp.conf", version_base="1.3"):
            cfg = hydra_compose(app, overrides=[*overrides, *search], return_hydra_config=True)
    finally:
        GlobalHydra.instance().clear()
    choices = dict(cfg.hydra.runtime.choices)
    with open_dict(cfg):
        del cfg["hydra"]
    return cfg, choices


def env_label(env_choice: str, overrides) -> str:
    """The env's name in the store: the config's name with the job's ``env.*`` overrides,
    e.g. ``default[p_free=0.25]``, so runs of one env config with other settings differ.
    Overrides of the observation design (:data:`beexp.sim.observation.OBSERVATION_SETTINGS`)
    are left out: they change what a policy sees, not the episodes' world, so a window-design
    model's episodes pair with the heuristics' on the same env (its run id still differs)."""
    changed = sorted(
        o.removeprefix("env.")
        for o in overrides
        if o.startswith("env.") and o.removeprefix("env.").split("=")[0] not in OBSERVATION_SETTINGS
    )
    return f"{env_choice}[{','.join(changed)}]" if changed else env_choice


def build_job(app: str, cfg, choices: dict, overrides=()):
    """The validated job of a composed ``eval`` or ``train`` config (raises BeexpError)."""
    label = env_label(choices["env"], overrides)
    try:
        if app == "eval":
            from beexp.experiment.runner import EvalJob

            return EvalJob.from_config(
                cfg, choices["method"], choices["env"], choices.get("ablation"), label
            )
        from beexp.experiment.train_job import TrainJob

        return TrainJob.from_config(
            cfg, choices["method"], choices["env"], choices["ablation"], label
        )
    except ModuleNotFoundError as exc:
        if exc.name != "torch":
            raise
        what = "beexp train" if app == "train" else f"method={choices['method']}"
        raise BeexpError(TORCH_MISSING.format(what=what)) from None


def compose_job(app: str, *overrides: str, config_dirs=()):
    """``build_job(compose(...))``: the job ``beexp <app> <overrides>`` would run."""
    cfg, choices = compose(app, overrides, config_dirs)
    return build_job(app, cfg, choices, overrides)
