"""Shell completion (``beexp -sc install=bash``): Hydra's script, with queries routed to the
subcommand's config."""

from __future__ import annotations

import os
import re
import sys

from beexp.cli.common import COMMANDS, DEMO_OPTIONS, fail
from beexp.cli.hydra_app import run_hydra, split_hydra_args


def shell_completion(args: list[str]) -> int:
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
        run_hydra("eval", ["-sc", actions[0]], "beexp")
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
    _, config_dirs, _ = split_hydra_args(words[2:])
    dirs = [item for d in config_dirs for item in ("--config-dir", d)]
    with open(os.devnull, "w") as devnull:  # no Hydra error text on the user's prompt
        stderr, sys.stderr = sys.stderr, devnull
        try:
            run_hydra(command, [*dirs, "-sc", actions[0]], "beexp", task=lambda cfg: None)
        except SystemExit:
            pass
        finally:
            sys.stderr = stderr
    return 0
