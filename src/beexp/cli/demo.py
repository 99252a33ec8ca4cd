"""``beexp demo``: a quick paired comparison on the default map, without the store."""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from beexp.cli.common import DEMO_METHODS, fail
from beexp.cli.hydra_app import os_error_text
from beexp.errors import BeexpError

DEMO_SUMMARY = (("steps", "steps"), ("n_decisions", "decisions"), ("path_m", "path m"),
                ("final_coverage", "coverage"))  # fmt: skip


def run_demo(argv: list[str]) -> int:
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
    import pandas as pd
    from PIL import Image

    from beexp.experiment.methods import load_method
    from beexp.experiment.rollout import make_env, run_episode
    from beexp.experiment.seeds import check_seed, episode_seed
    from beexp.formatting import episode_summary

    out = Path(args.out)
    try:
        methods = [load_method(name) for name in args.methods]  # validate all names first
        if args.episodes < 1:
            raise BeexpError(f"--episodes={args.episodes}: must be >= 1")
        check_seed(args.seed, "--seed")
        if any(p.exists() and not p.is_dir() for p in (out, *out.parents)):
            raise BeexpError(f"--out={args.out}: a file is in the way, need a folder")
        _check_writable(out)
    except BeexpError as exc:
        return fail(str(exc))
    except OSError as exc:  # a read-only or full --out
        return fail(f"--out={args.out}: cannot write there: {os_error_text(exc)}")
    print(
        f"{args.episodes} paired episodes per method on the default office map (seed {args.seed})"
    )
    rows = []
    for method in methods:
        env = make_env(method, render_mode="rgb_array")
        # episode i: the store's episode i (beexp eval seed=--seed), not a third set
        seeds = [episode_seed(args.seed, i) for i in range(args.episodes)]
        results = [run_episode(env, method, seed) for seed in seeds]
        rows += [{"method": method.name, **r.row()} for r in results]
        try:
            _save_png(Image.fromarray(env.unwrapped.render()), out / f"final_{method.name}.png")
        except OSError as exc:
            return fail(f"--out={args.out}: cannot write there: {os_error_text(exc)}")
    print(episode_summary(pd.DataFrame(rows), DEMO_SUMMARY))
    print(f"final snapshots (ground truth | belief and frontiers | occupancy) in {out}/")
    return 0


def _check_writable(out: Path) -> None:
    """Make ``out`` and write a file there, before any episode runs (raises OSError)."""
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=out, prefix=".beexp-demo-"):
        pass


def _save_png(image, path: Path) -> None:
    """Write ``path`` whole or not at all: a partial file is removed, an old one is kept."""
    partial = path.with_name(f".{path.name}.partial")
    try:
        image.save(partial, format="PNG")
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
