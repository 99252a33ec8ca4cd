"""The ``beexp`` command line.

``beexp demo`` runs a small paired comparison of methods on the default office map, prints
a summary table and writes a snapshot picture. (Hydra-based ``train``/``eval``/``figures``
come with later issues.)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from beexp.errors import BeexpError

DEMO_METHODS = ("alpha_0.2", "alpha_5.0", "shannon", "nearest_frontier", "random_alpha")


def _demo(args) -> None:
    from PIL import Image

    from beexp.methods import load_method
    from beexp.rollout import make_env, run_episode

    methods = [load_method(name) for name in args.methods]  # validate all names first
    if args.episodes < 1:
        raise BeexpError(f"--episodes={args.episodes}: must be >= 1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    header = f"{'method':<18}{'steps':>14}{'decisions':>14}{'path m':>14}{'coverage':>10}{'ok':>6}"
    print(
        f"{args.episodes} paired episodes per method on the default office map (seed {args.seed})"
    )
    print(header)
    for method in methods:
        env = make_env(method, render_mode="rgb_array")
        results = [run_episode(env, method, args.seed + i) for i in range(args.episodes)]

        def stat(values):
            return f"{np.mean(values):7.1f}±{np.std(values):<5.1f}"

        ok = sum(r.outcome == "success" for r in results)
        print(
            f"{method.name:<18}{stat([r.steps for r in results]):>14}"
            f"{stat([r.decision_steps for r in results]):>14}"
            f"{stat([r.path_m for r in results]):>14}"
            f"{np.mean([r.final_coverage for r in results]):>10.3f}{ok:>4}/{len(results)}"
        )
        Image.fromarray(env.unwrapped.render()).save(out / f"final_{method.name}.png")
    print(f"final snapshots (ground truth | belief and frontiers | occupancy) in {out}/")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="beexp", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="paired comparison of a few methods on the default map")
    demo.add_argument("--episodes", type=int, default=10)
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--methods", nargs="+", default=list(DEMO_METHODS))
    demo.add_argument("--out", default="analysis/out/demo")
    args = parser.parse_args(argv)
    try:
        if args.command == "demo":
            _demo(args)
    except BeexpError as exc:
        print(f"beexp: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
