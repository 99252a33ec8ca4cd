"""Shared test set-up: hypothesis profiles and the shared fixtures (the helpers the tests share
are the ``support`` package beside this file; torch loads only when used).

``HYPOTHESIS_PROFILE=ci`` (set by ``.ci/run``) derandomizes every property test, so CI draws the
same examples on every run and a rare example cannot block a landing by chance. Local runs
(``dev``, the default) draw new examples each time; a failure prints the ``@reproduce_failure``
blob and the seed (``pytest --hypothesis-seed=N``) that replay it.
"""

from __future__ import annotations

import os
import tempfile

import pytest
from hypothesis import settings

# The observable-cell cache (beexp.sim.maps.observable) of the tests: never the user's folder.
os.environ["BEEXP_CACHE_DIR"] = tempfile.mkdtemp(prefix="beexp-test-cache-")

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))


@pytest.fixture(scope="module")
def recorded():
    """16 recorded env transitions of a tiny map (``support.agents.record_episodes``)."""
    from support.agents import record_episodes

    return record_episodes(16)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """The tiny training run of ``support.agents.TINY_TRAIN``, uninterrupted, in-process."""
    from beexp.experiment.train import run_train
    from support.agents import TINY_TRAIN
    from support.jobs import compose_job

    root = tmp_path_factory.mktemp("trained") / "runs"
    job = compose_job("train", *TINY_TRAIN, f"store.root={root}")
    return job, root, run_train(job)


@pytest.fixture
def tiny_store(tmp_path):
    """The synthetic store of ``support.stores.tiny_episodes`` with 6 decisions per episode
    (tests/test_tables.py, tests/test_analysis_app.py)."""
    import numpy as np

    from support.stores import STEPS, decision_rows, tiny_episodes, write_store

    decisions = []
    rng = np.random.default_rng(3)
    for method in STEPS:
        for i in range(4):
            n = 6
            alphas = [0.2] * n if method == "alpha_0.2" else [5.0] * n
            if method == "random_alpha":
                alphas = list(rng.choice([0.2, 5.0], n))
            decisions += decision_rows(method, i, alphas, list(range(5, 5 * n + 1, 5)))
    return write_store(tmp_path / "runs", tiny_episodes(), decisions)


@pytest.fixture(scope="module")
def real_store(tmp_path_factory):
    """Two methods x 2 tiny real episodes by the runner, plus a synthetic training table
    (tests/test_tables.py, tests/test_analysis_app.py)."""
    from beexp.experiment.runner import run_eval
    from beexp.files import write_atomic
    from support.stores import eval_job, synthetic_training

    root = tmp_path_factory.mktemp("real") / "runs"
    for method in ("alpha_0.2", "random_alpha"):
        run_eval(eval_job(root, method))
    write_atomic(root / "training" / "part-train.parquet", synthetic_training())
    return root


@pytest.fixture
def diagonal_pocket_map(tmp_path):
    """(map path, start) where a re-plan stalls (tests/test_motion.py, test_soak.py).

    A 4 m x 4 m room at 0.05 m/cell split by a diagonal wall of single pixels with a 4-pixel
    gap. At the start, the planner's first move crosses the gap diagonally past two cells
    within the robot radius of the wall (the planner lets a path leave the robot's cell past
    impassable corners, the blocked test does not), and the cell it moves to is standable
    ground truth outside the main free component, so the robot is held back: without the
    progress rule, every motion step re-plans the same path, without moving, until the budget
    runs out."""
    import numpy as np
    from PIL import Image

    from beexp.sim.env import ExplorationEnv
    from beexp.sim.navigation.distance import obstacle_distance

    n, centre = 80, 45
    occupied = np.zeros((n, n), bool)
    occupied[:2, :] = occupied[-2:, :] = occupied[:, :2] = occupied[:, -2:] = True
    gap = {(centre + 2 - k, centre - 1 + k) for k in range(4)}
    for r in range(n):
        c = 2 * centre + 1 - r
        if 0 <= c < n and (r, c) not in gap:
            occupied[r, c] = True
    path = tmp_path / "diagonal_pocket.png"
    Image.fromarray(np.where(occupied, 0, 254).astype(np.uint8)).save(path)
    env = ExplorationEnv(map_path=str(path), resolution_m=0.05, scorers=["nearest"])
    env.reset(seed=0)
    world = env._world
    standable = ~world.occupied & (obstacle_distance(world.occupied) > 0.15 / 0.05)
    starts = [
        (int(r), int(c))
        for r, c in np.argwhere(world.reachable)
        for dr, dc in ((1, 1), (1, -1), (-1, 1), (-1, -1))
        if standable[r + dr, c + dc]
        and not world.reachable[r + dr, c + dc]
        and not standable[r + dr, c]
        and not standable[r, c + dc]
    ]
    assert len(starts) == 1  # the one reachable cell diagonally next to the pocket
    return str(path), starts[0]
