"""``beexp store check [--repair]``: verify every file of a result store (like ``git fsck``);
``beexp store merge SRC…``: copy the runs of other stores into it
(:mod:`beexp.experiment.store_merge`).

Prints one line per problem (``path: what is wrong``) and a summary line; exit status 0 when the
store is clean, 1 when problems were found, 2 for a usage error. ``--repair`` moves corrupt
files into ``<root>/quarantine/``, removes orphan temporaries and prints the runs to re-run
(:mod:`beexp.experiment.store_check`); it exits 0 when it repaired every problem, 1 when some
are left that it cannot repair.
"""

from __future__ import annotations

import argparse

from beexp.cli.common import fail
from beexp.errors import BeexpError

PROG = "beexp store"
EPILOG = """examples:
  beexp store check                        check runs/
  beexp store check store.root=/data/runs  (or --root /data/runs)
  beexp store check --repair               move corrupt files into runs/quarantine/,
                                           remove orphan temporaries, name the runs to re-run
  beexp store merge other/runs store.root=runs
                                           copy the runs and chunks runs/ lacks from other/runs

exit status: 0 the store is clean (after --repair: every problem repaired; merge: merged),
1 problems found (left), 2 a usage error or a merge refused (nothing written).
"""


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are beexp's one line and status 2."""

    def error(self, message: str):
        raise BeexpError(f"{self.prog}: {message} (beexp store --help)")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        description="Verify every file of a result store, and repair what can be repaired.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="action", metavar="{check,merge}", required=True)
    check = _command(
        commands,
        parser,
        "check",
        help="check every file of the store (--repair: and repair it)",
        description="Check every file of a result store: Parquet files readable with their "
        "table's schema, runs vs episodes, chunk rows joined to episodes, orphan "
        "temporaries, the lock folder.",
    )
    check.add_argument("--root", help="the store (default runs; also store.root=PATH)")
    check.add_argument(
        "--repair",
        action="store_true",
        help="move corrupt files into ROOT/quarantine/, remove orphan temporaries, "
        "name the runs to re-run",
    )
    check.add_argument("overrides", nargs="*", metavar="store.root=PATH")
    merge = _command(
        commands,
        parser,
        "merge",
        help="copy into the store the runs and finished chunks of other stores",
        description="Copy into the store (the target) every run and finished chunk of the "
        "SOURCE stores that it lacks; a chunk both hold must hold the same episodes. Sources "
        "are only read. A later `beexp eval` of a merged run plays only its missing episodes.",
    )
    merge.add_argument("--root", help="the target store (default runs; also store.root=PATH)")
    merge.add_argument("items", nargs="+", metavar="SOURCE", help="stores to copy from "
                       "(and store.root=PATH, the target)")  # fmt: skip
    return parser


def _command(commands, parser, name: str, **texts) -> argparse.ArgumentParser:
    """A ``beexp store`` subcommand with the shared epilog and the one-line usage errors."""
    command = commands.add_parser(
        name, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter, **texts
    )
    command.error = parser.error  # type: ignore[method-assign]
    return command


def run_store(argv: list[str]) -> int:
    """``beexp store …``; returns the exit status."""
    from beexp.experiment.store_check import check_store
    from beexp.experiment.store_repair import repair_store

    try:
        args = _parser().parse_args(argv)
        if args.action == "merge":
            return _merge(args)
        root = _store_root(args)
        report = check_store(root)
        for problem in report.problems:
            print(problem.line())
        if not args.repair:
            print(report.summary())
            return 1 if report.problems else 0
        repaired = repair_store(report)
    except BeexpError as exc:
        return fail(str(exc))
    for source, target in repaired.moved:
        print(f"moved {source} -> {target}")
    for path in repaired.removed:
        print(f"removed {path}")
    for run_id, how in repaired.reruns.items():
        print(f"re-run {run_id}: {how}")
    print(repaired.summary())
    return 1 if repaired.left else 0


def _merge(args) -> int:
    from beexp.experiment.store_merge import merge_stores

    args.overrides = [i for i in args.items if i.startswith("store.root=")]
    sources = [i for i in args.items if not i.startswith("store.root=")]
    if not sources:
        raise BeexpError("beexp store merge: give the stores to merge from (beexp store --help)")
    report = merge_stores(sources, _store_root(args))
    for line in report.left:
        print(line)
    print(report.summary())
    return 0


def _store_root(args) -> str:
    """The store from ``--root`` or ``store.root=PATH`` (not both), default ``runs``."""
    roots = [args.root] if args.root is not None else []
    for item in args.overrides:
        key, equals, value = item.partition("=")
        if key != "store.root" or not equals:
            raise BeexpError(
                f"{item}: unknown argument; the store is store.root=PATH or --root PATH"
            )
        roots.append(value)
    if len(roots) > 1:
        raise BeexpError(f"two stores given ({', '.join(roots)}): give store.root=PATH once")
    return roots[0] if roots else "runs"
