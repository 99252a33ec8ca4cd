"""The ``beexp`` command line: ``eval`` and ``train`` (Hydra), ``figures``, ``store``, ``demo``.

``beexp eval|train [-m] [overrides]`` composes ``conf/eval.yaml`` or ``conf/train.yaml`` with
the env, method and ablation groups and runs each job into the result store. Before Hydra
starts, every job the command line describes (each combination of swept values) is composed
and validated, so a user mistake — an unknown method, ``episodes=-1``, α ≤ 0, a missing map —
ends with one line and a non-zero exit before any episode runs or anything is written to the
store.

Hydra habits: ``--cfg job`` prints the composed config of every command, ``--help`` opens
with the command's own text, ``-sc install=bash`` prints a completion script whose queries
(``beexp -sc query=bash`` with the shell's ``COMP_LINE``) are routed to the subcommand's config,
and the end-of-job summaries go through ``logging`` (logger ``beexp``) so that they reach
Hydra's job log as well as the console.
"""

from __future__ import annotations

import sys

from beexp.cli.common import COMMANDS, DESCRIPTIONS, HELP, fail, version_text
from beexp.cli.completion import shell_completion
from beexp.cli.demo import run_demo
from beexp.cli.hydra_app import run_app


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
        return shell_completion(argv[1:])
    command, rest = argv[0], argv[1:]
    if "-sc" in rest or "--shell-completion" in rest:
        return shell_completion(rest)
    if any(a in ("-V", "--version") for a in rest):
        print(version_text())
        return 0
    if command in ("eval", "train"):
        return run_app(command, rest)
    if command == "figures":
        from beexp.analysis.app import main as figures_main

        return figures_main(rest)
    if command == "store":
        from beexp.cli.store import run_store

        return run_store(rest)
    if command == "demo":
        return run_demo(rest)
    return fail(f"unknown command {command!r}: available {', '.join(COMMANDS)}")
