"""``beexp eval`` and ``beexp train``: every job of the command line composed and validated
before Hydra starts, then Hydra's own command line (``-m`` sweeps, launchers, ``--cfg``)."""

from __future__ import annotations

import functools
import itertools
import sys
from pathlib import Path

from beexp.cli.common import fail, log
from beexp.errors import BeexpError, os_error_text

_HYDRA_FLAGS_WITH_VALUE = (
    "-cd", "--config-dir", "-cp", "--config-path", "-cn", "--config-name", "--cfg", "-c",
    "--package", "-p", "--experimental-rerun",
)  # fmt: skip
_INFO_CHOICES = ("all", "config", "defaults", "defaults-tree", "plugins", "searchpath")
_HYDRA_FLAGS = (
    "-m",
    "--multirun",
    "--cfg",
    "-c",
    "--resolve",
    "--info",
    "-i",
    "--help",
    "-h",
    "--hydra-help",
    "--version",
    "--shell-completion",
    "-sc",
    "--package",
    "-p",
)


def split_hydra_args(args: list[str]) -> tuple[list[str], list[str], bool]:
    """(overrides, config dirs, is_informational) from an ``eval`` or ``train`` command line.

    Informational: ``--cfg``, ``--info``, ``--help``, ``--hydra-help`` and ``-sc`` (shell
    completion, whose ``install=bash`` is not an override of the config).
    """
    overrides, config_dirs, informational = [], [], False
    i = 0
    while i < len(args):
        arg = args[i]
        if arg in _HYDRA_FLAGS_WITH_VALUE and i + 1 < len(args):
            if arg in ("-cd", "--config-dir"):
                config_dirs.append(args[i + 1])
            informational |= arg in ("--cfg", "-c")
            i += 2
            continue
        if arg.startswith("--config-dir="):
            config_dirs.append(arg.split("=", 1)[1])
        elif arg.startswith("--cfg=") or arg.startswith("--info="):
            informational = True
        elif arg in ("--info", "-i"):
            informational = True
            if i + 1 < len(args) and args[i + 1] in _INFO_CHOICES:
                i += 1
        elif arg in ("--cfg", "-c", "--help", "-h", "--hydra-help", "--shell-completion", "-sc"):
            informational = True
        elif arg not in _HYDRA_FLAGS and not arg.startswith("-"):
            overrides.append(arg)
        i += 1
    return overrides, config_dirs, informational


def _jobs(overrides: list[str]) -> list[list[str]]:
    """Every job's override list: the cartesian product of the swept values."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    axes = []
    for override in parsed:
        key = override.get_key_element()
        if override.is_sweep_override():
            try:
                values = list(override.sweep_string_iterator())
            except Exception:  # glob() and other sweeps need Hydra's own sweeper: skip them
                continue
            axes.append([f"{key}={v}" for v in values])
        else:
            axes.append([override.input_line])
    return [list(combo) for combo in itertools.product(*axes)]


def _check_group_choices(job: list[str], config_dirs: list[str]) -> None:
    """Each choice of a config group (``method=``, ``env=``, ``ablation=``, ``hydra/<group>=``)
    names one of its options; a name Hydra reads as a number, boolean or null is refused with
    the quoting that makes it a name."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from beexp.experiment.config import GROUPS, group_options

    parser = OverridesParser.create()
    for item in job:
        key, _, text = item.partition("=")
        group = key.lstrip("+")
        if group in GROUPS:
            options = group_options(group, config_dirs)
        elif group.startswith("hydra/"):
            options = _hydra_group_options(group, tuple(config_dirs))
        else:
            continue
        try:
            value = parser.parse_override(item).value()
        except Exception:  # Hydra's own message comes with the composition
            value = text
        if not isinstance(value, str):
            if text in options:
                kind = _HYDRA_TYPES.get(type(value), f"a {type(value).__name__}")
                raise BeexpError(
                    f"{group}={text}: Hydra reads {text} as {kind}, not a config name: "
                    f"quote it ({group}=\"'{text}'\") or rename {text}.yaml"
                )
            value = text
        if value not in options:
            raise BeexpError(f"unknown {group} {value!r}: available {', '.join(options)}")


_HYDRA_TYPES = {float: "a number", int: "a number", bool: "a boolean", type(None): "null"}


@functools.lru_cache(maxsize=16)
def _hydra_group_options(group: str, config_dirs: tuple[str, ...]) -> list[str]:
    """The options of one of Hydra's own groups (``hydra/launcher``: basic and the installed
    launcher plugins), plus those of the ``--config-dir`` folders."""
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from beexp.experiment.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module("beexp.conf", version_base="1.3"):
            names = set(GlobalHydra.instance().config_loader().get_group_options(group))
    finally:
        GlobalHydra.instance().clear()
    for root in config_dirs:
        folder = Path(root) / group
        if folder.is_dir():
            names.update(p.stem for p in folder.glob("*.yaml"))
    return sorted(names)


def _yaml_error(exc) -> str:
    """One line for a config file that is not plain YAML."""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    where = f" in {mark.name}, line {mark.line + 1}" if mark is not None else ""
    return f"a config file is not plain YAML: {problem}{where} (no !!python or other tags)"


