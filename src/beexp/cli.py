"""The ``beexp`` command line: ``beexp eval`` and ``beexp train`` (Hydra), ``figures``, ``demo``.

``beexp eval|train [-m] [overrides]`` composes ``conf/eval.yaml`` or ``conf/train.yaml`` with
the env, method and ablation groups and runs each job into the result store. Before Hydra
starts, every job the command line describes (each combination of swept values) is composed
and validated, so a user mistake — an unknown method, ``episodes=-1``, α ≤ 0, a missing map —
ends with one line and a non-zero exit before any episode runs or anything is written to the
store.

Hydra habits (#11): ``--cfg job`` prints the composed config of every command, ``--help`` opens
with the command's own text, ``-sc install=bash`` prints a completion script whose queries
(``beexp -sc query=bash`` with the shell's ``COMP_LINE``) are routed to the subcommand's config,
and the end-of-job summaries go through ``logging`` (logger ``beexp``) so that they reach
Hydra's job log as well as the console.
"""

from __future__ import annotations

import argparse
import itertools
import logging
import os
import re
import sys
from pathlib import Path

import numpy as np

from beexp.errors import BeexpError, report

COMMANDS = ("eval", "train", "figures", "demo")
DESCRIPTIONS = {
    "eval": "run paired episodes of one method (or a -m sweep) into the result store",
    "train": "train the DQN that picks the Prelec alpha at every decision (needs torch)",
    "figures": "the tables, figures and report.md of thesis §5 from the result store",
    "demo": "a quick paired comparison on the default map, without the store",
}
HELP = """usage: beexp {{eval,train,figures,demo}} [args ...]
       beexp <command> --help | beexp --version | beexp -sc install=bash

Behavioral-entropy frontier exploration with a learned risk attitude (thesis reproduction).

commands:
{commands}

examples:
  beexp eval method=alpha_0.2 episodes=100              100 episodes into runs/
  beexp eval -m method=alpha_0.2,alpha_5.0 episodes=100 workers=2
  beexp train method=model train.episodes=3000
  beexp figures store.root=runs out=analysis
  beexp demo --episodes 5 --seed 0
  beexp eval --cfg job method=shannon                   the composed config, nothing runs

options:
  -h, --help        this text (beexp <command> --help: the command's own)
  -V, --version     the beexp and simulation versions
  -sc install=bash  print a bash/zsh completion script: eval "$(beexp -sc install=bash)"
                    (uninstall=bash undoes it; install=fish for fish)
"""
DEMO_OPTIONS = ("--episodes", "--seed", "--methods", "--out", "--help")
DEMO_METHODS = ("alpha_0.2", "alpha_5.0", "shannon", "nearest_frontier", "random_alpha")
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


log = logging.getLogger("beexp")  # not __name__: that is __main__ under python -m beexp.cli


fail = report  # beexp: error: <one line>, exit status 2


def version_text() -> str:
    """``beexp <version>`` and the simulation version (episode numbers depend on it)."""
    from importlib.metadata import PackageNotFoundError, version

    from beexp.sim.env import SIMULATION_VERSION

    try:
        package = version("beexp")
    except PackageNotFoundError:  # a source tree on sys.path, not installed
        package = "unknown (not installed)"
    return f"beexp {package}\nsimulation version {SIMULATION_VERSION}"


# ------------------------------------------------------------------------------- eval
def _split_hydra_args(args: list[str]) -> tuple[list[str], list[str], bool]:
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
    from beexp.experiment.config import GROUPS, group_options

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

    from beexp.experiment.jobs import build_job, compose

    for job in _jobs(overrides):
        _check_group_choices(job, config_dirs)
        plain = [o for o in job if not o.lstrip("+~").startswith("hydra")]
        try:
            cfg, choices = compose(app, plain, config_dirs)
        except (HydraException, OmegaConfBaseException) as exc:
            raise BeexpError(_composition_error(exc, app)) from None
        except yaml.YAMLError as exc:  # e.g. a !!python tag (refused, never executed)
            raise BeexpError(_yaml_error(exc)) from None
        if build:
            build_job(app, cfg, choices, plain)


def _task(app: str):
    def task(cfg) -> None:
        from hydra.core.hydra_config import HydraConfig

        from beexp.experiment.jobs import build_job

        choices = HydraConfig.get().runtime.choices
        try:
            job = build_job(app, cfg, choices, HydraConfig.get().overrides.task)
            if app == "eval":
                from beexp.experiment.runner import run_eval, summary

                if job.model:
                    log.info("method=%s: checkpoint %s (%s), stored as method %s",
                             job.method.name, job.checkpoint, job.model.how, job.label)  # fmt: skip
                episodes = run_eval(job)
                log.info("%s: %d episodes in %s/", job.run_id, len(episodes), job.store_root)
                for line in summary(episodes).splitlines():  # one record a line: aligned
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

    return task


def _hydra_app(app: str, args: list[str]) -> int:
    if any(a in ("--version", "-V") for a in args):
        print(version_text())
        return 0
    if "-sc" in args or "--shell-completion" in args:
        return _shell_completion(args)
    overrides, config_dirs, informational = _split_hydra_args(args)
    if informational and any(a in ("-m", "--multirun") for a in args):
        shown = next((a for a in args if a.startswith("-") and a not in ("-m", "--multirun")), "")
        return fail(f"-m and {shown} do not go together: drop -m to see one job's config")
    try:
        _validate(app, overrides, config_dirs, build=not informational)
    except BeexpError as exc:
        return fail(str(exc))
    _run_hydra(app, args, f"beexp {app}")
    return 0


