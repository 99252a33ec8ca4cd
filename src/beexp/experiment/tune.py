"""The tuned heuristic: the (α, λ) of ``behavioral:α/m^λ`` (utility I(f) / length^λ, Eq. 4.6 at
λ = 1) with the fewest mean motion steps on the learners' validation episodes
(docs/scorers.md, "Tuned heuristic").

A learned policy selects its checkpoint on the greedy validation episodes of its training run
(:func:`beexp.experiment.seeds.validation_seed` of its seed, in its training env); the tuned
heuristic gets the same knob on the same episodes: every point of the grid plays the
validation episodes of every training seed, and the grid point of fewest mean steps wins
(ties: the lower λ, then the lower α — the simpler rule). No evaluation episode is played.

    python -m beexp.experiment.tune --out results/tuned/default.csv env=default env.starts=train

writes one row per grid point and validation episode (steps, success) to ``--out``, and prints
the ranking; the chosen scorer is the ``scorers`` of a method file (``conf/method/tuned_*.yaml``).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

from beexp.errors import BeexpError, report
from beexp.experiment.jobs import compose_job, composition_error
from beexp.experiment.methods import Method
from beexp.experiment.rollout import make_env, run_episode
from beexp.experiment.seeds import validation_seed
from beexp.files import write_with
from beexp.sim.settings import ANALYSIS_ALPHAS

GRID_POWERS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)  # λ: 0 the gain alone, 1 the thesis, 3 near-nearest
GRID_ALPHAS = ANALYSIS_ALPHAS


def grid_specs(alphas=GRID_ALPHAS, powers=GRID_POWERS) -> list[str]:
    """The scorer of every grid point, λ = 1 written as the thesis' ``behavioral:α``, and
    ``nearest``, the limit λ → ∞ (the length alone ranks), so that the tuned heuristic is
    never worse on validation than the nearest frontier."""
    grid = [
        f"behavioral:{float(a)!r}" + ("" if p == 1.0 else f"/m^{float(p)!r}")
        for p in powers
        for a in alphas
    ]
    return [*grid, "nearest"]


def training_env(overrides: list[str]) -> tuple[dict, int]:
    """(env settings, validation episodes per seed) of the training job ``beexp train
    <overrides>`` would run: the env its greedy validation plays."""
    job = compose_job("train", *overrides)
    env_kwargs = {k: v for k, v in job.env_kwargs.items() if k not in ("scorers", "observation")}
    return env_kwargs, int(job.dqn.eval_episodes)


_ENVS: dict = {}  # in a process: scorer spec → (its env settings, its env), built once


def _play(task) -> dict:
    spec, env_kwargs, seed, index = task
    method = Method("tuned", (spec,))
    if spec not in _ENVS or _ENVS[spec][0] != env_kwargs:  # a map is set up once per scorer
        _ENVS[spec] = (env_kwargs, make_env(method, **env_kwargs, observation="none"))
    result = run_episode(_ENVS[spec][1], method, validation_seed(seed, index))
    return dict(
        scorer=spec,
        seed=seed,
        validation_episode=index,
        steps=int(result.steps),
        success=result.outcome == "success",
    )


def tune(
    env_kwargs: dict, seeds: list[int], episodes: int, specs: list[str], workers: int = 1
) -> pd.DataFrame:
    """One row per scorer of ``specs`` and validation episode ``index < episodes`` of each
    training seed of ``seeds``: motion steps and success."""
    for spec in specs:
        Method("tuned", (spec,))  # a bad spec is refused before any episode
    tasks = [(spec, env_kwargs, s, i) for spec in specs for s in seeds for i in range(episodes)]
    if workers <= 1:
        rows = [_play(t) for t in tasks]
    else:
        with ProcessPoolExecutor(workers) as pool:
            rows = list(pool.map(_play, tasks, chunksize=8))
    return pd.DataFrame(rows)


def ranking(episodes: pd.DataFrame) -> pd.DataFrame:
    """Grid points by mean steps, best first (ties: lower λ, then lower α)."""
    from math import inf

    from beexp.sim.scoring.scorers import Scorer

    table = episodes.groupby("scorer", sort=False).agg(
        episodes=("steps", "size"), steps=("steps", "mean"), success=("success", "mean")
    )
    parsed = [Scorer.parse(s) for s in table.index]
    table["alpha"] = [s.alpha for s in parsed]
    table["length_power"] = [s.length_power if s.uses_information else inf for s in parsed]
    return table.sort_values(["steps", "length_power", "alpha"]).reset_index()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Tune (alpha, length power) of the heuristic on the training validation "
        "episodes; the remaining arguments are beexp train overrides (the training env)."
    )
    parser.add_argument("--out", required=True, help="CSV of the grid's validation episodes")
    parser.add_argument("--seeds", default="0,1,2,3,4", help="training seeds (comma-separated)")
    parser.add_argument("--episodes", type=int, default=None, help="default: train.eval_episodes")
    parser.add_argument("--workers", type=int, default=1)
    args, overrides = parser.parse_known_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        return report(BeexpError(f"--seeds {args.seeds!r}: comma-separated integers"))
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        env_kwargs, per_seed = training_env(overrides)
        episodes = tune(env_kwargs, seeds, args.episodes or per_seed, grid_specs(), args.workers)
    except BeexpError as exc:
        return report(exc)
    except (HydraException, OmegaConfBaseException) as exc:  # a bad override
        return report(composition_error(exc, "train"))
    out = Path(args.out)
    write_with(out, lambda temporary: episodes.to_csv(temporary, index=False))
    print(ranking(episodes).head(10).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
