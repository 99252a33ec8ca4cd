"""``beexp store check [--repair]``: verify every file of a result store (like ``git fsck``).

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

exit status: 0 the store is clean (after --repair: every problem repaired), 1 problems
found (left), 2 a usage error.
"""


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are beexp's one line and status 2."""

    def error(self, message: str):
        raise BeexpError(f"{self.prog}: {message} (beexp store check --help)")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        description="Verify every file of a result store, and repair what can be repaired.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="action", metavar="check", required=True)
    check = commands.add_parser(
        "check",
        help="check every file of the store (--repair: and repair it)",
        description="Check every file of a result store: Parquet files readable with their "
        "table's schema, runs vs episodes, chunk rows joined to episodes, orphan "
        "temporaries, the lock folder.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    check.error = parser.error  # type: ignore[method-assign]
    check.add_argument("--root", help="the store (default runs; also store.root=PATH)")
    check.add_argument(
        "--repair",
        action="store_true",
        help="move corrupt files into ROOT/quarantine/, remove orphan temporaries, "
        "name the runs to re-run",
    )
    check.add_argument("overrides", nargs="*", metavar="store.root=PATH")
    return parser


def run_store(argv: list[str]) -> int:
    """``beexp store …``; returns the exit status."""
    from beexp.experiment.store_check import check_store
    from beexp.experiment.store_repair import repair_store

    try:
        args = _parser().parse_args(argv)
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
