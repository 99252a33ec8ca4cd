"""The simulator still plays the committed result files' episodes: the first episodes of each
heuristic baseline on the fixed office's held-out starts, on unseen generated offices and
classrooms (results/seeds) and at both noise levels (results/noise), replayed as ``beexp eval``
plays them, give the stored steps, decisions, path and coverage exactly. A change that alters
episodes (a search that settles cells in another order, a sensor detail) fails here, so it
must come with a new simulation version and re-measured results (docs/simulation.md)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from support.jobs import compose_job

RESULTS = Path(__file__).resolve().parents[1] / "results"
REPLAYED = 3  # episodes per (method, env)
NOISE = {  # the noise study's level presets (scripts/noise_study.py LEVELS)
    "moderate": ("noise=moderate", "pose=slam"),
    "high": ("noise=high", "pose=odometry"),
}
CASES = [  # (results file, method, env overrides)
    *[("seeds", m, ("env=default", "env.starts=eval"))
      for m in ("alpha_0.2", "nearest_frontier", "alpha_5.0", "random_frontier")],
    *[("seeds", m, (f"env={env}",)) for m in ("alpha_0.2", "nearest_frontier")
      for env in ("office_random", "classroom")],
    *[("noise", m, (*env, *NOISE[level])) for m in ("alpha_0.2", "nearest_frontier")
      for env in (("env=default", "env.starts=eval"), ("env=office_random",))
      for level in NOISE],
]  # fmt: skip


def case_id(case) -> str:
    folder, method, overrides = case
    return f"{folder}-{method}-" + "-".join(o.split("=")[1] for o in overrides)


@pytest.mark.parametrize("case", CASES, ids=[case_id(c) for c in CASES])
def test_the_first_episodes_of_a_committed_file_replay_exactly(case):
    from beexp.experiment.rollout import make_env, run_episode
    from beexp.experiment.seeds import episode_seed

    folder, method, overrides = case
    path = RESULTS / folder / "episodes.parquet"
    if not path.is_file():
        pytest.skip(f"{path} is not in this checkout")
    job = compose_job("eval", f"method={method}", *overrides)
    stored = pd.read_parquet(path)
    stored = stored[(stored["method"] == method) & (stored["env"] == job.env_label)]
    stored = stored.set_index("episode").sort_index()
    assert len(stored) >= REPLAYED, f"{job.env_label}: {len(stored)} stored episodes"
    env = make_env(job.method, **job.episode_env_kwargs)
    for episode in range(REPLAYED):
        result = run_episode(env, job.method, episode_seed(job.seed, episode))
        row = stored.loc[episode]
        assert (result.steps, result.n_decisions) == (row["steps"], row["n_decisions"])
        np.testing.assert_allclose(result.path_m, row["path_m"], rtol=1e-9)
        np.testing.assert_allclose(result.final_coverage, row["final_coverage"], rtol=1e-9)
