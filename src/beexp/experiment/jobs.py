"""Composing a command's config and building its validated job: the one place the CLI, the
analysis and the tests turn ``beexp <app> <overrides>`` into a config or a job.

``compose`` runs Hydra's compose API on the shipped configs (``beexp.conf``) plus any
``--config-dir`` folders and returns the config without its ``hydra`` node and the group
choices; Hydra and OmegaConf errors propagate (the CLI turns them into one line).
``build_job`` validates the composed config into an
:class:`~beexp.experiment.eval_job.EvalJob`
or a :class:`~beexp.experiment.train_job.TrainJob` (a BeexpError, one line, for a bad value).
An ``eval`` or ``train`` config is checked as it is composed (:func:`check_config`: no key
beyond the schema, the seed, episode counts, workers, threads), so ``--cfg job`` shows no
config that would be refused for these.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from pathlib import Path

from beexp.errors import BeexpError
from beexp.experiment.config import EvalSchema, TrainSchema, register_configs
from beexp.experiment.seeds import check_seed
from beexp.sim.observation import OBSERVATION_SETTINGS
from beexp.sim.settings import scales_layout
from beexp.sim.uncertainty import UNCERTAINTY_SETTINGS

MAX_EPISODES = 10**7  # per job: ~2 weeks of episodes at 0.1 s; the store's index lists fit
SCHEMAS = {"eval": EvalSchema, "train": TrainSchema}

TORCH_MISSING = (
    "{what} needs torch, which is not installed: install torch first (a CPU build: pip install "
    "torch --index-url https://download.pytorch.org/whl/cpu; a bare spec may pull a multi-GB "
    "CUDA one), then pip install 'beexp[train]'"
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
    if app in SCHEMAS:
        check_config(app, cfg)
    return cfg, choices


# Env settings that another config group supplies (beexp.experiment.config.NOT_FROM_ENV_GROUP).
SUPPLIED_BY = {
    "env.scorers": "the method's scorers are its actions (method=NAME, method.scorers=[...])",
    "env.reward_mode": "the reward is the ablation's (ablation=dueling_per_shannon, "
    "ablation.reward_mode=shannon)",
}


def composition_error(exc: Exception, app: str) -> str:
    """One line for a Hydra/OmegaConf composition error, with its cause and without hints
    that do not apply (Hydra suggests ``+key=value`` for keys the schema does not have)."""

    message = " ".join(str(exc).split())
    unknown = re.match(r"Could not override '([^']+)'", message)
    if unknown and unknown.group(1) in SUPPLIED_BY:
        return f"{unknown.group(1)!r} is not an env setting here: {SUPPLIED_BY[unknown.group(1)]}"
    if unknown:
        return (
            f"unknown setting {unknown.group(1)!r}: the config has no such key "
            f"(`beexp {app} --cfg job` lists them)"
        )
    cause = exc.__cause__ or exc.__context__
    if cause is not None:
        detail = " ".join(str(cause).split()).split(" full_key:")[0]
        if detail and detail not in message:
            message = f"{message}: {detail}"
    return message


def _unknown_keys(node, schema, prefix: str = "") -> list[str]:
    """Dotted keys of ``node`` that ``schema`` (a dataclass) lacks, e.g. from ``+foo=1``."""
    from omegaconf import OmegaConf

    fields = {f.name: f for f in dataclasses.fields(schema)}
    unknown = []
    for key in node:
        name = f"{prefix}{key}"
        if key not in fields:
            unknown.append(name)
            continue
        default = fields[key].default_factory
        if not (callable(default) and dataclasses.is_dataclass(default)):
            continue
        if OmegaConf.is_missing(node, key):  # a missing value is _check_missing's to report
            continue
        child = node[key]
        if hasattr(child, "keys"):
            unknown += _unknown_keys(child, default, name + ".")
    return unknown


def _value(cfg, name: str):
    """The value of the dotted key ``name``; one line when it is left unset (``name=???``)."""
    from omegaconf import OmegaConf

    value = cfg
    for part in name.split("."):
        if OmegaConf.is_missing(value, part):
            raise BeexpError(f"{name}=???: give it a value")
        value = value[part]
    return value


def _count(cfg, name: str, low: int, high: int | None = None, meaning: str = "") -> None:
    value = _value(cfg, name)
    if isinstance(value, bool) or not isinstance(value, int):
        raise BeexpError(f"{name}={value!r}: must be an integer")
    if value < low:
        raise BeexpError(f"{name}={value}: must be >= {low}{meaning}")
    if high is not None and value > high:
        raise BeexpError(f"{name}={value}: must be <= {high} (at most 10^7 a job){meaning}")


def check_config(app: str, cfg) -> None:
    """The checks a composed ``eval`` or ``train`` config gets before it is shown or built
    (one-line BeexpError): every key is in the schema (Hydra's ``+key=value`` appends any),
    the seed lies in [0, 2^63), ``episodes`` in [1, 10^7], ``workers`` >= 1,
    ``train.threads`` >= 0."""
    unknown = _unknown_keys(cfg, SCHEMAS[app])
    if unknown:
        raise BeexpError(
            f"unknown setting {unknown[0]!r}: beexp {app} has no such key (`beexp {app} --cfg "
            "job` lists them)"
        )
    check_seed(_value(cfg, "seed"))
    if app == "eval":
        _count(cfg, "episodes", 1, MAX_EPISODES)
        _count(cfg, "workers", 1)
    else:
        _count(cfg, "train.episodes", 1, MAX_EPISODES)
        _count(cfg, "train.threads", 0, meaning=" (0: torch's default; N: N threads)")


_WARNED: set = set()  # (method, checkpoint) pairs warned about in this process


def warn_unused_checkpoint(cfg, method_name: str) -> bool:
    """One line on stderr when ``checkpoint=`` is given to a method that reads none (a
    heuristic; a sweep over ``method=model,alpha_0.2 checkpoint=PATH`` is fine and warns for
    the heuristics), once per method and checkpoint in a process; returns whether it did."""
    checkpoint = cfg.get("checkpoint")
    if checkpoint is None or cfg.method.policy == "model":
        return False
    if (method_name, checkpoint) in _WARNED:
        return False
    _WARNED.add((method_name, checkpoint))
    print(
        f"beexp: warning: checkpoint={checkpoint} is ignored by method={method_name} (only a "
        "method with policy: model reads one)",
        file=sys.stderr,
    )
    return True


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


def noise_overrides(cfg, overrides) -> list[str]:
    """The noise settings a preset (``noise=moderate``) set, as the ``env.*`` overrides that
    give the same env (none the command line sets itself): the store's env label names them,
    so noisy and exact episodes never share a label."""
    given = {o.split("=")[0].removeprefix("env.") for o in overrides if o.startswith("env.")}
    return [f"env.{k}={cfg.env[k]}" for k in UNCERTAINTY_SETTINGS
            if k not in given and cfg.env.get(k, 0.0) != 0.0]  # fmt: skip


def layout_overrides(cfg, overrides) -> list[str]:
    """``env.layout_cell_m`` where the env draws its layout in other cells than the map's
    (:func:`beexp.sim.settings.scales_layout`) and the command line does not set it: the
    store's env label names it, so a layout scaled to a finer map and one drawn in the map's
    own cells never share a label."""
    given = {o.split("=")[0].removeprefix("env.") for o in overrides if o.startswith("env.")}
    if "layout_cell_m" in given or not scales_layout(cfg.env):
        return []
    return [f"env.layout_cell_m={cfg.env['layout_cell_m']}"]


def env_label_overrides(label: str) -> tuple[str, list[str]]:
    """``default[max_steps=15,analysis_alphas=[5.0,1.0]]`` → (``default``,
    [``max_steps=15``, ``analysis_alphas=[5.0,1.0]``]): the inverse of
    :func:`env_label`."""
    name, bracket, inner = label.partition("[")
    if not bracket:
        return label, []
    inner, overrides, depth, current = inner[:-1], [], 0, ""
    for char in inner:
        depth += {"[": 1, "]": -1}.get(char, 0)
        if char == "," and depth == 0:
            overrides.append(current)
            current = ""
        else:
            current += char
    return name, [*overrides, current] if current else overrides


def build_job(app: str, cfg, choices: dict, overrides=(), warn: bool = True):
    """The validated job of a composed ``eval`` or ``train`` config (raises BeexpError).

    ``warn``: print the job's warnings (:func:`warn_unused_checkpoint`), only once the job
    validated, so that a refused job ends in its one error line; False leaves them to the
    caller (the CLI warns after every job of a sweep validated)."""
    label = env_label(choices["env"], [*overrides, *noise_overrides(cfg, overrides),
                                       *layout_overrides(cfg, overrides)])  # fmt: skip
    check_config(app, cfg)
    try:
        if app == "eval":
            from beexp.experiment.eval_job import EvalJob

            job = EvalJob.from_config(
                cfg, choices["method"], choices["env"], choices.get("ablation"), label
            )
            if warn:
                warn_unused_checkpoint(cfg, choices["method"])
            return job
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
