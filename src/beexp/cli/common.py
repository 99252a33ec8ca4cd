"""What every command shares: the ``beexp`` logger, the one-line error, the version text."""

from __future__ import annotations

import logging

from beexp.errors import report

COMMANDS = ("eval", "train", "figures", "store", "demo")
DESCRIPTIONS = {
    "eval": "run paired episodes of one method (or a -m sweep) into the result store",
    "train": "train the DQN that picks the Prelec alpha at every decision (needs torch)",
    "figures": "the tables, figures and report.md of thesis §5 from the result store",
    "store": "check every file of a result store (store check, --repair), merge stores",
    "demo": "a quick paired comparison on the default map, without the store",
}
HELP = """usage: beexp {{eval,train,figures,store,demo}} [args ...]
       beexp <command> --help | beexp --version | beexp -sc install=bash

Behavioral-entropy frontier exploration with a learned risk attitude (thesis reproduction).

commands:
{commands}

examples:
  beexp eval method=alpha_0.2 episodes=100              100 episodes into runs/
  beexp eval -m method=alpha_0.2,alpha_5.0 episodes=100 workers=2
  beexp train method=model train.episodes=3000
  beexp figures store.root=runs out=analysis
  beexp store check --repair store.root=runs           fsck: move corrupt files aside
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