def _validate(app: str, overrides: list[str], config_dirs: list[str], build: bool = True) -> None:
    """Compose and validate every job of the command line; raise BeexpError on the first bad.

    ``build=False`` (``--cfg``, ``--help``): only the composition is checked (group choices,
    keys, types), so a config is shown even when a value would fail the job's checks.
    """
    import yaml
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from beexp.experiment.jobs import (
        build_job,
        compose,
        composition_error,
        warn_unused_checkpoint,
    )

    built = []
    for job in _jobs(overrides):
        _check_group_choices(job, config_dirs)
        plain = [o for o in job if not o.lstrip("+~").startswith("hydra")]
        try:
            cfg, choices = compose(app, plain, config_dirs)
        except (HydraException, OmegaConfBaseException) as exc:
            raise BeexpError(composition_error(exc, app)) from None
        except yaml.YAMLError as exc:  # e.g. a !!python tag (refused, never executed)
            raise BeexpError(_yaml_error(exc)) from None
        if build:
            try:
                _check_missing(cfg, choices, plain)
                build_job(app, cfg, choices, plain, warn=False)
            except OmegaConfBaseException as exc:  # e.g. an interpolation ${...} to nothing
                raise BeexpError(_config_error(exc)) from None
            built.append((cfg, choices))
    if app == "eval":  # warnings once every job validated: a refused one is one error line
        for cfg, choices in built:
            warn_unused_checkpoint(cfg, choices["method"])


def _config_error(exc) -> str:
    """One line for an OmegaConf error met while reading a composed config."""
    first = (str(exc).splitlines() or [type(exc).__name__])[0]
    key = getattr(exc, "full_key", None) or getattr(exc, "key", None)
    return f"{key}: {first}" if key and not first.startswith(f"{key}:") else first


def _check_missing(cfg, choices: dict, overrides=()) -> None:
    """A value the config leaves unset (``???``), e.g. the scorers of an empty method YAML."""
    from omegaconf import OmegaConf

    missing = sorted(OmegaConf.missing_keys(cfg))
    if not missing:
        return
    if any(o.partition("=")[0].lstrip("+~") == missing[0] for o in overrides):
        raise BeexpError(f"{missing[0]}=???: give it a value")
    group, _, key = missing[0].partition(".")
    if key and group in choices:
        raise BeexpError(
            f"{group} {choices[group]!r}: no {key}: {group}/{choices[group]}.yaml is empty or "
            f"does not set `{key}:` (or give {group}.{key}=VALUE)"
        )
    raise BeexpError(f"{missing[0]} has no value: give {missing[0]}=VALUE")


def _task(app: str):
    def task(cfg) -> None:
        from hydra.core.hydra_config import HydraConfig
        from omegaconf.errors import OmegaConfBaseException

        from beexp.experiment.jobs import build_job

        choices = HydraConfig.get().runtime.choices
        try:
            try:
                overrides = HydraConfig.get().overrides.task
                _check_missing(cfg, choices, overrides)
                job = build_job(app, cfg, choices, overrides)
            except OmegaConfBaseException as exc:
                raise BeexpError(_config_error(exc)) from None
            if app == "eval":
                from beexp.experiment.runner import run_eval
                from beexp.formatting import episode_summary

                if job.model:
                    log.info("method=%s: checkpoint %s (%s), stored as method %s",
                             job.method.name, job.checkpoint, job.model.how, job.label)  # fmt: skip
                episodes = run_eval(job)
                log.info("%s: %d episodes in %s/", job.run_id, len(episodes), job.store_root)
                for line in episode_summary(episodes).splitlines():  # one record a line: aligned
                    log.info("%s", line)
            else:
                from beexp.experiment.train import run_train

                training = run_train(job)
                last = training.tail(50)
                validated = training.dropna(subset=["eval_steps"])
                greedy = (
                    f"; last greedy validation ({job.dqn.eval_episodes} episodes): steps "
                    f"{validated['eval_steps'].iloc[-1]:.1f}, success "
                    f"{100 * validated['eval_success'].iloc[-1]:.0f} %"
                    if len(validated)
                    else ""
                )
                log.info(
                    f"{job.run_id}: {len(training)} training episodes; last {len(last)}: "
                    f"steps {last['steps'].mean():.1f}, return {last['return'].mean():.1f}"
                    f"{greedy}; checkpoints in {job.checkpoint_dir()}/"
                )
        except BeexpError as exc:
            sys.exit(fail(str(exc)))
        except OSError as exc:  # a full disk, a read-only store: what is stored stays
            sys.exit(fail(os_error_text(exc)))

    return task


def run_app(app: str, args: list[str]) -> int:
    overrides, config_dirs, informational = split_hydra_args(args)
    if informational and any(a in ("-m", "--multirun") for a in args):
        shown = next((a for a in args if a.startswith("-") and a not in ("-m", "--multirun")), "")
        return fail(f"-m and {shown} do not go together: drop -m to see one job's config")
    try:
        _validate(app, overrides, config_dirs, build=not informational)
    except BeexpError as exc:
        return fail(str(exc))
    except OSError as exc:
        return fail(os_error_text(exc))
    run_hydra(app, args, f"beexp {app}")
    return 0


def run_hydra(app: str, args: list[str], program: str, task=None) -> None:
    """Hand ``args`` to Hydra's own command line for ``conf/<app>.yaml``."""
    import hydra

    if app == "figures":
        from beexp.analysis.config import register_configs
    else:
        from beexp.experiment.config import register_configs
    register_configs()
    main = hydra.main(config_path="pkg://beexp.conf", config_name=app, version_base="1.3")
    sys.argv = [program, *args]
    main(task or _task(app))()
