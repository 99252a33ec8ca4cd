"""The ``beexp`` command line: ``beexp eval`` and ``beexp train`` (Hydra), ``beexp demo``.

``beexp eval|train [-m] [overrides]`` composes ``conf/eval.yaml`` or ``conf/train.yaml`` with
the env, method and ablation groups and runs each job into the result store. Before Hydra
starts, every job the command line describes (each combination of swept values) is composed
and validated, so a user mistake — an unknown method, ``episodes=-1``, α ≤ 0, a missing map —
ends with one line and a non-zero exit before any episode runs or anything is written to the
store.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

from beexp.errors import BeexpError

COMMANDS = ("eval", "train", "figures", "demo")
DEMO_METHODS = ("alpha_0.2", "alpha_5.0", "shannon", "nearest_frontier", "random_alpha")
_HYDRA_FLAGS_WITH_VALUE = ("-cd", "--config-dir", "-cp", "--config-path", "-cn", "--config-name")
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


def fail(message: str) -> int:
    print(f"beexp: error: {message}", file=sys.stderr)
    return 2


# ------------------------------------------------------------------------------- eval
def _split_hydra_args(args: list[str]) -> tuple[list[str], list[str], bool]:
    """(overrides, config dirs, is_informational) from an ``eval`` command line."""
    overrides, config_dirs, informational = [], [], False
    i = 0
    while i < len(args):
        arg = args[i]
        if arg in _HYDRA_FLAGS_WITH_VALUE and i + 1 < len(args):
            if arg in ("-cd", "--config-dir"):
                config_dirs.append(args[i + 1])
            i += 2
            continue
        if arg.startswith("--config-dir="):
            config_dirs.append(arg.split("=", 1)[1])
        elif arg in ("--cfg", "-c", "--info", "-i", "--help", "-h", "--hydra-help"):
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
    from beexp.config import GROUPS, group_options

    for item in job:
        key, _, value = item.partition("=")
        if key.lstrip("+") in GROUPS:
            options = group_options(key.lstrip("+"), config_dirs)
            if value not in options:
                raise BeexpError(
                    f"unknown {key.lstrip('+')} {value!r}: available {', '.join(options)}"
                )


def _composition_error(exc: Exception, app: str) -> str:
    """One line for a Hydra/OmegaConf composition error, with its cause and without hints
    that do not apply (Hydra suggests ``+key=value`` for keys the schema does not have)."""
    import re

    message = " ".join(str(exc).split())
    unknown = re.match(r"Could not override '([^']+)'", message)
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


TORCH_MISSING = (
    "{what} needs torch, which is not installed: pip install torch==2.13.0 (a CPU build; any "
    "other spec may pull a multi-GB CUDA one), then pip install 'beexp[train]'"
)


def _yaml_error(exc) -> str:
    """One line for a config file that is not plain YAML."""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    where = f" in {mark.name}, line {mark.line + 1}" if mark is not None else ""
    return f"a config file is not plain YAML: {problem}{where} (no !!python or other tags)"


def _build_job(app: str, cfg, choices: dict):
    """The validated job of a composed config (raises BeexpError)."""
    try:
        if app == "eval":
            from beexp.runner import EvalJob

            return EvalJob.from_config(cfg, choices["method"], choices["env"])
        from beexp.agents.trainer import TrainJob

        return TrainJob.from_config(cfg, choices["method"], choices["env"], choices["ablation"])
    except ModuleNotFoundError as exc:
        if exc.name != "torch":
            raise
        what = "beexp train" if app == "train" else f"method={choices['method']}"
        raise BeexpError(TORCH_MISSING.format(what=what)) from None


def _validate(app: str, overrides: list[str], config_dirs: list[str]) -> None:
    """Compose and validate every job of the command line; raise BeexpError on the first bad."""
    import yaml
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf import open_dict
    from omegaconf.errors import OmegaConfBaseException

    from beexp.config import register_configs

    register_configs()
    dirs = ",".join("file://" + str(Path(d).resolve()) for d in config_dirs)
    search = [f"hydra.searchpath=[{dirs}]"] if config_dirs else []
    for job in _jobs(overrides):
        _check_group_choices(job, config_dirs)
        plain = [o for o in job if not o.lstrip("+~").startswith("hydra")]
        GlobalHydra.instance().clear()
        try:
            with initialize_config_module("beexp.conf", version_base="1.3"):
                cfg = compose(app, overrides=plain + search, return_hydra_config=True)
        except (HydraException, OmegaConfBaseException) as exc:
            raise BeexpError(_composition_error(exc, app)) from None
        except yaml.YAMLError as exc:  # e.g. a !!python tag (refused, never executed)
            raise BeexpError(_yaml_error(exc)) from None
        finally:
            GlobalHydra.instance().clear()
        choices = dict(cfg.hydra.runtime.choices)
        with open_dict(cfg):
            del cfg["hydra"]
        _build_job(app, cfg, choices)


def _task(app: str):
    def task(cfg) -> None:
        from hydra.core.hydra_config import HydraConfig

        choices = HydraConfig.get().runtime.choices
        try:
            job = _build_job(app, cfg, choices)
            if app == "eval":
                from beexp.runner import run_eval, summary

                if job.checkpoint:
                    print(f"method={job.method.name}: checkpoint {job.checkpoint} "
                          f"({job.checkpoint_source})", flush=True)  # fmt: skip
                episodes = run_eval(job)
                print(f"{job.run_id}: {len(episodes)} episodes in {job.store_root}/")
                print(summary(episodes))
            else:
                from beexp.agents.trainer import run_train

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
                print(
                    f"{job.run_id}: {len(training)} training episodes; last {len(last)}: "
                    f"steps {last['steps'].mean():.1f}, return {last['return'].mean():.1f}"
                    f"{greedy}; checkpoints in {job.checkpoint_dir()}/"
                )
        except BeexpError as exc:
            sys.exit(fail(str(exc)))

    return task


def _hydra_app(app: str, args: list[str]) -> int:
    import hydra

    from beexp.config import register_configs

    overrides, config_dirs, informational = _split_hydra_args(args)
    if not informational:
        try:
            _validate(app, overrides, config_dirs)
        except BeexpError as exc:
            return fail(str(exc))
    register_configs()
    main = hydra.main(config_path="pkg://beexp.conf", config_name=app, version_base="1.3")
    sys.argv = [f"beexp {app}", *args]
    main(_task(app))()
    return 0


# ------------------------------------------------------------------------------- demo
def _demo(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="beexp demo", description="paired comparison of a few methods on the default map"
    )
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--methods", nargs="+", default=list(DEMO_METHODS))
    parser.add_argument("--out", default="analysis/out/demo")
    args = parser.parse_args(argv)
    from PIL import Image

    from beexp.methods import load_method
    from beexp.rollout import make_env, run_episode
    from beexp.seeds import check_seed

    out = Path(args.out)
    try:
        methods = [load_method(name) for name in args.methods]  # validate all names first
        if args.episodes < 1:
            raise BeexpError(f"--episodes={args.episodes}: must be >= 1")
        check_seed(args.seed, "--seed")
        check_seed(args.seed + args.episodes - 1, "--seed + --episodes - 1")
        if any(p.exists() and not p.is_dir() for p in (out, *out.parents)):
            raise BeexpError(f"--out={args.out}: a file is in the way, need a folder")
    except BeexpError as exc:
        return fail(str(exc))
    out.mkdir(parents=True, exist_ok=True)
    print(
        f"{args.episodes} paired episodes per method on the default office map (seed {args.seed})"
    )
    print(f"{'method':<18}{'steps':>14}{'decisions':>14}{'path m':>14}{'coverage':>10}{'ok':>6}")

    def stat(values):
        return f"{np.mean(values):7.1f}±{np.std(values):<5.1f}"

    for method in methods:
        env = make_env(method, render_mode="rgb_array")
        results = [run_episode(env, method, args.seed + i) for i in range(args.episodes)]
        ok = sum(r.outcome == "success" for r in results)
        print(
            f"{method.name:<18}{stat([r.steps for r in results]):>14}"
            f"{stat([r.decision_steps for r in results]):>14}"
            f"{stat([r.path_m for r in results]):>14}"
            f"{np.mean([r.final_coverage for r in results]):>10.3f}{ok:>4}/{len(results)}"
        )
        Image.fromarray(env.unwrapped.render()).save(out / f"final_{method.name}.png")
    print(f"final snapshots (ground truth | belief and frontiers | occupancy) in {out}/")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: beexp {{{','.join(COMMANDS)}}} ...\n\n{__doc__}")
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command in ("eval", "train"):
        return _hydra_app(command, rest)
    if command == "figures":
        from beexp.analysis.app import main as figures_main

        return figures_main(rest)
    if command == "demo":
        return _demo(rest)
    return fail(f"unknown command {command!r}: available {', '.join(COMMANDS)}")


if __name__ == "__main__":
    sys.exit(main())
