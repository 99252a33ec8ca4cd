"""Shared test set-up: hypothesis profiles, composing jobs as the CLI does, and the learner
tests' shared fixtures (their helpers are in ``agents_support``; torch loads only when used).

``HYPOTHESIS_PROFILE=ci`` (set by ``.ci/run``) derandomizes every property test, so CI draws the
same examples on every run and a rare example cannot block a landing by chance. Local runs
(``dev``, the default) draw new examples each time; a failure prints the ``@reproduce_failure``
blob and the seed (``pytest --hypothesis-seed=N``) that replay it.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))


def compose_config(app: str, *overrides: str):
    """(config, group choices) of ``beexp <app> <overrides>``, composed as the CLI does."""
    from beexp.experiment.jobs import compose

    return compose(app, overrides)


def compose_job(app: str, *overrides: str):
    """The validated EvalJob/TrainJob ``beexp <app> <overrides>`` would run (as the CLI)."""
    from beexp.experiment.jobs import compose_job as build

    return build(app, *overrides)


@pytest.fixture(scope="module")
def recorded():
    """16 recorded env transitions of a tiny map (``agents_support.record_episodes``)."""
    from agents_support import record_episodes

    return record_episodes(16)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """The tiny training run of ``agents_support.TINY_TRAIN``, uninterrupted, in-process."""
    from agents_support import TINY_TRAIN
    from beexp.experiment.train import run_train

    root = tmp_path_factory.mktemp("trained") / "runs"
    job = compose_job("train", *TINY_TRAIN, f"store.root={root}")
    return job, root, run_train(job)