def _run_hydra(app: str, args: list[str], program: str, task=None) -> None:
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


# ------------------------------------------------------------------- shell completion
def _shell_completion(args: list[str]) -> int:
    """``-sc install=SHELL`` / ``uninstall=SHELL`` / ``query=SHELL``, for any command.

    The installed script completes the program ``beexp`` and calls ``beexp -sc query=SHELL``
    with the whole line in ``COMP_LINE`` (Hydra's ``BashCompletion``); the subcommand is read
    from that line and removed from it, so Hydra completes that command's config.
    """
    actions = [a for a in args if a.partition("=")[0] in ("install", "uninstall", "query")]
    if len(actions) != 1:
        return fail("-sc needs one of install=SHELL, uninstall=SHELL, query=SHELL (e.g. bash)")
    action, _, shell = actions[0].partition("=")
    if action != "query":
        # Hydra names the program to complete after sys.argv[0]: "beexp", not "beexp eval".
        _run_hydra("eval", ["-sc", actions[0]], "beexp")
        return 0
    line = os.environ.get("COMP_LINE")
    if line is None:
        return fail("-sc query=SHELL reads the line from COMP_LINE, which the shell sets")
    words = line.split()
    new_word = line[-1:].isspace()
    if len(words) < 2 or (len(words) == 2 and not new_word):  # completing the command itself
        print(("\n" if shell == "fish" else " ").join([*COMMANDS, "--help", "--version"]))
        return 0
    command = words[1]
    if command == "demo":
        if words[-1 if new_word else -2] == "--methods":
            from beexp.experiment.config import group_options

            print(" ".join(group_options("method")))
        else:
            print(" ".join(DEMO_OPTIONS))
        return 0
    if command not in ("eval", "train", "figures"):
        return 0
    # "beexp eval method=" → "beexp method=" (Hydra strips the program name only)
    os.environ["COMP_LINE"] = re.sub(r"^\s*\S+\s+\S+", "beexp", line, count=1)
    _, config_dirs, _ = _split_hydra_args(words[2:])
    dirs = [item for d in config_dirs for item in ("--config-dir", d)]
    with open(os.devnull, "w") as devnull:  # no Hydra error text on the user's prompt
        stderr, sys.stderr = sys.stderr, devnull
        try:
            _run_hydra(command, [*dirs, "-sc", actions[0]], "beexp", task=lambda cfg: None)
        except SystemExit:
            pass
        finally:
            sys.stderr = stderr
    return 0


# ------------------------------------------------------------------------------- demo
def _demo(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="beexp demo",
        description=(
            "Paired comparison of a few methods on the default map, without the store.\n"
            "Episode i is reset with the seed of `beexp eval` episode i for the same --seed,\n"
            "so its numbers are those the store holds for episode i."
        ),
        epilog=(
            "examples:\n"
            "  beexp demo --episodes 5 --seed 0\n"
            "  beexp demo --methods alpha_0.2 alpha_5.0 --out /tmp/demo\n\n"
            "Prints mean ± sd per method; the final snapshots go to OUT/final_METHOD.png.\n"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--episodes", type=int, default=10, help="paired episodes (10)")
    parser.add_argument("--seed", type=int, default=0, help="master seed, as beexp eval's (0)")
    parser.add_argument(
        "--methods", nargs="+", default=list(DEMO_METHODS), help="methods (default: 5 of them)"
    )
    parser.add_argument("--out", default="analysis/out/demo", help="snapshot folder")
    args = parser.parse_args(argv)
    from PIL import Image

    from beexp.experiment.methods import load_method
    from beexp.experiment.rollout import make_env, run_episode
    from beexp.experiment.seeds import check_seed, episode_seed
    from beexp.formatting import mean_sd, sample_sd

    out = Path(args.out)
    try:
        methods = [load_method(name) for name in args.methods]  # validate all names first
        if args.episodes < 1:
            raise BeexpError(f"--episodes={args.episodes}: must be >= 1")
        check_seed(args.seed, "--seed")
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
        return f"{mean_sd(float(np.mean(values)), sample_sd(values)):>13}"

    for method in methods:
        env = make_env(method, render_mode="rgb_array")
        # episode i: the store's episode i (beexp eval seed=--seed), not a third set (#11)
        seeds = [episode_seed(args.seed, i) for i in range(args.episodes)]
        results = [run_episode(env, method, seed) for seed in seeds]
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
        commands = "\n".join(f"  {c:<9} {DESCRIPTIONS[c]}" for c in COMMANDS)
        print(HELP.format(commands=commands), end="")
        return 0 if argv else 2
    if argv[0] in ("-V", "--version"):
        print(version_text())
        return 0
    if argv[0] in ("-sc", "--shell-completion"):
        return _shell_completion(argv[1:])
    command, rest = argv[0], argv[1:]
    if command in ("figures", "demo") and ("-sc" in rest or "--shell-completion" in rest):
        return _shell_completion(rest)
    if command in ("figures", "demo") and any(a in ("-V", "--version") for a in rest):
        print(version_text())
        return 0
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
