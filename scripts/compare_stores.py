"""Check that two result stores hold bit-identical episodes, decisions, choices and steps.

    python scripts/compare_stores.py BEFORE AFTER

For refactors and speed-ups that must not change a number (the same sweep run before and
after the change into two stores). Rows are matched by run id and keys; only what may
differ between two runs of the same job is left out: ``wall_s`` and the runs table
(timestamps, host, commit). Exit 0 when every table is identical, 1 with the first difference.
"""

from __future__ import annotations

import argparse
import sys

import pandas as pd

from beexp.experiment.store import Store

KEYS = {
    "episodes": ["run_id", "episode"],
    "decisions": ["run_id", "episode", "decision"],
    "alpha_choices": ["run_id", "episode", "decision", "alpha"],
    "steps": ["run_id", "episode", "step"],
}
VARIES = ["wall_s"]  # differs between two runs of the same job


def table(root, name: str, ignore=()) -> pd.DataFrame:
    frame = Store(root).load(name)
    frame = frame.drop(columns=[c for c in (*VARIES, *ignore) if c in frame])
    return frame.sort_values(KEYS[name]).reset_index(drop=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument(
        "--ignore",
        action="append",
        default=[],
        metavar="COLUMN",
        help="also leave out COLUMN, e.g. checkpoint (the model's path: two source trees)",
    )
    args = parser.parse_args()
    for name in KEYS:
        before, after = table(args.before, name, args.ignore), table(args.after, name, args.ignore)
        try:
            pd.testing.assert_frame_equal(before, after, check_exact=True)
        except AssertionError as difference:
            print(f"{name}: differ\n{difference}", file=sys.stderr)
            return 1
        print(f"{name}: {len(before)} rows, identical")
    return 0


if __name__ == "__main__":
    sys.exit(main())
